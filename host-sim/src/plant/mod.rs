//! The physical plant: engine, torque converter, Lepelletier six-speed gear set with five
//! friction elements and a one-way clutch, output shaft, final drive, compliant half-shafts,
//! wheels and vehicle body (paper Fig. 3).
//!
//! # Where each physical part lives
//! - [`params`]: every parameter with unit and reason.
//! - [`gearset`]: tooth counts → Willis kinematics → slip rows, mass matrix, ratios, torque
//!   factors.
//! - [`engine`], [`converter`]: torque sources between crankshaft and turbine.
//! - [`hydraulics`]: valve lag, piston fill and chamber pressure per element.
//! - [`friction`]: the shared stick–slip core (μ_s, μ_k(slip), modes).
//! - this module: the vehicle, the half-shaft, and the step that ties them together.
//!
//! # The step (fixed h, semi-implicit Euler, f64)
//! 1. Hydraulics advance (exact lags); each element's clamping pressure, the mean over the
//!    step, gives its capacity.
//! 2. External generalised forces: engine − pump torque, turbine torque − spin loss, half-shaft
//!    torque kφ + c·φ̇ on output and wheels, road load and brake on the wheels, and μ_k·capacity
//!    of every slipping element against its slip.
//! 3. Locked elements (and the one-way clutch when holding) are constraints rows·ω̇ = 0. The
//!    constrained accelerations and reactions come from precomputed projections
//!    (nalgebra, one per set of locked elements). A reaction beyond μ_s·capacity breaks the
//!    element away in the direction of that reaction; a one-way clutch asked to pull frees.
//! 4. Speeds and the half-shaft twist advance. A slipping element whose slip crosses zero with
//!    capacity locks (the residual slip is removed by an impulsive projection, whose energy is
//!    booked as that element's friction work); the one-way clutch locks when the carrier would
//!    turn backward.
//!
//! Everything is deterministic: the same inputs give bit-identical states.

// The element index addresses several parallel per-element arrays at once.
#![allow(clippy::needless_range_loop)]

pub mod converter;
pub mod engine;
pub mod friction;
pub mod gearset;
pub mod hydraulics;
pub mod params;
#[cfg(test)]
mod tests;

use calibration_map::{Element, Gear};
use nalgebra::{DMatrix, SMatrix};

use converter::Converter;
use engine::{Engine, RPM_PER_RAD_S};
use friction::{mu_kinetic, mu_static, Mode};
use gearset::{mass_matrix, GearSet, Matrix, Row, Vector, CARRIER, ENGINE, RING, TURBINE, WHEEL};
use hydraulics::{HydraulicConsts, Hydraulics};
use params::PlantParams;

const G: f64 = 9.81;
/// Constraint slots: the five elements, then the one-way clutch.
const SLOTS: usize = 6;
const OWC: usize = 5;
/// Speed scale of the smoothed sign used for rolling resistance and brakes at standstill
/// (rad/s at the wheel); the time constant it implies is far above the step.
const STANDSTILL_RAD_S: f64 = 0.2;

/// Inputs of one plant step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantInputs {
    pub throttle_pct: f64,
    /// Brake pedal 0..1.
    pub brake: f64,
    /// Pressure command per element (bar), C1, C2, C3, B1, B2.
    pub pressure_bar: [f64; 5],
    /// Engine torque reduction request (N·m).
    pub torque_reduction_nm: f64,
}

impl Default for PlantInputs {
    fn default() -> Self {
        PlantInputs {
            throttle_pct: 0.0,
            brake: 0.0,
            pressure_bar: [0.0; 5],
            torque_reduction_nm: 0.0,
        }
    }
}

/// What one element is doing.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ElementState {
    pub mode: Mode,
    /// Torque transmitted (N·m, magnitude).
    pub torque_nm: f64,
    /// Slip speed (rpm, signed).
    pub slip_rpm: f64,
    pub valve_bar: f64,
    pub chamber_bar: f64,
    /// Fraction of the fill volume taken up.
    pub fill_fraction: f64,
    pub stroked: bool,
}

