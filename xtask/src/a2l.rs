//! ASAM MCD-2 MC 1.71 description of the calibration region, generated from the parameter table.
//!
//! One flat CHARACTERISTIC per parameter (VALUE for scalars, CURVE with a COM_AXIS for curves),
//! AXIS_PTS for shared axes, FLOAT32_IEEE record layouts, one COMPU_METHOD per unit, limits from
//! the table, little-endian byte order (MSB_LAST), a MEMORY_SEGMENT over the whole region and one
//! GROUP per table group. Beside it the adaptation region: its own MEMORY_SEGMENT and one
//! READ_ONLY CHARACTERISTIC per learned value (the controller writes them, tools only read). No TYPEDEF/INSTANCE: INCA does not accept them. Addresses are the
//! image's: header length plus the parameter's payload offset. The XCP parts (A2ML, IF_DATA
//! XCP, the segment's pages, each measurement's event) are [`xcp`]'s.

use std::fmt::Write as _;
use std::net::SocketAddr;

use calibration_map::desc::{params, Kind, Unit};
use calibration_map::image::{payload_address, ADAPT_BASE_ADDRESS, ADAPT_REGION_SIZE};
use calibration_map::{Element, Upshift, CAL_BASE_ADDRESS, CAL_REGION_SIZE, GROUPS, LAYOUT_ID};
use firmware::adaptation;
use host_sim::xcp_ecu::{DRIVER_BASE_ADDRESS, DRIVER_INPUTS, MEASUREMENTS, MEAS_BASE_ADDRESS};

pub mod xcp;

/// Name of the COMPU_METHOD of a unit.
pub fn compu_method(u: Unit) -> String {
    format!("CM_{}", u.tag())
}

/// A2L strings are ASCII in practice; map the few non-ASCII characters the table uses.
fn ascii(s: &str) -> String {
    let mut out = String::new();
    for c in s.trim().chars() {
        match c {
            '"' => out.push('\''),
            '\\' => out.push('/'),
            c if c.is_ascii() && !c.is_ascii_control() => out.push(c),
            c if c.is_whitespace() => out.push(' '),
            c => out.push_str(calibration_map::desc::ascii_spelling(c).unwrap_or("?")),
        }
    }
    // One line, bounded: calibration tools show it as a tooltip.
    let out = out.split_whitespace().collect::<Vec<_>>().join(" ");
    if out.len() > 250 {
        let cut = out[..247].rfind(' ').unwrap_or(247);
        format!("{}...", &out[..cut])
    } else {
        out
    }
}

/// The measurement units and their COMPU_METHODs.
fn measurement_units() -> Vec<(&'static str, String)> {
    let mut v: Vec<(&'static str, String)> = Vec::new();
    for (_, unit, _) in MEASUREMENTS {
        if !v.iter().any(|(u, _)| *u == unit) {
            v.push((unit, measurement_cm(unit)));
        }
    }
    v
}

fn measurement_cm(unit: &str) -> String {
    let tag: String = unit
        .chars()
        .map(|c| match c {
            '%' => 'p',
            '/' => '_',
            '^' => 'e',
            '-' => 'x',
            c => c,
        })
        .collect();
    format!("CM_msr_{tag}")
}

/// COMPU_METHOD of counters.
const COUNT_CM: &str = "CM_count";

/// One learned value of the adaptation region as the A2L shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct AdaptEntry {
    pub name: String,
    pub description: String,
    pub address: u32,
    /// `None`: a u32 counter.
    pub unit: Option<Unit>,
    pub min: f32,
    pub max: f32,
}

