//! Analytic hierarchy process: weights from a pairwise judgment matrix, and their consistency.
//!
//! A judgment matrix A is positive and reciprocal (a_ji = 1/a_ij, a_ii = 1); a_ij says how much
//! more important criterion i is than j. Every method returns weights w (summing to 1),
//! λ_max, the consistency index CI = (λ_max − n)/(n − 1) and the consistency ratio
//! CR = CI/RI(n) with Saaty's random index RI; CR < 0.1 is acceptable.
//!
//! - `eigen`: Saaty's principal right eigenvector (power iteration), λ_max its eigenvalue.
//! - `geometric`: normalised row geometric means.
//! - `arithmetic`: mean of the column-normalised rows.
//! - `row_sum`: normalised row sums — the method that reproduces the paper's Table 4
//!   (0.3989, 0.3989, 0.1064, 0.0957; CR 0.0165). For the approximate methods λ_max is
//!   the mean of (A·w)_i / w_i.

#![allow(clippy::needless_range_loop)] // a[i][j] against a[j][i]: indices are the clearest

use serde::Serialize;

/// Saaty's random consistency index for n = 1..=15.
pub const RANDOM_INDEX: [f64; 15] = [
    0.0, 0.0, 0.58, 0.90, 1.12, 1.24, 1.32, 1.41, 1.45, 1.49, 1.51, 1.48, 1.56, 1.57, 1.59,
];

/// Largest relative deviation from reciprocity that is accepted (judgments are often written
/// with three digits, 1/3 as 0.333).
const RECIPROCAL_TOLERANCE: f64 = 2e-3;

/// A weighting method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    Eigen,
    Geometric,
    Arithmetic,
    RowSum,
}

impl Method {
    pub const ALL: [Method; 4] = [
        Method::Eigen,
        Method::Geometric,
        Method::Arithmetic,
        Method::RowSum,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Method::Eigen => "eigen",
            Method::Geometric => "geometric",
            Method::Arithmetic => "arithmetic",
            Method::RowSum => "row_sum",
        }
    }
}

/// The result of one method.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Weights {
    pub method: &'static str,
    pub weights: Vec<f64>,
    pub lambda_max: f64,
    pub ci: f64,
    pub cr: f64,
}

/// A checked judgment matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct Judgments {
    a: Vec<Vec<f64>>,
}

impl Judgments {
    /// Checks that the matrix is square (1..=15), positive, finite and reciprocal.
    pub fn new(a: Vec<Vec<f64>>) -> Result<Judgments, String> {
        let n = a.len();
        if n == 0 || n > RANDOM_INDEX.len() {
            return Err(format!(
                "judgment matrix has {n} rows; 1 to {} are supported",
                RANDOM_INDEX.len()
            ));
        }
        for (i, row) in a.iter().enumerate() {
            if row.len() != n {
                return Err(format!(
                    "row {} has {} entries; the matrix must be {n}×{n}",
                    i + 1,
                    row.len()
                ));
            }
            for (j, &x) in row.iter().enumerate() {
                if !x.is_finite() || x <= 0.0 {
                    return Err(format!(
                        "a[{}][{}] = {x}: judgments must be positive numbers",
                        i + 1,
                        j + 1
                    ));
                }
            }
        }
        for i in 0..n {
            if (a[i][i] - 1.0).abs() > RECIPROCAL_TOLERANCE {
                return Err(format!(
                    "a[{0}][{0}] = {1}: the diagonal must be 1",
                    i + 1,
                    a[i][i]
                ));
            }
            for j in (i + 1)..n {
                let prod = a[i][j] * a[j][i];
                if (prod - 1.0).abs() > RECIPROCAL_TOLERANCE {
                    return Err(format!(
                        "a[{}][{}] = {} and a[{}][{}] = {} are not reciprocal (product {prod:.4}, must be 1)",
                        i + 1,
                        j + 1,
                        a[i][j],
                        j + 1,
                        i + 1,
                        a[j][i]
                    ));
                }
            }
        }
        Ok(Judgments { a })
    }

