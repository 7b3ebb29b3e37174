//! Robustness of a calibration against plant variation: friction coefficient ±20 %,
//! return-spring pressure ±0.2 bar, fill volume ±15 %, engine-torque estimate error ±10 % and
//! oil temperature 20–100 °C (viscosity, hence fill and valve speed), sampled by a Latin
//! hypercube with a fixed seed. Reports each sample, the worst case of every indicator and the
//! fraction of samples meeting every goal.

use serde::Serialize;

use super::design::latin_hypercube;
use crate::evaluate::Indicators;
use crate::scenario::PlantVariation;

/// Bounds of each varied quantity.
pub const MU_SCALE: (f64, f64) = (0.8, 1.2);
pub const SPRING_OFFSET_BAR: (f64, f64) = (-0.2, 0.2);
pub const FILL_VOLUME_SCALE: (f64, f64) = (0.85, 1.15);
pub const TORQUE_ESTIMATE_ERROR: (f64, f64) = (-0.1, 0.1);
pub const OIL_TEMP_DEGC: (f64, f64) = (20.0, 100.0);

/// `n` plant variations.
pub fn variations(n: usize, seed: u64) -> Vec<PlantVariation> {
    let at = |(lo, hi): (f64, f64), u: f64| lo + (hi - lo) * u;
    // Each unit's tone wheels at their own angle (the golden ratio's fraction apart): a
    // unit's speed readings carry its own share of the pitch error.
    const GOLDEN_TURNS: f64 = 0.618_033_988_749_894_8;
    latin_hypercube(n, 5, seed)
        .into_iter()
        .enumerate()
        .map(|(i, u)| PlantVariation {
            mu_scale: Some(at(MU_SCALE, u[0])),
            spring_offset_bar: Some(at(SPRING_OFFSET_BAR, u[1])),
            fill_volume_scale: Some(at(FILL_VOLUME_SCALE, u[2])),
            torque_estimate_error: Some(at(TORQUE_ESTIMATE_ERROR, u[3])),
            oil_temp_degc: Some(at(OIL_TEMP_DEGC, u[4])),
            grade: None,
            tone_wheel_turns: Some((GOLDEN_TURNS * i as f64).rem_euclid(1.0)),
        })
        .collect()
}

/// Summary over the samples.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub samples: usize,
    pub failed_runs: usize,
    /// Fraction of samples meeting every Table 5 limit.
    pub all_goals: f64,
    /// Fraction meeting each limit, and the fraction where no phase limit fired.
    pub per_goal: [(&'static str, f64); 6],
    /// Worst value of each indicator (signed indicators by magnitude).
    pub worst: Option<Indicators>,
}

/// Summarises indicator results over plant samples.
pub fn summarise(results: &[Result<Indicators, String>]) -> Summary {
    let ok: Vec<&Indicators> = results.iter().filter_map(|r| r.as_ref().ok()).collect();
    let n = results.len().max(1) as f64;
    let frac = |f: &dyn Fn(&Indicators) -> bool| ok.iter().filter(|i| f(i)).count() as f64 / n;
    let worst = (!ok.is_empty()).then(|| {
        let pick = |f: &dyn Fn(&Indicators) -> f64| {
            ok.iter()
                .map(|i| f(i))
                .fold(0.0f64, |m, v| if v.abs() > m.abs() { v } else { m })
        };
        Indicators {
            t_delay_ms: pick(&|i| i.t_delay_ms),
            t_sp_ms: pick(&|i| i.t_sp_ms),
            turbine_og_rpm: pick(&|i| i.turbine_og_rpm),
            turbine_og_trend_rpm: pick(&|i| i.turbine_og_trend_rpm),
            fill_dip_m_s2: pick(&|i| i.fill_dip_m_s2),
            fill_late_ms: pick(&|i| i.fill_late_ms),
            output_pp_rpm: pick(&|i| i.output_pp_rpm),
            output_pp_shift_rpm: pick(&|i| i.output_pp_shift_rpm),
            turbine_sp_rpm: pick(&|i| i.turbine_sp_rpm),
            jerk_m_s3: pick(&|i| i.jerk_m_s3),
            friction_work_kj: pick(&|i| i.friction_work_kj),
            output_rigid_pp_rpm: pick(&|i| i.output_rigid_pp_rpm),
            output_windup_pp_rpm: pick(&|i| i.output_windup_pp_rpm),
            torque_phase_ms: pick(&|i| i.torque_phase_ms),
            shift_time_ms: pick(&|i| i.shift_time_ms),
            timed_out: ok.iter().any(|i| i.timed_out),
        }
    });
    Summary {
        samples: results.len(),
        failed_runs: results.len() - ok.len(),
        all_goals: frac(&|i| i.all_goals()),
        per_goal: core::array::from_fn(|k| {
            (
                crate::evaluate::GOAL_NAMES[k],
                frac(&|i| i.goal_list()[k].1),
            )
        }),
        worst,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variations_cover_the_stated_bounds() {
        let v = variations(50, 3);
        let range = |f: &dyn Fn(&PlantVariation) -> f64| {
            v.iter()
                .map(f)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(x), b.max(x))
                })
        };
        let (lo, hi) = range(&|p| p.mu_scale.unwrap());
        assert!(
            (0.8..0.82).contains(&lo) && hi <= 1.2 && hi > 1.18,
            "{lo} {hi}"
        );
        let (lo, hi) = range(&|p| p.oil_temp_degc.unwrap());
        assert!(lo >= 20.0 && hi <= 100.0 && hi - lo > 75.0);
        assert_eq!(variations(5, 1), variations(5, 1));
    }
}
