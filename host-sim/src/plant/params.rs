//! Every plant parameter in one reviewed place, with its unit and a reason or source.
//!
//! The defaults describe a plausible mid-size passenger car (1650 kg, 2.0 L turbo petrol,
//! 320 N·m) with a Lepelletier six-speed automatic whose tooth counts reproduce the paper's
//! Table 1. Ranges seen in public models are in `../shared/design/FIELD-NOTES.md`.

use serde::{Deserialize, Serialize};

/// Tooth counts of the gear set (integers; planetary assembly conditions hold, see
/// `gearset::tests`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Teeth {
    /// Front simple planetary: ring (driven by the turbine) and sun (held by the case).
    pub front_ring: u32,
    pub front_sun: u32,
    /// Planets in the front set (assembly: (ring + sun) divisible by it).
    pub front_planets: u32,
    /// Ravigneaux ring (output).
    pub rav_ring: u32,
    /// Small sun (double-pinion path, driven by C1).
    pub small_sun: u32,
    /// Large sun (single-pinion path via the long pinion, C3 / B1).
    pub large_sun: u32,
    /// Planet sets of the Ravigneaux carrier.
    pub rav_planets: u32,
}

/// One friction shift element and its hydraulics.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ElementParams {
    /// Friction faces (two per friction plate).
    pub faces: u32,
    /// Effective friction radius r_eff = 2(Ro³−Ri³)/(3(Ro²−Ri²)) (m).
    pub radius_m: f64,
    /// Piston area (m²).
    pub piston_area_m2: f64,
    /// Return-spring pressure at full stroke, the kiss pressure (bar). Field notes: 0.9–1.5.
    pub spring_bar: f64,
    /// Return-spring pressure at the start of the stroke (bar): springs are preloaded.
    pub spring_preload_bar: f64,
    /// Piston stroke that takes up the clearance (m).
    pub stroke_m: f64,
    /// Effective feed-flow area Cd·A of valve and feed orifice (m²).
    pub feed_area_m2: f64,
}

impl ElementParams {
    /// Volume to stroke the piston (m³).
    pub fn fill_volume_m3(&self) -> f64 {
        self.piston_area_m2 * self.stroke_m
    }
    /// Torque per bar above the kiss pressure per unit friction coefficient (N·m/bar).
    pub fn geometry_nm_per_bar(&self) -> f64 {
        f64::from(self.faces) * self.radius_m * self.piston_area_m2 * 1.0e5
    }
}

/// Friction coefficients of the wet plates (all elements share the ATF and lining).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Friction {
    /// Static coefficient (locked elements break away above μ_s·capacity).
    pub mu_static: f64,
    /// Kinetic coefficient at zero slip.
    pub mu_kinetic_0: f64,
    /// Kinetic coefficient at high slip: μ_k rises with slip (positive slope, as modern ATF
    /// is formulated to avoid shudder).
    pub mu_kinetic_inf: f64,
    /// Slip speed over which μ_k moves from μ_k0 to μ_k∞ (rad/s).
    pub mu_slip_scale_rad_s: f64,
    /// Scale on every μ (robustness studies; 1 = nominal).
    pub mu_scale: f64,
}

/// Engine: full-load torque curve, friction, idle governor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EngineParams {
    /// Crankshaft + flywheel + converter impeller inertia (kg·m²). Field notes: engine
    /// 0.15–0.4, impeller ≈ 0.1.
    pub inertia_kgm2: f64,
    /// Full-load net torque curve: speeds (rpm) and torques (N·m).
    pub full_load_rpm: Vec<f64>,
    pub full_load_nm: Vec<f64>,
    /// Pedal progression: engine load = (pedal/100)^exponent (drive-by-wire maps give more
    /// torque per pedal travel at small openings).
    pub pedal_exponent: f64,
    /// Friction and pumping torque at zero throttle: a + b·n (N·m, n in rpm).
    pub friction_nm: f64,
    pub friction_nm_per_rpm: f64,
    /// Idle governor set point (rpm), gains and authority.
    pub idle_rpm: f64,
    pub idle_kp_nm_per_rpm: f64,
    pub idle_ki_nm_per_rpm_s: f64,
    pub idle_max_nm: f64,
    /// Lag of a torque reduction request (ignition retard) (s).
    pub reduction_lag_s: f64,
    /// Rev limiter (rpm): torque is cut above it.
    pub limiter_rpm: f64,
}

