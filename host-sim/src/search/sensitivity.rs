//! Sensitivity and coupling from a space-filling design: a full quadratic response surface
//! fitted by least squares (nalgebra SVD) to the log of the objective over the unit cube, and
//! the share of the response's variance carried by each parameter's own terms (x, x²) and by
//! each pair's interaction term (x_i·x_j). A large interaction share is coupling: the best
//! value of one parameter depends on the other, which one-at-a-time sweeps cannot see.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::optimize::Evaluated;
use super::Knob;

/// Main and interaction effects.
#[derive(Clone, Debug, Serialize)]
pub struct Sensitivity {
    /// Fraction of the response's variance the quadratic surface explains.
    pub r_squared: f64,
    /// (parameter, share of variance from its own terms), largest first.
    pub main: Vec<(String, f64)>,
    /// (parameter, parameter, share of variance from their interaction), largest first.
    pub interactions: Vec<(String, String, f64)>,
    pub samples: usize,
}

fn variance(v: &[f64]) -> f64 {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n
}

/// Fits the surface to the design; `None` if the design is too small or degenerate.
pub fn sensitivity(
    knobs: &[Knob],
    design: &[Evaluated],
    response: impl Fn(&Evaluated) -> f64,
) -> Option<Sensitivity> {
    let d = knobs.len();
    let pts: Vec<(&Evaluated, f64)> = design
        .iter()
        .map(|e| (e, response(e)))
        .filter(|(_, y)| y.is_finite() && *y > 0.0)
        .map(|(e, y)| (e, y.ln()))
        .collect();
    let pairs: Vec<(usize, usize)> = (0..d)
        .flat_map(|i| ((i + 1)..d).map(move |j| (i, j)))
        .collect();
    let terms = 1 + 2 * d + pairs.len();
    if pts.len() < terms + d {
        return None;
    }
    let n = pts.len();
    let centred = |e: &Evaluated, i: usize| e.unit[i] - 0.5;
    let mut x = DMatrix::<f64>::zeros(n, terms);
    for (r, (e, _)) in pts.iter().enumerate() {
        x[(r, 0)] = 1.0;
        for i in 0..d {
            x[(r, 1 + i)] = centred(e, i);
            x[(r, 1 + d + i)] = centred(e, i).powi(2);
        }
        for (k, (i, j)) in pairs.iter().enumerate() {
            x[(r, 1 + 2 * d + k)] = centred(e, *i) * centred(e, *j);
        }
    }
    let y = DVector::from_iterator(n, pts.iter().map(|(_, y)| *y));
    let beta = x.clone().svd(true, true).solve(&y, 1e-10).ok()?;
    let fitted = &x * &beta;
    let var_y = variance(y.as_slice());
    if var_y <= 0.0 {
        return None;
    }
    let resid: Vec<f64> = (0..n).map(|r| y[r] - fitted[r]).collect();
    let r_squared = 1.0 - variance(&resid) / var_y;
    let contribution = |cols: &[usize]| {
        let v: Vec<f64> = (0..n)
            .map(|r| cols.iter().map(|&c| x[(r, c)] * beta[c]).sum())
            .collect();
        variance(&v) / var_y
    };
    let mut main: Vec<(String, f64)> = (0..d)
        .map(|i| {
            (
                knobs[i].short.to_string(),
                contribution(&[1 + i, 1 + d + i]),
            )
        })
        .collect();
    main.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut interactions: Vec<(String, String, f64)> = pairs
        .iter()
        .enumerate()
        .map(|(k, (i, j))| {
            (
                knobs[*i].short.to_string(),
                knobs[*j].short.to_string(),
                contribution(&[1 + 2 * d + k]),
            )
        })
        .collect();
    interactions.sort_by(|a, b| b.2.total_cmp(&a.2));
    Some(Sensitivity {
        r_squared,
        main,
        interactions,
        samples: n,
    })
}