/// Every learned value of the adaptation region, at its address, its limits from the
/// calibration table's adaptation limits (their largest allowed value).
pub fn adaptation_entries() -> Vec<AdaptEntry> {
    let limit = |field: &str| {
        calibration_map::AdaptCal::ITEMS
            .iter()
            .find(|i| i.field == field)
            .map_or(f32::MAX, |i| i.max)
    };
    let at = |offset: usize| ADAPT_BASE_ADDRESS + offset as u32;
    let mut v = vec![AdaptEntry {
        name: "scmwf_cnt_AdptWrites".into(),
        description: "Times the controller has written the adaptation region".into(),
        address: at(adaptation::WRITES_OFFSET),
        unit: None,
        min: 0.0,
        max: 4294967295.0,
    }];
    let ft = limit("fill_limit_ms");
    let (kp, g) = (limit("kiss_limit_bar"), limit("gain_limit_pct"));
    let rel = limit("release_limit_bar");
    for (l, (load, in_words)) in adaptation::LOAD_NAMES
        .iter()
        .zip(adaptation::LOAD_WORDS)
        .enumerate()
    {
        for (k, u) in Upshift::ALL.iter().enumerate() {
            for (b, band) in adaptation::BAND_NAMES.iter().enumerate() {
                v.push(AdaptEntry {
                    name: format!("scmwf_ms_{}AdptFt{band}{load}", u.name()),
                    description: format!(
                        "Learned fill-time offset on {} FillOC1FT, {} oil, {in_words} (ms)",
                        u.name(),
                        band.to_lowercase()
                    ),
                    address: at(adaptation::fill_time_offset(l, k, b)),
                    unit: Some(Unit::Ms),
                    min: -ft,
                    max: ft,
                });
            }
            v.push(AdaptEntry {
                name: format!("scmwf_pct_{}AdptGain{load}", u.name()),
                description: format!(
                    "Learned torque-gain correction of {}'s on-coming {} at {in_words} (% of TrqGain)",
                    u.name(),
                    u.on_coming().name()
                ),
                address: at(adaptation::gain_offset(l, k)),
                unit: Some(Unit::Pct),
                min: -g,
                max: g,
            });
            for (b, band) in adaptation::BAND_NAMES.iter().enumerate() {
                let Some(og) = u.off_going() else { break };
                v.push(AdaptEntry {
                    name: format!("scmwf_bar_{}AdptRel{band}{load}", u.name()),
                    description: format!(
                        "Learned release offset of {}'s off-going {}, {} oil, {in_words}: its torque-phase ramp ends this far below its kiss point (bar)",
                        u.name(),
                        og.name(),
                        band.to_lowercase()
                    ),
                    address: at(adaptation::release_offset(l, k, b)),
                    unit: Some(Unit::Bar),
                    min: -rel,
                    max: 0.0,
                });
            }
            v.push(AdaptEntry {
                name: format!("scmwf_cnt_{}AdptShifts{load}", u.name()),
                description: format!("{} shifts learned from at {in_words}", u.name()),
                address: at(adaptation::shifts_offset(l, k)),
                unit: None,
                min: 0.0,
                max: 4294967295.0,
            });
        }
        for e in Element::ALL {
            let n = e.name();
            v.push(AdaptEntry {
                name: format!("scmwf_bar_{n}AdptKp{load}"),
                description: format!(
                    "Learned kiss-point offset of {n} at {in_words} (on its KissP and the fills' KP, bar)"
                ),
                address: at(adaptation::kiss_offset(l, e.index())),
                unit: Some(Unit::Bar),
                min: -kp,
                max: kp,
            });
        }
    }
    v
}

fn num(v: f32) -> String {
    // Shortest round-trip decimal, with an exponent where that is shorter.
    format!("{v:?}")
}

/// The whole A2L text, with the ECU reached over XCP on UDP at [`xcp::default_address`].
pub fn generate() -> String {
    generate_for(xcp::default_address())
}

