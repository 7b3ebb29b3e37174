//! The MIL loop as a virtual ECU over XCP on Ethernet (UDP): `host-sim serve`.
//!
//! The calibration region with its reference and working page is the firmware's
//! ([`firmware::xcp_pages`], the target's XCP program has the same); the controller takes the
//! page the ECU uses at a safe point — only between shifts — and only if it passes the whole
//! validation (the rules between parameters too); a page that does not is refused and the
//! controller keeps what it had. Beside it the measurement area, rewritten at every tick of
//! the controller task, where the running DAQ lists are sampled, and the driver's inputs the
//! tool may write (checked, and used instead of the scenario's while their override is on).

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use calibration_map::Calibration;
use firmware::CalSource;
use xcp::slave::{MemError, Segment, Target};
use xcp::Slave;

use crate::mil::{Loop, Sample};
use crate::plant::params::PlantParams;
use crate::scenario::Scenario;

/// The measurement area: the loop's signals as f32, little-endian, rewritten at every tick of
/// the controller task (event 0), in the virtual ECU's RAM.
pub const MEAS_BASE_ADDRESS: u32 = 0x2000_7000;
/// The signals of the measurement area, in order: name, unit, and where a logged step has it.
pub type Signal = (&'static str, &'static str, fn(&Sample) -> f64);
pub const MEASUREMENTS: [Signal; 24] = [
    ("time_s", "s", |s| s.t_s),
    ("engine_rpm", "rpm", |s| s.engine_rpm),
    ("turbine_rpm", "rpm", |s| s.turbine_rpm),
    ("output_rpm", "rpm", |s| s.output_rpm),
    ("wheel_output_rpm", "rpm", |s| s.wheel_output_rpm),
    ("vehicle_speed_m_s", "m/s", |s| s.vehicle_speed_m_s),
    ("accel_m_s2", "m/s^2", |s| s.accel_m_s2),
    ("throttle_pct", "%", |s| s.throttle_pct),
    ("engine_torque_nm", "Nm", |s| s.engine_torque_nm),
    ("output_torque_nm", "Nm", |s| s.output_torque_nm),
    ("cmd_c1_bar", "bar", |s| s.cmd_bar[0]),
    ("cmd_c2_bar", "bar", |s| s.cmd_bar[1]),
    ("cmd_c3_bar", "bar", |s| s.cmd_bar[2]),
    ("cmd_b1_bar", "bar", |s| s.cmd_bar[3]),
    ("cmd_b2_bar", "bar", |s| s.cmd_bar[4]),
    ("chamber_c1_bar", "bar", |s| s.chamber_bar[0]),
    ("chamber_c2_bar", "bar", |s| s.chamber_bar[1]),
    ("chamber_c3_bar", "bar", |s| s.chamber_bar[2]),
    ("chamber_b1_bar", "bar", |s| s.chamber_bar[3]),
    ("chamber_b2_bar", "bar", |s| s.chamber_bar[4]),
    ("gear", "-", |s| f64::from(s.gear.number())),
    ("target_gear", "-", |s| f64::from(s.target_gear.number())),
    ("phase", "-", |s| phase_code(s.phase)),
    ("torque_reduction_nm", "Nm", |s| s.torque_reduction_nm),
];
const MEAS_LEN: usize = 4 * MEASUREMENTS.len();
/// The controller task's event: channel 0, every task period.
pub static EVENTS: [xcp::daq::Event; 1] = [xcp::daq::Event {
    name: "controller task",
    cycle_ms: 1,
}];

/// The driver's inputs, writable by the tool (f32 each): while `override` is 1 they replace
/// the scenario's — a test or an engineer commands a shift from the tool.
pub const DRIVER_BASE_ADDRESS: u32 = 0x2000_7100;
/// Name, smallest and largest value of each driver input, in order.
pub const DRIVER_INPUTS: [(&str, f32, f32); 5] = [
    ("override", 0.0, 1.0),
    ("throttle_pct", 0.0, 100.0),
    ("brake", 0.0, 1.0),
    // P 0, R 1, N 2, D 3.
    ("selector", 0.0, 3.0),
    // 0 the schedule, 1..6 a forward gear.
    ("gear_request", 0.0, 6.0),
];
const DRIVER_LEN: usize = 4 * DRIVER_INPUTS.len();

