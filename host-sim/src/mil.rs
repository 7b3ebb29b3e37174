//! Model-in-the-loop: the firmware's controller (compiled for the host) closes the loop with
//! the plant through the sensor layer.
//!
//! The plant steps at its fixed step (1 ms by default, any whole fraction of the controller's
//! period); the controller runs every `period_ms` on what the sensors show it, and its outputs
//! are held between ticks (sample-and-hold), as on the TCU. Every plant step is logged.

use calibration_map::image::{ADAPT_REGION_SIZE, ERASED};
use calibration_map::{Calibration, Element, Gear};
use firmware::adaptation::{AdaptSource, Learned, Observation, Step};
use firmware::{CalSource, Controller, Fallback, Phase, ShiftInfo, Timeout};

use crate::faults::Injector;
use crate::plant::friction::Mode;
use crate::plant::params::PlantParams;
use crate::plant::{Plant, PlantInputs};
use crate::scenario::Scenario;
use crate::sensors::{Driver, Sensors};

/// One logged plant step: what the paper's Fig. 15 shows and what evaluation needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub t_s: f64,
    pub throttle_pct: f64,
    pub engine_rpm: f64,
    pub turbine_rpm: f64,
    pub output_rpm: f64,
    /// Output-shaft speed the wheels alone would give (wheel speed × final drive): it differs
    /// from `output_rpm` by the wind-up rate of the half-shafts.
    pub wheel_output_rpm: f64,
    pub vehicle_speed_m_s: f64,
    pub accel_m_s2: f64,
    pub engine_torque_nm: f64,
    pub output_torque_nm: f64,
    /// Commanded pressure per element (bar).
    pub cmd_bar: [f64; 5],
    /// Chamber pressure per element (bar).
    pub chamber_bar: [f64; 5],
    /// Transmitted torque per element (N·m).
    pub torque_nm: [f64; 5],
    pub slip_rpm: [f64; 5],
    pub mode: [Mode; 5],
    /// Whether each element's piston has taken up its clearance (at the kiss point or beyond).
    pub stroked: [bool; 5],
    /// Whether the one-way clutch holds the Ravigneaux carrier (D1's reaction; D1D2's
    /// off-going).
    pub owc_locked: bool,
    /// Sliding work of all elements so far (J).
    pub friction_j: f64,
    pub gear: Gear,
    pub target_gear: Gear,
    pub phase: Phase,
    pub shift: Option<ShiftInfo>,
    pub timeout: Option<Timeout>,
    pub fallback: Fallback,
    pub torque_reduction_nm: f64,
}

/// A fault the controller recorded, as a run reports it.
pub type FaultRecord = firmware::diagnosis::FaultRecord;

impl Adaptation {
    /// A run whose controller was elsewhere (on the target): it started on erased flash, and
    /// what it learned was not reported.
    pub fn unreported() -> Adaptation {
        Adaptation {
            source: AdaptSource::Zero(firmware::adaptation::AdaptReset::Erased),
            steps: Vec::new(),
            learned: Learned::ZERO,
            region: vec![ERASED; ADAPT_REGION_SIZE],
            written: false,
        }
    }
}

/// A whole run.
#[derive(Clone, Debug)]
pub struct Run {
    pub samples: Vec<Sample>,
    pub cal_source: CalSource,
    pub period_ms: u32,
    /// The controller's fault memory at the end of the run.
    pub faults: Vec<FaultRecord>,
    pub adaptation: Adaptation,
}

/// What the controller learned in a run (one drive cycle).
#[derive(Clone, Debug)]
pub struct Adaptation {
    /// Where the offsets came from at start-up.
    pub source: AdaptSource,
    /// Every power-on upshift the monitor judged: when it ended (s), what was measured, what
    /// was learned.
    pub steps: Vec<(f64, Observation, Step)>,
    /// The offsets at the end.
    pub learned: Learned,
    /// The adaptation region after the drive cycle: rewritten if anything was learned, else
    /// as it was at start-up.
    pub region: Vec<u8>,
    /// Whether the controller rewrote it.
    pub written: bool,
}

/// The closed loop at one instant: plant, controller, sensors. Cloneable, so that a settled
/// state can be reused by many runs.
#[derive(Clone, Debug)]
pub struct Loop {
    pub plant: Plant,
    pub controller: Controller,
    pub sensors: Sensors,
    outputs: Option<firmware::Outputs>,
    step: u64,
    /// Plant steps per controller tick.
    steps_per_tick: u64,
    /// The controller's inputs, on the plant steps where the controller ticked.
    pub tick_inputs: Option<firmware::Inputs>,
    /// The scenario's faults.
    injector: Injector,
    /// The driver's inputs from elsewhere (a calibration tool over XCP) instead of the
    /// scenario's.
    pub driver_override: Option<crate::scenario::DriverState>,
}

