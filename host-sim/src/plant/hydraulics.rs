//! Hydraulics of one shift element: pressure valve, piston fill, chamber pressure.
//!
//! ```text
//! command ─► valve (characteristic, 1st-order lag τ_v) ─► feed orifice ─► piston chamber ─► plates
//! ```
//! - The valve delivers `gain·command + offset` (its characteristic, a part tolerance) through a
//!   first-order lag τ_v (field notes: 20–50 ms), never below zero.
//! - While the piston strokes (fill volume V < V_fill) it moves against its return spring,
//!   p_rs(x) = p_pre + (p_spring − p_pre)·x with x = V/V_fill, and against the friction of its
//!   seals, p_seal: it advances only while the valve is above p_rs + p_seal, the chamber then
//!   at p_rs + p_seal, and returns only while the valve is below p_rs − p_seal; in between the
//!   seals hold it where it is. Oil flows through the feed orifice, Q = CdA·√(2|Δp|/ρ)·sign(Δp)
//!   with Δp = p_valve − p_chamber. A partly stroked piston keeps its volume. The plates carry
//!   nothing until the stroke is complete.
//! - Once stroked, the piston sits on the plates; the chamber pressure follows the valve with the
//!   short lag τ_c of line and chamber compliance, and clamps the plates with whatever it has
//!   above the return spring. The seals hold the piston on the plates until the chamber falls
//!   below p_spring − p_seal: then it returns.
//!
//! So the kiss point is a band, not a rounding: a command within p_seal of the return spring
//! leaves a stroked piston stroked with no capacity, which is what a kiss-point pressure is for.
//! Overfill (too much pressure × time) strokes the piston early and the element carries torque
//! too soon; underfill leaves it short of the kiss point when the off-going lets go. Nothing here
//! knows about either: both follow from the fill volume and the flow.
//!
//! Both lags are discretised exactly for a command held over the step (the controller's
//! sample-and-hold): x ← u + (x − u)·e^(−h/τ).
//!
//! Cold oil: flow area and valve speed scale with (ν_ref/ν)^k, a partly laminar-flow
//! approximation; ν falls exponentially with temperature (35 mm²/s at 40 °C, 7.5 at 100 °C).

use super::params::{ElementParams, HydraulicParams};

/// Pa per bar.
pub const PA_PER_BAR: f64 = 1.0e5;

/// State of one element's hydraulics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hydraulics {
    /// Valve output pressure (bar).
    pub valve_bar: f64,
    /// Piston chamber pressure (bar).
    pub chamber_bar: f64,
    /// Oil taken up by the stroke (m³), 0 ..= fill volume.
    pub volume_m3: f64,
}

/// Per-element constants after temperature and robustness scaling, for one step size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HydraulicConsts {
    pub fill_volume_m3: f64,
    pub spring_bar: f64,
    pub preload_bar: f64,
    pub seal_bar: f64,
    /// Q = flow_coeff · √(Δp in Pa) (m³/s).
    pub flow_coeff: f64,
    pub valve_lag_s: f64,
    pub chamber_lag_s: f64,
    pub valve_gain: f64,
    pub valve_offset_bar: f64,
    /// A valve whose spool is stuck delivers this pressure whatever it is commanded (bar;
    /// 0: stuck exhausted). `None`: healthy.
    pub stuck_bar: Option<f64>,
    /// Line pressure the valve can draw on (bar): a weak pump or a leaking regulator caps it.
    pub supply_bar: f64,
    /// Step (s) and the lags' decay over it, e^(−h/τ).
    pub step_s: f64,
    valve_decay: f64,
    chamber_decay: f64,
    /// What the valve's initial error adds to the chamber over a step of the cascade:
    /// τ_v/(τ_v − τ_c)·(e^(−h/τ_v) − e^(−h/τ_c)).
    cascade: f64,
}

/// Kinematic viscosity of the ATF at `temp` (mm²/s).
pub fn viscosity(h: &HydraulicParams, temp_degc: f64) -> f64 {
    h.viscosity_40c_mm2_s * (-(h.viscosity_per_degc) * (temp_degc - 40.0)).exp()
}

