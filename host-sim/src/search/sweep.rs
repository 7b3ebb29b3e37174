//! One-at-a-time sweeps, as the paper does (§5): one Table 2 parameter over its interval at
//! its step with the others held, each point's full indicator set, the Table 7-style
//! normalised weighted score, and the refined interval where the phase's Table 5 goals hold —
//! coarse at the step, then fine (a fifth of the step) around each boundary.

use calibration_map::Calibration;
use serde::Serialize;

use super::campaign::Campaign;
use super::{Knob, PhaseOf};
use crate::evaluate::{score_batch, Indicators, PhaseWeights};

/// One swept value.
#[derive(Clone, Debug, Serialize)]
pub struct Point {
    pub value: f32,
    pub indicators: Option<Indicators>,
    pub error: Option<String>,
    /// Whether the goals of the parameter's phase hold.
    pub phase_goals: bool,
    /// The normalised weighted score of the parameter's phase within this sweep (lower is
    /// better).
    pub score: Option<f64>,
}

/// A whole sweep.
#[derive(Clone, Debug, Serialize)]
pub struct Sweep {
    pub param: String,
    pub short: &'static str,
    pub unit: &'static str,
    pub phase: PhaseOf,
    pub goals: &'static [&'static str],
    pub points: Vec<Point>,
    pub refined: Option<[f32; 2]>,
    /// Value with the lowest score among the points that meet every goal (Table 5's, the
    /// fill's, no phase limit), else among those that meet the phase's goals, else among all.
    pub best: Option<f32>,
}

/// The Table 5 goals a phase's parameters are judged by (Table 3's criteria).
pub fn phase_goals(phase: PhaseOf) -> &'static [&'static str] {
    match phase {
        PhaseOf::Fill => &["turbine_og_rpm", "fill_complete"],
        PhaseOf::Torque => &["turbine_og_rpm", "output_pp_rpm"],
        PhaseOf::Speed => &["t_sp_ms", "turbine_sp_rpm"],
    }
}

/// Whether `i` meets the goals `phase`'s parameters are judged by ([`phase_goals`]).
pub fn holds(phase: PhaseOf, i: &Indicators) -> bool {
    let g = i.goals();
    match phase {
        PhaseOf::Fill => g.turbine_og_rpm && g.fill_complete,
        PhaseOf::Torque => g.turbine_og_rpm && g.output_pp_rpm,
        PhaseOf::Speed => g.t_sp_ms && g.turbine_sp_rpm && !i.timed_out,
    }
}

/// Values from `from` to `to` (inclusive, to a hundredth of a step) at `step`.
pub fn grid(from: f32, to: f32, step: f32) -> Vec<f32> {
    let n = ((to - from) / step + 0.01).floor() as usize;
    (0..=n)
        .map(|k| from + step * k as f32)
        .map(|v| (v / step).round() * step)
        .map(|v| v.clamp(from, to))
        .collect()
}

fn run(c: &Campaign, case: usize, base: &Calibration, k: &Knob, values: &[f32]) -> Vec<Point> {
    let pts: Vec<Vec<_>> = values.iter().map(|v| vec![(k.param, *v)]).collect();
    c.run_case(case, base, &pts)
        .into_iter()
        .zip(values)
        .map(|(r, v)| match r.indicators {
            Ok(i) => Point {
                value: *v,
                phase_goals: holds(k.phase, &i),
                indicators: Some(i),
                error: None,
                score: None,
            },
            Err(e) => Point {
                value: *v,
                indicators: None,
                error: Some(e),
                phase_goals: false,
                score: None,
            },
        })
        .collect()
}

/// Sweeps `k` over [from, to] at `step` on case `case` of the campaign.
pub fn sweep(
    c: &Campaign,
    case: usize,
    base: &Calibration,
    k: &Knob,
    from: f32,
    to: f32,
    step: f32,
) -> Sweep {
    let coarse = grid(from, to, step);
    let mut points = run(c, case, base, k, &coarse);
    // Fine: four values between each pair of neighbours whose verdicts differ.
    let mut fine = Vec::new();
    for w in points.windows(2) {
        if w[0].phase_goals != w[1].phase_goals {
            for j in 1..5 {
                fine.push(w[0].value + (w[1].value - w[0].value) * j as f32 / 5.0);
            }
        }
    }
    if !fine.is_empty() {
        points.extend(run(c, case, base, k, &fine));
        points.sort_by(|a, b| a.value.total_cmp(&b.value));
    }
    // Table 7-style score over the batch of this sweep.
    let evaluated: Vec<Indicators> = points.iter().filter_map(|p| p.indicators).collect();
    let scores = score_batch(&evaluated, &PhaseWeights::default());
    let mut it = scores.iter();
    for p in points.iter_mut().filter(|p| p.indicators.is_some()) {
        p.score = it.next().map(|s| match k.phase {
            PhaseOf::Fill => s.fill,
            PhaseOf::Torque => s.torque,
            PhaseOf::Speed => s.speed,
        });
    }
    let refined = refined_interval(
        &points
            .iter()
            .map(|p| (p.value, p.phase_goals))
            .collect::<Vec<_>>(),
    );
    let best = best_point(&points);
    Sweep {
        param: k.param.to_string(),
        short: k.short,
        unit: k.param.item.unit.display(),
        phase: k.phase,
        goals: phase_goals(k.phase),
        points,
        refined,
        best,
    }
}

