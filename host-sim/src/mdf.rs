//! MDF4 measurement files of a trace (`--mdf F.mf4`), as CANape, INCA and asammdf open them.
//!
//! One channel group: the time master channel (s), then one channel per signal of the CSV
//! trace ([`crate::report::TRACE_COLUMNS`]) as f64 with its unit, named as the A2L names it
//! where the virtual ECU's measurement area has it (`msr_turbine_rpm`), else by its CSV name;
//! gear, target gear and phase as integers with value-to-text conversions (the A2L's codes),
//! the CSV's text columns (shift, timeout, fallback) likewise, each distinct text of the trace
//! one code. The header comment
//! names the calibration: layout id, the region's CRC-32 and every value changed from the
//! defaults. The writing is `mf4-rs`'s; only this module knows it, so it can be swapped.

use std::cell::RefCell;
use std::io::{Cursor, Seek, SeekFrom, Write};
use std::rc::Rc;

use calibration_map::{encode_region, values, Calibration, Gear, LAYOUT_ID};
use mf4_rs::blocks::common::DataType;
use mf4_rs::blocks::text_block::TextBlock;
use mf4_rs::parsing::decoder::DecodedValue;
use mf4_rs::writer::MdfWriter;

use crate::mil::Sample;
use crate::report::{trace_texts, TRACE_COLUMNS, TRACE_TEXTS};
use crate::xcp_ecu::{phase_code, MEASUREMENTS};

/// Link offsets in an MDF4 block: the 24-byte header, then 8 bytes per link.
const fn link(k: u64) -> u64 {
    24 + 8 * k
}
/// A channel's unit (cn_md_unit) and the header's comment (hd_md_comment).
const CN_UNIT: u64 = link(6);
const HD_COMMENT: u64 = link(5);

/// A `Write + Seek` over a buffer the caller keeps: the writer consumes its backend.
#[derive(Clone, Default)]
struct Shared(Rc<RefCell<Cursor<Vec<u8>>>>);