/// Energy bookkeeping since the start (J).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Energy {
    pub engine_j: f64,
    pub converter_loss_j: f64,
    /// Sliding work of each element, including the energy of lock-up impacts.
    pub friction_j: [f64; 5],
    pub owc_j: f64,
    pub spin_loss_j: f64,
    pub road_load_j: f64,
    pub brake_j: f64,
    pub halfshaft_damping_j: f64,
}

/// Precomputed solution for one set of locked constraints.
#[derive(Clone, Copy, Debug)]
struct Solve {
    /// ω̇ = q·f.
    q: Matrix,
    /// Reactions λ = −lambda·f (one row per slot, zero rows for free slots).
    lambda: SMatrix<f64, SLOTS, 5>,
    /// Projection removing the constrained slips: Δω = −proj·ω.
    proj: Matrix,
}

/// The plant model.
#[derive(Clone, Debug)]
pub struct Plant {
    p: PlantParams,
    gs: GearSet,
    conv: Converter,
    hc: [HydraulicConsts; 5],
    /// Capacity per bar of clamping pressure per unit μ (N·m/bar).
    geometry: [f64; 5],
    rows: [Row; SLOTS],
    m: Matrix,
    /// One per set of locked constraints; shared by clones (it depends only on the inertias).
    solves: std::sync::Arc<[Option<Solve>]>,
    // --- state ---
    /// Steps taken: the time is steps × h, never a sum of steps (events must fall on the same
    /// instant whatever the step).
    steps: u64,
    omega: Vector,
    twist_rad: f64,
    hyd: [Hydraulics; 5],
    mode: [Mode; 5],
    /// Direction of an incipient slip (used when the slip is exactly zero).
    dir: [f64; 5],
    owc_locked: bool,
    engine: Engine,
    // --- last step ---
    accel: Vector,
    torque_nm: [f64; SLOTS],
    engine_torque_nm: f64,
    pump_torque_nm: f64,
    turbine_torque_nm: f64,
    halfshaft_nm: f64,
    energy: Energy,
}

fn mask_of(locked: impl IntoIterator<Item = usize>) -> usize {
    locked.into_iter().fold(0, |m, k| m | (1 << k))
}

impl Plant {
    /// A plant at rest: engine idling at its governor speed, gearbox and car stopped, every
    /// element exhausted.
    pub fn new(p: PlantParams) -> Plant {
        let gs = GearSet::new(p.driveline.teeth);
        let wheel_side =
            p.vehicle.mass_kg * p.vehicle.wheel_radius_m.powi(2) + p.vehicle.wheel_inertia_kgm2;
        let m = mass_matrix(&gs, &p.driveline, p.engine.inertia_kgm2, wheel_side);
        let rows = [
            gs.slip_row(Element::C1),
            gs.slip_row(Element::C2),
            gs.slip_row(Element::C3),
            gs.slip_row(Element::B1),
            gs.slip_row(Element::B2),
            gs.owc_row(),
        ];
        let m_inv = m.try_inverse().unwrap_or_else(Matrix::zeros);
        let solves = (0..1usize << SLOTS)
            .map(|mask| Self::precompute(&rows, &m_inv, mask))
            .collect();
        let hc =
            core::array::from_fn(|k| HydraulicConsts::new(&p.elements[k], &p.hydraulics, p.step_s));
        // This element's own μ is the lining's times its factor: fold the factor in here.
        let geometry =
            core::array::from_fn(|k| p.elements[k].geometry_nm_per_bar() * p.elements[k].mu_factor);
        let mut omega = Vector::zeros();
        omega[ENGINE] = p.engine.idle_rpm / RPM_PER_RAD_S;
        Plant {
            conv: Converter::new(&p.converter),
            gs,
            hc,
            geometry,
            rows,
            m,
            solves,
            steps: 0,
            omega,
            twist_rad: 0.0,
            hyd: [Hydraulics::empty(); 5],
            mode: [Mode::Open; 5],
            dir: [1.0; 5],
            owc_locked: false,
            engine: Engine::new(),
            accel: Vector::zeros(),
            torque_nm: [0.0; SLOTS],
            engine_torque_nm: 0.0,
            pump_torque_nm: 0.0,
            turbine_torque_nm: 0.0,
            halfshaft_nm: 0.0,
            energy: Energy::default(),
            p,
        }
    }

