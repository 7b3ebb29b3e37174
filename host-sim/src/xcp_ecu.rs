//! The MIL loop as a virtual ECU over XCP on Ethernet (UDP): `host-sim serve`.
//!
//! One calibration segment, the calibration region at its flash address, with two pages as an
//! ECU has them: page 0 the reference page (the flashed image, read-only), page 1 the working
//! page in RAM (it starts as the reference's copy). A download is checked against the range of
//! every parameter it touches and refused with ERR_OUT_OF_RANGE, nothing applied, if it breaks
//! one; the header is write-protected. The controller takes the working page (if the ECU
//! accesses it) at a safe point — only between shifts — and only a page that passes the
//! firmware's whole validation (the rules between parameters too); a page that does not stays
//! pending and the controller keeps what it had.

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use calibration_map::desc::params;
use calibration_map::image::{
    payload_of, Region, CAL_BASE_ADDRESS, CAL_REGION_SIZE, HEADER_LEN, IMAGE_LEN,
};
use calibration_map::validate::{check_param, validate_payload};
use calibration_map::{encode_region, Calibration};
use firmware::CalSource;
use xcp::codes::*;
use xcp::slave::{MemError, Segment, Target};
use xcp::Slave;

use crate::mil::Loop;
use crate::plant::params::PlantParams;
use crate::scenario::Scenario;

/// The measurement area: the loop's signals as f32, little-endian, rewritten at every tick of
/// the controller task (event 0), in the virtual ECU's RAM.
pub const MEAS_BASE_ADDRESS: u32 = 0x2000_7000;
/// The signals of the measurement area, in order: name, unit.
pub const MEASUREMENTS: [(&str, &str); 24] = [
    ("time_s", "s"),
    ("engine_rpm", "rpm"),
    ("turbine_rpm", "rpm"),
    ("output_rpm", "rpm"),
    ("wheel_output_rpm", "rpm"),
    ("vehicle_speed_m_s", "m/s"),
    ("accel_m_s2", "m/s^2"),
    ("throttle_pct", "%"),
    ("engine_torque_nm", "Nm"),
    ("output_torque_nm", "Nm"),
    ("cmd_c1_bar", "bar"),
    ("cmd_c2_bar", "bar"),
    ("cmd_c3_bar", "bar"),
    ("cmd_b1_bar", "bar"),
    ("cmd_b2_bar", "bar"),
    ("chamber_c1_bar", "bar"),
    ("chamber_c2_bar", "bar"),
    ("chamber_c3_bar", "bar"),
    ("chamber_b1_bar", "bar"),
    ("chamber_b2_bar", "bar"),
    ("gear", "-"),
    ("target_gear", "-"),
    ("phase", "-"),
    ("torque_reduction_nm", "Nm"),
];
const MEAS_LEN: usize = 4 * MEASUREMENTS.len();
/// The controller task's event: channel 0, every task period.
pub static EVENTS: [xcp::daq::Event; 1] = [xcp::daq::Event {
    name: "controller task",
    cycle_ms: 1,
}];

/// A measurement's address.
pub fn measurement_address(name: &str) -> Option<u32> {
    MEASUREMENTS
        .iter()
        .position(|(n, _)| *n == name)
        .map(|k| MEAS_BASE_ADDRESS + 4 * k as u32)
}

/// The phase as a number (Idle 0, Fill 1, Torque 2, Speed 3, ShiftEnd 4, RapidRamp 5).
fn phase_code(p: firmware::Phase) -> f32 {
    use firmware::Phase::*;
    match p {
        Idle => 0.0,
        Fill => 1.0,
        Torque => 2.0,
        Speed => 3.0,
        ShiftEnd => 4.0,
        RapidRamp => 5.0,
    }
}

/// The measurement area's bytes for a logged step.
pub fn measurement_bytes(s: &crate::mil::Sample) -> [u8; MEAS_LEN] {
    let v: [f64; 24] = [
        s.t_s,
        s.engine_rpm,
        s.turbine_rpm,
        s.output_rpm,
        s.wheel_output_rpm,
        s.vehicle_speed_m_s,
        s.accel_m_s2,
        s.throttle_pct,
        s.engine_torque_nm,
        s.output_torque_nm,
        s.cmd_bar[0],
        s.cmd_bar[1],
        s.cmd_bar[2],
        s.cmd_bar[3],
        s.cmd_bar[4],
        s.chamber_bar[0],
        s.chamber_bar[1],
        s.chamber_bar[2],
        s.chamber_bar[3],
        s.chamber_bar[4],
        f64::from(s.gear.number()),
        f64::from(s.target_gear.number()),
        f64::from(phase_code(s.phase)),
        s.torque_reduction_nm,
    ];
    let mut out = [0u8; MEAS_LEN];
    for (dst, x) in out.chunks_exact_mut(4).zip(v) {
        dst.copy_from_slice(&(x as f32).to_le_bytes());
    }
    out
}

