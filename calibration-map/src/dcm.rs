//! DCM (DAMOS "Konservierung" format 2.0): the calibration exchange text that CANape, INCA and
//! the DAMOS tools read and write (feature `std`).
//!
//! Written ([`render`]) the way the A2L declares each parameter: a scalar as `FESTWERT`, a
//! shared axis (AXIS_PTS) as `STUETZSTELLENVERTEILUNG`, a curve over one (CURVE with COM_AXIS)
//! as `GRUPPENKENNLINIE` naming its axis (`*SSTX`) with the axis's points as `ST/X`; each with
//! its `LANGNAME` (the parameter's description) and units. Read back ([`parse_onto`]) with the
//! same checks and errors as a TOML values file — file:line, name, value, allowed range — plus
//! the DCM's own: the block kind must be the parameter's, the value count its length, and a
//! curve's `ST/X` must be its axis's points in the resulting calibration.

extern crate std;

use std::format;
use std::string::{String, ToString};
use std::vec::Vec;

use crate::desc::{params, word, Kind, Param};
use crate::find;
use crate::table::{Calibration, PAYLOAD_LEN};
use crate::values::{
    apply, checked, unknown_name, values_of, Assignment, ValueError, ValuesErrors, MAX_ERRORS,
    MAX_TEXT_BYTES,
};

/// Whether a file name says DCM (`.dcm`, any case).
pub fn is_dcm_name(file: &str) -> bool {
    file.rsplit('.')
        .next()
        .is_some_and(|e| e.eq_ignore_ascii_case("dcm"))
        && file.contains('.')
}

/// Values per `WERT` / `ST/X` line, as the DAMOS tools write them.
const PER_LINE: usize = 6;

/// DCM strings are Latin-1 text in double quotes: quotes and backslashes become plain
/// characters, anything outside ASCII a close ASCII spelling.
fn text(s: &str) -> String {
    let mut out = String::new();
    for c in s.split_whitespace().collect::<Vec<_>>().join(" ").chars() {
        match c {
            '"' => out.push('\''),
            '\\' => out.push('/'),
            c if c.is_ascii() && !c.is_ascii_control() => out.push(c),
            c => out.push_str(crate::desc::ascii_spelling(c).unwrap_or("?")),
        }
    }
    out
}

fn number(v: f32) -> String {
    // Shortest decimal that reads back to the same f32, without an exponent.
    format!("{v}")
}

fn numbers(out: &mut String, keyword: &str, values: &[f32]) {
    for chunk in values.chunks(PER_LINE) {
        let line: Vec<String> = chunk.iter().map(|v| number(*v)).collect();
        out.push_str(&format!("   {keyword} {}\n", line.join("   ")));
    }
}

/// The whole calibration as a DCM file, every parameter, in the table's order.
pub fn render(cal: &Calibration, header: &str) -> String {
    let mut payload = [0u8; PAYLOAD_LEN];
    cal.encode(&mut payload);
    let values = |p: Param| -> Vec<f32> { (0..p.item.len).map(|k| word(&payload, p, k)).collect() };
    let mut out = String::new();
    for line in header.lines() {
        out.push_str(&format!("* {}\n", text(line)));
    }
    out.push_str("\nKONSERVIERUNG_FORMAT 2.0\n");
    for p in params() {
        let name = p.to_string();
        let unit = text(p.item.unit.display());
        out.push('\n');
        match p.item.kind {
            Kind::Value => {
                out.push_str(&format!("FESTWERT {name}\n"));
                out.push_str(&format!("   LANGNAME \"{}\"\n", text(p.item.description)));
                out.push_str(&format!("   EINHEIT_W \"{unit}\"\n"));
                numbers(&mut out, "WERT", &values(p));
            }
            Kind::Axis => {
                out.push_str(&format!("STUETZSTELLENVERTEILUNG {name} {}\n", p.item.len));
                out.push_str(&format!("   LANGNAME \"{}\"\n", text(p.item.description)));
                out.push_str(&format!("   EINHEIT_X \"{unit}\"\n"));
                numbers(&mut out, "ST/X", &values(p));
            }
            Kind::Curve { axis } => {
                out.push_str(&format!("GRUPPENKENNLINIE {name} {}\n", p.item.len));
                out.push_str(&format!("   LANGNAME \"{}\"\n", text(p.item.description)));
                let ax = find(axis);
                let ax_unit = ax.map_or(String::new(), |a| text(a.item.unit.display()));
                out.push_str(&format!("   EINHEIT_X \"{ax_unit}\"\n"));
                out.push_str(&format!("   EINHEIT_W \"{unit}\"\n"));
                out.push_str(&format!("*SSTX {axis}\n"));
                if let Some(a) = ax {
                    numbers(&mut out, "ST/X", &values(a));
                }
                numbers(&mut out, "WERT", &values(p));
            }
        }
        out.push_str("END\n");
    }
    out
}