    fn precompute(rows: &[Row; SLOTS], m_inv: &Matrix, mask: usize) -> Option<Solve> {
        let slots: Vec<usize> = (0..SLOTS).filter(|k| mask & (1 << k) != 0).collect();
        if slots.is_empty() {
            return Some(Solve {
                q: *m_inv,
                lambda: SMatrix::zeros(),
                proj: Matrix::zeros(),
            });
        }
        let n = slots.len();
        let mut g = DMatrix::<f64>::zeros(n, 5);
        for (i, &k) in slots.iter().enumerate() {
            for j in 0..5 {
                g[(i, j)] = rows[k][j];
            }
        }
        let mi = DMatrix::from_column_slice(5, 5, m_inv.as_slice());
        let a = &g * &mi * g.transpose();
        // Dependent constraints (more than the gearbox's three degrees of freedom, or B2 with
        // the one-way clutch) have no unique reactions: the solver avoids these sets.
        let sv = a.clone().svd(false, false).singular_values;
        let (smax, smin) = (sv.max(), sv.min());
        if smin <= 1e-9 * smax.max(1e-300) {
            return None;
        }
        let a_inv = a.try_inverse()?;
        let w = &a_inv * &g * &mi; // n×5
        let proj_d = &mi * g.transpose() * &a_inv * &g;
        let q_d = &mi - &proj_d * &mi;
        let mut lambda = SMatrix::<f64, SLOTS, 5>::zeros();
        for (i, &k) in slots.iter().enumerate() {
            for j in 0..5 {
                lambda[(k, j)] = w[(i, j)];
            }
        }
        Some(Solve {
            q: Matrix::from_iterator(q_d.iter().copied()),
            lambda,
            proj: Matrix::from_iterator(proj_d.iter().copied()),
        })
    }