/// The A2L's name, as GET_ID (ASAM-MC2 file name without path and extension) gives it.
pub const A2L_NAME: &str = "TcuShiftCalibration";
/// Page properties (GET_PAGE_INFO): the reference page readable by ECU and XCP, the working
/// page readable and writable by both.
const REFERENCE_PAGE_PROPERTIES: u8 = 0x0F;
const WORKING_PAGE_PROPERTIES: u8 = 0x3F;

/// The calibration segment as the tool and the controller see it.
pub struct CalibrationPages {
    reference: Region,
    working: Region,
    ecu_page: u8,
    xcp_page: u8,
    /// The ECU's page changed (a download to the page it uses, a switch, a copy) and has not
    /// been taken yet.
    pub pending: bool,
    /// The measurement area.
    pub measurements: [u8; MEAS_LEN],
}

impl CalibrationPages {
    pub fn new(cal: &Calibration) -> CalibrationPages {
        let reference = encode_region(cal);
        CalibrationPages {
            reference,
            working: reference,
            ecu_page: 1,
            xcp_page: 1,
            pending: false,
            measurements: [0; MEAS_LEN],
        }
    }

    fn page(&self, p: u8) -> &Region {
        if p == 0 {
            &self.reference
        } else {
            &self.working
        }
    }

    /// The calibration of the page the ECU uses, if it passes the firmware's validation.
    pub fn ecu_calibration(&self) -> Result<Calibration, String> {
        let payload = payload_of(self.page(self.ecu_page)).ok_or("no payload")?;
        validate_payload(payload).map_err(|e| e.to_string())
    }
}

fn offset_of(address: u32, len: usize) -> Result<usize, MemError> {
    let at = address
        .checked_sub(CAL_BASE_ADDRESS)
        .ok_or(MemError::OutOfRange)? as usize;
    if at.checked_add(len).is_none_or(|end| end > CAL_REGION_SIZE) {
        return Err(MemError::OutOfRange);
    }
    Ok(at)
}

impl Target for CalibrationPages {
    fn read(&mut self, address: u32, _ext: u8, out: &mut [u8]) -> Result<(), MemError> {
        if let Some(at) = address.checked_sub(MEAS_BASE_ADDRESS) {
            let at = at as usize;
            let src = self
                .measurements
                .get(at..at.saturating_add(out.len()))
                .ok_or(MemError::OutOfRange)?;
            out.copy_from_slice(src);
            return Ok(());
        }
        let at = offset_of(address, out.len())?;
        out.copy_from_slice(&self.page(self.xcp_page)[at..at + out.len()]);
        Ok(())
    }

    fn write(&mut self, address: u32, _ext: u8, data: &[u8]) -> Result<(), MemError> {
        let at = offset_of(address, data.len())?;
        if self.xcp_page == 0 || at < HEADER_LEN || at + data.len() > IMAGE_LEN {
            return Err(MemError::WriteProtected);
        }
        // Try the write on a copy; every parameter it touches must stay in range.
        let mut next = self.working;
        next[at..at + data.len()].copy_from_slice(data);
        let payload = payload_of(&next).ok_or(MemError::OutOfRange)?;
        let (lo, hi) = (at - HEADER_LEN, at - HEADER_LEN + data.len());
        for p in params() {
            let (s, e) = (p.offset(), p.offset() + 4 * p.item.len);
            if s < hi && lo < e && check_param(payload, p).is_err() {
                return Err(MemError::OutOfRange);
            }
        }
        self.working = next;
        if self.ecu_page == 1 {
            self.pending = true;
        }
        Ok(())
    }

    fn id(&self, kind: u8) -> &[u8] {
        match kind {
            ID_ASAM_MC2_FILENAME => A2L_NAME.as_bytes(),
            _ => b"host-sim virtual TCU",
        }
    }