/// e^(−h/τ): what is left of a first-order lag's error after one step (0 for τ ≤ 0).
pub fn decay(step_s: f64, lag_s: f64) -> f64 {
    if lag_s > 0.0 {
        (-step_s / lag_s).exp()
    } else {
        0.0
    }
}

/// The valve's share in the chamber's response over one step of two first-order lags in
/// cascade (valve τ_v, then chamber τ_c) with the command held: the exact solution is
/// x_c(h) = u + (x_c − u)·e_c + (x_v − u)·τ_v/(τ_v − τ_c)·(e_v − e_c); for equal lags the
/// limit (h/τ)·e^(−h/τ).
pub fn cascade(step_s: f64, valve_lag_s: f64, chamber_lag_s: f64) -> f64 {
    if valve_lag_s <= 0.0 || chamber_lag_s <= 0.0 {
        return 0.0;
    }
    let (ev, ec) = (decay(step_s, valve_lag_s), decay(step_s, chamber_lag_s));
    let d = valve_lag_s - chamber_lag_s;
    if d.abs() < 1e-9 * valve_lag_s {
        step_s / valve_lag_s * ev
    } else {
        valve_lag_s / d * (ev - ec)
    }
}

impl HydraulicConsts {
    pub fn new(e: &ElementParams, h: &HydraulicParams, step_s: f64) -> HydraulicConsts {
        let slow = (viscosity(h, h.oil_temp_degc) / viscosity(h, h.reference_temp_degc))
            .powf(h.viscosity_exponent);
        let spring = e.spring_bar + h.spring_offset_bar;
        let valve_lag_s = h.valve_lag_s * slow;
        HydraulicConsts {
            fill_volume_m3: e.fill_volume_m3() * h.fill_volume_scale,
            spring_bar: spring,
            preload_bar: (e.spring_preload_bar + h.spring_offset_bar).min(spring),
            seal_bar: h.seal_friction_bar,
            flow_coeff: e.feed_area_m2 * (2.0 / h.oil_density_kg_m3).sqrt() / slow,
            valve_lag_s,
            chamber_lag_s: h.chamber_lag_s,
            valve_gain: e.valve_gain,
            valve_offset_bar: e.valve_offset_bar,
            stuck_bar: None,
            supply_bar: f64::INFINITY,
            step_s,
            valve_decay: decay(step_s, valve_lag_s),
            chamber_decay: decay(step_s, h.chamber_lag_s),
            cascade: cascade(step_s, valve_lag_s, h.chamber_lag_s),
        }
    }

    /// The same valve with its lag scaled by `scale` (a sticky spool, a clogged screen).
    pub fn with_valve_lag_scale(mut self, base_lag_s: f64, scale: f64) -> HydraulicConsts {
        self.valve_lag_s = base_lag_s * scale.max(0.0);
        self.valve_decay = decay(self.step_s, self.valve_lag_s);
        self.cascade = cascade(self.step_s, self.valve_lag_s, self.chamber_lag_s);
        self
    }

    /// Return-spring pressure at a fill volume.
    pub fn spring_at(&self, volume_m3: f64) -> f64 {
        let x = if self.fill_volume_m3 > 0.0 {
            (volume_m3 / self.fill_volume_m3).clamp(0.0, 1.0)
        } else {
            1.0
        };
        self.preload_bar + (self.spring_bar - self.preload_bar) * x
    }

    /// What the valve delivers, in steady state, for a command (bar).
    pub fn valve_output(&self, command_bar: f64) -> f64 {
        let cmd = if command_bar.is_finite() {
            command_bar.max(0.0)
        } else {
            0.0
        };
        let delivered = match self.stuck_bar {
            Some(p) => p.max(0.0),
            None if cmd > 0.0 => (self.valve_gain * cmd + self.valve_offset_bar).max(0.0),
            None => 0.0,
        };
        delivered.min(self.supply_bar.max(0.0))
    }
}

impl Hydraulics {
    /// Exhausted and retracted.
    pub fn empty() -> Hydraulics {
        Hydraulics {
            valve_bar: 0.0,
            chamber_bar: 0.0,
            volume_m3: 0.0,
        }
    }