    /// A plant rolling at `speed_m_s` in `gear` with its elements applied at `pressure_bar`,
    /// the engine at the speed where converter and engine torque balance at `throttle_pct`,
    /// and the half-shaft wound up by the road load: a start without transients to settle.
    pub fn rolling(
        p: PlantParams,
        gear: Gear,
        speed_m_s: f64,
        throttle_pct: f64,
        pressure_bar: f64,
    ) -> Plant {
        let mut plant = Plant::new(p);
        let v = &plant.p.vehicle;
        let d = &plant.p.driveline;
        let w_wheel = speed_m_s / v.wheel_radius_m;
        let ring = w_wheel * d.final_drive;
        let (turbine, carrier) = plant.gs.speeds_in_gear(gear, ring).unwrap_or((0.0, 0.0));
        plant.omega[WHEEL] = w_wheel;
        plant.omega[RING] = ring;
        plant.omega[TURBINE] = turbine;
        plant.omega[CARRIER] = carrier;
        plant.twist_rad = plant.road_load_nm(w_wheel) / d.halfshaft_stiffness_nm_per_rad;
        for e in gear.elements() {
            let k = e.index();
            plant.hyd[k] = Hydraulics::applied(&plant.hc[k], pressure_bar);
            plant.mode[k] = Mode::Locked;
        }
        plant.owc_locked = gear == Gear::D1;
        // Engine speed where pump torque equals engine torque (bisection; monotone in n_e).
        let (lo, hi) = (turbine.max(0.0), 6500.0 / RPM_PER_RAD_S);
        let balance = |pl: &Plant, we: f64| {
            let mut e = Engine::new();
            let te = e.torque(&pl.p.engine, throttle_pct, we * RPM_PER_RAD_S, 0.0, 0.0);
            te - pl.conv.torques(we, turbine).0
        };
        let (mut a, mut b) = (lo, hi);
        if balance(&plant, a) > 0.0 {
            for _ in 0..60 {
                let mid = 0.5 * (a + b);
                if balance(&plant, mid) > 0.0 {
                    a = mid;
                } else {
                    b = mid;
                }
            }
            plant.omega[ENGINE] = 0.5 * (a + b);
        } else {
            plant.omega[ENGINE] = lo.max(plant.p.engine.idle_rpm / RPM_PER_RAD_S);
        }
        // Report the engine's torque at that point before the first step (a zero here would tell
        // the controller the car is coasting).
        let rpm = plant.omega[ENGINE] * RPM_PER_RAD_S;
        plant.engine_torque_nm = Engine::new().torque(&plant.p.engine, throttle_pct, rpm, 0.0, 0.0);
        // Start as the accelerating car runs, not as a car at rest: the half-shafts wound up so
        // that both their ends accelerate alike, and the engine at the speed where it keeps its
        // speed ratio to the turbine. Both unknowns enter the accelerations smoothly; a few
        // Newton steps on trial steps of the plant find them, so no shuffle starts.
        let inputs = PlantInputs {
            throttle_pct,
            pressure_bar: core::array::from_fn(|k| {
                if gear.elements().iter().any(|e| e.index() == k) {
                    pressure_bar
                } else {
                    0.0
                }
            }),
            ..PlantInputs::default()
        };
        let residual = |pl: &Plant, x: [f64; 2]| -> [f64; 2] {
            let mut probe = pl.clone();
            probe.omega[ENGINE] = x[0];
            probe.twist_rad = x[1];
            let w0 = probe.omega;
            probe.step(&inputs);
            let a = (probe.omega - w0) / probe.p.step_s;
            let fd = probe.p.driveline.final_drive;
            let ratio = if w0[TURBINE] > 1.0 {
                w0[ENGINE] / w0[TURBINE]
            } else {
                0.0
            };
            [a[RING] / fd - a[WHEEL], a[ENGINE] - ratio * a[TURBINE]]
        };
        if plant.omega[TURBINE] > 1.0 {
            let mut x = [plant.omega[ENGINE], plant.twist_rad];
            let steps = [1e-2, 1e-4];
            for _ in 0..4 {
                let r = residual(&plant, x);
                let mut j = [[0.0; 2]; 2];
                for (k, dx) in steps.iter().enumerate() {
                    let mut y = x;
                    y[k] += dx;
                    let ry = residual(&plant, y);
                    for i in 0..2 {
                        j[i][k] = (ry[i] - r[i]) / dx;
                    }
                }
                let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
                if det.abs() < 1e-12 {
                    break;
                }
                x[0] -= (j[1][1] * r[0] - j[0][1] * r[1]) / det;
                x[1] -= (-j[1][0] * r[0] + j[0][0] * r[1]) / det;
            }
            if x.iter().all(|v| v.is_finite()) && x[0] >= plant.omega[TURBINE] {
                plant.omega[ENGINE] = x[0];
                plant.twist_rad = x[1];
                let rpm = x[0] * RPM_PER_RAD_S;
                plant.engine_torque_nm =
                    Engine::new().torque(&plant.p.engine, throttle_pct, rpm, 0.0, 0.0);
            }
        }
        plant
    }

    /// A valve fault on element `e` (or its repair): a spool stuck at a pressure (0: stuck
    /// exhausted), and a lag `lag_scale` times the healthy one.
    pub fn set_valve_fault(&mut self, e: Element, stuck_bar: Option<f64>, lag_scale: f64) {
        let k = e.index();
        let healthy = HydraulicConsts::new(&self.p.elements[k], &self.p.hydraulics, self.p.step_s);
        let mut c = healthy.with_valve_lag_scale(healthy.valve_lag_s, lag_scale);
        c.stuck_bar = stuck_bar;
        c.supply_bar = self.hc[k].supply_bar;
        self.hc[k] = c;
    }