impl Loop {
    /// The loop at the start of a scenario.
    pub fn new(
        scenario: &Scenario,
        cal: Calibration,
        source: CalSource,
        base: &PlantParams,
    ) -> Loop {
        let params = scenario.plant_params(base);
        let start = scenario.start_gear();
        let plant = if start == Gear::N {
            Plant::new(params)
        } else {
            let line = f64::from(cal.element(Element::C1).max_pressure_bar);
            Plant::rolling(
                params,
                start,
                scenario.start.speed_kph / 3.6,
                scenario.start.throttle_pct,
                line,
            )
        };
        let mut controller = Controller::new(cal, source, scenario.period_ms);
        if start != Gear::N {
            controller.assume_engaged(start);
        }
        let sensors = Sensors::new(plant.params().sensors, &plant);
        // A step that does not divide the period (the checked paths refuse it) ticks the
        // controller on the nearest whole number of steps, never on every step.
        let steps_per_tick = steps_per_tick(controller.period_ms(), plant.params().step_s)
            .unwrap_or_else(|| {
                let n = f64::from(controller.period_ms()) * 1e-3 / plant.params().step_s;
                if n.is_finite() {
                    n.round().max(1.0) as u64
                } else {
                    1
                }
            });
        Loop {
            plant,
            controller,
            sensors,
            outputs: None,
            step: 0,
            steps_per_tick,
            tick_inputs: None,
            // The callers check a scenario before they run it (`Scenario::check`, which checks
            // its faults); of one that was not checked, only the faults that check are run.
            injector: Injector::new(
                scenario
                    .faults
                    .iter()
                    .filter_map(|f| f.check(scenario.duration_s).ok())
                    .collect(),
            ),
            driver_override: None,
        }
    }

    /// Replaces the controller's calibration, keeping the engaged gear (for batch runs from a
    /// settled state). Only valid while no shift is under way.
    pub fn with_calibration(&self, cal: Calibration, scenario: &Scenario) -> Loop {
        self.with_calibration_and_adaptation(cal, scenario, None)
    }

    /// As [`Loop::with_calibration`], the controller starting on an adaptation region (what it
    /// learned in earlier drive cycles).
    pub fn with_calibration_and_adaptation(
        &self,
        cal: Calibration,
        scenario: &Scenario,
        region: Option<&[u8]>,
    ) -> Loop {
        let mut l = self.clone();
        let gear = self.outputs.map_or(scenario.start_gear(), |o| o.gear);
        l.controller = Controller::new(cal, CalSource::Flash, scenario.period_ms);
        if let Some(r) = region {
            l.controller.load_adaptation(r);
        }
        l.controller.assume_engaged(gear);
        // The car has been driving: the readings the settling controller kept.
        l.controller.carry_speed_history(&self.controller);
        l.outputs = None;
        l
    }

    /// Time of the plant (s).
    pub fn time_s(&self) -> f64 {
        self.plant.time_s()
    }

    /// One plant step (and a controller tick when one is due); returns the sample.
    pub fn step(&mut self, scenario: &Scenario) -> Sample {
        match self.step_inner::<std::convert::Infallible>(scenario, None) {
            Ok(s) => s,
            Err(e) => match e {},
        }
    }

    /// One plant step with the controller elsewhere (`tick` runs one controller tick: on the
    /// target, over the processor-in-the-loop link); an error of `tick` ends the step.
    pub fn step_with<E>(
        &mut self,
        scenario: &Scenario,
        tick: &mut dyn FnMut(&firmware::Inputs) -> Result<firmware::Outputs, E>,
    ) -> Result<Sample, E> {
        self.step_inner(scenario, Some(tick))
    }

