//! Joint search over all eight Table 2 parameters of one upshift: a Latin hypercube over the
//! paper's initial intervals, then Nelder–Mead from the best design points (bounded, in unit
//! coordinates), until the run budget is spent. Minimises the weighted score plus a penalty on
//! every Table 5 limit exceeded ([`super::Objective`]), aggregated over the campaign's cases
//! (throttles, or plant samples for a robust optimum).
//!
//! Nelder–Mead evaluates its candidate moves (reflection, expansion, both contractions) as one
//! parallel batch and then applies the standard rules, so the path — and the result — does not
//! depend on the number of threads.

use calibration_map::{Calibration, Param, Upshift};
use serde::Serialize;

use super::campaign::{Campaign, RunResult};
use super::design::{latin_hypercube, scale};
use super::sensitivity::{sensitivity, Sensitivity};
use super::Knob;

/// How results over several cases combine into one objective.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Aggregate {
    Mean,
    Worst,
    /// The q-quantile of the cases' objective values.
    Quantile(f64),
}

impl Aggregate {
    fn apply(self, xs: &[f64]) -> f64 {
        if xs.iter().any(|x| !x.is_finite()) {
            return f64::INFINITY;
        }
        match self {
            Aggregate::Mean => xs.iter().sum::<f64>() / xs.len().max(1) as f64,
            Aggregate::Worst => xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            Aggregate::Quantile(q) => {
                let mut v = xs.to_vec();
                v.sort_by(|a, b| a.total_cmp(b));
                let i = ((v.len() as f64 - 1.0) * q.clamp(0.0, 1.0)).round() as usize;
                v.get(i).copied().unwrap_or(f64::INFINITY)
            }
        }
    }
}

/// One evaluated point.
#[derive(Clone, Debug)]
pub struct Evaluated {
    pub unit: Vec<f64>,
    pub values: Vec<(Param, f32)>,
    pub per_case: Vec<RunResult>,
    pub value: f64,
}

/// The outcome of a joint search.
#[derive(Clone, Debug)]
pub struct Optimum {
    pub knobs: Vec<Knob>,
    pub best: Evaluated,
    pub evaluations: usize,
    pub design: Vec<Evaluated>,
    pub sensitivity: Option<Sensitivity>,
    pub calibration: Calibration,
}

/// A point of the unit cube as the knobs' values (each scaled onto its interval).
pub fn to_values(knobs: &[Knob], unit: &[f64]) -> Vec<(Param, f32)> {
    let bounds: Vec<(f64, f64)> = knobs
        .iter()
        .map(|k| (f64::from(k.lo), f64::from(k.hi)))
        .collect();
    let x = scale(unit, &bounds);
    knobs
        .iter()
        .zip(x)
        .map(|(k, v)| (k.param, v as f32))
        .collect()
}

fn evaluate(
    c: &Campaign,
    base: &Calibration,
    knobs: &[Knob],
    agg: Aggregate,
    units: &[Vec<f64>],
) -> Vec<Evaluated> {
    let points: Vec<Vec<(Param, f32)>> = units.iter().map(|u| to_values(knobs, u)).collect();
    let results = c.run_all_cases(base, &points);
    units
        .iter()
        .zip(points)
        .zip(results)
        .map(|((u, values), per_case)| {
            let objs: Vec<f64> = per_case.iter().map(|r| r.objective.value).collect();
            Evaluated {
                unit: u.clone(),
                values,
                value: agg.apply(&objs),
                per_case,
            }
        })
        .collect()
}

fn clamp01(x: &[f64]) -> Vec<f64> {
    x.iter().map(|v| v.clamp(0.0, 1.0)).collect()
}

fn lin(a: &[f64], b: &[f64], t: f64) -> Vec<f64> {
    // a + t·(b − a)
    a.iter().zip(b).map(|(x, y)| x + t * (y - x)).collect()
}

/// The tag of a design's records: their stage and the box the points were drawn in, so that
/// the sensitivity can be fitted again from a runs file (`host-sim report`).
pub fn design_tag(knobs: &[Knob]) -> serde_json::Value {
    let bounds: serde_json::Map<String, serde_json::Value> = knobs
        .iter()
        .map(|k| (k.param.to_string(), serde_json::json!([k.lo, k.hi])))
        .collect();
    serde_json::json!({"stage": "design", "box": bounds})
}

/// Runs the search over `u`'s Table 2 parameters at Table 6's intervals
/// ([`super::search_names`]) with `budget` point evaluations (each costs one run per case).
pub fn optimize(
    c: &Campaign,
    base: &Calibration,
    u: Upshift,
    budget: usize,
    seed: u64,
    agg: Aggregate,
) -> Result<Optimum, String> {
    optimize_in(c, base, &super::search_box(u, &[])?, budget, seed, agg)
}