/// The block kinds a DCM file may hold for our parameters, and those it may hold that we
/// have none of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Block {
    Festwert,
    Festwerteblock,
    Kennlinie,
    Gruppenkennlinie,
    Stuetzstellen,
}

impl Block {
    fn of(keyword: &str) -> Option<Block> {
        Some(match keyword {
            "FESTWERT" => Block::Festwert,
            "FESTWERTEBLOCK" => Block::Festwerteblock,
            "KENNLINIE" => Block::Kennlinie,
            "GRUPPENKENNLINIE" => Block::Gruppenkennlinie,
            "STUETZSTELLENVERTEILUNG" => Block::Stuetzstellen,
            _ => return None,
        })
    }

    fn keyword(self) -> &'static str {
        match self {
            Block::Festwert => "FESTWERT",
            Block::Festwerteblock => "FESTWERTEBLOCK",
            Block::Kennlinie => "KENNLINIE",
            Block::Gruppenkennlinie => "GRUPPENKENNLINIE",
            Block::Stuetzstellen => "STUETZSTELLENVERTEILUNG",
        }
    }

    /// Whether this block kind can carry `p`, and the block we write for it.
    fn fits(self, p: Param) -> bool {
        match p.item.kind {
            Kind::Value => self == Block::Festwert,
            Kind::Axis => matches!(self, Block::Stuetzstellen | Block::Festwerteblock),
            // A load curve's FESTWERT is its value at every load, as in a values file.
            Kind::Curve { .. } if self == Block::Festwert => crate::values::is_load_curve(p),
            Kind::Curve { .. } => matches!(self, Block::Gruppenkennlinie | Block::Kennlinie),
        }
    }
}

fn written_as(p: Param) -> &'static str {
    match p.item.kind {
        Kind::Value => "FESTWERT",
        Kind::Axis => "STUETZSTELLENVERTEILUNG",
        Kind::Curve { .. } => "GRUPPENKENNLINIE (or KENNLINIE)",
    }
}

/// One block as read: its parameter, values, the curve's `ST/X` and where it began.
struct Read {
    param: Param,
    block: Block,
    values: Vec<f32>,
    stx: Vec<f32>,
    line: usize,
    /// A line of the block was refused already: its counts say nothing more.
    bad: bool,
}

/// Keywords inside a block that carry no value we use.
const IGNORED: [&str; 10] = [
    "LANGNAME",
    "DISPLAYNAME",
    "FUNKTION",
    "EINHEIT_X",
    "EINHEIT_Y",
    "EINHEIT_W",
    "VAR",
    "*SSTX",
    "*SSTY",
    "ST_TX/X",
];