    #[allow(clippy::type_complexity)]
    fn step_inner<E>(
        &mut self,
        scenario: &Scenario,
        mut tick: Option<&mut dyn FnMut(&firmware::Inputs) -> Result<firmware::Outputs, E>>,
    ) -> Result<Sample, E> {
        let t = self.plant.time_s();
        // Events take effect on the step that begins at their time, to within half a step.
        let d = self
            .driver_override
            .unwrap_or_else(|| scenario.driver_at(t + 0.5 * self.plant.params().step_s));
        let faulty = !self.injector.is_empty();
        if faulty {
            self.injector.plant(&mut self.plant, t);
        }
        if self.step.is_multiple_of(self.steps_per_tick) || self.outputs.is_none() {
            let driver = Driver {
                throttle_pct: d.throttle_pct,
                brake: d.brake,
                selector: d.selector,
                gear_request: d.gear_request,
            };
            let mut inputs = self.sensors.read(&self.plant, &driver);
            if faulty {
                self.injector.corrupt(&mut inputs, t);
            }
            self.outputs = Some(match tick.as_mut() {
                Some(remote) => remote(&inputs)?,
                None => self.controller.step(&inputs),
            });
            self.tick_inputs = Some(inputs);
        } else {
            self.tick_inputs = None;
        }
        self.step += 1;
        let o = match self.outputs {
            Some(o) => o,
            None => unreachable!("set above"),
        };
        let cmd = o.pressure_bar.map(f64::from);
        self.plant.step(&PlantInputs {
            throttle_pct: d.throttle_pct,
            brake: d.brake,
            pressure_bar: cmd,
            torque_reduction_nm: self.sensors.requested_reduction_nm(),
        });
        if faulty {
            let lost = self.injector.frames_lost(self.plant.time_s());
            self.sensors.set_engine_frames_lost(lost);
        }
        self.sensors
            .observe(&self.plant, f64::from(o.torque_reduction_nm));
        let p = &self.plant;
        let el = Element::ALL.map(|e| p.element(e));
        Ok(Sample {
            t_s: p.time_s(),
            throttle_pct: d.throttle_pct,
            engine_rpm: p.engine_rpm(),
            turbine_rpm: p.turbine_rpm(),
            output_rpm: p.output_rpm(),
            wheel_output_rpm: p.wheel_rpm() * p.params().driveline.final_drive,
            vehicle_speed_m_s: p.vehicle_speed_m_s(),
            accel_m_s2: p.vehicle_accel_m_s2(),
            engine_torque_nm: p.engine_torque_nm(),
            output_torque_nm: p.output_torque_nm(),
            cmd_bar: cmd,
            chamber_bar: el.map(|s| s.chamber_bar),
            torque_nm: el.map(|s| s.torque_nm),
            slip_rpm: el.map(|s| s.slip_rpm),
            mode: el.map(|s| s.mode),
            stroked: el.map(|s| s.stroked),
            owc_locked: p.owc_locked(),
            friction_j: p.energy().friction_j.iter().sum::<f64>() + p.energy().owc_j,
            gear: o.gear,
            target_gear: o.target_gear,
            phase: o.phase,
            shift: o.shift,
            timeout: o.timeout,
            fallback: o.fallback,
            torque_reduction_nm: f64::from(o.torque_reduction_nm),
        })
    }

    /// Runs until `until_s`, appending samples.
    pub fn run_until(&mut self, scenario: &Scenario, until_s: f64, out: &mut Vec<Sample>) {
        let h = self.plant.params().step_s;
        while self.plant.time_s() + 0.5 * h < until_s {
            out.push(self.step(scenario));
        }
    }

    /// Runs without logging until `until_s`.
    pub fn advance(&mut self, scenario: &Scenario, until_s: f64) {
        let h = self.plant.params().step_s;
        while self.plant.time_s() + 0.5 * h < until_s {
            self.step(scenario);
        }
    }
}

/// Plant steps per controller tick, if the plant's step divides the period into whole steps
/// (to a millionth).
pub fn steps_per_tick(period_ms: u32, step_s: f64) -> Option<u64> {
    let n = f64::from(period_ms) * 1e-3 / step_s;
    let k = n.round();
    (step_s > 0.0 && k >= 1.0 && (n - k).abs() < 1e-6 * k).then_some(k as u64)
}

/// Runs a whole scenario from its start.
pub fn run(scenario: &Scenario, cal: Calibration, source: CalSource, base: &PlantParams) -> Run {
    run_adapted(scenario, cal, source, base, None)
}

/// [`run`] with the controller starting on an adaptation region (`None`: erased flash); the
/// drive cycle ends with the region written back if anything was learned.
pub fn run_adapted(
    scenario: &Scenario,
    cal: Calibration,
    source: CalSource,
    base: &PlantParams,
    region: Option<&[u8]>,
) -> Run {
    let mut l = Loop::new(scenario, cal, source, base);
    let start = region.map_or_else(|| vec![ERASED; ADAPT_REGION_SIZE], <[u8]>::to_vec);
    let adapt_source = l.controller.load_adaptation(&start);
    let steps = (scenario.duration_s / base.step_s).ceil() as usize;
    let mut samples = Vec::with_capacity(steps);
    let mut learned_steps = Vec::new();
    let h = base.step_s;
    let mut seen = l.controller.adaptation_count();
    while l.plant.time_s() + 0.5 * h < scenario.duration_s {
        let s = l.step(scenario);
        if l.controller.adaptation_count() != seen {
            seen = l.controller.adaptation_count();
            if let Some((o, st)) = l.controller.last_adaptation() {
                learned_steps.push((s.t_s, *o, *st));
            }
        }
        samples.push(s);
    }
    let mut out = [ERASED; ADAPT_REGION_SIZE];
    let written = l.controller.write_adaptation(&mut out);
    Run {
        samples,
        cal_source: source,
        period_ms: scenario.period_ms,
        faults: l.controller.fault_memory().records().to_vec(),
        adaptation: Adaptation {
            source: adapt_source,
            steps: learned_steps,
            learned: *l.controller.learned(),
            region: if written { out.to_vec() } else { start },
            written,
        },
    }
}