    /// The line pressure every valve can draw on (bar; infinite: the pump keeps up).
    pub fn set_supply_bar(&mut self, bar: f64) {
        for c in &mut self.hc {
            c.supply_bar = bar;
        }
    }

    pub fn params(&self) -> &PlantParams {
        &self.p
    }

    pub fn gear_set(&self) -> &GearSet {
        &self.gs
    }

    /// Road load at the wheels (N·m) at a wheel speed: rolling resistance, drag and grade.
    fn road_load_nm(&self, w_wheel: f64) -> f64 {
        let v = &self.p.vehicle;
        let speed = w_wheel * v.wheel_radius_m;
        let roll = v.rolling_resistance * v.mass_kg * G * (w_wheel / STANDSTILL_RAD_S).tanh();
        let aero = 0.5 * v.air_density_kg_m3 * v.drag_area_m2 * speed * speed.abs();
        let grade = v.mass_kg * G * v.grade / (1.0 + v.grade * v.grade).sqrt();
        (roll + aero + grade) * v.wheel_radius_m
    }

    fn locked_mask(&self) -> usize {
        let mut mask = mask_of((0..5).filter(|&k| self.mode[k] == Mode::Locked));
        if self.owc_locked {
            mask |= 1 << OWC;
        }
        mask
    }

    /// Drops constraints until the set has unique reactions: the one-way clutch first, then the
    /// weakest element.
    fn valid_mask(&self, mut mask: usize, capacity: &[f64; 5]) -> usize {
        for _ in 0..SLOTS {
            if self.solves[mask].is_some() {
                return mask;
            }
            if mask & (1 << OWC) != 0 {
                mask &= !(1 << OWC);
                continue;
            }
            let weakest = (0..5)
                .filter(|k| mask & (1 << k) != 0)
                .min_by(|a, b| capacity[*a].total_cmp(&capacity[*b]));
            match weakest {
                Some(k) => mask &= !(1 << k),
                None => break,
            }
        }
        mask
    }

