//! Hydrodynamic torque converter, lock-up open.
//!
//! Drive (speed ratio SR = n_t/n_p ≤ 1): pump torque T_p = (n_p / K(SR))², turbine torque
//! T_t = TR(SR)·T_p, with the capacity factor K and torque ratio TR tabulated over SR.
//! K rises steeply toward SR = 1, where no torque passes. Overrun (SR > 1): the turbine drives
//! the pump with capacity K_rev(1/SR) = overrun_k_scale·K(1/SR) and TR = 1, both torques
//! negative. Torque is continuous through SR = 1. The converter loss T_p·ω_p − T_t·ω_t is what
//! heats the oil.

use super::engine::{lookup, RPM_PER_RAD_S};
use super::params::ConverterParams;

/// Converter state-less model with its tables prepared.
#[derive(Clone, Debug, PartialEq)]
pub struct Converter {
    speed_ratio: Vec<f64>,
    /// 1/K² (N·m per rpm²); zero at coupling.
    capacity: Vec<f64>,
    torque_ratio: Vec<f64>,
    overrun_scale: f64,
}

impl Converter {
    pub fn new(p: &ConverterParams) -> Converter {
        let capacity = p
            .k_factor
            .iter()
            .map(|&k| if k > 0.0 { 1.0 / (k * k) } else { 0.0 })
            .collect();
        Converter {
            speed_ratio: p.speed_ratio.clone(),
            capacity,
            torque_ratio: p.torque_ratio.clone(),
            overrun_scale: p.overrun_k_scale,
        }
    }

    /// (pump torque, turbine torque) in N·m for pump and turbine speeds in rad/s.
    pub fn torques(&self, pump_rad_s: f64, turbine_rad_s: f64) -> (f64, f64) {
        let np = pump_rad_s.max(0.0) * RPM_PER_RAD_S;
        let nt = turbine_rad_s.max(0.0) * RPM_PER_RAD_S;
        if np >= nt {
            if np <= 0.0 {
                return (0.0, 0.0);
            }
            let sr = nt / np;
            let tp = lookup(&self.speed_ratio, &self.capacity, sr) * np * np;
            (tp, tp * lookup(&self.speed_ratio, &self.torque_ratio, sr))
        } else {
            let sr_rev = np / nt;
            let c = lookup(&self.speed_ratio, &self.capacity, sr_rev)
                / (self.overrun_scale * self.overrun_scale);
            let t = -c * nt * nt;
            (t, t)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::params::PlantParams;

    fn rad(rpm: f64) -> f64 {
        rpm / RPM_PER_RAD_S
    }

    #[test]
    fn stall_torque_follows_the_capacity_factor() {
        let p = PlantParams::default().converter;
        let c = Converter::new(&p);
        let (tp, tt) = c.torques(rad(1500.0), 0.0);
        assert!((tp - (1500.0f64 / p.k_factor[0]).powi(2)).abs() < 1e-9);
        assert!((tt / tp - p.torque_ratio[0]).abs() < 1e-12);
    }

    #[test]
    fn torque_is_continuous_through_coupling_and_reverses_in_overrun() {
        let c = Converter::new(&PlantParams::default().converter);
        let (a, _) = c.torques(rad(2000.0), rad(1999.0));
        let (b, _) = c.torques(rad(2000.0), rad(2001.0));
        assert!(
            a > 0.0 && b < 0.0 && a.abs() < 1.0 && b.abs() < 1.0,
            "{a} {b}"
        );
        let (tp, tt) = c.torques(rad(1500.0), rad(2000.0));
        assert!(tp < 0.0 && tp == tt);
    }

    #[test]
    fn the_converter_never_creates_energy() {
        let c = Converter::new(&PlantParams::default().converter);
        for np in [500.0, 1000.0, 2500.0, 4000.0] {
            for sr in [0.0, 0.3, 0.7, 0.9, 0.99, 1.01, 1.3, 2.0] {
                let (tp, tt) = c.torques(rad(np), rad(np * sr));
                let loss = tp * rad(np) - tt * rad(np * sr);
                assert!(loss >= -1e-9, "np {np} sr {sr}: loss {loss}");
            }
        }
    }
}
