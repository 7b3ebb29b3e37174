//! Space-filling designs over a box: Latin hypercube samples with a fixed seed.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `n` points in the unit cube of dimension `d`: every dimension is cut into n equal strata and
/// each stratum holds exactly one point (at a random place inside it).
pub fn latin_hypercube(n: usize, d: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut cols: Vec<Vec<f64>> = Vec::with_capacity(d);
    for _ in 0..d {
        let mut strata: Vec<usize> = (0..n).collect();
        strata.shuffle(&mut rng);
        cols.push(
            strata
                .iter()
                .map(|&s| (s as f64 + rng.gen::<f64>()) / n as f64)
                .collect(),
        );
    }
    (0..n)
        .map(|i| cols.iter().map(|c| c[i]).collect())
        .collect()
}

/// Maps unit-cube coordinates onto per-dimension intervals.
pub fn scale(unit: &[f64], bounds: &[(f64, f64)]) -> Vec<f64> {
    unit.iter()
        .zip(bounds)
        .map(|(u, (lo, hi))| lo + (hi - lo) * u)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_stratum_of_every_dimension_holds_one_point() {
        let n = 37;
        let pts = latin_hypercube(n, 5, 7);
        for dim in 0..5 {
            let mut seen = vec![false; n];
            for p in &pts {
                let s = (p[dim] * n as f64) as usize;
                assert!(!seen[s], "stratum {s} twice in dimension {dim}");
                seen[s] = true;
            }
            assert!(seen.iter().all(|x| *x));
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_design() {
        assert_eq!(latin_hypercube(10, 3, 1), latin_hypercube(10, 3, 1));
        assert_ne!(latin_hypercube(10, 3, 1), latin_hypercube(10, 3, 2));
    }
}
