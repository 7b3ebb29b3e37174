//! Calibration search: one-at-a-time sweeps (the paper's method), space-filling designs, a
//! derivative-free optimiser, sensitivities, robustness against plant variation and the
//! controller's adaptation over a population ([`adapt`]).
//!
//! Everything runs on the [`crate::batch`] engine through [`campaign::Campaign`], which spreads
//! runs over threads, shows progress and saves every run as a JSON line.

pub mod adapt;
pub mod campaign;
pub mod ceiling;
pub mod design;
pub mod optimize;
pub mod robust;
pub mod sensitivity;
pub mod sweep;

use calibration_map::{find, values, Calibration, Param, Upshift};
use serde::Serialize;

use crate::evaluate::{
    Indicators, PhaseWeights, GOAL_OUTPUT_PP_RPM, GOAL_TURBINE_OG_RPM, GOAL_TURBINE_SP_RPM,
    GOAL_T_SP_MS,
};

/// The eight Table 2 parameters by their short names.
pub const SHORT_NAMES: [&str; 8] = ["FP", "FT", "KP", "KT", "DP5", "DP6", "DP8", "T5"];

/// Every short name a sweep accepts: Table 2's, the torque-phase time TPTm, its rate TPRate
/// (the torque phase's length at high load) and the planned speed-phase time TrgTm.
pub const ALL_SHORT_NAMES: [&str; 11] = [
    "FP", "FT", "KP", "KT", "DP5", "DP6", "DP8", "T5", "TPTm", "TPRate", "TrgTm",
];

/// The parameters the joint search varies for an upshift: Table 2's eight, except for D1D2,
/// whose off-going is the one-way clutch — there are no off-going ramps (DP5, DP6) to
/// calibrate, and the torque phase is the on-coming's take-over time TPTm.
pub fn search_names(u: Upshift) -> &'static [&'static str] {
    if u == Upshift::D1D2 {
        &["FP", "FT", "KP", "KT", "TPTm", "DP8", "T5"]
    } else {
        &SHORT_NAMES
    }
}

/// Full-name suffix of a short name.
fn suffix(short: &str) -> Option<&'static str> {
    Some(match short {
        "FP" => "FillOC1FP",
        "FT" => "FillOC1FT",
        "KP" => "FillOC1KP",
        "KT" => "FillOC1KT",
        "DP5" => "TPOG1P2Ramp",
        "DP6" => "TPOG1P1Ramp",
        "DP8" => "SPOC1Ramp",
        "T5" => "SPOC1HoldTm",
        "TPTm" => "TPTm",
        "TPRate" => "TPTrqRate",
        "TrgTm" => "SPOC1TrgTm",
        _ => return None,
    })
}

/// The phase a Table 2 parameter acts in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PhaseOf {
    Fill,
    Torque,
    Speed,
}

/// A Table 2 parameter of one upshift.
#[derive(Clone, Copy, Debug)]
pub struct Knob {
    pub short: &'static str,
    pub param: Param,
    pub phase: PhaseOf,
    /// Initial interval (Table 6) and the paper's sweep step.
    pub lo: f32,
    pub hi: f32,
    pub step: f32,
}

