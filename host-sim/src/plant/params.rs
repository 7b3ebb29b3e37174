//! Every plant parameter in one reviewed place, with its unit and a reason or source.
//!
//! [`PlantParams::design`] is the car as drawn: a plausible mid-size passenger car (1650 kg,
//! 2.0 L turbo petrol, 320 N·m) with a Lepelletier six-speed automatic whose tooth counts
//! reproduce the paper's Table 1. The calibration's nominal figures (torque-to-pressure gains,
//! kiss pressures, the converter curve) describe that drawing. The nominal plant we simulate,
//! [`PlantParams::default`], is one built unit of it: [`THIS_UNIT`] states how far its friction
//! coefficients, return springs, fill volumes, valves, converter and sensors are off the
//! drawing, each within its part-to-part tolerance, so the controller never knows its plant
//! exactly. Robustness studies vary around this unit. Ranges seen in public models are in
//! `../shared/design/FIELD-NOTES.md`.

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
    /// This element's friction coefficient relative to the lining's (all μ scale with it).
    pub mu_factor: f64,
    /// Pressure-control valve characteristic: delivered = gain·command + offset (bar).
    pub valve_gain: f64,
    pub valve_offset_bar: f64,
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
    /// Friction of the piston seals, as a pressure (bar): a stroking piston needs this much
    /// above its return spring to move on, and returns only this much below it. Lip seals of a
    /// ≈ 115 mm piston drag with some 50–100 N, i.e. 0.05–0.1 bar on 103 cm².
    pub seal_friction_bar: f64,
}

/// The sensors as the TCU sees them: tone wheels with edge-time capture, and the engine
/// controller's signals over CAN.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorParams {
    /// Teeth of the turbine-speed tone wheel (on the C2 drum, which turns with the turbine).
    pub turbine_teeth: u32,
    /// Teeth of the output-speed tone wheel (the parking-lock gear on the output shaft).
    pub output_teeth: u32,
    /// Pitch error of the tone wheels: largest displacement of a tooth edge from its nominal
    /// angle, as a fraction of the pitch (a fixed pattern per wheel).
    pub pitch_error: f64,
    /// Resolution of the TCU's edge-capture timer (s).
    pub timer_resolution_s: f64,
    /// The speed is measured over the edges of at least this long (s), at least one pitch.
    pub min_span_s: f64,
    /// Time without an edge after which a shaft reads stopped (s).
    pub stall_s: f64,
    /// Engine controller frames (engine speed, torque estimate; the TCU's torque request back):
    /// period and latency (s).
    pub can_period_s: f64,
    pub can_latency_s: f64,
    /// Resolution of engine speed (rpm) and torque (N·m) in those frames.
    pub can_speed_res_rpm: f64,
    pub can_torque_res_nm: f64,
    /// The engine controller's torque estimate against the truth: relative gain error and
    /// offset (N·m).
    pub torque_estimate_gain_error: f64,
    pub torque_estimate_offset_nm: f64,
    /// Where the tone wheels stand when the run starts, as a fraction of a revolution (0–1):
    /// a car parks, and a shift begins, at any angle, and which teeth a speed reading spans —
    /// hence the pitch error it carries — follows from it.
    #[serde(default)]
    pub start_turns: f64,
}

/// How one built unit differs from the drawing, element by element (C1, C2, C3, B1, B2), each
/// deviation within its part-to-part tolerance.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PartToPart {
    /// Friction coefficient factor: wet paper linings spread ±5–8 % with batch, plate finish
    /// and break-in.
    pub mu_factor: [f64; 5],
    /// Return-spring pressure offset (bar), preload and full stroke alike: spring rate and
    /// installed length hold ±5 % of ≈ 1.3 bar.
    pub spring_offset_bar: [f64; 5],
    /// Fill-volume factor: the piston clearance is the stack-up of every plate's thickness,
    /// ±10 %.
    pub fill_volume_factor: [f64; 5],
    /// Valve characteristic: gain and offset (bar). Pressure-control solenoids hold ±3 % and
    /// ±0.05 bar over their range.
    pub valve_gain: [f64; 5],
    pub valve_offset_bar: [f64; 5],
    /// Converter capacity factor K and torque ratio, relative (blade casting and assembly:
    /// ±3–5 % on K).
    pub converter_k_factor: f64,
    pub converter_torque_ratio: f64,
    /// The engine controller's torque estimate: relative gain error and offset (N·m); ±5 %
    /// or ±10 N·m is typical of a torque-structure ECU.
    pub torque_estimate_gain_error: f64,
    pub torque_estimate_offset_nm: f64,
}