/// Reads every block of a DCM file into checked assignments (names, block kinds, counts,
/// finiteness, ranges) and the curves' `ST/X` lines; stops after [`MAX_ERRORS`].
fn read(text: &str) -> Result<Vec<(Assignment, Vec<f32>)>, Vec<ValueError>> {
    if text.len() > MAX_TEXT_BYTES {
        return Err(std::vec![ValueError {
            line: None,
            message: format!(
                "{} bytes: a DCM file may hold at most {MAX_TEXT_BYTES} bytes (limit MAX_TEXT_BYTES)",
                text.len()
            ),
        }]);
    }
    let mut errors: Vec<ValueError> = Vec::new();
    let mut out = Vec::new();
    let mut seen: Vec<Param> = Vec::new();
    let mut format_seen = false;
    // The block being read: None outside; Some(None) inside one we refused (skip to END).
    let mut open: Option<Option<Read>> = None;
    let err = |line: usize, message: String| ValueError {
        line: Some(line),
        message,
    };
    for (i, raw) in text.lines().enumerate() {
        if errors.len() >= MAX_ERRORS {
            errors.push(ValueError {
                line: None,
                message: format!(
                    "stopped after {MAX_ERRORS} errors (limit MAX_ERRORS); fix these and read again"
                ),
            });
            break;
        }
        let line = i + 1;
        let trimmed = raw.trim();
        // Comments: `*` (but `*SSTX`, `*SSTY` are keywords), `!`, `.`.
        if trimmed.is_empty()
            || trimmed.starts_with('!')
            || trimmed.starts_with('.')
            || (trimmed.starts_with('*') && !trimmed.starts_with("*SST"))
        {
            continue;
        }
        let mut words = trimmed.split_whitespace();
        let keyword = words.next().unwrap_or("");
        let rest: Vec<&str> = words.collect();
        match open.take() {
            None => {
                if keyword == "KONSERVIERUNG_FORMAT" {
                    if rest.first().copied() != Some("2.0") {
                        errors.push(err(
                            line,
                            format!(
                                "KONSERVIERUNG_FORMAT {}: only format 2.0 is read",
                                rest.join(" ")
                            ),
                        ));
                    }
                    format_seen = true;
                    continue;
                }
                if !format_seen {
                    errors.push(err(
                        line,
                        "not a DCM file: KONSERVIERUNG_FORMAT 2.0 must come before the first block"
                            .to_string(),
                    ));
                    return Err(errors);
                }
                if keyword == "FUNKTIONEN" || keyword == "VARIANTENKODIERUNG" {
                    // A list of the ECU's functions or variant codes: nothing to set.
                    open = Some(None);
                    continue;
                }
                let Some(block) = Block::of(keyword) else {
                    let what = match keyword {
                        "KENNFELD" | "GRUPPENKENNFELD" | "FESTKENNLINIE" | "FESTKENNFELD"
                        | "FESTWERTEBLOCK2" => "this calibration has no maps",
                        "TEXTSTRING" => "this calibration has no text parameters",
                        _ => "not a DCM block keyword",
                    };
                    errors.push(err(line, format!("{keyword}: {what}")));
                    open = Some(None);
                    continue;
                };
                let Some(name) = rest.first().copied() else {
                    errors.push(err(line, format!("{keyword} without a parameter name")));
                    open = Some(None);
                    continue;
                };
                let param = match find(name) {
                    Some(p) if name.chars().count() <= crate::values::MAX_NAME_CHARS => p,
                    _ => {
                        errors.push(unknown_name(name, line));
                        open = Some(None);
                        continue;
                    }
                };
                if !block.fits(param) {
                    errors.push(err(
                        line,
                        format!(
                            "{name}: a {} is written as {}, not {}",
                            match param.item.kind {
                                Kind::Value => "value",
                                Kind::Axis => "shared axis",
                                Kind::Curve { .. } => "curve",
                            },
                            written_as(param),
                            block.keyword()
                        ),
                    ));
                    open = Some(None);
                    continue;
                }
                if seen.contains(&param) {
                    errors.push(err(line, format!("{name}: set twice")));
                    open = Some(None);
                    continue;
                }
                seen.push(param);
                // The declared count, where the block has one, must be the parameter's length.
                if block != Block::Festwert {
                    let n = rest.get(1).and_then(|n| n.parse::<usize>().ok());
                    if n != Some(param.item.len) {
                        errors.push(err(
                            line,
                            format!(
                                "{name}: expected {} {} points, the block declares {}",
                                block.keyword(),
                                param.item.len,
                                rest.get(1).copied().unwrap_or("none")
                            ),
                        ));
                        open = Some(None);
                        continue;
                    }
                }
                open = Some(Some(Read {
                    param,
                    block,
                    values: Vec::new(),
                    stx: Vec::new(),
                    line,
                    bad: false,
                }));
            }
            Some(None) => {
                if keyword != "END" {
                    open = Some(None);
                }
            }
            Some(Some(mut r)) => {
                let name = r.param.to_string();
                let nums = |what: &str, errors: &mut Vec<ValueError>| -> Option<Vec<f32>> {
                    let mut v = Vec::new();
                    for w in &rest {
                        match w.parse::<f32>() {
                            Ok(x) => v.push(x),
                            Err(_) => {
                                errors.push(err(
                                    line,
                                    format!("{name}: {what} {w}: expected a number"),
                                ));
                                return None;
                            }
                        }
                    }
                    Some(v)
                };
                let before = errors.len();
                match keyword {
                    "END" if r.bad => continue,
                    "END" => {
                        let flat = r.block == Block::Festwert && r.param.item.len > 1;
                        let len = if flat { 1 } else { r.param.item.len };
                        let stx_ok = r.stx.is_empty() || r.stx.len() == len;
                        if r.values.len() != len {
                            errors.push(err(
                                r.line,
                                format!(
                                    "{name}: expected {len} value{}, found {}",
                                    if len == 1 { "" } else { "s" },
                                    r.values.len()
                                ),
                            ));
                        } else if !stx_ok {
                            errors.push(err(
                                r.line,
                                format!(
                                    "{name}: expected {len} axis points (ST/X), found {}",
                                    r.stx.len()
                                ),
                            ));
                        } else {
                            match checked(r.param, r.values, r.line) {
                                Ok(a) if flat => out.push((crate::values::every_load(a), r.stx)),
                                Ok(a) => out.push((a, r.stx)),
                                Err(e) => errors.extend(e),
                            }
                        }
                        continue;
                    }
                    "WERT" => {
                        let into_values = r.param.item.kind != Kind::Axis;
                        match nums("WERT", &mut errors) {
                            Some(v) if into_values => r.values.extend(v),
                            Some(_) => errors.push(err(
                                line,
                                format!("{name}: a shared axis has its points as ST/X, not WERT"),
                            )),
                            None => {}
                        }
                    }
                    "ST/X" => match (nums("ST/X", &mut errors), r.param.item.kind) {
                        (Some(v), Kind::Axis) => r.values.extend(v),
                        (Some(v), Kind::Curve { .. }) => r.stx.extend(v),
                        (Some(_), Kind::Value) => {
                            errors.push(err(line, format!("{name}: a value has no axis points")))
                        }
                        (None, _) => {}
                    },
                    "TEXT" => errors.push(err(
                        line,
                        format!("{name}: a text value where a number belongs"),
                    )),
                    k if IGNORED.contains(&k) => {}
                    k => errors.push(err(
                        line,
                        format!(
                            "{name}: {k} is not a keyword of a {} block",
                            written_as(r.param)
                        ),
                    )),
                }
                r.bad |= errors.len() > before;
                // Bounded: a block holds at most its parameter's words (and as many points).
                if r.values.len() > r.param.item.len.saturating_mul(2) + PER_LINE {
                    errors.push(err(
                        r.line,
                        format!(
                            "{name}: far more values than its {} points",
                            r.param.item.len
                        ),
                    ));
                    open = Some(None);
                    continue;
                }
                open = Some(Some(r));
            }
        }
    }
    if let Some(Some(r)) = open {
        errors.push(err(r.line, format!("{}: the block has no END", r.param)));
    }
    if !format_seen && errors.is_empty() {
        errors.push(ValueError {
            line: None,
            message: "not a DCM file: no KONSERVIERUNG_FORMAT 2.0".to_string(),
        });
    }
    if errors.is_empty() {
        Ok(out)
    } else {
        Err(errors)
    }
}