/// Resolves a short (FP, DP8, …) or full parameter name for an upshift.
pub fn knob(u: Upshift, name: &str) -> Result<Knob, String> {
    let short = ALL_SHORT_NAMES
        .iter()
        .copied()
        .find(|s| s.eq_ignore_ascii_case(name))
        .or_else(|| {
            ALL_SHORT_NAMES.iter().copied().find(|s| {
                suffix(s).is_some_and(|suf| {
                    find(name)
                        .is_some_and(|p| p.item.suffix == suf && p.instance_name() == u.name())
                })
            })
        });
    let Some(short) = short else {
        return Err(format!(
            "unknown parameter \"{name}\": expected one of {} or a full name such as scmwf_bar_{}FillOC1FP",
            ALL_SHORT_NAMES.join(", "),
            u.name()
        ));
    };
    let suf = suffix(short).unwrap_or_default();
    let param = calibration_map::params()
        .find(|p| {
            p.group.field == "upshift" && p.instance_name() == u.name() && p.item.suffix == suf
        })
        .ok_or_else(|| format!("{short}: not in the table"))?;
    // Table 6 intervals and the paper's steps; KT, DP6 and T5 have only bounds there, and
    // TPTm, TPRate and TrgTm are not the paper's.
    let (lo, hi, step, phase) = match short {
        "FP" => (1.8, 3.0, 0.2, PhaseOf::Fill),
        "FT" => (160.0, 250.0, 10.0, PhaseOf::Fill),
        "KP" => (0.8, 2.0, 0.2, PhaseOf::Fill),
        "KT" => (100.0, 300.0, 25.0, PhaseOf::Fill),
        "DP5" => (0.005, 0.01, 0.0005, PhaseOf::Torque),
        "DP6" => (0.0, 0.02, 0.0025, PhaseOf::Torque),
        "DP8" => (-0.002, 0.002, 0.0005, PhaseOf::Speed),
        // Below the default TPMaxTm of 600 ms, which would end the torque phase first.
        "TPTm" => (100.0, 500.0, 50.0, PhaseOf::Torque),
        // N·m/ms of output torque: from a 0.4 s hand-over of D2D3's 50 % step to none.
        "TPRate" => (0.5, 2.0, 0.1, PhaseOf::Torque),
        "TrgTm" => (150.0, 250.0, 10.0, PhaseOf::Speed),
        _ => (150.0, 250.0, 25.0, PhaseOf::Speed),
    };
    Ok(Knob {
        short,
        param,
        phase,
        lo,
        hi,
        step,
    })
}

/// One interval of a search box: a parameter (short name, or full name of one shift's) and
/// its bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxEntry {
    pub name: String,
    pub lo: f32,
    pub hi: f32,
}

/// Longest box file read (bytes): a box names a handful of parameters.
const BOX_FILE_MAX: usize = 64 * 1024;

/// Reads a box file: `name = [lo, hi]` per line, names short (`DP8`, for every shift) or full
/// (`scmwf_bardt_D1D2SPOC1Ramp`, for that shift only). Errors name the file and the key.
pub fn parse_box(file: &str, text: &str) -> Result<Vec<BoxEntry>, String> {
    if text.len() > BOX_FILE_MAX {
        return Err(format!(
            "{file}: {} bytes, more than a box file's {BOX_FILE_MAX}",
            text.len()
        ));
    }
    let table: toml::Table = toml::from_str(text).map_err(|e| format!("{file}: {e}"))?;
    table
        .iter()
        .map(|(name, v)| {
            let pair = v
                .as_array()
                .filter(|a| a.len() == 2)
                .and_then(|a| {
                    let num = |x: &toml::Value| x.as_float().or(x.as_integer().map(|i| i as f64));
                    Some((num(&a[0])?, num(&a[1])?))
                })
                .ok_or_else(|| format!("{file}: {name}: expected [lo, hi], two numbers"))?;
            let (lo, hi) = pair;
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(format!(
                    "{file}: {name} = [{lo}, {hi}]: need finite lo < hi"
                ));
            }
            Ok(BoxEntry {
                name: name.clone(),
                lo: lo as f32,
                hi: hi as f32,
            })
        })
        .collect()
}

/// The joint search's parameters for `u` with their intervals: [`search_names`] at Table 6's
/// intervals, then the box's entries — replacing an interval, or adding a parameter (any of
/// [`ALL_SHORT_NAMES`]). A full name of another shift's parameter is not this shift's and is
/// skipped; anything else unknown, or an interval the parameter's range refuses, is an error
/// that names it.
pub fn search_box(u: Upshift, entries: &[BoxEntry]) -> Result<Vec<Knob>, String> {
    let mut knobs: Vec<Knob> = search_names(u)
        .iter()
        .map(|s| knob(u, s))
        .collect::<Result<_, _>>()?;
    for e in entries {
        let k = match knob(u, &e.name) {
            Ok(k) => k,
            Err(_) if is_other_shifts_knob(u, &e.name) => continue,
            Err(m) => return Err(format!("box: {m}")),
        };
        if !(k.param.accepts(e.lo) && k.param.accepts(e.hi)) {
            return Err(format!(
                "box: {} = [{}, {}]: outside the allowed range [{}, {}] {}",
                k.param,
                e.lo,
                e.hi,
                k.param.item.min,
                k.param.item.max,
                k.param.item.unit.display()
            ));
        }
        let k = Knob {
            lo: e.lo,
            hi: e.hi,
            ..k
        };
        match knobs.iter_mut().find(|x| x.param == k.param) {
            Some(x) => *x = k,
            None => knobs.push(k),
        }
    }
    Ok(knobs)
}