/// Runs the search over `knobs` (a [`super::search_box`]).
pub fn optimize_in(
    c: &Campaign,
    base: &Calibration,
    knobs: &[Knob],
    budget: usize,
    seed: u64,
    agg: Aggregate,
) -> Result<Optimum, String> {
    if budget == 0 {
        return Err("--budget 0: at least one run is needed".into());
    }
    if knobs.is_empty() {
        return Err("no parameter to search".into());
    }
    let knobs: Vec<Knob> = knobs.to_vec();
    let d = knobs.len();
    let n_design = (budget / 2).max((d + 1).min(budget)).min(budget);
    c.tag(Some(design_tag(&knobs)));
    let design = evaluate(c, base, &knobs, agg, &latin_hypercube(n_design, d, seed));
    c.tag(Some(serde_json::json!({"stage": "search"})));
    let mut all: Vec<Evaluated> = design.clone();
    let mut used = design.len();
    // Nelder–Mead from the best design points, restarting when a simplex collapses.
    let mut starts: Vec<usize> = (0..design.len()).collect();
    starts.sort_by(|a, b| design[*a].value.total_cmp(&design[*b].value));
    let mut start_iter = starts.into_iter();
    while used + d < budget {
        let Some(s) = start_iter.next() else { break };
        let x0 = design[s].unit.clone();
        let mut init = vec![x0.clone()];
        for j in 0..d {
            let mut x = x0.clone();
            x[j] = if x[j] + 0.15 <= 1.0 {
                x[j] + 0.15
            } else {
                x[j] - 0.15
            };
            init.push(x);
        }
        let mut simplex = evaluate(c, base, &knobs, agg, &init);
        used += simplex.len();
        all.extend(simplex.iter().cloned());
        loop {
            simplex.sort_by(|a, b| a.value.total_cmp(&b.value));
            let size = simplex
                .iter()
                .skip(1)
                .map(|p| {
                    p.unit
                        .iter()
                        .zip(&simplex[0].unit)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max)
                })
                .fold(0.0, f64::max);
            if size < 1e-3 || used + 4 > budget {
                break;
            }
            let worst = simplex[d].unit.clone();
            let centroid: Vec<f64> = (0..d)
                .map(|j| simplex[..d].iter().map(|p| p.unit[j]).sum::<f64>() / d as f64)
                .collect();
            let cand = vec![
                clamp01(&lin(&centroid, &worst, -1.0)), // reflection
                clamp01(&lin(&centroid, &worst, -2.0)), // expansion
                clamp01(&lin(&centroid, &worst, -0.5)), // outside contraction
                clamp01(&lin(&centroid, &worst, 0.5)),  // inside contraction
            ];
            let ev = evaluate(c, base, &knobs, agg, &cand);
            used += ev.len();
            all.extend(ev.iter().cloned());
            let (fr, fe, fo, fi) = (ev[0].value, ev[1].value, ev[2].value, ev[3].value);
            let (best, second_worst, worst_v) =
                (simplex[0].value, simplex[d - 1].value, simplex[d].value);
            if fr < best {
                simplex[d] = if fe < fr {
                    ev[1].clone()
                } else {
                    ev[0].clone()
                };
            } else if fr < second_worst {
                simplex[d] = ev[0].clone();
            } else if fr < worst_v && fo <= fr {
                simplex[d] = ev[2].clone();
            } else if fi < worst_v {
                simplex[d] = ev[3].clone();
            } else {
                // Shrink toward the best point.
                if used + d > budget {
                    break;
                }
                let b = simplex[0].unit.clone();
                let shrunk: Vec<Vec<f64>> =
                    simplex[1..].iter().map(|p| lin(&b, &p.unit, 0.5)).collect();
                let ev = evaluate(c, base, &knobs, agg, &shrunk);
                used += ev.len();
                all.extend(ev.iter().cloned());
                for (k, e) in ev.into_iter().enumerate() {
                    simplex[k + 1] = e;
                }
            }
        }
    }
    c.tag(None);
    let best = all
        .iter()
        .min_by(|a, b| a.value.total_cmp(&b.value))
        .cloned()
        .ok_or("no evaluation")?;
    let calibration = super::apply(base, &best.values)?;
    let sens = sensitivity(&knobs, &design, |e| e.value);
    Ok(Optimum {
        knobs,
        best,
        evaluations: used,
        design,
        sensitivity: sens,
        calibration,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aggregates_combine_as_named() {
        let xs = [1.0, 4.0, 2.0, 3.0];
        assert_eq!(Aggregate::Mean.apply(&xs), 2.5);
        assert_eq!(Aggregate::Worst.apply(&xs), 4.0);
        assert_eq!(Aggregate::Quantile(0.0).apply(&xs), 1.0);
        assert_eq!(Aggregate::Quantile(1.0).apply(&xs), 4.0);
        assert!(Aggregate::Mean.apply(&[1.0, f64::INFINITY]).is_infinite());
    }
}