    /// Advances one fixed step.
    pub fn step(&mut self, inp: &PlantInputs) {
        let h = self.p.step_s;
        let w = self.omega;
        // 1. Hydraulics and capacities (per unit μ): the mechanics of this step see the mean of
        // the capacity at its start and its end, so that a release or a lock falls inside the
        // step where it belongs, not at one of its ends.
        let mut clamp_nm = [0.0; 5];
        for k in 0..5 {
            let before = self.hyd[k].clamping_bar(&self.hc[k]);
            self.hyd[k].step(&self.hc[k], inp.pressure_bar[k]);
            let after = self.hyd[k].clamping_bar(&self.hc[k]);
            clamp_nm[k] = self.geometry[k] * 0.5 * (before + after);
        }
        let fr = self.p.friction;
        let static_nm: [f64; 5] = core::array::from_fn(|k| mu_static(&fr) * clamp_nm[k]);
        // 2. External forces.
        let rpm = w[ENGINE] * RPM_PER_RAD_S;
        let te = self.engine.torque(
            &self.p.engine,
            inp.throttle_pct,
            rpm,
            inp.torque_reduction_nm,
            h,
        );
        let (tp, tt) = self.conv.torques(w[ENGINE], w[TURBINE]);
        let d = self.p.driveline;
        let rel = w[RING] / d.final_drive - w[WHEEL];
        let ths = d.halfshaft_stiffness_nm_per_rad * self.twist_rad
            + d.halfshaft_damping_nm_s_per_rad * rel;
        let road = self.road_load_nm(w[WHEEL]);
        let brake = inp.brake.clamp(0.0, 1.0)
            * self.p.vehicle.brake_max_nm
            * (w[WHEEL] / STANDSTILL_RAD_S).tanh();
        let spin = d.spin_loss_nm_per_rad_s * w[TURBINE];
        let mut f = Vector::zeros();
        f[ENGINE] = te - tp;
        f[TURBINE] = tt - spin;
        f[RING] = -ths / d.final_drive;
        f[WHEEL] = ths - road - brake;
        let slip0: [f64; SLOTS] = core::array::from_fn(|k| (self.rows[k] * w)[0]);
        let mut kinetic = [0.0; 5];
        let mut mask = self.locked_mask();
        for k in 0..5 {
            if mask & (1 << k) == 0 {
                if clamp_nm[k] > 0.0 {
                    let s = slip0[k];
                    let sign = if s.abs() > 1e-9 {
                        s.signum()
                    } else {
                        self.dir[k]
                    };
                    kinetic[k] = mu_kinetic(&fr, s) * clamp_nm[k] * sign;
                    f -= self.rows[k].transpose() * kinetic[k];
                    self.mode[k] = Mode::Slipping;
                } else {
                    self.mode[k] = Mode::Open;
                }
            }
        }
        // 3. Constrained accelerations; release what cannot hold.
        mask = self.valid_mask(mask, &static_nm);
        let mut lam = [0.0; SLOTS];
        for _ in 0..=SLOTS {
            let Some(s) = self.solves[mask] else { break };
            let l = -(s.lambda * f);
            let mut worst: Option<(usize, f64)> = None;
            for k in 0..SLOTS {
                if mask & (1 << k) == 0 {
                    continue;
                }
                lam[k] = l[k];
                let over = if k == OWC {
                    // The one-way clutch only pushes the carrier forward.
                    if l[k] < 0.0 {
                        f64::INFINITY
                    } else {
                        0.0
                    }
                } else if l[k].abs() > static_nm[k] {
                    l[k].abs() / static_nm[k].max(1e-12)
                } else {
                    0.0
                };
                if over > 0.0 && worst.is_none_or(|(_, o)| over > o) {
                    worst = Some((k, over));
                }
            }
            let Some((k, _)) = worst else { break };
            mask &= !(1 << k);
            lam[k] = 0.0;
            if k == OWC {
                self.owc_locked = false;
            } else {
                // Break away: slip starts in the direction that keeps the torque's sign.
                self.dir[k] = if l[k] > 0.0 { -1.0 } else { 1.0 };
                kinetic[k] = mu_kinetic(&fr, 0.0) * clamp_nm[k] * self.dir[k];
                f -= self.rows[k].transpose() * kinetic[k];
                self.mode[k] = if clamp_nm[k] > 0.0 {
                    Mode::Slipping
                } else {
                    Mode::Open
                };
            }
        }
        let q = self.solves[mask].map_or(Matrix::zeros(), |s| s.q);
        let acc = q * f;
        // 4. Integrate. A slip that crosses zero inside the step locks its element at the
        // crossing, not at the step's end: the step runs to that instant, the element locks,
        // and the rest of the step runs with it locked (event location to first order).
        let w_end = w + acc * h;
        let mut new_locks = 0usize;
        // Where in the step each slip crosses zero (fraction of the step).
        let mut crossing = [1.0f64; SLOTS];
        for k in 0..5 {
            if mask & (1 << k) != 0 || clamp_nm[k] <= 0.0 {
                continue;
            }
            let s0 = if slip0[k].abs() > 1e-9 {
                slip0[k]
            } else {
                self.dir[k] * 1e-9
            };
            let s1 = (self.rows[k] * w_end)[0];
            if s0 * s1 <= 0.0 {
                new_locks |= 1 << k;
                crossing[k] = s0 / (s0 - s1);
            }
        }
        if mask & (1 << OWC) == 0 && w_end[CARRIER] < 0.0 && w[CARRIER] >= -1e-9 {
            new_locks |= 1 << OWC;
            let (c0, c1) = (w[CARRIER].max(0.0), w_end[CARRIER]);
            crossing[OWC] = c0 / (c0 - c1);
        }
        let target = if new_locks != 0 {
            let t = self.valid_mask(mask | new_locks, &static_nm);
            Some(t).filter(|t| t & !mask != 0 && self.solves[*t].is_some())
        } else {
            None
        };
        // The step runs to the first crossing of an element that does lock.
        let theta = target
            .map_or(1.0, |t| {
                (0..SLOTS)
                    .filter(|k| t & !mask & (1 << k) != 0)
                    .map(|k| crossing[k])
                    .fold(1.0, f64::min)
            })
            .clamp(0.0, 1.0);
        let w1 = match target {
            None => {
                self.advance_twist_and_book(
                    &w,
                    &w_end,
                    h,
                    &kinetic,
                    [te, tp, tt, spin, road, brake, rel],
                );
                w_end
            }
            Some(target) => {
                let added = target & !mask;
                let mut wa = w + acc * (theta * h);
                self.advance_twist_and_book(
                    &w,
                    &wa,
                    theta * h,
                    &kinetic,
                    [te, tp, tt, spin, road, brake, rel],
                );
                let solve = self.solves[target].unwrap_or_else(|| unreachable!("checked above"));
                let before = 0.5 * (wa.transpose() * self.m * wa)[0];
                wa -= solve.proj * wa;
                let after = 0.5 * (wa.transpose() * self.m * wa)[0];
                let loss = (before - after).max(0.0);
                let n = added.count_ones() as f64;
                // The rest of the step: the newly locked elements hold by reaction.
                let mut f2 = f;
                let mut kinetic2 = kinetic;
                for k in 0..SLOTS {
                    if added & (1 << k) == 0 {
                        continue;
                    }
                    if k == OWC {
                        self.owc_locked = true;
                        self.energy.owc_j += loss / n;
                    } else {
                        self.mode[k] = Mode::Locked;
                        self.energy.friction_j[k] += loss / n;
                        f2 += self.rows[k].transpose() * kinetic[k];
                        kinetic2[k] = 0.0;
                    }
                }
                let acc2 = solve.q * f2;
                let l2 = -(solve.lambda * f2);
                for k in 0..SLOTS {
                    if target & (1 << k) != 0 {
                        lam[k] = l2[k];
                    }
                }
                let wb = wa + acc2 * ((1.0 - theta) * h);
                self.advance_twist_and_book(
                    &wa,
                    &wb,
                    (1.0 - theta) * h,
                    &kinetic2,
                    [te, tp, tt, spin, road, brake, rel],
                );
                kinetic = kinetic2;
                mask = target;
                wb
            }
        };
        let acc = (w1 - w) / h;
        for k in 0..5 {
            self.torque_nm[k] = if mask & (1 << k) != 0 {
                lam[k].abs()
            } else {
                kinetic[k].abs()
            };
            if mask & (1 << k) == 0 && self.mode[k] == Mode::Locked {
                self.mode[k] = if clamp_nm[k] > 0.0 {
                    Mode::Slipping
                } else {
                    Mode::Open
                };
            }
        }
        self.torque_nm[OWC] = if self.owc_locked { lam[OWC].abs() } else { 0.0 };
        self.omega = w1;
        self.accel = acc;
        self.engine_torque_nm = te;
        self.pump_torque_nm = tp;
        self.turbine_torque_nm = tt;
        self.halfshaft_nm = ths;
        self.steps += 1;
    }

