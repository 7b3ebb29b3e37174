//! Values files: the calibration engineer's text form of a calibration (feature `std`).
//!
//! A values file is TOML with one `name = value` line per parameter that differs from the
//! defaults (arrays for axes and curves):
//! ```toml
//! scmwf_bar_D2D3FillOC1FP = 2.3
//! scmwf_rpm_D2D3UpLine = [500, 533, 667, 933, 1333, 1933]
//! ```
//! [`parse`] refuses unknown names (suggesting the nearest), duplicates, wrong types, non-finite
//! and out-of-range values, and combinations the image validation refuses, each error with file
//! line, name, value and allowed range. Numbers are read from their source text straight to
//! `f32`, so a file written by [`render`] reproduces the image bit for bit.

extern crate std;

use std::fmt;
use std::string::{String, ToString};
use std::vec::Vec;

use crate::desc::{params, set_word, word, Kind, Param};
use crate::find;
use crate::table::{Calibration, LOAD_AXES, PAYLOAD_LEN};
use crate::validate::{validate_payload, ImageError};

/// One problem in a values file.
#[derive(Clone, Debug, PartialEq)]
pub struct ValueError {
    /// 1-based line, when the problem sits on one.
    pub line: Option<usize>,
    pub message: String,
}

impl fmt::Display for ValueError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "line {l}: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

/// Every problem found in a values file, with the file's name for display.
#[derive(Clone, Debug, PartialEq)]
pub struct ValuesErrors {
    pub file: String,
    pub errors: Vec<ValueError>,
}

impl fmt::Display for ValuesErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, e) in self.errors.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            match e.line {
                Some(l) => write!(f, "{}:{l}: {}", self.file, e.message)?,
                None => write!(f, "{}: {}", self.file, e.message)?,
            }
        }
        Ok(())
    }
}

impl std::error::Error for ValuesErrors {}

impl ValuesErrors {
    /// The errors of `file`.
    pub fn new(file: &str, errors: Vec<ValueError>) -> ValuesErrors {
        ValuesErrors {
            file: file.to_string(),
            errors,
        }
    }
}

/// One assignment read from a file.
#[derive(Clone, Debug)]
pub struct Assignment {
    pub param: Param,
    pub values: Vec<f32>,
    pub line: usize,
}

/// Parses a values file on top of the defaults and validates the result like the firmware.
pub fn parse(file: &str, text: &str) -> Result<Calibration, ValuesErrors> {
    parse_onto(file, text, &Calibration::DEFAULT).map(|(cal, _)| cal)
}

/// Parses a values file on top of `base`; returns the validated calibration and what was set.
pub fn parse_onto(
    file: &str,
    text: &str,
    base: &Calibration,
) -> Result<(Calibration, Vec<Assignment>), ValuesErrors> {
    let fail = |errors: Vec<ValueError>| ValuesErrors::new(file, errors);
    let assignments = read_assignments(text).map_err(fail)?;
    apply(file, assignments, base)
}

/// Puts checked assignments on top of `base` and validates the result like the firmware (the
/// rules between parameters too); an error names the line of the parameter it is about.
pub fn apply(
    file: &str,
    assignments: Vec<Assignment>,
    base: &Calibration,
) -> Result<(Calibration, Vec<Assignment>), ValuesErrors> {
    let fail = |errors: Vec<ValueError>| ValuesErrors::new(file, errors);
    let mut payload = [0u8; PAYLOAD_LEN];
    base.encode(&mut payload);
    for a in &assignments {
        for (k, v) in a.values.iter().enumerate() {
            set_word(&mut payload, a.param, k, *v);
        }
    }
    match validate_payload(&payload) {
        Ok(cal) => Ok((cal, assignments)),
        Err(e) => {
            let line = e
                .param()
                .and_then(|p| assignments.iter().find(|a| a.param == p))
                .map(|a| a.line);
            Err(fail(std::vec![ValueError {
                line,
                message: e.to_string()
            }]))
        }
    }
}

fn line_of(text: &str, offset: usize) -> usize {
    text.get(..offset)
        .map_or(1, |s| s.bytes().filter(|&b| b == b'\n').count() + 1)
}

fn number(text: &str, v: &toml_edit::Value) -> Option<f32> {
    let raw = v
        .span()
        .and_then(|s| text.get(s))
        .map(|s| s.trim().replace('_', ""));
    match v {
        toml_edit::Value::Float(f) => Some(
            raw.and_then(|r| r.parse::<f32>().ok())
                .unwrap_or(*f.value() as f32),
        ),
        toml_edit::Value::Integer(i) => Some(*i.value() as f32),
        _ => None,
    }
}