/// Hydrodynamic torque converter, lock-up open.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConverterParams {
    /// Speed ratio breakpoints (turbine/pump).
    pub speed_ratio: Vec<f64>,
    /// Capacity factor K = n_pump/√T_pump (rpm/√(N·m)) at each breakpoint; the last, at
    /// speed ratio 1, is infinite (no torque at coupling speed) and stored as 0 = "none".
    pub k_factor: Vec<f64>,
    /// Torque ratio T_turbine/T_pump.
    pub torque_ratio: Vec<f64>,
    /// Overrun (turbine faster than pump) capacity relative to drive.
    pub overrun_k_scale: f64,
}

/// Gear set, members and driveline.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DrivelineParams {
    pub teeth: Teeth,
    /// Turbine, turbine shaft, front ring and C2 drum (kg·m²).
    pub turbine_inertia_kgm2: f64,
    /// Front carrier with pinions and the C1/C3 drums (kg·m²).
    pub front_carrier_inertia_kgm2: f64,
    /// Small sun with C1 hub (kg·m²).
    pub small_sun_inertia_kgm2: f64,
    /// Large sun with C3 hub and B1 disc (kg·m²).
    pub large_sun_inertia_kgm2: f64,
    /// Ravigneaux carrier with pinions, C2 hub and B2 disc (kg·m²).
    pub carrier_inertia_kgm2: f64,
    /// Ravigneaux ring, output shaft, final-drive pinion and the differential reflected (kg·m²).
    pub output_inertia_kgm2: f64,
    /// Gearbox spin loss (churning, bearings) on the turbine shaft (N·m per rad/s).
    pub spin_loss_nm_per_rad_s: f64,
    /// Final-drive ratio.
    pub final_drive: f64,
    /// Torsional stiffness of both half-shafts and tyres, at the wheels (N·m/rad).
    pub halfshaft_stiffness_nm_per_rad: f64,
    /// Torsional damping of the same (N·m·s/rad).
    pub halfshaft_damping_nm_s_per_rad: f64,
}

/// Vehicle body and road.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct VehicleParams {
    pub mass_kg: f64,
    /// Dynamic rolling radius (m).
    pub wheel_radius_m: f64,
    /// All four wheels with brake discs (kg·m²).
    pub wheel_inertia_kgm2: f64,
    pub rolling_resistance: f64,
    /// Drag area Cd·A (m²).
    pub drag_area_m2: f64,
    pub air_density_kg_m3: f64,
    /// Road grade (rise over run, + uphill).
    pub grade: f64,
    /// Brake torque at full pedal, all wheels (N·m).
    pub brake_max_nm: f64,
}

/// Hydraulic supply shared by all elements.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HydraulicParams {
    /// Lag from pressure command to valve output pressure at the reference temperature (s).
    /// Field notes: first order, 20–50 ms.
    pub valve_lag_s: f64,
    /// Lag of chamber pressure behind the valve once the piston is stroked (s): line and
    /// chamber compliance.
    pub chamber_lag_s: f64,
    /// ATF density (kg/m³).
    pub oil_density_kg_m3: f64,
    /// ATF kinematic viscosity at 40 °C (mm²/s) and its exponential fall per °C.
    pub viscosity_40c_mm2_s: f64,
    pub viscosity_per_degc: f64,
    /// Exponent by which flow and valve speed fall with viscosity (partly laminar flow).
    pub viscosity_exponent: f64,
    /// Reference temperature of the lags and flow areas (°C).
    pub reference_temp_degc: f64,
    /// Oil temperature of the run (°C).
    pub oil_temp_degc: f64,
    /// Scale on every element's fill volume (robustness studies; 1 = nominal).
    pub fill_volume_scale: f64,
    /// Offset on every element's return-spring pressure (bar; robustness studies).
    pub spring_offset_bar: f64,
}