/// Parses a DCM file on top of `base` and validates the result like the firmware; a curve's
/// `ST/X` must then equal its axis's points (the axis set in the same file, or `base`'s).
pub fn parse_onto(
    file: &str,
    text: &str,
    base: &Calibration,
) -> Result<(Calibration, Vec<Assignment>), ValuesErrors> {
    let fail = |errors: Vec<ValueError>| ValuesErrors::new(file, errors);
    let read = read(text).map_err(fail)?;
    let stx: Vec<(Param, usize, Vec<f32>)> = read
        .iter()
        .filter(|(_, s)| !s.is_empty())
        .map(|(a, s)| (a.param, a.line, s.clone()))
        .collect();
    let (cal, assignments) = apply(file, read.into_iter().map(|(a, _)| a).collect(), base)?;
    let mut errors = Vec::new();
    for (p, line, points) in stx {
        let Kind::Curve { axis } = p.item.kind else {
            continue;
        };
        let Some(ax) = find(axis) else { continue };
        let want = values_of(&cal, ax);
        if want
            .iter()
            .zip(&points)
            .any(|(a, b)| a.to_bits() != b.to_bits())
        {
            errors.push(ValueError {
                line: Some(line),
                message: format!(
                    "{p}: its ST/X {points:?} are not the points of its axis {axis} {want:?}"
                ),
            });
        }
    }
    if errors.is_empty() {
        Ok((cal, assignments))
    } else {
        Err(fail(errors))
    }
}