    pub fn n(&self) -> usize {
        self.a.len()
    }

    fn times(&self, w: &[f64]) -> Vec<f64> {
        self.a
            .iter()
            .map(|row| row.iter().zip(w).map(|(x, y)| x * y).sum())
            .collect()
    }

    fn consistency(&self, method: Method, w: Vec<f64>, lambda: f64) -> Weights {
        let n = self.n() as f64;
        let ci = if self.n() > 1 {
            (lambda - n) / (n - 1.0)
        } else {
            0.0
        };
        let ri = RANDOM_INDEX[self.n() - 1];
        let cr = if ri > 0.0 { ci / ri } else { 0.0 };
        Weights {
            method: method.name(),
            weights: w,
            lambda_max: lambda,
            ci,
            cr,
        }
    }

    fn normalised(v: Vec<f64>) -> Vec<f64> {
        let s: f64 = v.iter().sum();
        v.into_iter().map(|x| x / s).collect()
    }

    /// Weights by one method.
    pub fn weights(&self, method: Method) -> Weights {
        let n = self.n();
        let mean_ratio = |w: &[f64]| {
            let aw = self.times(w);
            aw.iter().zip(w).map(|(x, y)| x / y).sum::<f64>() / n as f64
        };
        match method {
            Method::Eigen => {
                // Power iteration: A is positive, so the Perron vector is unique and positive.
                let mut w = vec![1.0 / n as f64; n];
                let mut lambda = n as f64;
                for _ in 0..1000 {
                    let aw = self.times(&w);
                    let s: f64 = aw.iter().sum();
                    let next: Vec<f64> = aw.iter().map(|x| x / s).collect();
                    lambda = s; // Σ(Aw) with Σw = 1
                    let delta = next
                        .iter()
                        .zip(&w)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max);
                    w = next;
                    if delta < 1e-15 {
                        break;
                    }
                }
                self.consistency(method, w, lambda)
            }
            Method::Geometric => {
                let w = Self::normalised(
                    self.a
                        .iter()
                        .map(|r| r.iter().map(|x| x.ln()).sum::<f64>() / n as f64)
                        .map(f64::exp)
                        .collect(),
                );
                let l = mean_ratio(&w);
                self.consistency(method, w, l)
            }
            Method::Arithmetic => {
                let col: Vec<f64> = (0..n).map(|j| self.a.iter().map(|r| r[j]).sum()).collect();
                let w = Self::normalised(
                    self.a
                        .iter()
                        .map(|r| r.iter().zip(&col).map(|(x, c)| x / c).sum::<f64>() / n as f64)
                        .collect(),
                );
                let l = mean_ratio(&w);
                self.consistency(method, w, l)
            }
            Method::RowSum => {
                let w = Self::normalised(self.a.iter().map(|r| r.iter().sum()).collect());
                let l = mean_ratio(&w);
                self.consistency(method, w, l)
            }
        }
    }

    /// Every method.
    pub fn all(&self) -> Vec<Weights> {
        Method::ALL.iter().map(|m| self.weights(*m)).collect()
    }
}

/// The paper's Table 4 judgment matrix over B6 (turbine deviation in the speed phase), B7
/// (jerk), B8 (speed-phase time), B9 (friction work).
pub fn table4() -> Judgments {
    let third = 1.0 / 3.0;
    Judgments::new(vec![
        vec![1.0, 1.0, 3.0, 5.0],
        vec![1.0, 1.0, 3.0, 5.0],
        vec![third, third, 1.0, 1.0],
        vec![0.2, 0.2, 1.0, 1.0],
    ])
    .unwrap_or_else(|e| unreachable!("Table 4 is reciprocal: {e}"))
}