    fn segment(&self, n: u8) -> Option<Segment> {
        (n == 0).then_some(Segment {
            address: CAL_BASE_ADDRESS,
            length: CAL_REGION_SIZE as u32,
            pages: 2,
        })
    }

    fn segments(&self) -> u8 {
        1
    }

    fn page_properties(&self, segment: u8, page: u8) -> Option<u8> {
        match (segment, page) {
            (0, 0) => Some(REFERENCE_PAGE_PROPERTIES),
            (0, 1) => Some(WORKING_PAGE_PROPERTIES),
            _ => None,
        }
    }

    fn set_page(&mut self, mode: u8, segment: u8, page: u8) -> Result<(), u8> {
        if segment != 0 && mode & CAL_PAGE_ALL == 0 {
            return Err(ERR_SEGMENT_NOT_VALID);
        }
        if page > 1 {
            return Err(ERR_PAGE_NOT_VALID);
        }
        if mode & (CAL_PAGE_ECU | CAL_PAGE_XCP) == 0 {
            return Err(ERR_MODE_NOT_VALID);
        }
        if mode & CAL_PAGE_ECU != 0 && self.ecu_page != page {
            self.ecu_page = page;
            self.pending = true;
        }
        if mode & CAL_PAGE_XCP != 0 {
            self.xcp_page = page;
        }
        Ok(())
    }

    fn page(&self, mode: u8, segment: u8) -> Result<u8, u8> {
        if segment != 0 {
            return Err(ERR_SEGMENT_NOT_VALID);
        }
        match mode {
            CAL_PAGE_ECU => Ok(self.ecu_page),
            CAL_PAGE_XCP => Ok(self.xcp_page),
            _ => Err(ERR_MODE_NOT_VALID),
        }
    }

    fn copy_page(&mut self, from: (u8, u8), to: (u8, u8)) -> Result<(), u8> {
        if from.0 != 0 || to.0 != 0 {
            return Err(ERR_SEGMENT_NOT_VALID);
        }
        if from.1 > 1 || to.1 > 1 {
            return Err(ERR_PAGE_NOT_VALID);
        }
        if to.1 == 0 {
            return Err(ERR_WRITE_PROTECTED);
        }
        self.working = *self.page(from.1);
        if self.ecu_page == 1 {
            self.pending = true;
        }
        Ok(())
    }
}

/// How `serve` runs.
#[derive(Clone, Debug)]
pub struct ServeOptions {
    pub address: SocketAddr,
    /// Simulated seconds per wall-clock second (1: real time; 0: as fast as possible).
    pub speed: f64,
    /// Keep answering this long (wall-clock s) after the scenario has ended.
    pub linger_s: f64,
}

/// What a serve session did.
#[derive(Clone, Debug, Default)]
pub struct ServeReport {
    pub datagrams: u64,
    pub answers: u64,
    /// Datagrams of DAQ samples sent.
    pub dtos: u64,
    /// Working pages the controller took, and pages it refused (rules between parameters).
    pub taken: u64,
    pub refused: Vec<String>,
    pub sim_s: f64,
}