fn type_name(v: &toml_edit::Value) -> &'static str {
    match v {
        toml_edit::Value::String(_) => "a string",
        toml_edit::Value::Integer(_) => "a number",
        toml_edit::Value::Float(_) => "a number",
        toml_edit::Value::Boolean(_) => "a boolean",
        toml_edit::Value::Datetime(_) => "a date",
        toml_edit::Value::Array(_) => "an array",
        toml_edit::Value::InlineTable(_) => "a table",
    }
}

/// Values as a values file writes them: one number alone, several as an array.
pub fn show(values: &[f32]) -> String {
    if values.len() == 1 {
        std::format!("{:?}", values[0])
    } else {
        let parts: Vec<String> = values.iter().map(|v| std::format!("{v:?}")).collect();
        std::format!("[{}]", parts.join(", "))
    }
}

/// Largest values file read (bytes): a file that sets every parameter is about 12 kB.
pub const MAX_TEXT_BYTES: usize = 1 << 20;
/// Longest name looked up (characters); the longest declared name is far shorter.
pub const MAX_NAME_CHARS: usize = 128;
/// Errors reported before reading stops.
pub const MAX_ERRORS: usize = 20;

/// A name as it may appear in a message: at most 64 characters of it.
fn shown_name(name: &str) -> String {
    let mut chars = name.chars();
    let head: String = chars.by_ref().take(64).collect();
    if chars.next().is_some() {
        std::format!("{head}… ({} characters)", name.chars().count())
    } else {
        head
    }
}

/// Reads and checks every assignment (names, types, shapes, finiteness, ranges). Stops after
/// [`MAX_ERRORS`] errors; refuses a text over [`MAX_TEXT_BYTES`].
pub fn read_assignments(text: &str) -> Result<Vec<Assignment>, Vec<ValueError>> {
    if text.len() > MAX_TEXT_BYTES {
        return Err(std::vec![ValueError {
            line: None,
            message: std::format!(
                "{} bytes: a values file may hold at most {MAX_TEXT_BYTES} bytes (limit MAX_TEXT_BYTES)",
                text.len()
            ),
        }]);
    }
    let doc: toml_edit::ImDocument<String> = match text.to_string().parse() {
        Ok(d) => d,
        Err(e) => {
            let line = e.span().map(|s| line_of(text, s.start));
            let msg = e.message().trim().to_string();
            return Err(std::vec![ValueError {
                line,
                message: std::format!("not valid TOML: {msg}")
            }]);
        }
    };
    let mut out = Vec::new();
    let mut errors = Vec::new();
    for (name, item) in doc.as_table().iter() {
        if errors.len() >= MAX_ERRORS {
            errors.push(ValueError {
                line: None,
                message: std::format!(
                    "stopped after {MAX_ERRORS} errors (limit MAX_ERRORS); fix these and read again"
                ),
            });
            break;
        }
        let line = doc
            .as_table()
            .get_key_value(name)
            .and_then(|(k, _)| k.span())
            .map_or(1, |s| line_of(text, s.start));
        let err = |message: String| ValueError {
            line: Some(line),
            message,
        };
        let param = match find(name) {
            Some(p) if name.chars().count() <= MAX_NAME_CHARS => p,
            _ => {
                errors.push(unknown_name(name, line));
                continue;
            }
        };
        let Some(value) = item.as_value() else {
            errors.push(err(std::format!(
                "{name}: sections are not part of a values file; write `{name} = value` at the top level"
            )));
            continue;
        };
        let values: Vec<f32> = match (param.item.kind, value) {
            (Kind::Value, v) => match number(text, v) {
                Some(x) => std::vec![x],
                None => {
                    errors.push(err(std::format!(
                        "{name}: expected a number, found {}",
                        type_name(v)
                    )));
                    continue;
                }
            },
            // A load curve's one number is its value at every load (a Table 2 set that does
            // not follow the load is written as the paper writes it).
            (_, v) if is_load_curve(param) && !v.is_array() => match number(text, v) {
                Some(x) => {
                    match checked(param, std::vec![x], line) {
                        Ok(a) => out.push(every_load(a)),
                        Err(e) => errors.extend(e),
                    }
                    continue;
                }
                None => {
                    errors.push(err(std::format!(
                            "{name}: expected a number (every load) or an array of {} numbers (one per point of {}), found {}",
                            param.item.len,
                            match param.item.kind {
                                Kind::Curve { axis } => axis,
                                _ => "its axis",
                            },
                            type_name(v)
                        )));
                    continue;
                }
            },
            (_, toml_edit::Value::Array(a)) => {
                let nums: Option<Vec<f32>> = a.iter().map(|v| number(text, v)).collect();
                match nums {
                    Some(n) if n.len() == param.item.len => n,
                    Some(n) => {
                        errors.push(err(std::format!(
                            "{name}: expected an array of {} numbers, found {}",
                            param.item.len,
                            n.len()
                        )));
                        continue;
                    }
                    None => {
                        errors.push(err(std::format!("{name}: every element must be a number")));
                        continue;
                    }
                }
            }
            (_, v) => {
                errors.push(err(std::format!(
                    "{name}: expected an array of {} numbers, found {}",
                    param.item.len,
                    type_name(v)
                )));
                continue;
            }
        };
        match checked(param, values, line) {
            Ok(a) => out.push(a),
            Err(e) => errors.extend(e),
        }
    }
    if errors.is_empty() {
        Ok(out)
    } else {
        Err(errors)
    }
}