/// Parses a DCM file on top of the defaults.
pub fn parse(file: &str, text: &str) -> Result<Calibration, ValuesErrors> {
    parse_onto(file, text, &Calibration::DEFAULT).map(|(cal, _)| cal)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn errors(text: &str) -> Vec<String> {
        match parse("t.dcm", text) {
            Ok(_) => Vec::new(),
            Err(e) => e.to_string().lines().map(String::from).collect(),
        }
    }

    const HEAD: &str = "KONSERVIERUNG_FORMAT 2.0\n";

    #[test]
    fn render_then_parse_is_every_word_bit_for_bit() {
        let mut cal = Calibration::DEFAULT;
        cal.upshift[1].fill_fast_pressure_bar = [2.1354265, 2.4];
        let text = render(&cal, "test");
        let back = parse("t.dcm", &text).unwrap();
        let (mut a, mut b) = ([0u8; PAYLOAD_LEN], [0u8; PAYLOAD_LEN]);
        cal.encode(&mut a);
        back.encode(&mut b);
        assert_eq!(a, b);
    }

    #[test]
    fn every_parameter_is_one_block_of_its_kind() {
        let text = render(&Calibration::DEFAULT, "");
        for p in params() {
            let head = match p.item.kind {
                Kind::Value => format!("\nFESTWERT {p}\n"),
                Kind::Axis => format!("\nSTUETZSTELLENVERTEILUNG {p} {}\n", p.item.len),
                Kind::Curve { .. } => format!("\nGRUPPENKENNLINIE {p} {}\n", p.item.len),
            };
            assert_eq!(text.matches(&head).count(), 1, "{head}");
        }
    }

    #[test]
    fn a_load_curve_s_festwert_is_its_value_at_every_load_and_other_curves_refuse_one() {
        let cal = parse(
            "t.dcm",
            &format!("{HEAD}FESTWERT scmwf_ms_D1D2TPTm\n   WERT 400\nEND\n"),
        )
        .unwrap();
        assert_eq!(cal.upshift[0].tp_time_ms, [400.0; 2]);
        let e = errors(&format!(
            "{HEAD}FESTWERT scmwf_ms_D1D2TPTm\n   WERT 4000\nEND\n"
        ));
        assert_eq!(
            e,
            ["t.dcm:2: scmwf_ms_D1D2TPTm = 4000: outside the allowed range [20, 1000] ms"]
        );
        let e = errors(&format!(
            "{HEAD}FESTWERT scmwf_rpm_D2D3UpLine\n   WERT 900\nEND\n"
        ));
        assert!(
            e[0].contains("a curve is written as GRUPPENKENNLINIE"),
            "{e:?}"
        );
    }

    #[test]
    fn bad_input_is_refused_as_a_values_file_is_with_file_line_name_value_and_range() {
        let fp = "scmwf_bar_D2D3FillOC1FP";
        let e = errors(&format!("{HEAD}FESTWERT {fp}\n   WERT 9.0\nEND\n"));
        assert_eq!(
            e,
            [format!(
                "t.dcm:2: {fp} = 9: outside the allowed range [1, 5] bar"
            )]
        );
        let e = errors(&format!(
            "{HEAD}\nFESTWERT scmwf_bar_D2D3FillOC1PF\n   WERT 2.0\nEND\n"
        ));
        assert!(
            e[0].starts_with("t.dcm:3: unknown parameter scmwf_bar_D2D3FillOC1PF (did you mean"),
            "{e:?}"
        );
        let up = "scmwf_rpm_D2D3UpLine";
        let e = errors(&format!(
            "{HEAD}GRUPPENKENNLINIE {up} 6\n   WERT 1 2 3\nEND\n"
        ));
        assert_eq!(e, [format!("t.dcm:2: {up}: expected 6 values, found 3")]);
        let e = errors(&format!(
            "{HEAD}GRUPPENKENNLINIE {up} 4\n   WERT 1 2 3 4\nEND\n"
        ));
        assert!(e[0].contains("the block declares 4"), "{e:?}");
        let e = errors(&format!("{HEAD}KENNFELD {up} 6 2\nEND\n"));
        assert_eq!(
            e,
            ["t.dcm:2: KENNFELD: this calibration has no maps".to_string()]
        );
        let e = errors(&format!("{HEAD}FESTWERT {up}\n   WERT 1\nEND\n"));
        assert!(e[0].contains("is written as GRUPPENKENNLINIE"), "{e:?}");
        let e = errors(&format!("FESTWERT {fp}\n   WERT 2\nEND\n"));
        assert!(e[0].contains("not a DCM file"), "{e:?}");
        let e = errors(&format!("{HEAD}FESTWERT {fp}\n   WERT 2.2\n"));
        assert_eq!(e, [format!("t.dcm:2: {fp}: the block has no END")]);
        let e = errors(&format!("{HEAD}FESTWERT {fp}\n   WERT zwei\nEND\n"));
        assert_eq!(e, [format!("t.dcm:3: {fp}: WERT zwei: expected a number")]);
        let e = errors(&format!(
            "{HEAD}FESTWERT {fp}\n   WERT 2\nEND\nFESTWERT {fp}\n   WERT 2\nEND\n"
        ));
        assert_eq!(e, [format!("t.dcm:5: {fp}: set twice")]);
    }

    #[test]
    fn a_curves_axis_points_must_be_its_axis() {
        let text = render(&Calibration::DEFAULT, "");
        let up = "scmwf_rpm_D2D3UpLine";
        let start = text.find(&format!("GRUPPENKENNLINIE {up}")).unwrap();
        let stx = start + text[start..].find("ST/X").unwrap();
        let eol = stx + text[stx..].find('\n').unwrap();
        let mut changed = text.clone();
        changed.replace_range(stx..eol, "ST/X 0 1 2 3 4 5");
        let e = parse("t.dcm", &changed).unwrap_err().to_string();
        assert!(e.contains("are not the points of its axis"), "{e}");
    }

    #[test]
    fn only_dcm_names_are_read_as_dcm() {
        assert!(is_dcm_name("a/b/tuned.DCM"));
        assert!(is_dcm_name("x.dcm"));
        assert!(!is_dcm_name("dcm"));
        assert!(!is_dcm_name("values.toml"));
    }
}