/// The unit we simulate. The signs are chosen, not found: each deviation is what production
/// spread allows, and together they make a unit on which the drawing's calibration is a start,
/// not the answer — the on-coming C3 of D2D3 grips less and fills more than drawn, its
/// off-going B1 grips more, the converter slips a little more, and the engine controller
/// reports more torque than there is.
pub const THIS_UNIT: PartToPart = PartToPart {
    mu_factor: [1.02, 0.97, 0.94, 1.05, 0.98],
    spring_offset_bar: [0.03, -0.03, 0.05, -0.04, 0.04],
    fill_volume_factor: [1.04, 0.94, 1.08, 0.95, 1.03],
    valve_gain: [1.01, 0.99, 0.98, 1.02, 1.0],
    valve_offset_bar: [0.02, -0.02, 0.03, -0.02, 0.01],
    converter_k_factor: 1.03,
    converter_torque_ratio: 0.98,
    torque_estimate_gain_error: 0.04,
    torque_estimate_offset_nm: 3.0,
};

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
    pub sensors: SensorParams,
}

/// C1 and C3 share the pack design: 10 faces, r_eff 75 mm, 103 cm² piston, 1.3 bar spring
/// (C3's stroke is its own, identified from the paper's fill).
const LARGE_CLUTCH: ElementParams = ElementParams {
    faces: 10,
    radius_m: 0.075,
    piston_area_m2: 0.0103,
    spring_bar: 1.3,
    spring_preload_bar: 1.0,
    stroke_m: 1.5e-3,
    feed_area_m2: 5.2e-6,
    mu_factor: 1.0,
    valve_gain: 1.0,
    valve_offset_bar: 0.0,
};

impl Default for PlantParams {
    /// The nominal plant: [`THIS_UNIT`] built to [`PlantParams::design`].
    fn default() -> Self {
        PlantParams::design().built(&THIS_UNIT)
    }
}

impl PlantParams {
    /// This drawing, built with a unit's deviations.
    pub fn built(mut self, u: &PartToPart) -> PlantParams {
        for (k, e) in self.elements.iter_mut().enumerate() {
            e.mu_factor *= u.mu_factor[k];
            e.spring_bar += u.spring_offset_bar[k];
            e.spring_preload_bar += u.spring_offset_bar[k];
            e.stroke_m *= u.fill_volume_factor[k];
            e.valve_gain *= u.valve_gain[k];
            e.valve_offset_bar += u.valve_offset_bar[k];
        }
        for k in self.converter.k_factor.iter_mut() {
            *k *= u.converter_k_factor;
        }
        // The torque ratio's deviation is in the multiplication above one: coupling stays 1.
        for tr in self.converter.torque_ratio.iter_mut() {
            *tr = 1.0 + (*tr - 1.0) * u.converter_torque_ratio;
        }
        self.sensors.torque_estimate_gain_error += u.torque_estimate_gain_error;
        self.sensors.torque_estimate_offset_nm += u.torque_estimate_offset_nm;
        self
    }

    /// The car as drawn: what the calibration's nominal figures describe.
    pub fn design() -> PlantParams {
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
                seal_friction_bar: 0.05,
            },
            // Sized so that each element holds its worst gear at stall torque with margin at
            // 16 bar line pressure; strokes of 1.5 mm (C3's 1.4); feed areas give a 150–250 ms stroke at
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
                    ..LARGE_CLUTCH
                },
                // C3: 1.63 T_t in reverse. Its stroke is identified from the paper's optimised fill
                // (§5: FT 190–215 ms with FP 2.3–2.6 bar on D2D3 at 30 %): 1.40 mm puts this
                // unit's fill window, from the kiss point reached in time to the −30 rpm tie-up,
                // at FT 196–216 ms (FP 2.3 bar) and FP 2.28–2.44 bar (FT 200 ms).
                ElementParams {
                    stroke_m: 1.40e-3,
                    ..LARGE_CLUTCH
                },
                // B1: 6 faces, r 85 mm, 105 cm² — 1.36 T_t in D2.
                ElementParams {
                    faces: 6,
                    radius_m: 0.085,
                    piston_area_m2: 0.0105,
                    spring_bar: 1.2,
                    spring_preload_bar: 0.9,
                    stroke_m: 1.5e-3,
                    feed_area_m2: 5.2e-6,
                    ..LARGE_CLUTCH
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
                    ..LARGE_CLUTCH
                },
            ],
            sensors: SensorParams {
                // Hall sensors on a 36-tooth ring of the C2 drum and the 24-tooth parking gear.
                turbine_teeth: 36,
                output_teeth: 24,
                // Sintered and stamped tone wheels: edges within ±0.3 % of a pitch.
                pitch_error: 0.003,
                // A 1 MHz capture timer.
                timer_resolution_s: 1.0e-6,
                // At least 4 ms of edges: ≈ 40 edges of the output wheel at 100 km/h, one at
                // walking pace; the measured speed is the mean over that span, ≈ 2 ms old.
                min_span_s: 4.0e-3,
                stall_s: 0.1,
                // Powertrain CAN: the engine controller's 10 ms frame, ≈ 2 ms to the TCU.
                can_period_s: 0.01,
                can_latency_s: 0.002,
                can_speed_res_rpm: 0.25,
                can_torque_res_nm: 0.5,
                torque_estimate_gain_error: 0.0,
                torque_estimate_offset_nm: 0.0,
                start_turns: 0.0,
            },
        }
    }
}
