//! The ceiling an adaptation's figures are measured against: per plant sample, a calibration
//! of its own — the joint search ([`super::optimize`]) on that sample alone, over the upshift's
//! Table 2 set (and a box), with the on-coming element's torque gain and kiss pressure free
//! within the adaptation's own limits (AdptGainLim, AdptKpLim). That is everything the
//! controller learns (fill time, kiss point, gain) and more (every ramp and time). A sample it
//! brings to a goal has a calibration that meets it, proven by the run; one it does not is out
//! of that search's reach, a lower bound on what is possible (another box or budget may find
//! one). The calibration as given counts too, so the ceiling never reads below it.

use calibration_map::{desc, Calibration, Param, Upshift};
use rayon::prelude::*;

use super::campaign::Campaign;
use super::optimize::{optimize_in, Aggregate};
use super::{Knob, PhaseOf};
use crate::batch::ShiftCase;
use crate::evaluate::Indicators;
use crate::scenario::PlantVariation;

/// One sample's outcome: as given, and the best of its own search.
#[derive(Clone, Debug)]
pub struct Reach {
    pub given: Result<Indicators, String>,
    pub best: Result<Indicators, String>,
    /// The best point's values (the knobs, in order).
    pub values: Vec<(Param, f32)>,
}

impl Reach {
    /// Table 5's four goals met by the calibration as given or by the sample's own.
    pub fn table5(&self) -> bool {
        [&self.given, &self.best]
            .iter()
            .any(|r| r.as_ref().is_ok_and(|i| i.goals().table5()))
    }

    /// Every goal (Table 5's, the fill's, no phase limit) met, as given or by its own.
    pub fn all_goals(&self) -> bool {
        [&self.given, &self.best]
            .iter()
            .any(|r| r.as_ref().is_ok_and(Indicators::all_goals))
    }
}

fn param(name: &str) -> Result<Param, String> {
    desc::find(name).ok_or_else(|| format!("{name}: not in the calibration map"))
}

/// `knobs` and the on-coming's torque gain (± AdptGainLim) and kiss pressure (± AdptKpLim)
/// about `cal`'s values, each bound by the parameter's own range.
pub fn with_element_model(
    u: Upshift,
    cal: &Calibration,
    mut knobs: Vec<Knob>,
) -> Result<Vec<Knob>, String> {
    let e = u.on_coming();
    let a = cal.adapt();
    let gain = param(&format!("scmwf_nmpbar_{}TrqGain", e.name()))?;
    let kiss = param(&format!("scmwf_bar_{}KissP", e.name()))?;
    let g = cal.element(e).torque_gain_nm_per_bar;
    let k = cal.element(e).kiss_pressure_bar;
    let share = a.gain_limit_pct / 100.0;
    for (p, lo, hi) in [
        (gain, g * (1.0 - share), g * (1.0 + share)),
        (kiss, k - a.kiss_limit_bar, k + a.kiss_limit_bar),
    ] {
        let (lo, hi) = (lo.max(p.item.min), hi.min(p.item.max));
        if lo < hi {
            knobs.push(Knob {
                short: "model",
                param: p,
                phase: PhaseOf::Torque,
                lo,
                hi,
                step: (hi - lo) / 10.0,
            });
        }
    }
    Ok(knobs)
}

/// Each sample's reach: `cal` as given, and the joint search over `knobs` on that sample
/// alone with `budget` points. The records of every run go to `records` (JSON Lines).
#[allow(clippy::too_many_arguments)]
pub fn ceiling(
    u: Upshift,
    throttle: f64,
    cal: &Calibration,
    knobs: &[Knob],
    plants: &[PlantVariation],
    budget: usize,
    seed: u64,
    pool: &rayon::ThreadPool,
    records: &mut String,
) -> Result<Vec<Reach>, String> {
    // One sample per worker, each search on one thread: the samples are independent, and a
    // search's own batches are too small to keep every core busy. Results in sample order.
    let out: Vec<Result<(Reach, String), String>> = pool.install(|| {
        plants
            .par_iter()
            .enumerate()
            .map(|(k, p)| {
                one(u, throttle, cal, knobs, p, budget, seed)
                    .map_err(|e| format!("sample #{k}: {e}"))
            })
            .collect()
    });
    out.into_iter()
        .map(|r| {
            r.map(|(reach, jsonl)| {
                records.push_str(&jsonl);
                reach
            })
        })
        .collect()
}