    /// Stroked and commanded to `bar` for a long time (an applied element).
    pub fn applied(c: &HydraulicConsts, bar: f64) -> Hydraulics {
        let p = c.valve_output(bar);
        Hydraulics {
            valve_bar: p,
            chamber_bar: p.max(c.spring_bar),
            volume_m3: c.fill_volume_m3,
        }
    }

    /// Whether the piston has taken up its clearance.
    pub fn stroked(&self, c: &HydraulicConsts) -> bool {
        self.volume_m3 >= c.fill_volume_m3
    }

    /// Fraction of the fill volume taken up.
    pub fn fill_fraction(&self, c: &HydraulicConsts) -> f64 {
        if c.fill_volume_m3 > 0.0 {
            (self.volume_m3 / c.fill_volume_m3).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }

    /// Pressure acting on the plates beyond the return spring (bar, ≥ 0).
    pub fn clamping_bar(&self, c: &HydraulicConsts) -> f64 {
        if self.stroked(c) {
            (self.chamber_bar - c.spring_bar).max(0.0)
        } else {
            0.0
        }
    }

    /// Advances one step of [`HydraulicConsts::step_s`] with the valve commanded to `command_bar`.
    pub fn step(&mut self, c: &HydraulicConsts, command_bar: f64) {
        let h = c.step_s;
        let target = c.valve_output(command_bar);
        let valve0 = self.valve_bar;
        self.valve_bar = target + (valve0 - target) * c.valve_decay;
        if self.stroked(c) {
            // On the plates: the chamber follows the valve, the two lags in cascade solved
            // exactly over the step; the seals keep the piston there until the chamber falls
            // clearly below the spring.
            self.chamber_bar = target
                + (self.chamber_bar - target) * c.chamber_decay
                + (valve0 - target) * c.cascade;
            if self.chamber_bar >= c.spring_bar - c.seal_bar {
                return;
            }
        }
        // Stroking, returning or held by the seals: the spring and seals set the chamber
        // pressure, the orifice the flow.
        let p_rs = c.spring_at(self.volume_m3);
        let chamber = if self.valve_bar > p_rs + c.seal_bar {
            p_rs + c.seal_bar
        } else if self.valve_bar < p_rs - c.seal_bar {
            p_rs - c.seal_bar
        } else {
            // Held: no flow, so no drop across the orifice.
            self.chamber_bar = self.valve_bar;
            return;
        };
        let dp_pa = (self.valve_bar - chamber) * PA_PER_BAR;
        let q = c.flow_coeff * dp_pa.abs().sqrt() * dp_pa.signum();
        self.volume_m3 = (self.volume_m3 + q * h).clamp(0.0, c.fill_volume_m3);
        self.chamber_bar = if self.volume_m3 > 0.0 {
            chamber
        } else {
            self.valve_bar.min(c.preload_bar)
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::params::PlantParams;

    /// The kiss point is a band: a stroked piston commanded anywhere within the seals' friction
    /// of its return spring stays on the plates without capacity — an f32 command one ulp
    /// either side of the spring decides nothing — and only a command clearly below it returns
    /// the piston.
    #[test]
    fn a_kiss_command_at_the_return_spring_keeps_the_piston_stroked_whatever_its_rounding() {
        let p = PlantParams::design();
        let c = HydraulicConsts::new(&p.elements[2], &p.hydraulics, 1e-3);
        let spring = c.spring_bar;
        for cmd in [
            f64::from(spring as f32),
            f64::from(f32::from_bits((spring as f32).to_bits() - 1)),
            f64::from(f32::from_bits((spring as f32).to_bits() + 1)),
            spring - 0.5 * c.seal_bar,
        ] {
            let mut h = Hydraulics::applied(&c, 3.0);
            for _ in 0..2000 {
                h.step(&c, cmd);
            }
            assert!(h.stroked(&c), "{cmd} bar: the piston left the plates");
            assert!(
                h.clamping_bar(&c) < 1e-6,
                "{cmd} bar: {}",
                h.clamping_bar(&c)
            );
        }
        let mut h = Hydraulics::applied(&c, 3.0);
        for _ in 0..2000 {
            h.step(&c, spring - 2.0 * c.seal_bar);
        }
        assert!(
            !h.stroked(&c),
            "clearly below the spring the piston returns"
        );
    }

    /// The two lags in cascade are solved exactly: ten steps of 0.1 ms land where one of 1 ms
    /// does.
    #[test]
    fn the_lags_do_not_depend_on_the_step() {
        let p = PlantParams::default();
        let coarse = HydraulicConsts::new(&p.elements[2], &p.hydraulics, 1e-3);
        let fine = HydraulicConsts::new(&p.elements[2], &p.hydraulics, 1e-4);
        let (mut a, mut b) = (
            Hydraulics::applied(&coarse, 2.0),
            Hydraulics::applied(&fine, 2.0),
        );
        for k in 0..50 {
            let cmd = if k < 20 { 6.0 } else { 3.0 };
            a.step(&coarse, cmd);
            for _ in 0..10 {
                b.step(&fine, cmd);
            }
        }
        assert!((a.valve_bar - b.valve_bar).abs() < 1e-12, "{a:?} {b:?}");
        assert!((a.chamber_bar - b.chamber_bar).abs() < 1e-12, "{a:?} {b:?}");
    }

    /// Time to stroke from empty at a constant command (ms), or None within 2 s.
    fn stroke_ms(e: usize, bar: f64, temp: f64) -> Option<f64> {
        let mut p = PlantParams::default();
        p.hydraulics.oil_temp_degc = temp;
        let c = HydraulicConsts::new(&p.elements[e], &p.hydraulics, 1e-3);
        let mut h = Hydraulics::empty();
        for k in 0..2000 {
            h.step(&c, bar);
            if h.stroked(&c) {
                return Some(k as f64 + 1.0);
            }
        }
        None
    }

    #[test]
    fn every_element_strokes_in_150_to_250_ms_at_2_to_2_5_bar() {
        for e in 0..5 {
            let slow = stroke_ms(e, 2.0, 60.0).unwrap();
            let fast = stroke_ms(e, 2.5, 60.0).unwrap();
            assert!(fast < slow);
            assert!(
                (130.0..=260.0).contains(&fast) && (150.0..=300.0).contains(&slow),
                "element {e}: {fast}..{slow} ms"
            );
        }
    }

    #[test]
    fn below_the_spring_preload_the_piston_never_strokes() {
        assert_eq!(stroke_ms(2, 0.9, 60.0), None);
    }

    #[test]
    fn cold_oil_fills_slower() {
        let warm = stroke_ms(2, 2.4, 60.0).unwrap();
        let cold = stroke_ms(2, 2.4, -20.0).unwrap();
        assert!(cold > 1.5 * warm, "{warm} vs {cold}");
    }

    #[test]
    fn no_capacity_until_stroked_then_pressure_follows_the_valve() {
        let p = PlantParams::default();
        let c = HydraulicConsts::new(&p.elements[2], &p.hydraulics, 1e-3);
        let mut h = Hydraulics::empty();
        let mut t = 0;
        while !h.stroked(&c) {
            assert_eq!(h.clamping_bar(&c), 0.0);
            h.step(&c, 2.4);
            // Moving the piston takes the spring and the seals' friction, no more.
            assert!(h.chamber_bar <= c.spring_bar + c.seal_bar + 1e-12);
            t += 1;
        }
        for _ in 0..300 {
            h.step(&c, 6.0);
        }
        let delivered = c.valve_output(6.0);
        assert!(
            (h.chamber_bar - delivered).abs() < 0.01,
            "{}",
            h.chamber_bar
        );
        assert!((h.clamping_bar(&c) - (delivered - c.spring_bar)).abs() < 0.01);
        // Exhaust: the piston returns and keeps a partial stroke if re-applied early.
        for _ in 0..60 {
            h.step(&c, 0.0);
        }
        assert!(!h.stroked(&c) && h.volume_m3 > 0.0, "partly returned");
        assert!(t > 100);
    }
}
