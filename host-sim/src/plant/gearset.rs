//! Kinematics of the Lepelletier gear set, derived from members and constraints.
//!
//! Members: the front simple planetary has its ring on the turbine and its sun on the case, so
//! its carrier turns at ω_t/f with f = 1 + Z_S1/Z_R1. The Ravigneaux set has two degrees of
//! freedom; we take the carrier ω_C and the ring ω_R (= output) as coordinates. Willis:
//! - small sun, double-pinion path:  ω_S2 − ω_C = +a (ω_R − ω_C),  a = Z_R/Z_S2
//! - large sun, single-pinion path:  ω_S3 − ω_C = −b (ω_R − ω_C),  b = Z_R/Z_S3
//!
//! The model's generalised speeds are `[ω_e, ω_t, ω_C, ω_R, ω_w]` (engine, turbine, carrier,
//! ring/output, wheels). Every shift element is a relation between two members, so its slip is
//! a row vector times the speeds: that row is all the solver needs. Ratios are never tabled:
//! they come out of the null space of the engaged elements' rows.

use calibration_map::{Element, Gear};
use nalgebra::{Matrix2, SMatrix, SVector, Vector2};

use super::params::{DrivelineParams, Teeth};

/// Number of generalised speeds.
pub const DOF: usize = 5;
pub type Vector = SVector<f64, DOF>;
pub type Matrix = SMatrix<f64, DOF, DOF>;
pub type Row = SMatrix<f64, 1, DOF>;

/// Indices into the speed vector.
pub const ENGINE: usize = 0;
pub const TURBINE: usize = 1;
pub const CARRIER: usize = 2;
pub const RING: usize = 3;
pub const WHEEL: usize = 4;

/// Gear-set constants derived from the tooth counts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GearSet {
    pub teeth: Teeth,
    /// Front set: carrier speed = turbine speed / f.
    pub f: f64,
    /// Ravigneaux: ring / small sun teeth.
    pub a: f64,
    /// Ravigneaux: ring / large sun teeth.
    pub b: f64,
}

impl GearSet {
    pub fn new(teeth: Teeth) -> GearSet {
        let t = teeth;
        GearSet {
            teeth,
            f: 1.0 + f64::from(t.front_sun) / f64::from(t.front_ring),
            a: f64::from(t.rav_ring) / f64::from(t.small_sun),
            b: f64::from(t.rav_ring) / f64::from(t.large_sun),
        }
    }

    /// Small-sun speed as a row over the generalised speeds.
    pub fn small_sun(&self) -> Row {
        Row::from_row_slice(&[0.0, 0.0, 1.0 - self.a, self.a, 0.0])
    }

    /// Large-sun speed as a row over the generalised speeds.
    pub fn large_sun(&self) -> Row {
        Row::from_row_slice(&[0.0, 0.0, 1.0 + self.b, -self.b, 0.0])
    }

    /// Front-carrier speed as a row.
    pub fn front_carrier(&self) -> Row {
        Row::from_row_slice(&[0.0, 1.0 / self.f, 0.0, 0.0, 0.0])
    }

    fn unit(i: usize) -> Row {
        let mut r = Row::zeros();
        r[i] = 1.0;
        r
    }

    /// Slip of a shift element (driving member minus driven member, or member speed for
    /// brakes) as a row: slip = row · ω.
    pub fn slip_row(&self, e: Element) -> Row {
        match e {
            Element::C1 => self.front_carrier() - self.small_sun(),
            Element::C3 => self.front_carrier() - self.large_sun(),
            Element::C2 => Self::unit(TURBINE) - Self::unit(CARRIER),
            Element::B1 => self.large_sun(),
            Element::B2 => Self::unit(CARRIER),
        }
    }

    /// The one-way clutch acts on the carrier: it holds ω_C ≥ 0.
    pub fn owc_row(&self) -> Row {
        Self::unit(CARRIER)
    }

    /// Rows of the constraints that make a gear: its elements, plus the one-way clutch in D1.
    pub fn gear_rows(&self, g: Gear) -> Vec<Row> {
        let mut rows: Vec<Row> = g.elements().iter().map(|e| self.slip_row(*e)).collect();
        if g == Gear::D1 {
            rows.push(self.owc_row());
        }
        rows
    }

    /// Turbine/output ratio of a gear from the null space of its constraints (None for N).
    pub fn ratio(&self, g: Gear) -> Option<f64> {
        self.speeds_in_gear(g, 1.0).map(|(turbine, _)| turbine)
    }

    /// The gearbox speeds (turbine, carrier) for output speed `ring` in gear `g`: the two
    /// constraint rows solved for ω_t and ω_C with ω_R given.
    pub fn speeds_in_gear(&self, g: Gear, ring: f64) -> Option<(f64, f64)> {
        let rows = self.gear_rows(g);
        if rows.len() != 2 {
            return None;
        }
        let m = Matrix2::new(
            rows[0][TURBINE],
            rows[0][CARRIER],
            rows[1][TURBINE],
            rows[1][CARRIER],
        );
        let rhs = Vector2::new(-rows[0][RING] * ring, -rows[1][RING] * ring);
        let x = m.lu().solve(&rhs)?;
        Some((x[0], x[1]))
    }