/// Whether a single number may stand for `p`'s every point: a curve over a two-point load
/// axis (a set that does not follow the load).
pub fn is_load_curve(p: Param) -> bool {
    matches!(p.item.kind, Kind::Curve { axis } if LOAD_AXES.contains(&axis))
}

/// A load curve's checked single number as every point of it.
pub fn every_load(a: Assignment) -> Assignment {
    let x = a.values.first().copied().unwrap_or(f32::NAN);
    Assignment {
        values: std::vec![x; a.param.item.len],
        ..a
    }
}

/// The checks every word of an assignment passes, whatever file it came from: finite, within
/// the parameter's range. Each failing word is one error naming it, its value and the range.
pub fn checked(param: Param, values: Vec<f32>, line: usize) -> Result<Assignment, Vec<ValueError>> {
    let mut errors = Vec::new();
    for (k, v) in values.iter().enumerate() {
        let at = if values.len() > 1 {
            std::format!("[{k}]")
        } else {
            String::new()
        };
        let message = if !v.is_finite() {
            std::format!("{param}{at} = {v}: not a finite number")
        } else if !param.accepts(*v) {
            std::format!(
                "{param}{at} = {v}: outside the allowed range [{}, {}] {}",
                param.item.min,
                param.item.max,
                param.item.unit.display()
            )
        } else {
            continue;
        };
        errors.push(ValueError {
            line: Some(line),
            message,
        });
    }
    if errors.is_empty() {
        Ok(Assignment {
            param,
            values,
            line,
        })
    } else {
        Err(errors)
    }
}

/// An unknown name's error, with the nearest declared name when one is close; a name too long
/// to look up is refused without being searched.
pub fn unknown_name(name: &str, line: usize) -> ValueError {
    let message = if name.chars().count() > MAX_NAME_CHARS {
        std::format!(
            "unknown parameter {}: names are at most {MAX_NAME_CHARS} characters (limit MAX_NAME_CHARS)",
            shown_name(name)
        )
    } else {
        let hint = nearest(name)
            .map(|n| std::format!(" (did you mean {n}?)"))
            .unwrap_or_default();
        std::format!("unknown parameter {name}{hint}")
    };
    ValueError {
        line: Some(line),
        message,
    }
}

/// Parses a calibration file on top of the defaults: DCM when its name ends in `.dcm` (any
/// case), a TOML values file otherwise — the same checks and errors either way.
pub fn parse_file(file: &str, text: &str) -> Result<Calibration, ValuesErrors> {
    parse_file_onto(file, text, &Calibration::DEFAULT).map(|(cal, _)| cal)
}

/// [`parse_file`] on top of `base`.
pub fn parse_file_onto(
    file: &str,
    text: &str,
    base: &Calibration,
) -> Result<(Calibration, Vec<Assignment>), ValuesErrors> {
    if crate::dcm::is_dcm_name(file) {
        crate::dcm::parse_onto(file, text, base)
    } else {
        parse_onto(file, text, base)
    }
}