/// A driver input's address.
pub fn driver_address(name: &str) -> Option<u32> {
    DRIVER_INPUTS
        .iter()
        .position(|(n, _, _)| *n == name)
        .map(|k| DRIVER_BASE_ADDRESS + 4 * k as u32)
}

/// The driver state the inputs hold, if the override is on.
fn driver_state(bytes: &[u8; DRIVER_LEN]) -> Option<crate::scenario::DriverState> {
    let v: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    if v[0] < 0.5 {
        return None;
    }
    use firmware::Selector::*;
    Some(crate::scenario::DriverState {
        throttle_pct: f64::from(v[1]),
        brake: f64::from(v[2]),
        selector: [P, R, N, D][(v[3].round() as usize).min(3)],
        gear_request: calibration_map::Gear::forward(v[4].round() as i8),
    })
}

/// A measurement's address.
pub fn measurement_address(name: &str) -> Option<u32> {
    MEASUREMENTS
        .iter()
        .position(|(n, _, _)| *n == name)
        .map(|k| MEAS_BASE_ADDRESS + 4 * k as u32)
}

/// The phase as a number (Idle 0, Fill 1, Torque 2, Speed 3, ShiftEnd 4, RapidRamp 5).
pub fn phase_code(p: firmware::Phase) -> f64 {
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
pub fn measurement_bytes(s: &Sample) -> [u8; MEAS_LEN] {
    let mut out = [0u8; MEAS_LEN];
    for (dst, (_, _, get)) in out.chunks_exact_mut(4).zip(MEASUREMENTS) {
        dst.copy_from_slice(&(get(s) as f32).to_le_bytes());
    }
    out
}

pub use firmware::xcp_pages::{CalibrationPages, A2L_NAME};

/// The virtual ECU's memory as the tool reaches it: the calibration pages, and the
/// measurement area in its RAM (read-only to the tool).
pub struct HostTarget {
    pub pages: CalibrationPages,
    pub measurements: [u8; MEAS_LEN],
    pub driver: [u8; DRIVER_LEN],
}

impl Target for HostTarget {
    fn read(&mut self, address: u32, ext: u8, out: &mut [u8]) -> Result<(), MemError> {
        // The driver inputs lie above the measurement area: looked at first.
        for (area, base) in [
            (&self.driver[..], DRIVER_BASE_ADDRESS),
            (&self.measurements[..], MEAS_BASE_ADDRESS),
        ] {
            if let Some(at) = address.checked_sub(base) {
                let at = at as usize;
                let src = area
                    .get(at..at.saturating_add(out.len()))
                    .ok_or(MemError::OutOfRange)?;
                out.copy_from_slice(src);
                return Ok(());
            }
        }
        self.pages.read(address, ext, out)
    }
    fn write(&mut self, address: u32, ext: u8, data: &[u8]) -> Result<(), MemError> {
        if let Some(at) = address.checked_sub(DRIVER_BASE_ADDRESS) {
            let at = at as usize;
            let mut next = self.driver;
            next.get_mut(at..at.saturating_add(data.len()))
                .ok_or(MemError::OutOfRange)?
                .copy_from_slice(data);
            // Every input in its range, whole numbers where it names a position.
            for (k, (_, lo, hi)) in DRIVER_INPUTS.iter().enumerate() {
                let v = f32::from_le_bytes([
                    next[4 * k],
                    next[4 * k + 1],
                    next[4 * k + 2],
                    next[4 * k + 3],
                ]);
                // The selector and the gear request name positions: whole numbers.
                let whole = k < 3 || v.fract() == 0.0;
                if !(v >= *lo && v <= *hi && whole) {
                    return Err(MemError::OutOfRange);
                }
            }
            self.driver = next;
            return Ok(());
        }
        if address >= MEAS_BASE_ADDRESS {
            return Err(MemError::WriteProtected);
        }
        self.pages.write(address, ext, data)
    }
    fn id(&self, kind: u8) -> &[u8] {
        self.pages.id(kind)
    }
    fn segment(&self, n: u8) -> Option<Segment> {
        self.pages.segment(n)
    }
    fn segments(&self) -> u8 {
        self.pages.segments()
    }
    fn page_properties(&self, segment: u8, page: u8) -> Option<u8> {
        self.pages.page_properties(segment, page)
    }
    fn set_page(&mut self, mode: u8, segment: u8, page: u8) -> Result<(), u8> {
        self.pages.set_page(mode, segment, page)
    }
    fn page(&self, mode: u8, segment: u8) -> Result<u8, u8> {
        self.pages.page(mode, segment)
    }
    fn copy_page(&mut self, from: (u8, u8), to: (u8, u8)) -> Result<(), u8> {
        self.pages.copy_page(from, to)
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
    /// Ended by the caller's stop (Ctrl-C) before the scenario and its linger were over; a
    /// connected master was sent EV_SESSION_TERMINATED.
    pub interrupted: bool,
}

/// Serves the MIL loop of `scenario` over XCP until the scenario ends (and `linger_s` after),
/// or until `stop()` says so (checked at least every 50 ms of simulation and after every wait
/// for a datagram).
pub fn serve(
    scenario: &Scenario,
    cal: Calibration,
    opts: &ServeOptions,
    mut ready: impl FnMut(SocketAddr),
    stop: impl Fn() -> bool,
) -> Result<ServeReport, String> {
    let sock = UdpSocket::bind(opts.address).map_err(|e| format!("{}: {e}", opts.address))?;
    // A short blocking wait instead of a sleep: a command is answered as soon as it arrives.
    sock.set_read_timeout(Some(Duration::from_millis(1)))
        .map_err(|e| format!("socket: {e}"))?;
    let local = sock.local_addr().map_err(|e| format!("socket: {e}"))?;
    ready(local);
    let plant = PlantParams::default();
    let mut lp = Loop::new(scenario, cal, CalSource::Flash, &plant);
    let mut mem = HostTarget {
        pages: CalibrationPages::new(&cal),
        measurements: [0; MEAS_LEN],
        driver: [0; DRIVER_LEN],
    };
    let mut slave = Slave::new(&EVENTS);
    let mut master: Option<SocketAddr> = None;
    let mut report = ServeReport::default();
    let mut buf = [0u8; 2048];
    let mut out = [0u8; 4096];
    let start = Instant::now();
    let mut ended_at: Option<Instant> = None;
    let h = plant.step_s;
    loop {
        if stop() {
            // Tell the master the session is over rather than leave it to time out.
            let k = slave.terminate_session(&mut out);
            if let (true, Some(m)) = (k > 0, master) {
                let _ = sock.send_to(&out[..k], m);
            }
            report.interrupted = true;
            break;
        }
        loop {
            match sock.recv_from(&mut buf) {
                Ok((n, from)) => {
                    report.datagrams += 1;
                    // One master at a time: another address is not answered while connected.
                    if slave.connected() && master.is_some_and(|m| m != from) {
                        continue;
                    }
                    let k = slave.datagram(&mut mem, &buf[..n], &mut out);
                    master = slave.connected().then_some(from);
                    if k > 0 {
                        report.answers += 1;
                        let _ = sock.send_to(&out[..k], from);
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock
                            | std::io::ErrorKind::TimedOut
                            // A signal (Ctrl-C) interrupted the wait: the stop check is next.
                            | std::io::ErrorKind::Interrupted
                    ) =>
                {
                    break
                }
                Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => continue,
                Err(e) => return Err(format!("socket: {e}")),
            }
        }
        // The safe point: between shifts.
        if mem.pages.pending && lp.controller.shift().is_none() {
            mem.pages.pending = false;
            match mem.pages.ecu_calibration() {
                Ok(c) => {
                    if lp.controller.replace_calibration(c) {
                        report.taken += 1;
                    }
                }
                Err(e) => report.refused.push(e.to_string()),
            }
        }
        lp.driver_override = driver_state(&mem.driver);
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
                mem.measurements = measurement_bytes(&sample);
                slave.set_clock_us((sample.t_s * 1e6).round() as u32);
                if slave.daq_running() {
                    let k = slave.daq_event(&mut mem, 0, &mut out);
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