/// Serves the MIL loop of `scenario` over XCP until the scenario ends (and `linger_s` after).
pub fn serve(
    scenario: &Scenario,
    cal: Calibration,
    opts: &ServeOptions,
    mut ready: impl FnMut(SocketAddr),
) -> Result<ServeReport, String> {
    let sock = UdpSocket::bind(opts.address).map_err(|e| format!("{}: {e}", opts.address))?;
    // A short blocking wait instead of a sleep: a command is answered as soon as it arrives.
    sock.set_read_timeout(Some(Duration::from_millis(1)))
        .map_err(|e| format!("socket: {e}"))?;
    let local = sock.local_addr().map_err(|e| format!("socket: {e}"))?;
    ready(local);
    let plant = PlantParams::default();
    let mut lp = Loop::new(scenario, cal, CalSource::Flash, &plant);
    let mut pages = CalibrationPages::new(&cal);
    let mut slave = Slave::new(&EVENTS);
    let mut master: Option<SocketAddr> = None;
    let mut report = ServeReport::default();
    let mut buf = [0u8; 2048];
    let mut out = [0u8; 4096];
    let start = Instant::now();
    let mut ended_at: Option<Instant> = None;
    let h = plant.step_s;
    loop {
        loop {
            match sock.recv_from(&mut buf) {
                Ok((n, from)) => {
                    report.datagrams += 1;
                    // One master at a time: another address is not answered while connected.
                    if slave.connected() && master.is_some_and(|m| m != from) {
                        continue;
                    }
                    let k = slave.datagram(&mut pages, &buf[..n], &mut out);
                    master = slave.connected().then_some(from);
                    if k > 0 {
                        report.answers += 1;
                        let _ = sock.send_to(&out[..k], from);
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    break
                }
                Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => continue,
                Err(e) => return Err(format!("socket: {e}")),
            }
        }
        // The safe point: between shifts.
        if pages.pending && lp.controller.shift().is_none() {
            pages.pending = false;
            match pages.ecu_calibration() {
                Ok(c) => {
                    if lp.controller.replace_calibration(c) {
                        report.taken += 1;
                    }
                }
                Err(e) => report.refused.push(e),
            }
        }
        let wall = start.elapsed().as_secs_f64();
        let until = if opts.speed > 0.0 {
            (wall * opts.speed).min(scenario.duration_s)
        } else {
            scenario.duration_s
        };
        // At most 50 ms of simulation between socket polls.
        let mut budget = (0.05 / h) as u64;
        while lp.time_s() + 0.5 * h < until && budget > 0 {
            let sample = lp.step(scenario);
            budget -= 1;
            if lp.tick_inputs.is_some() {
                // The controller ticked: the measurement area and the task's event.
                pages.measurements = measurement_bytes(&sample);
                slave.set_clock_us((sample.t_s * 1e6).round() as u32);
                if slave.daq_running() {
                    let k = slave.daq_event(&mut pages, 0, &mut out);
                    if let (true, Some(m)) = (k > 0, master) {
                        report.dtos += 1;
                        let _ = sock.send_to(&out[..k], m);
                    }
                }
            }
        }
        if lp.time_s() + 0.5 * h >= scenario.duration_s {
            let t = *ended_at.get_or_insert_with(Instant::now);
            if t.elapsed().as_secs_f64() >= opts.linger_s {
                break;
            }
        }
    }
    report.sim_s = lp.time_s();
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn addr(name: &str) -> u32 {
        let p = calibration_map::find(name).unwrap();
        CAL_BASE_ADDRESS + (HEADER_LEN + p.offset()) as u32
    }

    #[test]
    fn a_download_in_range_lands_on_the_working_page_one_out_of_range_changes_nothing() {
        let cal = Calibration::default();
        let mut pages = CalibrationPages::new(&cal);
        let fp = addr("scmwf_bar_D2D3FillOC1FP");
        pages.write(fp, 0, &2.2f32.to_le_bytes()).unwrap();
        assert!(pages.pending);
        assert_eq!(
            pages.ecu_calibration().unwrap().upshift[1].fill_fast_pressure_bar,
            2.2
        );
        let before = pages.working;
        assert_eq!(
            pages.write(fp, 0, &9.0f32.to_le_bytes()),
            Err(MemError::OutOfRange)
        );
        assert_eq!(
            pages.write(fp, 0, &f32::NAN.to_le_bytes()),
            Err(MemError::OutOfRange)
        );
        assert_eq!(pages.working, before);
        // The header and the reference page are write-protected.
        assert_eq!(
            pages.write(CAL_BASE_ADDRESS, 0, &[0; 4]),
            Err(MemError::WriteProtected)
        );
        pages.set_page(CAL_PAGE_XCP, 0, 0).unwrap();
        assert_eq!(
            pages.write(fp, 0, &2.0f32.to_le_bytes()),
            Err(MemError::WriteProtected)
        );
        // Reading the reference page gives the flashed value.
        let mut b = [0u8; 4];
        pages.read(fp, 0, &mut b).unwrap();
        assert_eq!(f32::from_le_bytes(b), 2.4);
    }

    #[test]
    fn a_working_page_breaking_a_rule_between_parameters_is_not_taken() {
        let cal = Calibration::default();
        let mut pages = CalibrationPages::new(&cal);
        // A downshift line above its upshift line: each value in range, the pair inconsistent.
        let dn = addr("scmwf_rpm_D3D2DnLine");
        pages.write(dn, 0, &600.0f32.to_le_bytes()).unwrap();
        assert!(pages.ecu_calibration().is_err());
    }
}