/// The declared name closest to `name` (edit distance, ignoring case), if any is close.
pub fn nearest(name: &str) -> Option<String> {
    let lower = name.to_ascii_lowercase();
    let limit = name.len().max(6) / 3;
    let len = lower.chars().count();
    params()
        .filter_map(|p| {
            let n = p.to_string();
            // Names whose lengths differ by more than the limit cannot be within it, nor those
            // whose letters differ by more (the bag distance bounds the edit distance below).
            if n.chars().count().abs_diff(len) > limit || bag_distance(&lower, &n) > limit {
                return None;
            }
            edit_distance_within(&lower, &n.to_ascii_lowercase(), limit).map(|d| (d, n))
        })
        .min_by_key(|(d, _)| *d)
        .map(|(_, n)| n)
}

/// max(letters of `a` not in `b`, letters of `b` not in `a`), counted with multiplicity and
/// ignoring ASCII case: never more than the edit distance.
fn bag_distance(a: &str, b: &str) -> usize {
    let mut count = [0i32; 128];
    // Letters beyond ASCII: those of `a` are surplus of `a`, those of `b` surplus of `b`.
    let (mut plus, mut minus) = (0usize, 0usize);
    for c in a.chars() {
        match count.get_mut(c.to_ascii_lowercase() as usize) {
            Some(n) => *n += 1,
            None => plus += 1,
        }
    }
    for c in b.chars() {
        match count.get_mut(c.to_ascii_lowercase() as usize) {
            Some(n) => *n -= 1,
            None => minus += 1,
        }
    }
    for n in count {
        if n > 0 {
            plus += n as usize;
        } else {
            minus += n.unsigned_abs() as usize;
        }
    }
    plus.max(minus)
}

/// The edit distance of `a` and `b` if it is at most `limit` (stops as soon as every cell of
/// a row is beyond it).
fn edit_distance_within(a: &str, b: &str, limit: usize) -> Option<usize> {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = std::vec![i + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur.push(sub.min(prev[j + 1] + 1).min(cur[j] + 1));
        }
        if cur.iter().min().is_some_and(|&m| m > limit) {
            return None;
        }
        prev = cur;
    }
    prev.get(b.len()).copied().filter(|&d| d <= limit)
}

/// Which parameters to write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Render {
    /// Every parameter.
    All,
    /// Only those that differ from the defaults.
    Changed,
}

/// Writes a calibration as a values file, grouped and commented by the table.
pub fn render(cal: &Calibration, which: Render, header: &str) -> String {
    let mut payload = [0u8; PAYLOAD_LEN];
    cal.encode(&mut payload);
    let mut defaults = [0u8; PAYLOAD_LEN];
    Calibration::DEFAULT.encode(&mut defaults);
    let mut out = String::new();
    for line in header.lines() {
        out.push_str("# ");
        out.push_str(line);
        out.push('\n');
    }
    let mut last_group = "";
    for p in params() {
        let values: Vec<f32> = (0..p.item.len).map(|k| word(&payload, p, k)).collect();
        let same = (0..p.item.len).all(|k| word(&defaults, p, k).to_bits() == values[k].to_bits());
        if which == Render::Changed && same {
            continue;
        }
        if p.group.field != last_group {
            last_group = p.group.field;
            out.push_str(&std::format!("\n# --- {} ---\n", p.group.field));
        }
        out.push_str(&std::format!(
            "{} = {}  # {}\n",
            p,
            show(&values),
            p.item.unit.display()
        ));
    }
    out
}

/// The values of one parameter in a calibration.
pub fn values_of(cal: &Calibration, p: Param) -> Vec<f32> {
    let mut payload = [0u8; PAYLOAD_LEN];
    cal.encode(&mut payload);
    (0..p.item.len).map(|k| word(&payload, p, k)).collect()
}

/// Sets one parameter (all its words) and re-validates; the error names what is wrong.
pub fn with_values(cal: &Calibration, p: Param, values: &[f32]) -> Result<Calibration, ImageError> {
    let mut payload = [0u8; PAYLOAD_LEN];
    cal.encode(&mut payload);
    for (k, v) in values.iter().enumerate() {
        set_word(&mut payload, p, k, *v);
    }
    validate_payload(&payload)
}