impl Write for Shared {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.borrow_mut().write(b)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for Shared {
    fn seek(&mut self, p: SeekFrom) -> std::io::Result<u64> {
        self.0.borrow_mut().seek(p)
    }
}

/// The A2L's name of a CSV column, where the measurement area has the signal.
pub fn a2l_name(csv: &str) -> Option<String> {
    // Element columns are `C3_cmd_bar` in the CSV and `cmd_c3_bar` in the measurement area.
    let candidate = match csv.split_once('_') {
        Some((e, rest)) if e.len() == 2 && e.starts_with(['C', 'B']) => {
            let (what, unit) = rest.split_once('_')?;
            format!("{what}_{}_{unit}", e.to_ascii_lowercase())
        }
        _ => csv.to_string(),
    };
    MEASUREMENTS
        .iter()
        .any(|(n, _, _)| *n == candidate)
        .then(|| format!("msr_{candidate}"))
}

/// The header comment: what calibration the trace was made with.
pub fn calibration_comment(title: &str, cal: &Calibration) -> String {
    let region = encode_region(cal);
    let crc = region
        .get(12..16)
        .map_or(0, |b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
    let changed = values::diff(&Calibration::DEFAULT, cal);
    let mut s = format!(
        "{title}\ncalibration: layout 0x{LAYOUT_ID:08X}, region CRC-32 0x{crc:08X}, {} values changed from the defaults",
        changed.len()
    );
    for (p, _, v) in changed {
        let shown: Vec<String> = v.iter().map(|x| format!("{x}")).collect();
        s.push_str(&format!("\n{p} = {}", shown.join(", ")));
    }
    s
}

fn gear_texts() -> Vec<(i64, &'static str)> {
    Gear::ALL
        .iter()
        .map(|g| (i64::from(g.number()), g.name()))
        .collect()
}

fn phase_texts() -> Vec<(i64, &'static str)> {
    use firmware::Phase::*;
    [Idle, Fill, Torque, Speed, ShiftEnd, RapidRamp]
        .iter()
        .map(|p| (phase_code(*p) as i64, p.name()))
        .collect()
}

/// The trace as an MDF4 file's bytes.
pub fn trace(samples: &[Sample], comment: &str) -> Result<Vec<u8>, String> {
    let e = |e: mf4_rs::error::MdfError| format!("MDF4: {e}");
    let buf = Shared::default();
    let mut w = MdfWriter::new_from_writer(buf.clone());
    w.init_mdf_file().map_err(e)?;
    let tx = TextBlock::new(comment).to_bytes().map_err(e)?;
    w.write_block_with_id(&tx, "tx_hd_comment").map_err(e)?;
    w.update_block_link("hd_block", HD_COMMENT, "tx_hd_comment")
        .map_err(e)?;
    let cg = w.add_channel_group(None, |_| {}).map_err(e)?;
    w.set_channel_group_name(&cg, "MIL trace").map_err(e)?;
    let mut prev: Option<String> = None;
    let mut add = |w: &mut MdfWriter,
                   name: &str,
                   unit: &str,
                   ty: DataType,
                   bits: u32|
     -> Result<String, String> {
        let name = name.to_string();
        let cn = w
            .add_channel(&cg, prev.as_deref(), |ch| {
                ch.data_type = ty;
                ch.bit_count = bits;
                ch.name = Some(name);
            })
            .map_err(e)?;
        let tx_id = format!("tx_unit_{cn}");
        let tx = TextBlock::new(unit).to_bytes().map_err(e)?;
        w.write_block_with_id(&tx, &tx_id).map_err(e)?;
        w.update_block_link(&cn, CN_UNIT, &tx_id).map_err(e)?;
        prev = Some(cn.clone());
        Ok(cn)
    };
    let t = add(&mut w, "time", "s", DataType::FloatLE, 64)?;
    w.set_time_channel(&t).map_err(e)?;
    for c in TRACE_COLUMNS.iter().skip(1) {
        let name = a2l_name(c.name).unwrap_or_else(|| c.name.to_string());
        add(&mut w, &name, c.unit, DataType::FloatLE, 64)?;
    }
    let texts = [gear_texts(), gear_texts(), phase_texts()];
    for (name, texts) in ["msr_gear", "msr_target_gear", "msr_phase"]
        .iter()
        .zip(&texts)
    {
        let cn = add(&mut w, name, "-", DataType::SignedIntegerLE, 8)?;
        w.add_value_to_text_conversion(texts, "?", Some(&cn))
            .map_err(e)?;
    }
    // The text columns: each distinct text of the trace a code, in order of appearance.
    let texts: Vec<[String; 3]> = samples.iter().map(trace_texts).collect();
    let mut dictionaries: [Vec<String>; 3] = Default::default();
    for row in &texts {
        for (d, t) in dictionaries.iter_mut().zip(row) {
            if !d.contains(t) {
                d.push(t.clone());
            }
        }
    }
    for (name, d) in TRACE_TEXTS.iter().zip(&dictionaries) {
        let cn = add(&mut w, name, "-", DataType::UnsignedIntegerLE, 16)?;
        let map: Vec<(i64, &str)> = d
            .iter()
            .enumerate()
            .map(|(k, t)| (k as i64, t.as_str()))
            .collect();
        w.add_value_to_text_conversion(&map, "?", Some(&cn))
            .map_err(e)?;
    }
    w.start_data_block_for_cg(&cg, 0).map_err(e)?;
    for (s, row) in samples.iter().zip(&texts) {
        let mut rec: Vec<DecodedValue> = Vec::with_capacity(TRACE_COLUMNS.len() + 6);
        rec.push(DecodedValue::Float(s.t_s));
        for c in TRACE_COLUMNS.iter().skip(1) {
            rec.push(DecodedValue::Float((c.get)(s)));
        }
        rec.push(DecodedValue::SignedInteger(i64::from(s.gear.number())));
        rec.push(DecodedValue::SignedInteger(i64::from(
            s.target_gear.number(),
        )));
        rec.push(DecodedValue::SignedInteger(phase_code(s.phase) as i64));
        for (d, t) in dictionaries.iter().zip(row) {
            let code = d.iter().position(|x| x == t).unwrap_or(0);
            rec.push(DecodedValue::UnsignedInteger(code as u64));
        }
        w.write_record(&cg, &rec).map_err(e)?;
    }
    w.finish_data_block(&cg).map_err(e)?;
    w.finalize().map_err(e)?;
    let bytes = buf.0.borrow().get_ref().clone();
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_columns_take_the_a2l_names_where_the_measurement_area_has_them() {
        assert_eq!(a2l_name("turbine_rpm").as_deref(), Some("msr_turbine_rpm"));
        assert_eq!(a2l_name("C3_cmd_bar").as_deref(), Some("msr_cmd_c3_bar"));
        assert_eq!(
            a2l_name("B1_chamber_bar").as_deref(),
            Some("msr_chamber_b1_bar")
        );
        assert_eq!(a2l_name("C3_slip_rpm"), None);
        assert_eq!(a2l_name("friction_j"), None);
    }

    #[test]
    fn a_trace_reads_back_channel_for_channel_with_its_units() {
        let cal = Calibration::DEFAULT;
        let scenario =
            crate::scenario::Scenario::forced_upshift(calibration_map::Upshift::D2D3, 30.0, &cal);
        let run = crate::mil::run(
            &scenario,
            cal,
            firmware::CalSource::Flash,
            &crate::plant::params::PlantParams::default(),
        );
        let samples = &run.samples[..500];
        let bytes = trace(samples, "test").unwrap();
        assert_eq!(&bytes[..8], b"MDF     ");
        let m = mf4_rs::api::mdf::MDF::from_bytes(bytes).unwrap();
        let g = &m.channel_groups()[0];
        assert_eq!(
            g.channels().len(),
            TRACE_COLUMNS.len() + 3 + TRACE_TEXTS.len()
        );
        let c = g.channel("msr_turbine_rpm").unwrap();
        assert_eq!(c.unit().unwrap().as_deref(), Some("rpm"));
        let v = c.values_as_f64().unwrap();
        assert_eq!(v.len(), samples.len());
        assert!(v.iter().zip(samples).all(|(a, s)| *a == s.turbine_rpm));
        let t = g.master_channel().unwrap().values_as_f64().unwrap();
        assert!(t.iter().zip(samples).all(|(a, s)| *a == s.t_s));
    }

    #[test]
    fn the_header_names_the_calibration() {
        let mut cal = Calibration::DEFAULT;
        cal.upshift[1].fill_fast_pressure_bar = [2.2; 2];
        let c = calibration_comment("D2D3", &cal);
        assert!(c.contains(&format!("layout 0x{LAYOUT_ID:08X}")), "{c}");
        assert!(c.contains("1 values changed"), "{c}");
        assert!(c.contains("scmwf_bar_D2D3FillOC1FP = 2.2"), "{c}");
    }
}