/// The refined interval of a sweep: the ends of the longest contiguous run of points (in the
/// order given, ascending value) meeting the phase's goals; the first such run on a tie.
pub fn refined_interval(points: &[(f32, bool)]) -> Option<[f32; 2]> {
    let mut best_run: Option<(usize, usize)> = None;
    let mut start = None;
    for (i, (_, ok)) in points.iter().enumerate() {
        match (*ok, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                if best_run.is_none_or(|(a, b)| i - s > b - a + 1) {
                    best_run = Some((s, i - 1));
                }
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        let e = points.len() - 1;
        if best_run.is_none_or(|(a, b)| e - s > b - a) {
            best_run = Some((s, e));
        }
    }
    best_run.map(|(a, b)| [points[a].0, points[b].0])
}

/// The best point of a sweep: the lowest score among those meeting every goal (Table 5's, the
/// fill's, no phase limit); if none does, among those meeting the phase's goals; if none does
/// either, among all. A score ranks
/// points within a batch, it does not judge them: a low score must never pick a point that
/// misses a goal another point meets.
fn best_point(points: &[Point]) -> Option<f32> {
    let lowest = |keep: &dyn Fn(&Point) -> bool| {
        points
            .iter()
            .filter(|p| keep(p))
            .filter_map(|p| p.score.map(|s| (s, p.value)))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, v)| v)
    };
    lowest(&|p| p.indicators.is_some_and(|i| i.all_goals()))
        .or_else(|| lowest(&|p| p.phase_goals))
        .or_else(|| lowest(&|_| true))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::Indicators;

    fn point(value: f32, score: f64, og_rpm: f64, late_ms: f64) -> Point {
        let i = Indicators {
            t_delay_ms: 700.0,
            t_sp_ms: 200.0,
            turbine_og_rpm: og_rpm,
            turbine_og_trend_rpm: og_rpm,
            fill_dip_m_s2: 0.1,
            fill_late_ms: late_ms,
            output_pp_rpm: 3.0,
            output_pp_shift_rpm: 30.0,
            turbine_sp_rpm: -40.0,
            jerk_m_s3: 20.0,
            friction_work_kj: 4.0,
            output_rigid_pp_rpm: 10.0,
            output_windup_pp_rpm: 40.0,
            torque_phase_ms: 200.0,
            shift_time_ms: 1200.0,
            timed_out: false,
        };
        Point {
            value,
            phase_goals: i.goals().turbine_og_rpm && i.goals().fill_complete,
            indicators: Some(i),
            error: None,
            score: Some(score),
        }
    }

    /// The FP sweep's old failure: the lowest score sat on a point that missed its goals. The
    /// best point is the lowest score among the points that meet every goal.
    #[test]
    fn a_low_score_never_picks_a_point_that_misses_a_goal_another_meets() {
        let pts = [
            point(1.8, 0.05, -20.0, 120.0), // fill short: lowest score, misses
            point(2.4, 0.30, -21.0, 0.0),   // meets every goal
            point(2.6, 0.20, -40.0, 0.0),   // ties up: misses
            point(2.3, 0.25, -22.0, 0.0),   // meets every goal, lower score than 2.4
        ];
        assert_eq!(best_point(&pts), Some(2.3));
        // Where none meets every goal, the phase's goals decide; where none meets those, the score.
        let none = [point(1.8, 0.05, -20.0, 120.0), point(2.6, 0.2, -40.0, 0.0)];
        assert_eq!(best_point(&none), Some(1.8));
    }

    #[test]
    fn grids_include_both_ends_at_the_papers_steps() {
        assert_eq!(grid(1.8, 3.0, 0.2).len(), 7);
        assert_eq!(grid(160.0, 250.0, 10.0).len(), 10);
        assert_eq!(grid(-0.002, 0.002, 0.0005).len(), 9);
        assert_eq!(grid(0.005, 0.01, 0.0005).len(), 11);
        let g = grid(1.8, 3.0, 0.2);
        assert!((g[6] - 3.0).abs() < 1e-6 && (g[0] - 1.8).abs() < 1e-6);
    }
}