/// Parameters whose words differ between two calibrations, with both values.
pub fn diff(a: &Calibration, b: &Calibration) -> Vec<(Param, Vec<f32>, Vec<f32>)> {
    let (mut pa, mut pb) = ([0u8; PAYLOAD_LEN], [0u8; PAYLOAD_LEN]);
    a.encode(&mut pa);
    b.encode(&mut pb);
    params()
        .filter_map(|p| {
            let va: Vec<f32> = (0..p.item.len).map(|k| word(&pa, p, k)).collect();
            let vb: Vec<f32> = (0..p.item.len).map(|k| word(&pb, p, k)).collect();
            let same = va.iter().zip(&vb).all(|(x, y)| x.to_bits() == y.to_bits());
            (!same).then_some((p, va, vb))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn errors(text: &str) -> Vec<String> {
        match parse("t.toml", text) {
            Ok(_) => Vec::new(),
            Err(e) => e.to_string().lines().map(|l| l.to_string()).collect(),
        }
    }

    /// The pruned suggestion finds what the full search over every name finds: the nearest
    /// name within a third of the name's length, for typos of every parameter.
    #[test]
    fn the_pruned_suggestion_is_the_full_searchs() {
        fn full(a: &str, b: &str) -> usize {
            let b: Vec<char> = b.chars().collect();
            let mut prev: Vec<usize> = (0..=b.len()).collect();
            for (i, ca) in a.chars().enumerate() {
                let mut cur = std::vec![i + 1];
                for (j, cb) in b.iter().enumerate() {
                    cur.push(
                        (prev[j] + usize::from(ca != *cb))
                            .min(prev[j + 1] + 1)
                            .min(cur[j] + 1),
                    );
                }
                prev = cur;
            }
            prev[b.len()]
        }
        for p in params() {
            let name = p.to_string();
            let mut typos = std::vec![name[1..].to_string(), std::format!("{name}x")];
            typos.push(name.replacen('_', "-", 1));
            for t in typos {
                let lower = t.to_ascii_lowercase();
                let best = params()
                    .map(|q| full(&lower, &q.to_string().to_ascii_lowercase()))
                    .min()
                    .unwrap();
                let got = nearest(&t).map(|n| full(&lower, &n.to_ascii_lowercase()));
                let want = (best <= t.len().max(6) / 3).then_some(best);
                assert_eq!(got, want, "{t}");
            }
        }
    }

    #[test]
    fn an_empty_file_is_the_defaults() {
        assert_eq!(parse("t.toml", "# nothing\n"), Ok(Calibration::DEFAULT));
    }

    #[test]
    fn values_land_on_their_parameters() {
        let cal = parse(
            "t.toml",
            "scmwf_bar_D2D3FillOC1FP = 2.3\nscmwf_ms_D2D3FillOC1FT = 200\nscmwf_bardt_D2D3SPOC1Ramp = -1.25e-3\n",
        )
        .unwrap();
        let u = cal.upshift(crate::Upshift::D2D3);
        assert_eq!(u.fill_fast_pressure_bar, [2.3; 2]);
        assert_eq!(u.fill_fast_time_ms, [200.0; 2]);
        assert_eq!(u.sp_oc_ramp_bar_per_ms, [-0.00125; 2]);
    }

    #[test]
    fn a_load_curve_takes_one_number_for_every_load_or_one_per_load_point() {
        let cal = parse(
            "t.toml",
            "scmwf_ms_D1D2TPTm = 400
scmwf_bardt_D1D2SPOC1Ramp = [-0.005, -0.002]
",
        )
        .unwrap();
        let u = cal.upshift(crate::Upshift::D1D2);
        assert_eq!(u.tp_time_ms, [400.0; 2]);
        assert_eq!(u.sp_oc_ramp_bar_per_ms, [-0.005, -0.002]);
        // Other curves keep their shape: one number is not six.
        assert_eq!(
            errors("scmwf_rpm_D2D3UpLine = 900\n"),
            ["t.toml:1: scmwf_rpm_D2D3UpLine: expected an array of 6 numbers, found a number"]
        );
        assert_eq!(
            errors("scmwf_ms_D1D2TPTm = [1, 2, 3]\n"),
            ["t.toml:1: scmwf_ms_D1D2TPTm: expected an array of 2 numbers, found 3"]
        );
    }

    #[test]
    fn each_class_of_bad_input_is_named() {
        assert_eq!(
            errors("scmwf_bar_D2D3FillOC1PF = 2.3\n"),
            ["t.toml:1: unknown parameter scmwf_bar_D2D3FillOC1PF (did you mean scmwf_bar_D2D3FillOC1FP?)"]
        );
        assert_eq!(
            errors("\nscmwf_bar_D2D3FillOC1FP = 7\n"),
            ["t.toml:2: scmwf_bar_D2D3FillOC1FP = 7: outside the allowed range [1, 5] bar"]
        );
        assert_eq!(
            errors("scmwf_bar_D2D3FillOC1FP = nan\n"),
            ["t.toml:1: scmwf_bar_D2D3FillOC1FP = NaN: not a finite number"]
        );
        assert_eq!(
            errors("scmwf_bar_D2D3FillOC1FP = \"2.3\"\n"),
            ["t.toml:1: scmwf_bar_D2D3FillOC1FP: expected a number (every load) or an array of 2 numbers (one per point of scmwf_pct_UpLoadAxis), found a string"]
        );
        assert_eq!(
            errors("scmwf_rpm_D2D3UpLine = [1, 2]\n"),
            ["t.toml:1: scmwf_rpm_D2D3UpLine: expected an array of 6 numbers, found 2"]
        );
        let dup = errors("scmwf_bar_D2D3FillOC1FP = 2.3\nscmwf_bar_D2D3FillOC1FP = 2.4\n");
        assert_eq!(dup.len(), 1);
        assert!(
            dup[0].starts_with("t.toml:2: not valid TOML: duplicate key `scmwf_bar_D2D3FillOC1FP`"),
            "{dup:?}"
        );
        assert_eq!(
            errors("scmwf_rpm_D3D2DnLine = [367, 383, 700, 567, 800, 1267]\n"),
            ["t.toml:1: scmwf_rpm_D3D2DnLine[2] must lie at least scmwf_rpm_SchedHystMin below scmwf_rpm_D2D3UpLine[2]"]
        );
    }

    #[test]
    fn all_errors_are_reported_at_once() {
        assert_eq!(errors("a = 1\nscmwf_ms_D2D3FillOC1FT = -5\n").len(), 2);
    }

    #[test]
    fn render_then_parse_is_exact() {
        let mut cal = Calibration::DEFAULT;
        cal.upshift[1].sp_oc_ramp_bar_per_ms = [-0.001_234_567, -0.002];
        cal.upshift[1].fill_fast_pressure_bar = [2.3; 2];
        cal.element[0].torque_gain_nm_per_bar = 1.0 / 3.0 * 200.0;
        for which in [Render::All, Render::Changed] {
            let text = render(&cal, which, "test");
            let back = parse("r.toml", &text).unwrap();
            assert_eq!(diff(&cal, &back), Vec::new(), "{text}");
        }
        assert_eq!(
            render(&Calibration::DEFAULT, Render::Changed, "").trim(),
            ""
        );
    }

    mod props {
        use super::*;
        use crate::{encode_region, validate_region};
        use proptest::prelude::*;
        use std::format;

        /// A value near, inside or outside a parameter's range, or not a number at all.
        fn value_for(p: Param, pick: u8, t: f32) -> f32 {
            let (lo, hi) = (p.item.min, p.item.max);
            match pick % 6 {
                0 => lo + (hi - lo) * t,
                1 => lo,
                2 => hi,
                3 => hi + (hi - lo).max(1.0) * t,
                4 => lo - (hi - lo).max(1.0) * t,
                _ => f32::NAN,
            }
        }

        proptest! {
            /// A values file the parser accepts always makes an image the firmware accepts: the
            /// tools never hand over a calibration the controller would refuse (the fuzz target
            /// `values_file` drives the same property with arbitrary text).
            #[test]
            fn what_parses_validates(
                edits in proptest::collection::vec((0usize..1000, any::<u8>(), 0.0f32..=1.0), 0..12)
            ) {
                let all: std::vec::Vec<Param> = params().collect();
                let mut text = String::new();
                for (idx, pick, t) in edits {
                    let p = all[idx % all.len()];
                    let v = value_for(p, pick, t);
                    let lit = if v.is_nan() { "nan".to_string() } else { format!("{v:?}") };
                    if p.item.len == 1 {
                        text.push_str(&format!("{p} = {lit}\n"));
                    } else {
                        // Arrays: the default curve with one element replaced.
                        let mut vals = values_of(&Calibration::DEFAULT, p);
                        let k = (pick as usize) % vals.len();
                        vals[k] = v;
                        let items: std::vec::Vec<String> = vals
                            .iter()
                            .map(|x| if x.is_nan() { "nan".to_string() } else { format!("{x:?}") })
                            .collect();
                        text.push_str(&format!("{p} = [{}]\n", items.join(", ")));
                    }
                }
                if let Ok(cal) = parse("p.toml", &text) {
                    prop_assert!(validate_region(&encode_region(&cal)).is_ok(), "{}", text);
                }
            }
        }
    }
}