/// The whole A2L text, with the ECU reached over XCP on UDP at `address`.
pub fn generate_for(address: SocketAddr) -> String {
    let mut a = String::new();
    let w = &mut a;
    let _ = writeln!(
        w,
        "/* Generated by `cargo xtask calib a2l` from calibration-map, do not edit. */"
    );
    let _ = writeln!(w, "ASAP2_VERSION 1 71");
    let _ = writeln!(
        w,
        "/begin PROJECT {} \"Six-speed automatic: shift controller calibration\"",
        firmware::xcp_pages::A2L_NAME
    );
    let _ = writeln!(
        w,
        "  /begin HEADER \"Calibration region of the TCU shift controller\""
    );
    let _ = writeln!(w, "    VERSION \"layout 0x{LAYOUT_ID:08X}\"");
    let _ = writeln!(w, "  /end HEADER");
    let _ = writeln!(w, "  /begin MODULE ShiftController \"Shift controller calibration (layout 0x{LAYOUT_ID:08X})\"");
    w.push_str(&xcp::a2ml());
    let _ = writeln!(w, "    /begin MOD_COMMON \"Cortex-M4F, little-endian\"");
    let _ = writeln!(w, "      BYTE_ORDER MSB_LAST");
    let _ = writeln!(w, "      ALIGNMENT_FLOAT32_IEEE 4");
    let _ = writeln!(w, "    /end MOD_COMMON");
    let _ = writeln!(w, "    /begin MOD_PAR \"Calibration region: 16-byte header (magic, layout id, length, CRC-32), then the parameters\"");
    let _ = writeln!(
        w,
        "      /begin MEMORY_SEGMENT CalibrationRegion \"Flashable calibration region\" DATA FLASH INTERN 0x{CAL_BASE_ADDRESS:X} 0x{CAL_REGION_SIZE:X} -1 -1 -1 -1 -1"
    );
    w.push_str(&xcp::segment_if_data());
    let _ = writeln!(w, "      /end MEMORY_SEGMENT");
    let _ = writeln!(
        w,
        "      /begin MEMORY_SEGMENT AdaptationRegion \"Learned offsets, written by the controller (read-only to tools)\" DATA FLASH INTERN 0x{ADAPT_BASE_ADDRESS:X} 0x{ADAPT_REGION_SIZE:X} -1 -1 -1 -1 -1"
    );
    let _ = writeln!(w, "      /end MEMORY_SEGMENT");
    let _ = writeln!(w, "    /end MOD_PAR");
    w.push_str(&xcp::module_if_data(address));
    let _ = writeln!(w, "    /begin RECORD_LAYOUT RL_VALUE_F32");
    let _ = writeln!(w, "      FNC_VALUES 1 FLOAT32_IEEE COLUMN_DIR DIRECT");
    let _ = writeln!(w, "    /end RECORD_LAYOUT");
    let _ = writeln!(w, "    /begin RECORD_LAYOUT RL_VALUE_U32");
    let _ = writeln!(w, "      FNC_VALUES 1 ULONG COLUMN_DIR DIRECT");
    let _ = writeln!(w, "    /end RECORD_LAYOUT");
    let _ = writeln!(w, "    /begin RECORD_LAYOUT RL_AXIS_F32");
    let _ = writeln!(w, "      AXIS_PTS_X 1 FLOAT32_IEEE INDEX_INCR DIRECT");
    let _ = writeln!(w, "    /end RECORD_LAYOUT");
    for u in Unit::ALL {
        let _ = writeln!(
            w,
            "    /begin COMPU_METHOD {} \"Physical value in {}\" IDENTICAL \"%12.6\" \"{}\"",
            compu_method(u),
            ascii(u.display()),
            ascii(u.display())
        );
        let _ = writeln!(w, "    /end COMPU_METHOD");
    }
    let _ = writeln!(
        w,
        "    /begin COMPU_METHOD {COUNT_CM} \"A count\" IDENTICAL \"%10.0\" \"-\""
    );
    let _ = writeln!(w, "    /end COMPU_METHOD");
    for p in params() {
        let name = p.to_string();
        let desc = ascii(p.item.description);
        let addr = payload_address(p.offset());
        let cm = compu_method(p.item.unit);
        let (lo, hi) = (num(p.item.min), num(p.item.max));
        match p.item.kind {
            Kind::Value => {
                let _ = writeln!(w, "    /begin CHARACTERISTIC {name} \"{desc}\"");
                let _ = writeln!(w, "      VALUE 0x{addr:X} RL_VALUE_F32 0 {cm} {lo} {hi}");
                let _ = writeln!(w, "      FORMAT \"%12.6\"");
                let _ = writeln!(w, "    /end CHARACTERISTIC");
            }
            Kind::Curve { axis } => {
                let ax = calibration_map::find(axis);
                let (acm, alo, ahi) = ax
                    .map(|a| (compu_method(a.item.unit), num(a.item.min), num(a.item.max)))
                    .unwrap_or_else(|| (cm.clone(), lo.clone(), hi.clone()));
                let _ = writeln!(w, "    /begin CHARACTERISTIC {name} \"{desc}\"");
                let _ = writeln!(w, "      CURVE 0x{addr:X} RL_VALUE_F32 0 {cm} {lo} {hi}");
                let _ = writeln!(
                    w,
                    "      /begin AXIS_DESCR COM_AXIS NO_INPUT_QUANTITY {acm} {} {alo} {ahi}",
                    p.item.len
                );
                let _ = writeln!(w, "        AXIS_PTS_REF {axis}");
                let _ = writeln!(w, "      /end AXIS_DESCR");
                let _ = writeln!(w, "    /end CHARACTERISTIC");
            }
            Kind::Axis => {
                let _ = writeln!(
                    w,
                    "    /begin AXIS_PTS {name} \"{desc}\" 0x{addr:X} NO_INPUT_QUANTITY RL_AXIS_F32 0 {cm} {} {lo} {hi}",
                    p.item.len
                );
                let _ = writeln!(w, "    /end AXIS_PTS");
            }
        }
    }
    for a in adaptation_entries() {
        let cm = a.unit.map_or(COUNT_CM.to_string(), compu_method);
        let rl = if a.unit.is_some() {
            "RL_VALUE_F32"
        } else {
            "RL_VALUE_U32"
        };
        let _ = writeln!(
            w,
            "    /begin CHARACTERISTIC {} \"{}\"",
            a.name, a.description
        );
        let _ = writeln!(
            w,
            "      VALUE 0x{:X} {rl} 0 {cm} {} {}",
            a.address,
            num(a.min),
            num(a.max)
        );
        let _ = writeln!(w, "      READ_ONLY");
        let _ = writeln!(w, "    /end CHARACTERISTIC");
    }
    // The virtual ECU's measurement area (`host-sim serve`), sampled at the controller task.
    for (unit, cm) in measurement_units() {
        let _ = writeln!(
            w,
            "    /begin COMPU_METHOD {cm} \"Measured value in {unit}\" IDENTICAL \"%12.4\" \"{unit}\""
        );
        let _ = writeln!(w, "    /end COMPU_METHOD");
    }
    for (k, (name, unit, _)) in MEASUREMENTS.iter().enumerate() {
        let cm = measurement_cm(unit);
        let _ = writeln!(
            w,
            "    /begin MEASUREMENT msr_{name} \"{name} ({unit}), at every controller tick\" FLOAT32_IEEE {cm} 0 0 -1e9 1e9"
        );
        let _ = writeln!(
            w,
            "      ECU_ADDRESS 0x{:X}",
            MEAS_BASE_ADDRESS + 4 * k as u32
        );
        w.push_str(&xcp::measurement_if_data());
        let _ = writeln!(w, "    /end MEASUREMENT");
    }
    // The driver's inputs a tool may write (READ_WRITE), with their ranges.
    for (k, (name, lo, hi)) in DRIVER_INPUTS.iter().enumerate() {
        let _ = writeln!(
            w,
            "    /begin MEASUREMENT drv_{name} \"Driver input {name}, used while drv_override is 1\" FLOAT32_IEEE {COUNT_CM} 0 0 {} {}",
            num(*lo),
            num(*hi)
        );
        let _ = writeln!(
            w,
            "      ECU_ADDRESS 0x{:X}",
            DRIVER_BASE_ADDRESS + 4 * k as u32
        );
        let _ = writeln!(w, "      READ_WRITE");
        let _ = writeln!(w, "    /end MEASUREMENT");
    }
    let _ = writeln!(
        w,
        "    /begin GROUP measurements \"The virtual ECU's signals (host-sim serve)\" ROOT"
    );
    let _ = writeln!(w, "      /begin REF_MEASUREMENT");
    for (name, _, _) in MEASUREMENTS {
        let _ = writeln!(w, "        msr_{name}");
    }
    for (name, _, _) in DRIVER_INPUTS {
        let _ = writeln!(w, "        drv_{name}");
    }
    let _ = writeln!(w, "      /end REF_MEASUREMENT");
    let _ = writeln!(w, "    /end GROUP");
    let _ = writeln!(
        w,
        "    /begin GROUP adaptation \"Learned offsets (adaptation region, read-only)\" ROOT"
    );
    let _ = writeln!(w, "      /begin REF_CHARACTERISTIC");
    for a in adaptation_entries() {
        let _ = writeln!(w, "        {}", a.name);
    }
    let _ = writeln!(w, "      /end REF_CHARACTERISTIC");
    let _ = writeln!(w, "    /end GROUP");
    for g in GROUPS {
        let _ = writeln!(
            w,
            "    /begin GROUP {} \"Parameter group {}\" ROOT",
            g.field, g.field
        );
        let members: Vec<String> = params()
            .filter(|p| p.group.field == g.field && p.item.kind != Kind::Axis)
            .map(|p| p.to_string())
            .collect();
        if !members.is_empty() {
            let _ = writeln!(w, "      /begin REF_CHARACTERISTIC");
            for m in members {
                let _ = writeln!(w, "        {m}");
            }
            let _ = writeln!(w, "      /end REF_CHARACTERISTIC");
        }
        let _ = writeln!(w, "    /end GROUP");
    }
    let _ = writeln!(w, "  /end MODULE");
    let _ = writeln!(w, "/end PROJECT");
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a2lfile_parses_it_strictly_and_finds_no_problems() {
        let text = generate();
        let (file, log) = a2lfile::load_from_string(&text, None, true).expect("strict parse");
        assert!(log.is_empty(), "{log:?}");
        let problems = file.check();
        assert!(problems.is_empty(), "{problems:?}");
        let m = &file.project.module[0];
        let n_axes = params().filter(|p| p.item.kind == Kind::Axis).count();
        let n_adapt = adaptation_entries().len();
        assert_eq!(
            m.characteristic.len() + m.axis_pts.len(),
            params().count() + n_adapt
        );
        assert_eq!(m.axis_pts.len(), n_axes);
        let read_only = m
            .characteristic
            .iter()
            .filter(|c| c.read_only.is_some())
            .count();
        assert_eq!(
            read_only, n_adapt,
            "exactly the learned values are read-only"
        );
    }

    /// Every IF_DATA of `text` and whether it matched the file's A2ML.
    fn if_data_validity(text: &str) -> Vec<bool> {
        let (file, _) = a2lfile::load_from_string(text, None, true).expect("strict parse");
        let m = &file.project.module[0];
        let mut v: Vec<bool> = m.if_data.iter().map(|d| d.ifdata_valid).collect();
        let par = m.mod_par.as_ref().expect("MOD_PAR");
        for s in &par.memory_segment {
            v.extend(s.if_data.iter().map(|d| d.ifdata_valid));
        }
        for x in &m.measurement {
            v.extend(x.if_data.iter().map(|d| d.ifdata_valid));
        }
        v
    }

    #[test]
    fn every_if_data_xcp_follows_the_a2ml_it_declares() {
        let text = generate_for("192.168.7.2:5556".parse().unwrap());
        let valid = if_data_validity(&text);
        // The module's, the calibration segment's and one per signal of the measurement area.
        assert_eq!(valid.len(), 2 + MEASUREMENTS.len());
        assert!(valid.iter().all(|v| *v), "{valid:?}");
        assert!(text.contains("/begin XCP_ON_UDP_IP 0x0100 5556 ADDRESS \"192.168.7.2\""));
        for (_, name) in ::xcp::codes::OPTIONAL_COMMANDS {
            assert!(text.contains(&format!("OPTIONAL_CMD {name}\n")), "{name}");
        }
        // The check can fail: a port that is not a number no longer matches the grammar.
        let broken = text.replace("0x0100 5556 ADDRESS", "0x0100 port ADDRESS");
        assert!(!if_data_validity(&broken)[0]);
    }

    #[test]
    fn every_group_lists_its_characteristics() {
        let text = generate();
        let (file, _) = a2lfile::load_from_string(&text, None, true).unwrap();
        let m = &file.project.module[0];
        assert_eq!(m.group.len(), GROUPS.len() + 2);
        let listed: usize = m
            .group
            .iter()
            .filter_map(|g| g.ref_characteristic.as_ref())
            .map(|r| r.identifier_list.len())
            .sum();
        assert_eq!(listed, m.characteristic.len());
    }

    #[test]
    fn every_address_matches_the_image_layout() {
        let text = generate();
        let (file, _) = a2lfile::load_from_string(&text, None, true).unwrap();
        let m = &file.project.module[0];
        for p in params() {
            let name = p.to_string();
            let want = CAL_BASE_ADDRESS + 16 + p.offset() as u32;
            let got = m
                .characteristic
                .iter()
                .find(|c| c.get_name() == name)
                .map(|c| c.address)
                .or_else(|| {
                    m.axis_pts
                        .iter()
                        .find(|a| a.get_name() == name)
                        .map(|a| a.address)
                })
                .unwrap_or_else(|| panic!("{name} missing"));
            assert_eq!(got, want, "{name}");
        }
    }

    #[test]
    fn every_signal_of_the_measurement_area_is_a_measurement_at_its_address() {
        let text = generate();
        let (file, _) = a2lfile::load_from_string(&text, None, true).unwrap();
        let m = &file.project.module[0];
        assert_eq!(
            m.measurement.len(),
            MEASUREMENTS.len() + DRIVER_INPUTS.len()
        );
        let writable = m
            .measurement
            .iter()
            .filter(|x| x.read_write.is_some())
            .count();
        assert_eq!(
            writable,
            DRIVER_INPUTS.len(),
            "only the driver's inputs are writable"
        );
        for (name, _, _) in MEASUREMENTS {
            let got = m
                .measurement
                .iter()
                .find(|x| x.get_name() == format!("msr_{name}"))
                .and_then(|x| x.ecu_address.as_ref())
                .map(|a| a.address);
            assert_eq!(got, host_sim::xcp_ecu::measurement_address(name), "{name}");
        }
    }

    #[test]
    fn the_learned_values_lie_in_the_adaptation_region_where_the_codec_puts_them() {
        let mut l = adaptation::Learned::ZERO;
        l.cell[2].fill_time_ms[3][2] = 7.5;
        l.cell[0].kiss_bar[4] = 0.5;
        l.cell[1].kiss_bar[4] = -0.25;
        l.cell[2].kiss_bar[4] = 0.125;
        l.cell[1].shifts[0] = 9;
        l.cell[2].release_bar[1][0] = -0.0625;
        l.cell[1].release_bar[4][2] = -0.03125;
        let region = adaptation::encode_region(&l, 4);
        let at = |name: &str| {
            let e = adaptation_entries()
                .into_iter()
                .find(|e| e.name == name)
                .unwrap();
            let o = (e.address - ADAPT_BASE_ADDRESS) as usize;
            assert!(o + 4 <= ADAPT_REGION_SIZE);
            [region[o], region[o + 1], region[o + 2], region[o + 3]]
        };
        assert_eq!(
            f32::from_le_bytes(at("scmwf_ms_D4D5AdptFtHotHighLoad")),
            7.5
        );
        assert_eq!(
            f32::from_le_bytes(at("scmwf_ms_D4D5AdptFtHotPartLoad")),
            0.0
        );
        assert_eq!(f32::from_le_bytes(at("scmwf_bar_B2AdptKpLightLoad")), 0.5);
        assert_eq!(f32::from_le_bytes(at("scmwf_bar_B2AdptKpPartLoad")), -0.25);
        assert_eq!(f32::from_le_bytes(at("scmwf_bar_B2AdptKpHighLoad")), 0.125);
        assert_eq!(
            u32::from_le_bytes(at("scmwf_cnt_D1D2AdptShiftsPartLoad")),
            9
        );
        assert_eq!(
            f32::from_le_bytes(at("scmwf_bar_D2D3AdptRelColdHighLoad")),
            -0.0625
        );
        assert_eq!(
            f32::from_le_bytes(at("scmwf_bar_D5D6AdptRelHotPartLoad")),
            -0.03125
        );
        assert_eq!(
            f32::from_le_bytes(at("scmwf_bar_D2D3AdptRelWarmHighLoad")),
            0.0
        );
        // D1D2's off-going is a one-way clutch: no release.
        assert!(!adaptation_entries()
            .iter()
            .any(|e| e.name.starts_with("scmwf_bar_D1D2AdptRel")));
        assert_eq!(u32::from_le_bytes(at("scmwf_cnt_AdptWrites")), 4);
    }

    use a2lfile::A2lObjectName;
}
