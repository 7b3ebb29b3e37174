//! Small numeric helpers with defined behaviour for every input: no NaN out, no panics.
//!
//! Only `+ - * /`, comparisons and bit operations: they give the same f32 result on the host
//! and on the Cortex-M4F, so host and target runs of the controller are bit-identical.

/// |x| by clearing the sign bit.
pub fn abs(x: f32) -> f32 {
    f32::from_bits(x.to_bits() & 0x7FFF_FFFF)
}

/// `x` if finite, else `fallback`.
pub fn finite_or(x: f32, fallback: f32) -> f32 {
    if x.is_finite() {
        x
    } else {
        fallback
    }
}

/// Clamps into `[lo, hi]`; NaN goes to `lo`.
pub fn clamp(x: f32, lo: f32, hi: f32) -> f32 {
    if x.is_nan() || x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

/// Piecewise-linear lookup of `values` over strictly increasing `axis`, held constant beyond
/// the ends. NaN `x` reads the first value.
pub fn interp<const N: usize>(axis: &[f32; N], values: &[f32; N], x: f32) -> f32 {
    let (Some(&a0), Some(&v0)) = (axis.first(), values.first()) else {
        return 0.0;
    };
    if x.is_nan() || x <= a0 {
        return v0;
    }
    let mut last = v0;
    for (a, v) in axis.windows(2).zip(values.windows(2)) {
        if let (&[xa, xb], &[ya, yb]) = (a, v) {
            if x <= xb {
                let span = xb - xa;
                // Axes are validated strictly increasing; guard anyway.
                if span <= 0.0 {
                    return yb;
                }
                return ya + (yb - ya) * ((x - xa) / span);
            }
            last = yb;
        }
    }
    last
}

/// Moves `from` toward `to` by at most `step` (≥ 0).
pub fn approach(from: f32, to: f32, step: f32) -> f32 {
    let step = abs(step);
    if from < to {
        if to - from <= step {
            to
        } else {
            from + step
        }
    } else if from - to <= step {
        to
    } else {
        from - step
    }
}

/// Smooth 0→1 step over x in [0, 1] (3x² − 2x³): zero slope at both ends.
pub fn smoothstep(x: f32) -> f32 {
    let x = clamp(x, 0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Slope of [`smoothstep`] (6x − 6x²), zero outside [0, 1].
pub fn smoothstep_slope(x: f32) -> f32 {
    if x.is_nan() || !(0.0..=1.0).contains(&x) {
        0.0
    } else {
        6.0 * x * (1.0 - x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_interp(x: f32, want: f32) {
        let axis = [0.0, 10.0, 25.0, 50.0];
        let vals = [100.0, 200.0, 230.0, 180.0];
        let got = interp(&axis, &vals, x);
        assert!(
            (got - want).abs() < 1e-4,
            "interp({x}) = {got}, want {want}"
        );
    }

    #[test]
    fn interp_is_linear_inside_and_flat_outside() {
        check_interp(-5.0, 100.0);
        check_interp(0.0, 100.0);
        check_interp(5.0, 150.0);
        check_interp(10.0, 200.0);
        check_interp(17.5, 215.0);
        check_interp(37.5, 205.0);
        check_interp(50.0, 180.0);
        check_interp(99.0, 180.0);
        check_interp(f32::NAN, 100.0);
        check_interp(f32::INFINITY, 180.0);
    }

    #[test]
    fn helpers_never_return_nan() {
        for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -1.0, 0.5, 2.0] {
            assert!(clamp(x, 0.0, 1.0).is_finite());
            assert!(smoothstep(x).is_finite());
            assert!(smoothstep_slope(x).is_finite());
            assert!(finite_or(x, 0.0).is_finite());
        }
        assert_eq!(abs(-3.5), 3.5);
        assert_eq!(approach(1.0, 2.0, 0.25), 1.25);
        assert_eq!(approach(1.0, 1.1, 0.25), 1.1);
        assert_eq!(approach(2.0, 0.0, 0.5), 1.5);
        assert_eq!(smoothstep(0.5), 0.5);
    }
}