    /// Advances the half-shaft twist over `dt` (with the end speeds: semi-implicit) and books
    /// this part of the step's energy at its mid speeds. `loads` are the step's torques:
    /// engine, pump, turbine, spin loss, road, brake, and the half-shaft's relative speed at the
    /// step's start (its damping force).
    fn advance_twist_and_book(
        &mut self,
        from: &Vector,
        to: &Vector,
        dt: f64,
        kinetic: &[f64; 5],
        loads: [f64; 7],
    ) {
        let [te, tp, tt, spin, road, brake, rel] = loads;
        let d = self.p.driveline;
        let mid = (from + to) * 0.5;
        let rel_end = to[RING] / d.final_drive - to[WHEEL];
        let rel_mid = mid[RING] / d.final_drive - mid[WHEEL];
        self.twist_rad += rel_end * dt;
        let en = &mut self.energy;
        en.engine_j += te * mid[ENGINE] * dt;
        en.converter_loss_j += (tp * mid[ENGINE] - tt * mid[TURBINE]) * dt;
        en.spin_loss_j += spin * mid[TURBINE] * dt;
        en.road_load_j += road * mid[WHEEL] * dt;
        en.brake_j += brake * mid[WHEEL] * dt;
        en.halfshaft_damping_j += d.halfshaft_damping_nm_s_per_rad * rel * rel_mid * dt;
        for k in 0..5 {
            en.friction_j[k] += kinetic[k] * (self.rows[k] * mid)[0] * dt;
        }
    }

