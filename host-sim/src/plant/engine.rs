//! Engine: net torque from throttle and speed, idle governor, torque-reduction request.
//!
//! T_net = l·(T_fl(n) + T_fr(n)) − T_fr(n) with load l = (pedal/100)^k, the full-load curve T_fl
//! and motoring friction T_fr(n) = a + b·n: at closed throttle the engine drags, at full
//! throttle it gives the full-load curve. An idle governor (PI on 850 rpm, bounded authority)
//! adds torque when the engine falls toward idle. A torque-reduction request (ignition retard)
//! takes effect through a short lag and cannot drive torque below the motoring drag.

use super::params::EngineParams;

/// rad/s → rpm.
pub const RPM_PER_RAD_S: f64 = 60.0 / (2.0 * std::f64::consts::PI);

/// Piecewise-linear lookup, flat beyond the ends.
pub fn lookup(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    match (xs.first(), ys.first(), xs.last(), ys.last()) {
        (Some(&x0), Some(&y0), Some(&xn), Some(&yn)) => {
            if x <= x0 {
                return y0;
            }
            if x >= xn {
                return yn;
            }
            for i in 1..xs.len() {
                if x <= xs[i] {
                    let t = (x - xs[i - 1]) / (xs[i] - xs[i - 1]);
                    return ys[i - 1] + (ys[i] - ys[i - 1]) * t;
                }
            }
            yn
        }
        _ => 0.0,
    }
}

/// Engine state beyond its speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Engine {
    idle_integral_nm: f64,
    reduction_nm: f64,
}

impl Engine {
    pub fn new() -> Engine {
        Engine {
            idle_integral_nm: 0.0,
            reduction_nm: 0.0,
        }
    }

    pub fn friction_nm(p: &EngineParams, rpm: f64) -> f64 {
        p.friction_nm + p.friction_nm_per_rpm * rpm.max(0.0)
    }

    /// Net crankshaft torque for this step, advancing governor and reduction states by `h` s.
    pub fn torque(
        &mut self,
        p: &EngineParams,
        throttle_pct: f64,
        rpm: f64,
        reduction_request_nm: f64,
        h: f64,
    ) -> f64 {
        let load = (throttle_pct / 100.0)
            .clamp(0.0, 1.0)
            .powf(p.pedal_exponent);
        let fr = Self::friction_nm(p, rpm);
        let full = lookup(&p.full_load_rpm, &p.full_load_nm, rpm);
        let mut t = load * (full + fr) - fr;
        // Idle governor, with the integrator held when it saturates (anti-windup).
        let err = p.idle_rpm - rpm;
        let gov = p.idle_kp_nm_per_rpm * err + self.idle_integral_nm;
        if (0.0..p.idle_max_nm).contains(&gov)
            || (gov <= 0.0 && err > 0.0)
            || (gov >= p.idle_max_nm && err < 0.0)
        {
            self.idle_integral_nm = (self.idle_integral_nm + p.idle_ki_nm_per_rpm_s * err * h)
                .clamp(-p.idle_max_nm, p.idle_max_nm);
        }
        t += gov.clamp(0.0, p.idle_max_nm);
        let req = if reduction_request_nm.is_finite() {
            reduction_request_nm.max(0.0)
        } else {
            0.0
        };
        // First-order lag, exact for a request held over the step.
        let decay = super::hydraulics::decay(h, p.reduction_lag_s);
        self.reduction_nm = req + (self.reduction_nm - req) * decay;
        t = (t - self.reduction_nm).max(-fr);
        if rpm > p.limiter_rpm {
            t = -fr;
        }
        t
    }
}

impl Default for Engine {
    fn default() -> Self {
        Engine::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::params::PlantParams;

    #[test]
    fn full_throttle_gives_the_full_load_curve_and_closed_throttle_drags() {
        let p = PlantParams::default().engine;
        let mut e = Engine::new();
        let t = e.torque(&p, 100.0, 3000.0, 0.0, 1e-3);
        assert!((t - 320.0).abs() < 1.0, "{t}");
        let mut e = Engine::new();
        let t = e.torque(&p, 0.0, 3000.0, 0.0, 1e-3);
        assert!((t + 30.0).abs() < 1.0, "{t}");
        assert!(lookup(&[0.0, 1.0], &[0.0, 10.0], 0.25) == 2.5);
    }

    #[test]
    fn a_reduction_request_takes_torque_away_after_its_lag() {
        let p = PlantParams::default().engine;
        let mut e = Engine::new();
        let mut t = 0.0;
        for _ in 0..200 {
            t = e.torque(&p, 50.0, 3000.0, 50.0, 1e-3);
        }
        let mut e = Engine::new();
        let base = e.torque(&p, 50.0, 3000.0, 0.0, 1e-3);
        assert!((base - t - 50.0).abs() < 0.5, "{base} {t}");
    }
}
