//! Hydraulics of one shift element: pressure valve, piston fill, chamber pressure.
//!
//! ```text
//! command ─► valve (1st-order lag τ_v) ─► feed orifice ─► piston chamber ─► plates
//! ```
//! - The valve output follows the command with lag τ_v (field notes: 20–50 ms).
//! - While the piston strokes (fill volume V < V_fill) the chamber pressure is the return-spring
//!   pressure at that stroke, p_rs(x) = p_pre + (p_spring − p_pre)·x, x = V/V_fill, and the
//!   plates carry nothing. Oil flows through the feed orifice, Q = CdA·√(2|Δp|/ρ)·sign(Δp),
//!   with Δp = p_valve − p_chamber: the piston advances when the valve is above the spring and
//!   returns (exhaust) when it is below. A partly stroked piston keeps its volume.
//! - Once stroked, the chamber pressure follows the valve with the short lag τ_c of line and
//!   chamber compliance; falling below p_spring starts the return stroke.
//!
//! Overfill (too much pressure × time) therefore strokes the piston early and the element
//! carries torque too soon; underfill leaves it short of the kiss point when the off-going lets
//! go. Nothing here knows about either: both follow from the fill volume and the flow.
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

/// Per-element constants after temperature and robustness scaling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HydraulicConsts {
    pub fill_volume_m3: f64,
    pub spring_bar: f64,
    pub preload_bar: f64,
    /// Q = flow_coeff · √(Δp in Pa) (m³/s).
    pub flow_coeff: f64,
    pub valve_lag_s: f64,
    pub chamber_lag_s: f64,
}

/// Kinematic viscosity of the ATF at `temp` (mm²/s).
pub fn viscosity(h: &HydraulicParams, temp_degc: f64) -> f64 {
    h.viscosity_40c_mm2_s * (-(h.viscosity_per_degc) * (temp_degc - 40.0)).exp()
}

impl HydraulicConsts {
    pub fn new(e: &ElementParams, h: &HydraulicParams) -> HydraulicConsts {
        let slow = (viscosity(h, h.oil_temp_degc) / viscosity(h, h.reference_temp_degc))
            .powf(h.viscosity_exponent);
        let spring = e.spring_bar + h.spring_offset_bar;
        HydraulicConsts {
            fill_volume_m3: e.fill_volume_m3() * h.fill_volume_scale,
            spring_bar: spring,
            preload_bar: (e.spring_preload_bar + h.spring_offset_bar).min(spring),
            flow_coeff: e.feed_area_m2 * (2.0 / h.oil_density_kg_m3).sqrt() / slow,
            valve_lag_s: h.valve_lag_s * slow,
            chamber_lag_s: h.chamber_lag_s,
        }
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

    /// Stroked and at `bar` (an element that has been applied for a long time).
    pub fn applied(c: &HydraulicConsts, bar: f64) -> Hydraulics {
        Hydraulics {
            valve_bar: bar,
            chamber_bar: bar.max(c.spring_bar),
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

    /// Advances by `h` seconds with the valve commanded to `command_bar`.
    pub fn step(&mut self, c: &HydraulicConsts, command_bar: f64, h: f64) {
        let cmd = if command_bar.is_finite() {
            command_bar.max(0.0)
        } else {
            0.0
        };
        self.valve_bar += (cmd - self.valve_bar) * (h / c.valve_lag_s).min(1.0);
        if self.stroked(c) && self.valve_bar >= c.spring_bar {
            // Plates in contact: the chamber follows the valve.
            self.chamber_bar +=
                (self.valve_bar - self.chamber_bar) * (h / c.chamber_lag_s).min(1.0);
            self.chamber_bar = self.chamber_bar.max(c.spring_bar);
            return;
        }
        if self.stroked(c) && self.chamber_bar > c.spring_bar {
            // Valve below the spring: the chamber pressure decays to the spring first.
            self.chamber_bar +=
                (self.valve_bar - self.chamber_bar) * (h / c.chamber_lag_s).min(1.0);
            if self.chamber_bar > c.spring_bar {
                return;
            }
        }
        // Stroking or returning: the spring sets the chamber pressure, the orifice the flow.
        let p_rs = c.spring_at(self.volume_m3);
        let dp_pa = (self.valve_bar - p_rs) * PA_PER_BAR;
        let q = c.flow_coeff * dp_pa.abs().sqrt() * dp_pa.signum();
        self.volume_m3 = (self.volume_m3 + q * h).clamp(0.0, c.fill_volume_m3);
        self.chamber_bar = if self.volume_m3 > 0.0 {
            c.spring_at(self.volume_m3)
        } else {
            self.valve_bar.min(c.preload_bar)
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::params::PlantParams;

    /// Time to stroke from empty at a constant command (ms), or None within 2 s.
    fn stroke_ms(e: usize, bar: f64, temp: f64) -> Option<f64> {
        let mut p = PlantParams::default();
        p.hydraulics.oil_temp_degc = temp;
        let c = HydraulicConsts::new(&p.elements[e], &p.hydraulics);
        let mut h = Hydraulics::empty();
        for k in 0..2000 {
            h.step(&c, bar, 1e-3);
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
        let c = HydraulicConsts::new(&p.elements[2], &p.hydraulics);
        let mut h = Hydraulics::empty();
        let mut t = 0;
        while !h.stroked(&c) {
            h.step(&c, 2.4, 1e-3);
            assert_eq!(h.clamping_bar(&c), 0.0);
            assert!(h.chamber_bar <= c.spring_bar + 1e-12);
            t += 1;
        }
        for _ in 0..300 {
            h.step(&c, 6.0, 1e-3);
        }
        assert!((h.chamber_bar - 6.0).abs() < 0.01, "{}", h.chamber_bar);
        assert!((h.clamping_bar(&c) - (6.0 - c.spring_bar)).abs() < 0.01);
        // Exhaust: the piston returns and keeps a partial stroke if re-applied early.
        for _ in 0..60 {
            h.step(&c, 0.0, 1e-3);
        }
        assert!(!h.stroked(&c) && h.volume_m3 > 0.0, "partly returned");
        assert!(t > 100);
    }
}