    // --- observations ---

    pub fn time_s(&self) -> f64 {
        self.steps as f64 * self.p.step_s
    }
    pub fn engine_rpm(&self) -> f64 {
        self.omega[ENGINE] * RPM_PER_RAD_S
    }
    pub fn turbine_rpm(&self) -> f64 {
        self.omega[TURBINE] * RPM_PER_RAD_S
    }
    /// Output shaft (Ravigneaux ring) speed.
    pub fn output_rpm(&self) -> f64 {
        self.omega[RING] * RPM_PER_RAD_S
    }
    pub fn wheel_rpm(&self) -> f64 {
        self.omega[WHEEL] * RPM_PER_RAD_S
    }
    pub fn carrier_rpm(&self) -> f64 {
        self.omega[CARRIER] * RPM_PER_RAD_S
    }
    pub fn vehicle_speed_m_s(&self) -> f64 {
        self.omega[WHEEL] * self.p.vehicle.wheel_radius_m
    }
    /// Longitudinal acceleration of the last step (m/s²).
    pub fn vehicle_accel_m_s2(&self) -> f64 {
        self.accel[WHEEL] * self.p.vehicle.wheel_radius_m
    }
    /// Net engine torque of the last step (N·m).
    pub fn engine_torque_nm(&self) -> f64 {
        self.engine_torque_nm
    }
    pub fn turbine_torque_nm(&self) -> f64 {
        self.turbine_torque_nm
    }
    pub fn pump_torque_nm(&self) -> f64 {
        self.pump_torque_nm
    }
    /// Torque in the half-shafts (N·m, at the wheels): the output torque the car feels.
    pub fn halfshaft_torque_nm(&self) -> f64 {
        self.halfshaft_nm
    }
    /// Output-shaft torque (N·m): the half-shaft torque divided by the final drive.
    pub fn output_torque_nm(&self) -> f64 {
        self.halfshaft_nm / self.p.driveline.final_drive
    }
    pub fn owc_locked(&self) -> bool {
        self.owc_locked
    }
    pub fn owc_torque_nm(&self) -> f64 {
        self.torque_nm[OWC]
    }
    pub fn element(&self, e: Element) -> ElementState {
        let k = e.index();
        let (h, c) = (&self.hyd[k], &self.hc[k]);
        ElementState {
            mode: self.mode[k],
            torque_nm: self.torque_nm[k],
            slip_rpm: (self.rows[k] * self.omega)[0] * RPM_PER_RAD_S,
            valve_bar: h.valve_bar,
            chamber_bar: h.chamber_bar,
            fill_fraction: h.fill_fraction(c),
            stroked: h.stroked(c),
        }
    }
    pub fn energy(&self) -> &Energy {
        &self.energy
    }
    /// Kinetic energy of every inertia plus the half-shaft's potential energy (J).
    pub fn stored_energy_j(&self) -> f64 {
        let ke = 0.5 * (self.omega.transpose() * self.m * self.omega)[0];
        ke + 0.5 * self.p.driveline.halfshaft_stiffness_nm_per_rad * self.twist_rad * self.twist_rad
    }
    /// Speeds as the solver sees them, for tests.
    pub fn speeds_rad_s(&self) -> [f64; 5] {
        [
            self.omega[0],
            self.omega[1],
            self.omega[2],
            self.omega[3],
            self.omega[4],
        ]
    }
}
