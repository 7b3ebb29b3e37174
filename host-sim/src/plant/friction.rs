//! The one stick–slip core shared by every friction element (clutches, brakes and the one-way
//! clutch), in the spirit of Modelica's `PartialFriction`.
//!
//! - Capacity: T_cap = μ · z · r_eff · A · max(p − p_spring, 0) (SPEC §3).
//! - Slipping: the element transmits μ_k(|Δω|) · (z r A p_clamp) against its slip, with μ_k
//!   rising from μ_k0 at zero slip to μ_k∞ at high slip (exponential blend over a slip scale).
//! - Locked: a kinematic constraint; the reaction torque comes from the solver and must stay
//!   within μ_s · (z r A p_clamp), else the element breaks away in the direction of that
//!   reaction. It locks again when its slip crosses zero with capacity to hold.
//! - Open: no capacity.
//! - One-way clutch: a constraint that may only push the carrier forward (reaction ≥ 0);
//!   it frees when the solver asks it to pull, and locks when the carrier would turn backward.

use super::params::Friction;

/// Mode of a friction element, as in Modelica (forward/backward sliding merged into the sign
/// of the slip).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Mode {
    Open,
    Slipping,
    Locked,
}

/// Kinetic friction coefficient at a slip speed (rad/s).
pub fn mu_kinetic(f: &Friction, slip_rad_s: f64) -> f64 {
    let blend = 1.0 - (-slip_rad_s.abs() / f.mu_slip_scale_rad_s).exp();
    f.mu_scale * (f.mu_kinetic_0 + (f.mu_kinetic_inf - f.mu_kinetic_0) * blend)
}

/// Static friction coefficient.
pub fn mu_static(f: &Friction) -> f64 {
    f.mu_scale * f.mu_static
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::params::PlantParams;

    #[test]
    fn static_exceeds_kinetic_and_kinetic_rises_with_slip() {
        let f = PlantParams::default().friction;
        assert!(mu_static(&f) > mu_kinetic(&f, 1000.0));
        let mut last = 0.0;
        for s in [0.0, 1.0, 10.0, 50.0, 500.0] {
            let m = mu_kinetic(&f, s);
            assert!(m >= last);
            last = m;
        }
        assert_eq!(mu_kinetic(&f, -20.0), mu_kinetic(&f, 20.0));
    }
}