/// Min–max normalisation of the paper's eq. (2) over a batch, (x − min)/(max − min), with the
/// span floored at the indicator's `resolution` (SPEC §6): a spread below the resolution — float
/// noise, a step's worth of timing — cannot stretch over 0…1 and rank points; it stays below
/// spread/resolution. A batch without spread maps to zeros.
pub fn normalise(xs: &[f64], resolution: f64) -> Vec<f64> {
    let (lo, hi) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let span = (hi - lo).max(resolution.max(0.0));
    xs.iter()
        .map(|&x| if span > 0.0 { (x - lo) / span } else { 0.0 })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn row_sums_reproduce_the_papers_table_4() {
        let w = table4().weights(Method::RowSum);
        for (got, want) in w.weights.iter().zip([0.3989, 0.3989, 0.1064, 0.0957]) {
            assert!(close(*got, want, 5e-5), "{:?}", w.weights);
        }
        assert!(close(w.cr, 0.0165, 5e-5), "CR {}", w.cr);
        // Saaty's eigenvector does not: it gives 0.3961/0.3961/0.1170/0.0908, CR 0.0121.
        let e = table4().weights(Method::Eigen);
        assert!(
            close(e.weights[2], 0.1170, 5e-5) && close(e.cr, 0.0121, 5e-5),
            "{e:?}"
        );
    }

    #[test]
    fn a_consistent_matrix_gives_exact_weights_and_zero_cr() {
        // Built from weights 0.5, 0.3, 0.2: a_ij = w_i / w_j.
        let w = [0.5, 0.3, 0.2];
        let a = w
            .iter()
            .map(|wi| w.iter().map(|wj| wi / wj).collect())
            .collect();
        let j = Judgments::new(a).unwrap();
        for r in j.all() {
            for (got, want) in r.weights.iter().zip(w) {
                assert!(close(*got, want, 1e-12), "{}: {:?}", r.method, r.weights);
            }
            assert!(
                close(r.lambda_max, 3.0, 1e-12) && close(r.cr, 0.0, 1e-12),
                "{r:?}"
            );
        }
    }

    #[test]
    fn the_eigenvector_satisfies_its_equation() {
        let j = table4();
        let e = j.weights(Method::Eigen);
        let aw = j.times(&e.weights);
        for (x, w) in aw.iter().zip(&e.weights) {
            assert!(close(*x, e.lambda_max * w, 1e-12));
        }
    }

    #[test]
    fn bad_matrices_are_refused_with_a_reason() {
        let e = Judgments::new(vec![vec![1.0, 2.0], vec![2.0, 1.0]]).unwrap_err();
        assert!(e.contains("not reciprocal"), "{e}");
        let e = Judgments::new(vec![vec![1.0, -1.0], vec![-1.0, 1.0]]).unwrap_err();
        assert!(e.contains("positive"), "{e}");
        let e = Judgments::new(vec![vec![1.0, 2.0, 3.0], vec![0.5, 1.0]]).unwrap_err();
        assert!(e.contains("row 1 has 3 entries"), "{e}");
        let e = Judgments::new(vec![vec![2.0]]).unwrap_err();
        assert!(e.contains("diagonal"), "{e}");
        assert!(Judgments::new(vec![]).is_err());
        let e = Judgments::new(vec![vec![1.0, f64::NAN], vec![1.0, 1.0]]).unwrap_err();
        assert!(e.contains("positive numbers"), "{e}");
    }

    #[test]
    fn normalisation_maps_the_batch_onto_zero_to_one() {
        assert_eq!(normalise(&[2.0, 4.0, 3.0], 0.0), vec![0.0, 1.0, 0.5]);
        assert_eq!(normalise(&[2.0, 4.0, 3.0], 1.0), vec![0.0, 1.0, 0.5]);
        assert_eq!(normalise(&[7.0, 7.0], 0.0), vec![0.0, 0.0]);
    }

    #[test]
    fn a_spread_below_the_resolution_does_not_rank() {
        // A few 1e-6 rpm of float noise on a 1 rpm indicator: nothing near the full range.
        let n = normalise(&[0.000_284, 0.000_281, 0.000_287], 1.0);
        assert!(n.iter().all(|x| *x < 1e-5), "{n:?}");
        // Half the resolution spreads over half the range, not all of it.
        assert_eq!(normalise(&[10.0, 10.5], 1.0), vec![0.0, 0.5]);
    }
}