/// The whole plant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantParams {
    /// Fixed step (s); 1 ms as in the paper.
    pub step_s: f64,
    pub engine: EngineParams,
    pub converter: ConverterParams,
    pub driveline: DrivelineParams,
    pub vehicle: VehicleParams,
    pub friction: Friction,
    pub hydraulics: HydraulicParams,
    /// C1, C2, C3, B1, B2.
    pub elements: [ElementParams; 5],
}

/// C1 and C3 are the same pack: 10 faces, r_eff 75 mm, 103 cm² piston, 1.3 bar spring.
const LARGE_CLUTCH: ElementParams = ElementParams {
    faces: 10,
    radius_m: 0.075,
    piston_area_m2: 0.0103,
    spring_bar: 1.3,
    spring_preload_bar: 1.0,
    stroke_m: 1.5e-3,
    feed_area_m2: 5.2e-6,
};

impl Default for PlantParams {
    fn default() -> Self {
        PlantParams {
            step_s: 1.0e-3,
            engine: EngineParams {
                // 2.0 L four-cylinder with dual-mass flywheel 0.18 + impeller 0.07.
                inertia_kgm2: 0.25,
                full_load_rpm: vec![
                    0.0, 800.0, 1000.0, 1500.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0, 6500.0,
                ],
                // Turbo petrol: 320 N·m plateau 2000–4500 rpm (issue: 200–350 N·m).
                full_load_nm: vec![
                    0.0, 150.0, 190.0, 270.0, 320.0, 320.0, 320.0, 300.0, 260.0, 230.0,
                ],
                // 25 % pedal ≈ 33 % load, 50 % ≈ 57 %.
                pedal_exponent: 0.8,
                // Motoring torque ≈ 12 N·m + 6 N·m per 1000 rpm: typical of a 2.0 L engine.
                friction_nm: 12.0,
                friction_nm_per_rpm: 0.006,
                // Paper §2: idle ≈ 850 rpm.
                idle_rpm: 850.0,
                idle_kp_nm_per_rpm: 0.4,
                idle_ki_nm_per_rpm_s: 2.0,
                idle_max_nm: 80.0,
                // Ignition-retard torque reduction acts within a few combustion events.
                reduction_lag_s: 0.02,
                limiter_rpm: 6800.0,
            },
            converter: ConverterParams {
                // Field notes: K ≈ 140–160 rpm/√(N·m) at stall rising toward coupling, torque
                // ratio 1.8–2.0 at stall falling to 1.0 near speed ratio 0.85–0.9.
                speed_ratio: vec![0.0, 0.2, 0.4, 0.6, 0.7, 0.8, 0.85, 0.9, 0.95, 0.98, 1.0],
                k_factor: vec![
                    150.0, 151.0, 153.0, 157.0, 162.0, 172.0, 182.0, 203.0, 255.0, 380.0, 0.0,
                ],
                torque_ratio: vec![2.0, 1.82, 1.62, 1.42, 1.30, 1.16, 1.07, 1.0, 1.0, 1.0, 1.0],
                // Overrun couples more weakly than drive (blade angles favour drive).
                overrun_k_scale: 1.3,
            },
            driveline: DrivelineParams {
                // Integer tooth counts; ratios within 0.64 % of Table 1 (see gearset tests).
                teeth: Teeth {
                    front_ring: 71,
                    front_sun: 45,
                    front_planets: 4,
                    rav_ring: 89,
                    small_sun: 25,
                    large_sun: 43,
                    rav_planets: 4,
                },
                // Field notes: turbine ≈ 0.05 kg·m²; shafts and drums add the rest.
                turbine_inertia_kgm2: 0.06,
                front_carrier_inertia_kgm2: 0.02,
                small_sun_inertia_kgm2: 0.004,
                large_sun_inertia_kgm2: 0.008,
                carrier_inertia_kgm2: 0.015,
                output_inertia_kgm2: 0.025,
                // ≈ 1 N·m at 2000 rpm of churning and bearing loss.
                spin_loss_nm_per_rad_s: 0.005,
                final_drive: 3.2,
                // Two 25 mm steel half-shafts of 0.5 m: G·J/L ≈ 6100 N·m/rad each. With the
                // engine's inertia counted (the whole car) the shuffle mode sits at 2.7–6.4 Hz
                // from D1 to D3 (field notes: 2–8 Hz); damping ratio ≈ 0.1.
                halfshaft_stiffness_nm_per_rad: 12000.0,
                halfshaft_damping_nm_s_per_rad: 50.0,
            },
            vehicle: VehicleParams {
                // Mid-size saloon (issue: 1500–1800 kg) on 225/45 R17 tyres.
                mass_kg: 1650.0,
                wheel_radius_m: 0.317,
                wheel_inertia_kgm2: 3.2,
                rolling_resistance: 0.011,
                drag_area_m2: 0.68,
                air_density_kg_m3: 1.2,
                grade: 0.0,
                brake_max_nm: 6000.0,
            },
            friction: Friction {
                // Wet paper lining in ATF: μ ≈ 0.1–0.15 (field notes); μ_s > μ_k.
                mu_static: 0.13,
                mu_kinetic_0: 0.110,
                mu_kinetic_inf: 0.125,
                mu_slip_scale_rad_s: 15.0,
                mu_scale: 1.0,
            },
            hydraulics: HydraulicParams {
                valve_lag_s: 0.025,
                chamber_lag_s: 0.008,
                oil_density_kg_m3: 850.0,
                // ATF: ≈ 35 mm²/s at 40 °C, ≈ 7.5 at 100 °C.
                viscosity_40c_mm2_s: 35.0,
                viscosity_per_degc: 0.0257,
                viscosity_exponent: 0.3,
                reference_temp_degc: 60.0,
                oil_temp_degc: 60.0,
                fill_volume_scale: 1.0,
                spring_offset_bar: 0.0,
            },
            // Sized so that each element holds its worst gear at stall torque with margin at
            // 16 bar line pressure; strokes of 1.5 mm; feed areas give a 150–250 ms stroke at
            // 2–2.5 bar (see hydraulics tests).
            elements: [
                // C1: carries 1.63 T_t in D1/D2.
                LARGE_CLUTCH,
                // C2: 6 faces, r 70 mm, 80 cm² — 1.25 T_t in D5 at most, high gears only.
                ElementParams {
                    faces: 6,
                    radius_m: 0.070,
                    piston_area_m2: 0.0080,
                    spring_bar: 1.3,
                    spring_preload_bar: 1.0,
                    stroke_m: 1.5e-3,
                    feed_area_m2: 4.0e-6,
                },
                // C3: 1.63 T_t in reverse.
                LARGE_CLUTCH,
                // B1: 6 faces, r 85 mm, 105 cm² — 1.36 T_t in D2.
                ElementParams {
                    faces: 6,
                    radius_m: 0.085,
                    piston_area_m2: 0.0105,
                    spring_bar: 1.2,
                    spring_preload_bar: 0.9,
                    stroke_m: 1.5e-3,
                    feed_area_m2: 5.2e-6,
                },
                // B2: 12 faces, r 100 mm, 200 cm² — 5.0 T_t in reverse.
                ElementParams {
                    faces: 12,
                    radius_m: 0.100,
                    piston_area_m2: 0.0200,
                    spring_bar: 1.4,
                    spring_preload_bar: 1.1,
                    stroke_m: 1.5e-3,
                    feed_area_m2: 1.0e-5,
                },
            ],
        }
    }
}
