//! First-order low-pass on the measured speeds: y ← y + α·(x − y), α = 1 − e^(−T/τ) for the
//! task period T and the time constant τ. The exponential is micromath's, called through
//! `F32Ext` on purpose: on the host std's inherent `f32::exp` would shadow it, and host and
//! target would then disagree in the last bits.

use micromath::F32Ext;

use crate::math::clamp;

/// A first-order low-pass whose state starts at the first sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LowPass {
    alpha: f32,
    y: Option<f32>,
}

impl LowPass {
    /// A filter of time constant `tau_ms` run every `period_ms` (τ ≤ 0: passes the input).
    pub fn new(tau_ms: f32, period_ms: u32) -> LowPass {
        let alpha = if tau_ms > 0.0 && tau_ms.is_finite() {
            let x = -(period_ms as f32) / tau_ms;
            clamp(1.0 - F32Ext::exp(x), 0.0, 1.0)
        } else {
            1.0
        };
        LowPass { alpha, y: None }
    }

    /// The gain per tick.
    pub fn alpha(&self) -> f32 {
        self.alpha
    }

    /// Takes over another filter's state (its output so far), keeping this one's gain.
    pub fn carry_state(&mut self, from: &LowPass) {
        self.y = from.y;
    }

    /// Forgets its state: the next sample passes through.
    pub fn reset(&mut self) {
        self.y = None;
    }

    /// Filters one sample (finite in, finite out).
    pub fn step(&mut self, x: f32) -> f32 {
        let y = match self.y {
            Some(y) if y.is_finite() => y + self.alpha * (x - y),
            _ => x,
        };
        self.y = Some(y);
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gain_is_one_minus_exp_of_minus_period_over_tau() {
        for (tau, period) in [(5.0f32, 1u32), (5.0, 10), (20.0, 1), (1.0, 1)] {
            let want = 1.0 - (-(period as f64) / tau as f64).exp();
            let got = f64::from(LowPass::new(tau, period).alpha());
            // micromath's exp is an approximation (its own tests allow 1e-3): the gain within
            // 0.1 % of itself, or 1e-4 absolute for the small gains of long time constants.
            assert!(
                (got - want).abs() < 1e-3 * want.max(0.1),
                "{tau} {period}: {got} vs {want}"
            );
        }
        assert_eq!(LowPass::new(0.0, 1).alpha(), 1.0);
        assert_eq!(LowPass::new(f32::NAN, 1).alpha(), 1.0);
    }

    #[test]
    fn a_step_reaches_63_percent_after_one_time_constant() {
        let mut f = LowPass::new(5.0, 1);
        f.step(0.0);
        let mut y = 0.0;
        for _ in 0..5 {
            y = f.step(100.0);
        }
        assert!((y - 63.2).abs() < 0.5, "{y}");
    }
}