    /// Torque each engaged element carries per N·m of turbine torque in gear `g`, from static
    /// equilibrium of the massless gear set with the output held (virtual work).
    pub fn torque_factors(&self, g: Gear) -> [f64; 5] {
        let mut out = [0.0; 5];
        let rows = self.gear_rows(g);
        if rows.len() != 2 {
            return out;
        }
        // Gearbox coordinates (ω_t, ω_C, ω_R): input torque on the turbine, reaction on the
        // output, element reactions λ: Σ rowᵀλ + [1, 0, T_out] = 0 with three unknowns.
        let mut m = nalgebra::Matrix3::zeros();
        for (k, r) in rows.iter().enumerate() {
            m[(0, k)] = r[TURBINE];
            m[(1, k)] = r[CARRIER];
            m[(2, k)] = r[RING];
        }
        m[(2, 2)] = 1.0; // output reaction torque
        let rhs = nalgebra::Vector3::new(-1.0, 0.0, 0.0);
        if let Some(x) = m.lu().solve(&rhs) {
            for (k, e) in g.elements().iter().enumerate() {
                out[e.index()] = x[k].abs();
            }
        }
        out
    }
}

/// Mass matrix over the generalised speeds: kinetic energy ½ωᵀMω of every member.
pub fn mass_matrix(
    gs: &GearSet,
    d: &DrivelineParams,
    engine_inertia: f64,
    wheel_side_inertia: f64,
) -> Matrix {
    let mut m = Matrix::zeros();
    m[(ENGINE, ENGINE)] = engine_inertia;
    let fc = gs.front_carrier();
    m += fc.transpose() * fc * d.front_carrier_inertia_kgm2;
    m[(TURBINE, TURBINE)] += d.turbine_inertia_kgm2;
    let s2 = gs.small_sun();
    let s3 = gs.large_sun();
    m += s2.transpose() * s2 * d.small_sun_inertia_kgm2;
    m += s3.transpose() * s3 * d.large_sun_inertia_kgm2;
    m[(CARRIER, CARRIER)] += d.carrier_inertia_kgm2;
    m[(RING, RING)] += d.output_inertia_kgm2;
    m[(WHEEL, WHEEL)] = wheel_side_inertia;
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::params::PlantParams;

    fn gs() -> GearSet {
        GearSet::new(PlantParams::default().driveline.teeth)
    }

    #[test]
    fn tooth_counts_satisfy_assembly_conditions() {
        let t = gs().teeth;
        // Simple planetary: pinion teeth integer, planets equally spaced.
        assert_eq!((t.front_ring - t.front_sun) % 2, 0);
        assert_eq!((t.front_ring + t.front_sun) % t.front_planets, 0);
        // Long pinion meshes ring and large sun: integer pinion, equal spacing.
        assert_eq!((t.rav_ring - t.large_sun) % 2, 0);
        assert_eq!((t.rav_ring + t.large_sun) % t.rav_planets, 0);
        // Double-pinion path: equal spacing condition.
        assert_eq!((t.rav_ring - t.small_sun) % t.rav_planets, 0);
    }

    #[test]
    fn ratios_follow_the_willis_formulas() {
        let g = gs();
        let (f, a, b) = (g.f, g.a, g.b);
        let want = [
            (Gear::D1, f * a),
            (Gear::D2, f * (a + b) / (1.0 + b)),
            (Gear::D3, f),
            (Gear::D4, 1.0 / (1.0 - (1.0 - 1.0 / f) / a)),
            (Gear::D5, 1.0 / (1.0 + (1.0 - 1.0 / f) / b)),
            (Gear::D6, b / (1.0 + b)),
            (Gear::R, -f * b),
        ];
        for (gear, r) in want {
            let got = g.ratio(gear).unwrap();
            assert!((got - r).abs() < 1e-12, "{gear:?}: {got} vs {r}");
        }
        assert_eq!(g.ratio(Gear::N), None);
    }

    #[test]
    fn forward_ratios_are_within_one_percent_of_table_1() {
        let g = gs();
        for (gear, table) in [
            (Gear::D1, 5.85),
            (Gear::D2, 2.98),
            (Gear::D3, 1.63),
            (Gear::D4, 1.12),
            (Gear::D5, 0.84),
            (Gear::D6, 0.67),
        ] {
            let r = g.ratio(gear).unwrap();
            assert!((r / table - 1.0).abs() < 0.01, "{gear:?}: {r} vs {table}");
        }
    }

    #[test]
    fn torque_factors_balance_power() {
        // Output torque = ratio × turbine torque, and each element's factor matches the
        // calibration defaults (which were derived the same way).
        let g = gs();
        let cal = calibration_map::Calibration::DEFAULT;
        for gear in Gear::RATIO_GEARS {
            let f = g.torque_factors(gear);
            let c = cal.gear(gear).unwrap();
            for e in Element::ALL {
                assert!(
                    (f[e.index()] - f64::from(c.torque_factor(e))).abs() < 1e-5,
                    "{gear:?} {e:?}: {}",
                    f[e.index()]
                );
            }
            assert!(
                (g.ratio(gear).unwrap() - f64::from(c.ratio)).abs() < 1e-5,
                "{gear:?} ratio"
            );
        }
    }
}