/// One sample: its run as given, then its own search.
fn one(
    u: Upshift,
    throttle: f64,
    cal: &Calibration,
    knobs: &[Knob],
    p: &PlantVariation,
    budget: usize,
    seed: u64,
) -> Result<(Reach, String), String> {
    let case = ShiftCase {
        plant: p.clone(),
        ..ShiftCase::new(u, throttle)
    };
    let c = Campaign::new(&format!("ceiling {}", u.name()), vec![case], *cal, 1, false)?;
    let given = c
        .run_case(0, cal, &[vec![]])
        .into_iter()
        .next()
        .map_or(Err("as given: no run".to_string()), |r| r.indicators);
    let o = optimize_in(&c, cal, knobs, budget, seed, Aggregate::Mean)?;
    let best = o
        .best
        .per_case
        .first()
        .map_or(Err("its own search: no run".to_string()), |r| {
            r.indicators.clone()
        });
    Ok((
        Reach {
            given,
            best,
            values: o.best.values,
        },
        c.jsonl(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::search::search_box;
    use calibration_map::Element;

    #[test]
    fn the_element_model_knobs_are_the_on_coming_s_within_the_adaptation_s_limits() {
        let cal = Calibration::DEFAULT;
        let base = search_box(Upshift::D2D3, &[]).unwrap();
        let knobs = with_element_model(Upshift::D2D3, &cal, base.clone()).unwrap();
        assert_eq!(knobs.len(), base.len() + 2);
        let a = cal.adapt();
        let gain = knobs[base.len()];
        let kiss = knobs[base.len() + 1];
        // D2→D3 engages C3.
        assert_eq!(gain.param.to_string(), "scmwf_nmpbar_C3TrqGain");
        assert_eq!(kiss.param.to_string(), "scmwf_bar_C3KissP");
        let g = cal.element(Element::C3).torque_gain_nm_per_bar;
        assert!((gain.hi / g - 1.0 - a.gain_limit_pct / 100.0).abs() < 1e-5);
        assert!((g - gain.lo - g * a.gain_limit_pct / 100.0).abs() < 1e-3);
        let k = cal.element(Element::C3).kiss_pressure_bar;
        assert!((kiss.hi - k - a.kiss_limit_bar).abs() < 1e-5);
        assert!((k - kiss.lo - a.kiss_limit_bar).abs() < 1e-5);
    }

    #[test]
    fn an_overfill_the_calibration_gives_is_within_reach_of_the_unit_s_own() {
        // FP 3.0 bar overfills D2D3 at 30 % on the nominal unit: Δω_Turb-OG −129 rpm
        // (docs/evaluation.md), a tie-up well past the goal; the fill window lies inside
        // Table 6's box, so the unit's own search finds a calibration that meets Table 5.
        let fp = param("scmwf_bar_D2D3FillOC1FP").unwrap();
        let cal = super::super::apply(&Calibration::DEFAULT, &[(fp, 3.0)]).unwrap();
        let knobs =
            with_element_model(Upshift::D2D3, &cal, search_box(Upshift::D2D3, &[]).unwrap())
                .unwrap();
        let mut records = String::new();
        let reach = ceiling(
            Upshift::D2D3,
            30.0,
            &cal,
            &knobs,
            &[PlantVariation::default()],
            200,
            1,
            &rayon::ThreadPoolBuilder::new().build().unwrap(),
            &mut records,
        )
        .unwrap();
        let r = &reach[0];
        let given = r.given.as_ref().unwrap();
        assert!(
            given.turbine_og_rpm < -100.0,
            "as given {}",
            given.turbine_og_rpm
        );
        assert!(!given.goals().table5());
        let own = r.best.as_ref().unwrap();
        assert!(
            own.goals().table5(),
            "own: Δω_Turb-OG {}",
            own.turbine_og_rpm
        );
        assert!(r.table5());
        // The given run and every search point are recorded, within the budget.
        let n = records.lines().count();
        assert!(n > 100 && n <= 201, "{n} records");
    }
}