/// Whether `name` is the full name of a searchable parameter of another upshift than `u`.
fn is_other_shifts_knob(u: Upshift, name: &str) -> bool {
    find(name).is_some_and(|p| {
        p.group.field == "upshift"
            && p.instance_name() != u.name()
            && ALL_SHORT_NAMES
                .iter()
                .any(|s| suffix(s) == Some(p.item.suffix))
    })
}

/// A calibration with some parameters set (a curve flat at the value), validated like the
/// firmware; the error names them.
pub fn apply(base: &Calibration, values: &[(Param, f32)]) -> Result<Calibration, String> {
    let mut payload = [0u8; calibration_map::PAYLOAD_LEN];
    base.encode(&mut payload);
    for (p, v) in values {
        if !p.accepts(*v) {
            return Err(format!(
                "{p} = {v}: outside the allowed range [{}, {}] {}",
                p.item.min,
                p.item.max,
                p.item.unit.display()
            ));
        }
        // A curve's every point: a search's value holds at every load.
        for k in 0..p.item.len {
            calibration_map::desc::set_word(&mut payload, *p, k, *v);
        }
    }
    calibration_map::validate::validate_payload(&payload).map_err(|e| e.to_string())
}

/// Values file text with the given parameters (only those that differ from the defaults).
pub fn values_file(cal: &Calibration, header: &str) -> String {
    values::render(cal, values::Render::Changed, header)
}

/// Fixed scales of the optimiser's objective: one unit of each indicator.
pub const SCALES: Indicators = Indicators {
    t_delay_ms: 1000.0,
    t_sp_ms: GOAL_T_SP_MS,
    turbine_og_rpm: GOAL_TURBINE_OG_RPM,
    turbine_og_trend_rpm: GOAL_TURBINE_OG_RPM,
    // A dip a driver just notices in a shift (a tenth of a g would be a jolt).
    fill_dip_m_s2: 0.3,
    fill_late_ms: 50.0,
    output_pp_rpm: GOAL_OUTPUT_PP_RPM,
    output_pp_shift_rpm: GOAL_OUTPUT_PP_RPM,
    turbine_sp_rpm: GOAL_TURBINE_SP_RPM,
    jerk_m_s3: 10.0,
    friction_work_kj: 5.0,
    output_rigid_pp_rpm: GOAL_OUTPUT_PP_RPM,
    output_windup_pp_rpm: GOAL_OUTPUT_PP_RPM,
    torque_phase_ms: 1000.0,
    shift_time_ms: 1000.0,
    timed_out: false,
};

/// Weight of one unit of goal violation against one unit of score.
pub const PENALTY: f64 = 10.0;

/// The optimiser's view of one shift: the weighted phase score on fixed scales (the paper's
/// weights), and how badly the goals are missed — Table 5's and the fill's (0 when every goal
/// holds; each missed goal 1 plus its relative excess capped at 1; a phase limit firing 3,
/// worse than any one goal: it means the designed sequence did not happen).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Objective {
    pub score: f64,
    pub violation: f64,
    pub value: f64,
}

impl Objective {
    pub fn of(i: &Indicators) -> Objective {
        let s = SCALES;
        let w = PhaseWeights::default();
        let og = i.turbine_og_rpm.abs() / s.turbine_og_rpm;
        let fill = w.fill[0] * og
            + w.fill[1] * i.fill_dip_m_s2 / s.fill_dip_m_s2
            + w.fill[2] * i.t_delay_ms / s.t_delay_ms;
        let torque = 0.5 * og + 0.5 * i.output_pp_rpm.abs() / s.output_pp_rpm;
        let speed = w.speed[0] * i.turbine_sp_rpm.abs() / s.turbine_sp_rpm
            + w.speed[1] * i.jerk_m_s3 / s.jerk_m_s3
            + w.speed[2] * i.t_sp_ms / s.t_sp_ms
            + w.speed[3] * i.friction_work_kj / s.friction_work_kj;
        let score = (fill + torque + speed) / 3.0;
        // A missed goal costs 1 plus its relative excess, capped at 1: one goal that cannot be
        // met (Δω_Turb-SP of D1D2 at 50 %) must not drown the others, least of all over plant
        // samples.
        let over = |x: f64, lim: f64| {
            if x > lim {
                1.0 + (x / lim - 1.0).min(1.0)
            } else {
                0.0
            }
        };
        let violation = over(i.turbine_og_rpm.abs(), GOAL_TURBINE_OG_RPM)
            + over(i.output_pp_rpm.abs(), GOAL_OUTPUT_PP_RPM)
            + over(i.turbine_sp_rpm.abs(), GOAL_TURBINE_SP_RPM)
            + over(i.t_sp_ms, GOAL_T_SP_MS)
            + if !i.goals().fill_complete {
                1.0 + (i.fill_late_ms / s.fill_late_ms).min(1.0)
            } else {
                0.0
            }
            + if i.timed_out { 3.0 } else { 0.0 };
        Objective {
            score,
            violation,
            value: score + PENALTY * violation,
        }
    }

