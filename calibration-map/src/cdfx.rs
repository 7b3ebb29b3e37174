//! ASAM CDF 2.0 (CDF-X): calibration data as XML, the MSRSW document CANape, INCA and the
//! calibration data managers exchange (feature `std`).
//!
//! One SW-INSTANCE per parameter under one SW-INSTANCE-TREE: a scalar is a VALUE, a shared
//! axis a COM_AXIS (its points in SW-AXIS-CONT), a curve a CURVE whose one SW-AXIS-CONT is a
//! COM_AXIS referring to its axis instance; physical values with the unit's display name. The
//! DOCTYPE names ASAM's DTD; the DTD itself is not shipped.

extern crate std;

use std::format;
use std::string::String;
use std::vec::Vec;

use crate::desc::{params, word, Kind, Param};
use crate::find;
use crate::table::{Calibration, PAYLOAD_LEN};

/// XML text: the five characters that must be escaped, control characters dropped.
fn xml(s: &str) -> String {
    let mut out = String::new();
    for c in s.split_whitespace().collect::<Vec<_>>().join(" ").chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if c.is_control() => {}
            c => out.push(c),
        }
    }
    out
}

fn values_xml(out: &mut String, indent: &str, values: &[f32]) {
    out.push_str(&format!("{indent}<SW-VALUES-PHYS>\n"));
    for v in values {
        // Shortest decimal that reads back to the same f32.
        out.push_str(&format!("{indent}  <V>{v}</V>\n"));
    }
    out.push_str(&format!("{indent}</SW-VALUES-PHYS>\n"));
}

/// The whole calibration as a CDF 2.0 document, every parameter.
pub fn render(cal: &Calibration, name: &str, comment: &str) -> String {
    let mut payload = [0u8; PAYLOAD_LEN];
    cal.encode(&mut payload);
    let values = |p: Param| -> Vec<f32> { (0..p.item.len).map(|k| word(&payload, p, k)).collect() };
    let mut o = String::new();
    o.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    o.push_str("<!DOCTYPE MSRSW PUBLIC \"-//ASAM//DTD CALIBRATION DATA FORMAT:V2.0.0:LAI:IAI:XML:CDF200.XSD//EN\" \"cdf_v2.0.0.sl.dtd\">\n");
    o.push_str("<MSRSW>\n");
    o.push_str(&format!("  <SHORT-NAME>{}</SHORT-NAME>\n", xml(name)));
    o.push_str("  <CATEGORY>CDF20</CATEGORY>\n");
    o.push_str("  <SW-SYSTEMS>\n    <SW-SYSTEM>\n");
    o.push_str("      <SHORT-NAME>ShiftController</SHORT-NAME>\n");
    o.push_str("      <SW-INSTANCE-SPEC>\n        <SW-INSTANCE-TREE>\n");
    o.push_str(&format!(
        "          <SHORT-NAME>{}</SHORT-NAME>\n",
        xml(name)
    ));
    o.push_str(&format!("          <DESC>{}</DESC>\n", xml(comment)));
    o.push_str("          <CATEGORY>NO_VCD</CATEGORY>\n");
    for p in params() {
        let i = "          ";
        o.push_str(&format!("{i}<SW-INSTANCE>\n"));
        o.push_str(&format!("{i}  <SHORT-NAME>{p}</SHORT-NAME>\n"));
        o.push_str(&format!(
            "{i}  <LONG-NAME>{}</LONG-NAME>\n",
            xml(p.item.description)
        ));
        let unit = xml(p.item.unit.display());
        match p.item.kind {
            Kind::Value => {
                o.push_str(&format!("{i}  <CATEGORY>VALUE</CATEGORY>\n"));
                o.push_str(&format!("{i}  <SW-VALUE-CONT>\n"));
                o.push_str(&format!(
                    "{i}    <UNIT-DISPLAY-NAME>{unit}</UNIT-DISPLAY-NAME>\n"
                ));
                values_xml(&mut o, &format!("{i}    "), &values(p));
                o.push_str(&format!("{i}  </SW-VALUE-CONT>\n"));
            }
            Kind::Axis => {
                o.push_str(&format!("{i}  <CATEGORY>COM_AXIS</CATEGORY>\n"));
                o.push_str(&format!("{i}  <SW-AXIS-CONTS>\n{i}    <SW-AXIS-CONT>\n"));
                o.push_str(&format!("{i}      <CATEGORY>COM_AXIS</CATEGORY>\n"));
                o.push_str(&format!(
                    "{i}      <UNIT-DISPLAY-NAME>{unit}</UNIT-DISPLAY-NAME>\n"
                ));
                values_xml(&mut o, &format!("{i}      "), &values(p));
                o.push_str(&format!("{i}    </SW-AXIS-CONT>\n{i}  </SW-AXIS-CONTS>\n"));
            }
            Kind::Curve { axis } => {
                o.push_str(&format!("{i}  <CATEGORY>CURVE</CATEGORY>\n"));
                o.push_str(&format!("{i}  <SW-VALUE-CONT>\n"));
                o.push_str(&format!(
                    "{i}    <UNIT-DISPLAY-NAME>{unit}</UNIT-DISPLAY-NAME>\n"
                ));
                values_xml(&mut o, &format!("{i}    "), &values(p));
                o.push_str(&format!("{i}  </SW-VALUE-CONT>\n"));
                o.push_str(&format!("{i}  <SW-AXIS-CONTS>\n{i}    <SW-AXIS-CONT>\n"));
                o.push_str(&format!("{i}      <CATEGORY>COM_AXIS</CATEGORY>\n"));
                if let Some(a) = find(axis) {
                    o.push_str(&format!(
                        "{i}      <UNIT-DISPLAY-NAME>{}</UNIT-DISPLAY-NAME>\n",
                        xml(a.item.unit.display())
                    ));
                    o.push_str(&format!(
                        "{i}      <SW-INSTANCE-REF>{a}</SW-INSTANCE-REF>\n"
                    ));
                    values_xml(&mut o, &format!("{i}      "), &values(a));
                }
                o.push_str(&format!("{i}    </SW-AXIS-CONT>\n{i}  </SW-AXIS-CONTS>\n"));
            }
        }
        o.push_str(&format!("{i}</SW-INSTANCE>\n"));
    }
    o.push_str("        </SW-INSTANCE-TREE>\n      </SW-INSTANCE-SPEC>\n");
    o.push_str("    </SW-SYSTEM>\n  </SW-SYSTEMS>\n</MSRSW>\n");
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_parameter_is_one_instance_and_text_is_escaped() {
        let x = render(&Calibration::DEFAULT, "T", "a < b & \"c\"");
        assert_eq!(x.matches("<SW-INSTANCE>").count(), params().count());
        assert!(x.contains("<DESC>a &lt; b &amp; &quot;c&quot;</DESC>"));
        assert!(!x.contains("< b"));
    }
}
