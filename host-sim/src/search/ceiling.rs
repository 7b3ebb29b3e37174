//! The ceiling an adaptation's figures are measured against: per plant sample, a calibration
//! of its own — the joint search ([`super::optimize`]) on that sample alone, over the upshift's
//! Table 2 set (and a box), with the on-coming element's torque gain and kiss pressure free
//! within the adaptation's own limits (AdptGainLim, AdptKpLim). That is everything the
//! controller learns (fill time, kiss point, gain) and more (every ramp and time), so a sample
//! it cannot bring to a goal no learning of these offsets can: the goal is out of this
//! controller's reach on that unit, not the learning's. The calibration as given counts too,
//! so the ceiling never reads below it.

use calibration_map::{desc, Calibration, Element, Param, Upshift};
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

/// The on-coming element of an upshift.
pub fn on_coming(u: Upshift) -> Option<Element> {
    firmware::shift::swapped_elements(u.from_gear(), u.to_gear()).1
}

fn param(name: &str) -> Result<Param, String> {
    desc::find(name).ok_or_else(|| format!("{name}: not in the calibration map"))
}

fn value(cal: &Calibration, p: Param) -> f32 {
    let mut payload = [0u8; calibration_map::PAYLOAD_LEN];
    cal.encode(&mut payload);
    desc::word(&payload, p, 0)
}

/// `knobs` and the on-coming's torque gain (± AdptGainLim) and kiss pressure (± AdptKpLim)
/// about `cal`'s values, each bound by the parameter's own range.
pub fn with_element_model(
    u: Upshift,
    cal: &Calibration,
    mut knobs: Vec<Knob>,
) -> Result<Vec<Knob>, String> {
    let Some(e) = on_coming(u) else {
        return Ok(knobs);
    };
    let a = cal.adapt();
    let gain = param(&format!("scmwf_nmpbar_{}TrqGain", e.name()))?;
    let kiss = param(&format!("scmwf_bar_{}KissP", e.name()))?;
    let g = value(cal, gain);
    let k = value(cal, kiss);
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
    threads: usize,
    records: &mut String,
) -> Result<Vec<Reach>, String> {
    crate::limits::at_most("--threads", threads, crate::limits::MAX_THREADS, "threads")?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| format!("thread pool: {e}"))?;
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
        let g = value(&cal, gain.param);
        assert!((gain.hi / g - 1.0 - a.gain_limit_pct / 100.0).abs() < 1e-5);
        assert!((g - gain.lo - g * a.gain_limit_pct / 100.0).abs() < 1e-3);
        let k = value(&cal, kiss.param);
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
            0,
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