    /// The objective of a failed run.
    pub fn failed() -> Objective {
        Objective {
            score: f64::INFINITY,
            violation: f64::INFINITY,
            value: f64::INFINITY,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_and_full_names_resolve_to_the_same_parameter() {
        let a = knob(Upshift::D2D3, "FP").unwrap();
        let b = knob(Upshift::D2D3, "scmwf_bar_D2D3FillOC1FP").unwrap();
        assert_eq!(a.param, b.param);
        assert_eq!(a.param.to_string(), "scmwf_bar_D2D3FillOC1FP");
        assert_eq!(
            knob(Upshift::D4D5, "dp8").unwrap().param.to_string(),
            "scmwf_bardt_D4D5SPOC1Ramp"
        );
        let e = knob(Upshift::D2D3, "XY").unwrap_err();
        assert!(e.contains("unknown parameter \"XY\""), "{e}");
        // A full name of another shift is not this shift's parameter.
        assert!(knob(Upshift::D2D3, "scmwf_bar_D3D4FillOC1FP").is_err());
    }

    #[test]
    fn a_box_widens_an_interval_adds_a_parameter_and_refuses_what_the_range_refuses() {
        let entries = parse_box(
            "b.toml",
            "DP8 = [-0.008, 0.002]\nscmwf_ms_D1D2SPOC1TrgTm = [150, 250]\nscmwf_ms_D2D3TPTm = [100, 300]\n",
        )
        .unwrap();
        let k = search_box(Upshift::D1D2, &entries).unwrap();
        let dp8 = k.iter().find(|k| k.short == "DP8").unwrap();
        assert_eq!((dp8.lo, dp8.hi), (-0.008, 0.002));
        assert!(k.iter().any(|k| k.short == "TrgTm"), "added");
        // D2D3's TPTm is not D1D2's: skipped; D1D2 searches its own TPTm at its default interval.
        let tp = k.iter().find(|k| k.short == "TPTm").unwrap();
        assert_eq!((tp.lo, tp.hi), (100.0, 500.0));
        let e = search_box(
            Upshift::D2D3,
            &parse_box("b.toml", "DP8 = [-0.5, 0.0]").unwrap(),
        )
        .unwrap_err();
        assert!(
            e.contains("scmwf_bardt_D2D3SPOC1Ramp = [-0.5, 0]: outside"),
            "{e}"
        );
        let e = parse_box("b.toml", "FP = [3, 2]").unwrap_err();
        assert!(
            e.contains("b.toml: FP = [3, 2]: need finite lo < hi"),
            "{e}"
        );
        let e = parse_box("b.toml", "FP = 2").unwrap_err();
        assert!(e.contains("expected [lo, hi]"), "{e}");
        let e =
            search_box(Upshift::D2D3, &parse_box("b.toml", "XY = [0, 1]").unwrap()).unwrap_err();
        assert!(e.contains("unknown parameter \"XY\""), "{e}");
    }

    #[test]
    fn table6_intervals_lie_inside_the_declared_ranges() {
        for u in Upshift::ALL {
            for s in ALL_SHORT_NAMES {
                let k = knob(u, s).unwrap();
                assert!(
                    k.param.accepts(k.lo) && k.param.accepts(k.hi),
                    "{s}: [{}, {}]",
                    k.lo,
                    k.hi
                );
            }
        }
    }
}
