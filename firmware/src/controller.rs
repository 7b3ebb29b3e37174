//! The controller: one struct holding all state, stepped once per task tick.

use calibration_map::{Calibration, Element, Gear};

use crate::adaptation::{
    self, AdaptReset, AdaptSource, Learned, Monitor, Observation, Seen, Step, Trims,
};
use crate::diagnosis::{Debounce, FaultMemory, FreezeFrame};
use crate::filter::LowPass;
use crate::io::{CalSource, Fallback, Fault, Inputs, Outputs, Phase, Selector, ShiftKind, Timeout};
use crate::math::{abs, clamp, finite_or, interp};
use crate::schedule;
use crate::shift::{ms, pump_torque_nm, Shift, Tick};

/// Task periods the controller accepts (ms); others are clamped into this range.
pub const PERIOD_MS_MIN: u32 = 1;
pub const PERIOD_MS_MAX: u32 = 50;
/// Output speed below which the vehicle counts as stopped for selector logic (rpm).
const STANDSTILL_OUTPUT_RPM: f32 = 60.0;
/// Output speed below which ratio monitoring is skipped: sensors are coarse there (rpm).
const RATIO_CHECK_MIN_OUTPUT_RPM: f32 = 150.0;
/// Time in a gear before ratio monitoring starts (ms): lets a just-closed shift settle.
const RATIO_CHECK_SETTLE_MS: u32 = 300;
/// Bound on the turbine-torque estimate (N·m): far beyond any engine this controller drives.
const TURBINE_TORQUE_LIMIT_NM: f32 = 3000.0;
/// Limp-home gears in order of preference: D3 drives off and reaches motorway speed; then
/// the gears around it.
pub const LIMP_HOME_PREFERENCE: [Gear; 5] = [Gear::D3, Gear::D4, Gear::D5, Gear::D2, Gear::D6];
/// Oil temperature sensor's range (°C): beyond it the sensor is open or shorted.
const OIL_TEMP_RANGE_DEGC: (f32, f32) = (-40.0, 150.0);
/// Oil temperature used while the sensor is faulty (°C): a warm transmission.
pub const OIL_TEMP_SUBSTITUTE_DEGC: f32 = 80.0;
/// Largest engine torque estimate that can be true (N·m).
const ENGINE_TORQUE_PLAUSIBLE_NM: f32 = 1000.0;
/// A turbine below this share of the slowest engaged ratio's speed is a lost signal.
const TURBINE_LOW_SHARE: f32 = 0.5;
/// Turbine speed the "too low" check needs before it can tell (rpm).
const TURBINE_CHECK_MIN_RPM: f32 = 400.0;
/// Engine torque above which the engine drives the converter (N·m), and the margin by which
/// the turbine may then exceed the engine before the engine speed is implausible (rpm).
const ENGINE_DRIVES_NM: f32 = 30.0;
const ENGINE_BELOW_TURBINE_RPM: f32 = 300.0;
/// Output speed below which the tie-up check is off (rpm): a car stopping in gear.
const TIE_UP_MIN_OUTPUT_RPM: f32 = 200.0;
/// Share of TieUpDecel by which a car slowing with the brake off tells a holding off-going
/// from an empty on-coming when a shift reaches T5 near the old gear (≈ 0.8 m/s²).
const TIE_UP_SLOWING_SHARE: f32 = 0.1;
/// Time constant of the output-speed derivative the tie-up check reads (ms): long enough to
/// average the tone wheel's pitch errors, short against a tie-up.
const OUTPUT_RATE_TC_MS: f32 = 20.0;
/// A speed phase that reached T5 with the turbine still far from the new gear's speed, but
/// closing on it fast enough to get there within this (ms) at its filtered rate, has an
/// on-coming with capacity: the rapid ramp finishes the shift. One that would not get there
/// within it is taken back as an on-coming without capacity. Checked once, at T5: an on-coming
/// that stalls later is the in-gear ratio check's (RatioMismatch).
const T5_CLOSING_MS: f32 = 50.0;

/// The TCU shift controller.
///
/// Build it from a validated calibration ([`Controller::new`]) or straight from the flashed
/// region ([`Controller::from_region`]), then call [`Controller::step`] every task period.
#[derive(Clone, Debug)]
pub struct Controller {
    /// The flashed calibration: never written.
    cal: Calibration,
    /// The calibration the shifts run on: `cal` with the learned offsets for the present oil
    /// band and load cell, taken over only while no shift is under way.
    eff: Calibration,
    source: CalSource,
    st: State,
    ad: Adaptation,
}

/// The learned offsets, where they came from, and the monitor that teaches them.
#[derive(Clone, Debug)]
struct Adaptation {
    learned: Learned,
    source: AdaptSource,
    monitor: Monitor,
    /// Oil band and load-axis position (AdptLoadAxis) `eff` was built for.
    band: usize,
    load: f32,
    /// The Table 2 sets' high-load share (UpLoadAxis) the next or present shift runs on.
    set_load: f32,
    /// Per upshift, its on-coming's learned gain over the element's in `eff`, and its
    /// off-going's release offset.
    trims: Trims,
    /// `eff` is behind `learned`.
    stale: bool,
    /// `learned` differs from the region: written at the end of the drive cycle.
    dirty: bool,
    writes: u32,
    last: Option<(Observation, Step)>,
    /// Power-on upshifts observed (each with a [`Step`], taught or skipped).
    count: u32,
}

/// Everything that changes from tick to tick (kept apart from the calibration so both can be
/// borrowed at once).
#[derive(Clone, Debug)]
struct State {
    period_ms: u32,
    gear: Gear,
    shift: Option<Shift>,
    time_in_gear_ms: u32,
    fallback: Fallback,
    /// Controller time since start (ms).
    time_ms: u32,
    /// Last plausible values, used while a signal is implausible.
    last_turbine_rpm: f32,
    last_output_rpm: f32,
    last_engine_rpm: f32,
    last_torque_nm: f32,
    last_phase: Phase,
    last_pressure_bar: [f32; 5],
    /// The speed filter on turbine and output speed (SpdFiltTc).
    turbine_filter: LowPass,
    output_filter: LowPass,
    /// The element the shift into the present gear applied: the first suspect if it slips;
    /// and the one it released: the first suspect if the gear set ties up.
    applied_last: Option<Element>,
    released_last: Option<Element>,
    /// The gear of a latched limp-home.
    limp_gear: Gear,
    /// Oil temperature in use (the sensor's, or the substitute) (°C).
    oil_temp_degc: f32,
    /// The shift's speed phase ran into T5 on the last tick.
    t5_hit: bool,
    /// This tick's checked inputs and whether every signal check passed: what the
    /// adaptation's monitor reads.
    last_clean: Clean,
    signals_ok: bool,
    diag: Diag,
}

/// The debounced checks and the fault memory.
#[derive(Clone, Debug)]
struct Diag {
    turbine: Debounce,
    output: Debounce,
    engine: Debounce,
    frame: Debounce,
    torque: Debounce,
    throttle: Debounce,
    oil: Debounce,
    ratio: Debounce,
    flare: Debounce,
    tie_up: Debounce,
    /// A shift whose turbine never left the old gear: the off-going holds.
    held: Debounce,
    /// Slew-limited reference the output reading is checked against (rpm).
    output_ref_rpm: Option<f32>,
    /// Filtered derivative of the output speed (rpm/s) and the speed it was taken from.
    output_rate: LowPass,
    output_prev_rpm: Option<f32>,
    /// The turbine's approach to the new gear's speed from a shift's fill's end on (rpm/s,
    /// filtered as the output's rate; > 0 closing) and the gap it was taken from.
    closing_rate: LowPass,
    gap_prev_rpm: Option<f32>,
    memory: FaultMemory,
}

/// Inputs after plausibility checks, always finite.
#[derive(Clone, Copy, Debug)]
struct Clean {
    engine_rpm: f32,
    turbine_rpm: f32,
    output_rpm: f32,
    throttle_pct: f32,
    engine_torque_nm: f32,
    oil_temp_degc: f32,
    /// The worst reaction the signal checks ask for.
    fallback: Fallback,
}

impl Controller {
    /// A controller on `cal` (which must come from validation) at a task period in ms.
    pub fn new(cal: Calibration, source: CalSource, period_ms: u32) -> Controller {
        let period_ms = period_ms.clamp(PERIOD_MS_MIN, PERIOD_MS_MAX);
        let filter = LowPass::new(cal.plausibility().speed_filter_ms, period_ms);
        let learned = Learned::ZERO;
        let band = adaptation::band(cal.adapt(), OIL_TEMP_SUBSTITUTE_DEGC);
        let load = adaptation::load_share(cal.adapt(), 0.0);
        Controller {
            cal,
            eff: learned.apply(&cal, band, load),
            source,
            ad: Adaptation {
                learned,
                source: AdaptSource::Zero(AdaptReset::Erased),
                monitor: Monitor::default(),
                band,
                load,
                set_load: adaptation::share_on(cal.shift_ctl().set_load_axis_pct, 0.0),
                trims: learned.trims(&cal, band, load),
                stale: false,
                dirty: false,
                writes: 0,
                last: None,
                count: 0,
            },
            st: State {
                period_ms,
                gear: Gear::N,
                shift: None,
                time_in_gear_ms: 0,
                fallback: Fallback::None,
                time_ms: 0,
                last_turbine_rpm: 0.0,
                last_output_rpm: 0.0,
                last_engine_rpm: 0.0,
                last_torque_nm: 0.0,
                last_phase: Phase::Idle,
                last_pressure_bar: [0.0; 5],
                turbine_filter: filter,
                output_filter: filter,
                applied_last: None,
                released_last: None,
                limp_gear: Gear::N,
                oil_temp_degc: OIL_TEMP_SUBSTITUTE_DEGC,
                t5_hit: false,
                last_clean: Clean {
                    engine_rpm: 0.0,
                    turbine_rpm: 0.0,
                    output_rpm: 0.0,
                    throttle_pct: 0.0,
                    engine_torque_nm: 0.0,
                    oil_temp_degc: OIL_TEMP_SUBSTITUTE_DEGC,
                    fallback: Fallback::None,
                },
                signals_ok: true,
                diag: Diag {
                    turbine: Debounce::default(),
                    output: Debounce::default(),
                    engine: Debounce::default(),
                    frame: Debounce::default(),
                    torque: Debounce::default(),
                    throttle: Debounce::default(),
                    oil: Debounce::default(),
                    ratio: Debounce::default(),
                    flare: Debounce::default(),
                    tie_up: Debounce::default(),
                    held: Debounce::default(),
                    output_ref_rpm: None,
                    output_rate: LowPass::new(OUTPUT_RATE_TC_MS, period_ms),
                    output_prev_rpm: None,
                    closing_rate: LowPass::new(OUTPUT_RATE_TC_MS, period_ms),
                    gap_prev_rpm: None,
                    memory: FaultMemory::default(),
                },
            },
        }
    }

    /// Validates the flashed region and starts on it, or on the built-in defaults if refused.
    pub fn from_region(region: &[u8], period_ms: u32) -> Controller {
        let (cal, source) = crate::calibration::select(region);
        Controller::new(cal, source, period_ms)
    }

    /// The running calibration.
    pub fn calibration(&self) -> &Calibration {
        &self.cal
    }

    /// Where the running calibration came from.
    pub fn calibration_source(&self) -> CalSource {
        self.source
    }

    /// The task period (ms).
    pub fn period_ms(&self) -> u32 {
        self.st.period_ms
    }

    /// The shift under way, if any.
    pub fn shift(&self) -> Option<&Shift> {
        self.st.shift.as_ref()
    }

    /// The fault memory: every fault that qualified, with its freeze frame.
    pub fn fault_memory(&self) -> &FaultMemory {
        &self.st.diag.memory
    }

    /// The oil temperature in use: the sensor's, or the substitute while it is faulty (°C).
    pub fn oil_temp_degc(&self) -> f32 {
        self.st.oil_temp_degc
    }

    /// Starts the controller in a gear as if it had been engaged for a long time (for a run that
    /// begins rolling, e.g. a model-in-the-loop scenario settled in D2).
    pub fn assume_engaged(&mut self, gear: Gear) {
        self.st.gear = gear;
        self.st.shift = None;
        self.st.time_in_gear_ms = u32::MAX / 2;
        self.st.applied_last = None;
        self.st.released_last = None;
    }

    /// Takes over the speeds another controller has measured — its speed filters' state and the
    /// readings its shift monitor kept — for a controller started on a car that has been
    /// driving (a model-in-the-loop shift on a loop settled by another controller): the
    /// filtered speeds run on without a seam, and the monitor reads the pre-shift level over
    /// the revolutions before the shift, as a controller that had been running would.
    pub fn carry_speed_history(&mut self, from: &Controller) {
        self.st.turbine_filter.carry_state(&from.st.turbine_filter);
        self.st.output_filter.carry_state(&from.st.output_filter);
        self.ad.monitor.carry_history(&from.ad.monitor);
    }

    /// Takes a new calibration (a calibration tool's working page), validated by the caller,
    /// at a safe point: only while no shift is under way (returns whether it was taken). The
    /// learned offsets apply to it as to the flashed one.
    pub fn replace_calibration(&mut self, cal: Calibration) -> bool {
        if self.st.shift.is_some() {
            return false;
        }
        self.cal = cal;
        self.refresh_now();
        true
    }

    /// The calibration the shifts run on: the flashed one with the learned offsets.
    pub fn effective_calibration(&self) -> &Calibration {
        &self.eff
    }

    /// Takes the adaptation region read at start-up (before the first tick): a sound region
    /// of this layout within the calibration's limits, else zero offsets and the reason.
    pub fn load_adaptation(&mut self, region: &[u8]) -> AdaptSource {
        let (l, src) = adaptation::decode_region(region, self.cal.adapt());
        self.ad.learned = l;
        self.ad.source = src;
        self.ad.writes = match src {
            AdaptSource::Flash { writes } => writes,
            AdaptSource::Zero(_) => 0,
        };
        self.ad.dirty = false;
        self.refresh_now();
        if let AdaptSource::Zero(r) = src {
            crate::log::adaptation_reset(r);
        }
        src
    }

    /// Clears every learned offset (a tester's reset, or after a repair): written at the next
    /// end of the drive cycle.
    pub fn reset_adaptation(&mut self) {
        self.ad.learned = Learned::ZERO;
        self.ad.source = AdaptSource::Zero(AdaptReset::Requested);
        self.ad.dirty = true;
        self.ad.stale = true;
        if self.st.shift.is_none() {
            self.refresh_now();
        }
    }

    /// The learned offsets in use.
    pub fn learned(&self) -> &Learned {
        &self.ad.learned
    }

    /// Where the learned offsets came from at start-up.
    pub fn adaptation_source(&self) -> AdaptSource {
        self.ad.source
    }

    /// Shifts the adaptation's monitor has judged since start-up.
    pub fn adaptation_count(&self) -> u32 {
        self.ad.count
    }

    /// The last power-on upshift's observation and what it taught.
    pub fn last_adaptation(&self) -> Option<&(Observation, Step)> {
        self.ad.last.as_ref()
    }

    /// The end of the drive cycle (ignition off): if anything was learned since the region
    /// was last written, the region's new bytes (its write counter one up) go into `out` and
    /// `true` is returned; the caller erases the block and programs them.
    pub fn write_adaptation(
        &mut self,
        out: &mut [u8; calibration_map::image::ADAPT_REGION_SIZE],
    ) -> bool {
        if !self.ad.dirty {
            return false;
        }
        self.ad.writes = self.ad.writes.saturating_add(1);
        *out = adaptation::encode_region(&self.ad.learned, self.ad.writes);
        self.ad.dirty = false;
        true
    }

    /// Rebuilds the shifts' calibration now, for the last checked oil and throttle readings.
    fn refresh_now(&mut self) {
        let c = self.st.last_clean;
        self.refresh_effective(true, c.oil_temp_degc, c.throttle_pct);
    }

    /// Rebuilds the shifts' calibration if the offsets, the oil band or the load-axis position
    /// changed.
    /// Band and share are read from this tick's oil and throttle readings if within the
    /// sensors' ranges (a controller started just before a shift has no checked reading yet),
    /// else from the last checked ones.
    fn refresh_effective(&mut self, force: bool, oil_reading_degc: f32, throttle_reading_pct: f32) {
        let (lo, hi) = OIL_TEMP_RANGE_DEGC;
        let oil = if oil_reading_degc >= lo && oil_reading_degc <= hi {
            oil_reading_degc
        } else {
            self.st.last_clean.oil_temp_degc
        };
        let throttle = if (0.0..=100.0).contains(&throttle_reading_pct) {
            throttle_reading_pct
        } else {
            self.st.last_clean.throttle_pct
        };
        let b = adaptation::band(self.cal.adapt(), oil);
        let k = adaptation::load_share(self.cal.adapt(), throttle);
        self.ad.set_load = adaptation::share_on(self.cal.shift_ctl().set_load_axis_pct, throttle);
        if force || self.ad.stale || b != self.ad.band || k != self.ad.load {
            self.eff = self.cal;
            self.ad.trims = self.ad.learned.apply_with_trims(&mut self.eff, b, k);
            self.ad.band = b;
            self.ad.load = k;
            self.ad.stale = false;
        }
    }

    /// One task tick.
    pub fn step(&mut self, inputs: &Inputs) -> Outputs {
        // A safe point: the offsets, the oil band and the load share change only between shifts.
        if self.st.shift.is_none() {
            self.refresh_effective(false, inputs.oil_temp_degc, inputs.throttle_pct);
        }
        let out = self
            .st
            .step(&self.eff, self.ad.set_load, self.ad.trims, inputs);
        let c = self.st.last_clean;
        let seen = Seen {
            shift: out.shift,
            phase: out.phase,
            turbine_rpm: c.turbine_rpm,
            output_rpm: c.output_rpm,
            throttle_pct: c.throttle_pct,
            oil_temp_degc: c.oil_temp_degc,
            band: self.ad.band,
            load: self.ad.load,
            set_load: self.ad.set_load,
            fault: !self.st.signals_ok
                || !matches!(
                    out.fallback,
                    Fallback::None | Fallback::LimpHome(Fault::ShiftFlare)
                ),
            flare_out: self.st.signals_ok && out.fallback == Fallback::LimpHome(Fault::ShiftFlare),
            timeout: out.timeout.is_some(),
            sp_timeout: out.timeout == Some(Timeout::SpeedPhase),
            sp_trim_bar: self.st.shift.map_or(0.0, |s| s.speed_trim_bar().0),
            sp_ff_bar: self.st.shift.map_or(0.0, |s| s.speed_trim_bar().1),
            dt_ms: self.st.period_ms,
        };
        if let Some(obs) = self.ad.monitor.tick(&self.eff, &seen) {
            let step = adaptation::learn(&mut self.ad.learned, &obs, &self.cal);
            if step.moved() {
                self.ad.dirty = true;
                self.ad.stale = true;
            }
            crate::log::adaptation(&step);
            self.ad.last = Some((obs, step));
            self.ad.count = self.ad.count.saturating_add(1);
        }
        out
    }
}

impl State {
    /// The gears whose ratios bound the turbine now: the present gear, and the target of a
    /// shift under way (forward gears only).
    fn ratio_span(&self, cal: &Calibration) -> Option<(f32, f32)> {
        let r = |g: Gear| {
            (g.number() >= 1)
                .then(|| cal.gear(g).map(|c| abs(c.ratio)))
                .flatten()
        };
        let a = r(self.gear)?;
        let b = self.shift.and_then(|s| r(s.info.to)).unwrap_or(a);
        Some((a.min(b), a.max(b)))
    }

    /// The ratio of the present gear when it is held steadily (no shift).
    fn steady_ratio(&self, cal: &Calibration) -> Option<f32> {
        if self.shift.is_some() || self.gear.number() < 1 {
            return None;
        }
        cal.gear(self.gear).map(|g| abs(g.ratio))
    }

    /// Checks every signal, substitutes what is faulty, and says what the checks ask for.
    fn clean(&mut self, cal: &Calibration, i: &Inputs) -> Clean {
        let pl = cal.plausibility();
        let dt = self.period_ms;
        let deb = ms(pl.debounce_ms);
        let vmax = pl.speed_max_rpm;
        // Speed sensors do not see direction: a speed is its magnitude.
        let in_range = |x: f32| x.is_finite() && abs(x) <= vmax;
        let mut worst = Fallback::None;
        let mut raise =
            |d: &mut Debounce, bad: bool, range_bad: bool, qualify_ms: u32, f: Fallback| {
                let q = d.update(bad || range_bad, dt, if range_bad { 0 } else { qualify_ms });
                if q && f.severity() > worst.severity() {
                    worst = f;
                }
                q
            };

        // Engine speed and torque, over CAN: first whether the frame is fresh at all.
        let frame_lost = f32::from(i.engine_frame_age_ms) > pl.can_timeout_ms;
        let frame_q = raise(
            &mut self.diag.frame,
            frame_lost,
            false,
            0,
            Fallback::HoldGear(Fault::EngineFrameLost),
        );
        let ratio_now = self.steady_ratio(cal);
        // Under drive the pump turns faster than the turbine: an engine reading well below a
        // turbine that agrees with the gear is the engine signal's fault.
        let turbine_agrees = ratio_now.is_some_and(|r| {
            in_range(i.turbine_speed_rpm)
                && in_range(i.output_speed_rpm)
                && abs(abs(i.turbine_speed_rpm) - abs(i.output_speed_rpm) * r) < pl.ratio_error_rpm
        });
        let engine_low = !frame_lost
            && turbine_agrees
            && i.engine_torque_nm.is_finite()
            && i.engine_torque_nm > ENGINE_DRIVES_NM
            && in_range(i.engine_speed_rpm)
            && abs(i.turbine_speed_rpm) > abs(i.engine_speed_rpm) + ENGINE_BELOW_TURBINE_RPM;
        let engine_q = raise(
            &mut self.diag.engine,
            engine_low,
            !in_range(i.engine_speed_rpm),
            deb,
            Fallback::HoldGear(Fault::EngineSpeed),
        );
        let torque_bad = !(i.engine_torque_nm.is_finite()
            && abs(i.engine_torque_nm) <= ENGINE_TORQUE_PLAUSIBLE_NM);
        let torque_q = raise(
            &mut self.diag.torque,
            false,
            torque_bad,
            0,
            Fallback::HoldGear(Fault::EngineTorque),
        );
        let throttle_q = raise(
            &mut self.diag.throttle,
            false,
            !i.throttle_pct.is_finite(),
            0,
            Fallback::HoldGear(Fault::ThrottleSignal),
        );
        let oil_bad = !(i.oil_temp_degc.is_finite()
            && (OIL_TEMP_RANGE_DEGC.0..=OIL_TEMP_RANGE_DEGC.1).contains(&i.oil_temp_degc));
        let oil_q = raise(
            &mut self.diag.oil,
            oil_bad,
            false,
            deb,
            Fallback::Substitute(Fault::OilTemp),
        );

        // Output speed: the car's inertia bounds how fast it can change, so a reading that runs
        // away from a reference slewing at OutSlewMax is the sensor's.
        let out_raw = if in_range(i.output_speed_rpm) {
            Some(abs(i.output_speed_rpm))
        } else {
            None
        };
        let slew = pl.output_slew_rpm_s * dt as f32 * 1e-3;
        // The reference follows a reading within OutDevTol at OutSlewMax and holds while the
        // reading is away from it, so a loss at low speed stays a deviation for its debounce.
        let reference = match (self.diag.output_ref_rpm, out_raw) {
            (Some(r), Some(x))
                if abs(x - r) <= pl.output_dev_rpm && !self.diag.output.qualified() =>
            {
                r + clamp(x - r, -slew, slew)
            }
            (Some(r), _) => r,
            (None, Some(x)) => x,
            (None, None) => self.last_output_rpm,
        };
        let out_dev = out_raw.is_some_and(|x| abs(x - reference) > pl.output_dev_rpm);
        // The mirror of the turbine check: a turbine well above idle that agrees with nothing
        // but a car rolling in the held gear, and an output reading of almost nothing.
        let out_low = match (self.steady_ratio(cal), out_raw) {
            (Some(r), Some(x)) if self.time_in_gear_ms >= RATIO_CHECK_SETTLE_MS => {
                let t = abs(i.turbine_speed_rpm);
                // The engine vouches for the turbine: with the car (nearly) stopped the wheels
                // cannot drive the turbine past the pump.
                let engine_backs = !frame_lost
                    && in_range(i.engine_speed_rpm)
                    && t <= abs(i.engine_speed_rpm) + ENGINE_BELOW_TURBINE_RPM;
                in_range(i.turbine_speed_rpm)
                    && engine_backs
                    && t > 2.0 * TURBINE_CHECK_MIN_RPM
                    && x * r < TURBINE_LOW_SHARE * t
                    && x < STANDSTILL_OUTPUT_RPM
            }
            _ => false,
        };
        let out_q = raise(
            &mut self.diag.output,
            out_dev || out_low,
            out_raw.is_none(),
            deb,
            Fallback::HoldGear(Fault::OutputSpeed),
        );

        // Turbine speed: never far below the slowest ratio engaged (a healthy gear set holds it
        // at or above it; a slipping element only raises it).
        let out_for_check = if out_q { None } else { out_raw };
        let turbine_low = match (self.ratio_span(cal), out_for_check) {
            (Some((r_lo, _)), Some(o)) if o * r_lo > TURBINE_CHECK_MIN_RPM => {
                in_range(i.turbine_speed_rpm)
                    && abs(i.turbine_speed_rpm) < TURBINE_LOW_SHARE * o * r_lo
            }
            _ => false,
        };
        // And never above the pump with the car (nearly) stopped: only the wheels could drive
        // it there.
        let turbine_high = out_for_check.is_some_and(|o| o < STANDSTILL_OUTPUT_RPM)
            && !frame_lost
            && in_range(i.engine_speed_rpm)
            && in_range(i.turbine_speed_rpm)
            && abs(i.turbine_speed_rpm) > abs(i.engine_speed_rpm) + ENGINE_BELOW_TURBINE_RPM;
        let turbine_q = raise(
            &mut self.diag.turbine,
            turbine_low || turbine_high,
            !in_range(i.turbine_speed_rpm),
            deb,
            Fallback::HoldGear(Fault::TurbineSpeed),
        );

        // Substitutes: from the other shaft through the held gear, else the last good value —
        // also while a check is failing but not yet qualified, so that a dropout shorter than
        // the debounce never reaches the schedule or the shift.
        let turbine_sus = turbine_q || self.diag.turbine.bad_now();
        let output_sus = out_q || self.diag.output.bad_now();
        let turbine_sub = if turbine_sus {
            None
        } else {
            in_range(i.turbine_speed_rpm).then(|| abs(i.turbine_speed_rpm))
        };
        let output_sub = if output_sus { None } else { out_raw };
        let turbine_in = match (turbine_sub, output_sub, ratio_now) {
            (Some(t), _, _) => t,
            (None, Some(o), Some(r)) => o * r,
            _ => self.last_turbine_rpm,
        };
        let output_in = match (output_sub, turbine_sub, ratio_now) {
            (Some(o), _, _) => o,
            (None, Some(t), Some(r)) if r > 0.0 => t / r,
            _ => self.last_output_rpm,
        };
        self.last_turbine_rpm = turbine_in;
        self.last_output_rpm = output_in;
        // While the output is faulty its reference follows the substitute, so that it heals
        // only when the reading comes back to what the car does.
        self.diag.output_ref_rpm = Some(if out_q { output_in } else { reference });
        let engine_rpm = if frame_q || engine_q {
            // The converter keeps the engine near the turbine.
            turbine_in
        } else {
            abs(i.engine_speed_rpm)
        };
        self.last_engine_rpm = engine_rpm;
        let engine_torque_nm = if frame_q || torque_q {
            self.last_torque_nm
        } else {
            clamp(
                i.engine_torque_nm,
                -ENGINE_TORQUE_PLAUSIBLE_NM,
                ENGINE_TORQUE_PLAUSIBLE_NM,
            )
        };
        self.last_torque_nm = engine_torque_nm;
        let turbine_rpm = self.turbine_filter.step(turbine_in);
        let output_rpm = self.output_filter.step(output_in);
        let _ = (throttle_q, oil_q);
        Clean {
            engine_rpm,
            turbine_rpm,
            output_rpm,
            throttle_pct: clamp(finite_or(i.throttle_pct, 0.0), 0.0, 100.0),
            engine_torque_nm,
            oil_temp_degc: if oil_bad || self.diag.oil.qualified() {
                OIL_TEMP_SUBSTITUTE_DEGC
            } else {
                i.oil_temp_degc
            },
            fallback: worst,
        }
    }

    /// The shift and gear checks: slip in a held gear, a flare in a power-on upshift, a
    /// tie-up. Returns the reaction they ask for.
    fn gear_checks(&mut self, cal: &Calibration, c: &Clean, i: &Inputs) -> Fallback {
        let pl = cal.plausibility();
        let dt = self.period_ms;
        let deb = ms(pl.debounce_ms);
        // A signal that is failing its check (even before it qualifies) makes every verdict on
        // the gear set worthless.
        let d = &self.diag;
        let pending = [d.turbine, d.output, d.engine, d.frame, d.torque, d.throttle]
            .iter()
            .any(|x| x.bad_now() || x.qualified());
        let signals_ok = !pending && matches!(c.fallback, Fallback::None | Fallback::Substitute(_));
        // Output deceleration, filtered.
        let rate = match self.diag.output_prev_rpm {
            Some(p) => (c.output_rpm - p) * 1000.0 / dt as f32,
            None => 0.0,
        };
        self.diag.output_prev_rpm = Some(c.output_rpm);
        let rate = self.diag.output_rate.step(rate);
        self.signals_ok = signals_ok;

        let steady = self.shift.is_none() && self.time_in_gear_ms >= RATIO_CHECK_SETTLE_MS;
        let slip = match cal.gear(self.gear).map(|g| g.ratio) {
            Some(r)
                if signals_ok
                    && steady
                    && self.gear.number() >= 1
                    && c.output_rpm > RATIO_CHECK_MIN_OUTPUT_RPM =>
            {
                abs(c.turbine_rpm - c.output_rpm * abs(r)) > pl.ratio_error_rpm
            }
            _ => false,
        };
        let slip_q = self.diag.ratio.update(slip, dt, deb);

        // A flare: in a power-on upshift the turbine above the old gear's speed, in a power-on
        // downshift above the new gear's — the on-coming does not take the torque.
        let speed_of = |g: Gear| cal.gear(g).map_or(0.0, |x| abs(x.ratio)) * c.output_rpm;
        let flare = match self.shift {
            Some(s) if signals_ok && matches!(s.phase, Phase::Torque | Phase::Speed) => match s
                .info
                .kind
            {
                ShiftKind::PowerOnUpshift => c.turbine_rpm > speed_of(s.info.from) + pl.flare_rpm,
                // A power-on downshift runs the turbine up to the new gear's speed itself;
                // only in the hand-over, past twice the tolerance, is it a runaway.
                ShiftKind::PowerOnDownshift => {
                    s.phase == Phase::Torque
                        && c.turbine_rpm > speed_of(s.info.to) + 2.0 * pl.flare_rpm
                }
                _ => false,
            },
            _ => false,
        };
        // The turbine closing on the new gear's speed, from the fill's end on (the tick after
        // T5, when it is read, is a power-on upshift's rapid ramp and a power-on downshift's
        // hand-over).
        let closing_rpm_s = match self.shift {
            Some(s) if signals_ok && s.phase > Phase::Fill => {
                let gap = abs(c.turbine_rpm - speed_of(s.info.to));
                let r = self
                    .diag
                    .gap_prev_rpm
                    .map_or(0.0, |p| (p - gap) * 1000.0 / dt.max(1) as f32);
                self.diag.gap_prev_rpm = Some(gap);
                self.diag.closing_rate.step(r)
            }
            _ => {
                self.diag.gap_prev_rpm = None;
                self.diag.closing_rate.reset();
                0.0
            }
        };
        // A speed phase that ran into T5 far from synchronism and not closing on it: if the
        // turbine never left the old gear's speed, the off-going holds (a tie-up); otherwise
        // the on-coming has no capacity. One still closing fast (D1D2 at 50 %: 180 rpm off,
        // falling at 10 000 rpm/s, B1 carrying 640 N·m) has capacity: the rapid ramp locks it.
        let (unsynced, stayed) = match self.shift {
            Some(s) if signals_ok && self.t5_hit => {
                let gap = abs(c.turbine_rpm - speed_of(s.info.to));
                let closes = gap <= closing_rpm_s * T5_CLOSING_MS / 1000.0;
                (
                    gap > pl.flare_rpm && !closes,
                    abs(c.turbine_rpm - speed_of(s.info.from)) <= pl.flare_rpm,
                )
            }
            _ => (false, false),
        };
        self.t5_hit = false;
        // The turbine stays near the old gear's speed also when nothing holds it (a power-off
        // upshift whose on-coming is empty): only a car that slows tells a holding off-going.
        let slowing = !i.brake && rate < -pl.tie_up_decel_rpm_s * TIE_UP_SLOWING_SHARE;
        let held = unsynced && stayed && slowing;
        let no_capacity = unsynced && !held;
        let flare_q = self.diag.flare.update(
            flare || no_capacity,
            dt,
            if no_capacity { 0 } else { deb / 4 },
        );

        // A tie-up: a deceleration that only engaged gears fighting can give, or the car
        // slowing while the engine drives it hard enough to accelerate on any road.
        let rolling = signals_ok
            && !i.brake
            && self.gear.number() >= 1
            && c.output_rpm > TIE_UP_MIN_OUTPUT_RPM;
        let violent = rate < -pl.tie_up_decel_rpm_s;
        // (A car that merely slows under drive is no tie-up: a grade does that too. A dragging
        // off-going shows at the shift's T5 instead, where the turbine never left the old gear.)
        let violent_q = self.diag.tie_up.update(rolling && violent, dt, deb / 2);
        let held_q = self.diag.held.update(held, dt, 0);
        let tie_q = violent_q || held_q;

        if tie_q {
            Fallback::SafeNeutral(Fault::TieUp)
        } else if flare_q {
            Fallback::LimpHome(Fault::ShiftFlare)
        } else if slip_q {
            Fallback::LimpHome(Fault::RatioMismatch)
        } else {
            Fallback::None
        }
    }

    /// The limp-home gear for `fault`: avoiding an element that has no capacity, or keeping
    /// one that will not release; the turbine below LimpMaxSpd at the present output speed if
    /// any allowed gear gives that. `None`: no gear is safe (neutral).
    fn limp_gear(&self, cal: &Calibration, fault: Fault, output_rpm: f32) -> Option<Gear> {
        let mut avoid: [Option<Element>; 2] = [None, None];
        let mut keep = None;
        match (fault, self.shift.map(|s| s.info)) {
            (Fault::ShiftFlare, Some(s)) => avoid[0] = s.on_coming,
            (Fault::TieUp, Some(s)) => keep = s.off_going,
            (Fault::TieUp, None) => match self.released_last {
                Some(e) => keep = Some(e),
                None => return None,
            },
            _ => match self.applied_last.filter(|e| self.gear.engages(*e)) {
                Some(e) => avoid[0] = Some(e),
                None => {
                    for (slot, e) in avoid.iter_mut().zip(self.gear.elements()) {
                        *slot = Some(*e);
                    }
                }
            },
        }
        let allowed = |g: Gear| {
            !avoid.iter().flatten().any(|e| g.engages(*e)) && keep.is_none_or(|e| g.engages(e))
        };
        let turbine = |g: Gear| cal.gear(g).map_or(f32::MAX, |c| output_rpm * abs(c.ratio));
        let limit = cal.plausibility().limp_max_rpm;
        // A shift that failed goes back to its old gear: it holds whether the on-coming has no
        // capacity or the off-going will not release.
        if let (Fault::ShiftFlare | Fault::TieUp, Some(s)) = (fault, self.shift) {
            if s.info.from.number() >= 1 && allowed(s.info.from) {
                return Some(s.info.from);
            }
        }
        // The first allowed gear (in order of preference) whose turbine is below LimpMaxSpd.
        let within = |ok: &dyn Fn(Gear) -> bool| {
            LIMP_HOME_PREFERENCE
                .iter()
                .copied()
                .find(|&g| ok(g) && turbine(g) <= limit)
        };
        // When both of a slipping gear's elements are suspect, a gear that avoids either is a
        // better bet than neutral at speed (D4's C1 and C2: no gear avoids both; D5's: only D2,
        // too fast at speed). It is not checked again: a speed reading that is wrong looks like
        // a slip in every gear, and the matrix shows that escalating to neutral then puts the
        // car in neutral at speed for a sensor fault.
        let avoids_one = |g: Gear| {
            g != self.gear
                && avoid.iter().flatten().any(|e| !g.engages(*e))
                && keep.is_none_or(|e| g.engages(e))
        };
        // Else the allowed gear that comes within LimpMaxSpd soonest (neutral until then).
        let slowest = LIMP_HOME_PREFERENCE
            .iter()
            .copied()
            .filter(|&g| allowed(g))
            .min_by(|a, b| turbine(*a).total_cmp(&turbine(*b)));
        within(&allowed).or_else(|| within(&avoids_one)).or(slowest)
    }

    /// Enters a newly qualified reaction in the fault memory (with its freeze frame) and the
    /// log; heals what is no longer qualified.
    fn record(&mut self, reaction: Fallback, i: &Inputs) {
        if let Some(fault) = reaction.fault() {
            self.record_fault(fault, reaction, i);
        }
    }

    /// Enters one qualified fault with the reaction in force.
    fn record_fault(&mut self, fault: Fault, reaction: Fallback, i: &Inputs) {
        let freeze = FreezeFrame {
            time_ms: self.time_ms,
            gear: self.gear,
            target_gear: self.shift.map_or(self.gear, |s| s.info.to),
            phase: self.shift.map_or(Phase::Idle, |s| s.phase),
            engine_rpm: i.engine_speed_rpm,
            turbine_rpm: i.turbine_speed_rpm,
            output_rpm: i.output_speed_rpm,
            throttle_pct: i.throttle_pct,
            engine_torque_nm: i.engine_torque_nm,
            oil_temp_degc: i.oil_temp_degc,
            pressure_bar: self.last_pressure_bar,
        };
        if self.diag.memory.qualify(fault, reaction, freeze) {
            crate::log::fault(fault, reaction);
        }
    }

    /// Every check's fault and whether it is qualified now.
    fn qualified(&self) -> [(Fault, bool); 10] {
        let d = &self.diag;
        [
            (Fault::TurbineSpeed, d.turbine.qualified()),
            (Fault::OutputSpeed, d.output.qualified()),
            (Fault::EngineSpeed, d.engine.qualified()),
            (Fault::EngineFrameLost, d.frame.qualified()),
            (Fault::EngineTorque, d.torque.qualified()),
            (Fault::ThrottleSignal, d.throttle.qualified()),
            (Fault::OilTemp, d.oil.qualified()),
            (Fault::RatioMismatch, d.ratio.qualified()),
            (Fault::ShiftFlare, d.flare.qualified()),
            (Fault::TieUp, d.tie_up.qualified() || d.held.qualified()),
        ]
    }

    /// Records every qualified fault that is not yet in the memory as active (with the
    /// reaction in force: the worst one decides the reaction, the others are kept too) and
    /// heals the records of checks that are good again.
    fn heal(&mut self, i: &Inputs) {
        let states = self.qualified();
        for (f, q) in states {
            if q && !self.diag.memory.active(f) {
                self.record_fault(f, self.fallback, i);
            }
        }
        // A latched reaction keeps its fault active: the check may be good again (the shift
        // was taken back), the reaction is still in force.
        let latched = match self.fallback {
            Fallback::LimpHome(f) | Fallback::SafeNeutral(f) => Some(f),
            _ => None,
        };
        for (f, q) in states {
            if !q && latched != Some(f) {
                self.diag.memory.heal(f);
            }
        }
    }

    fn set_fallback(&mut self, f: Fallback) {
        if self.fallback != f {
            self.fallback = f;
            crate::log::fallback(f);
        }
    }

    /// The kind of a shift from the present gear to `to` under the present load.
    fn kind(&self, cal: &Calibration, to: Gear, c: &Clean, input_torque_nm: f32) -> ShiftKind {
        let power = c.throttle_pct >= cal.other().power_on_throttle_pct && input_torque_nm > 0.0;
        match (to.number() > self.gear.number(), power) {
            (true, true) => ShiftKind::PowerOnUpshift,
            (true, false) => ShiftKind::PowerOffUpshift,
            (false, true) => ShiftKind::PowerOnDownshift,
            (false, false) => ShiftKind::CoastDownshift,
        }
    }

    /// The gear the driver and the schedule want now.
    fn wanted(&self, cal: &Calibration, i: &Inputs, c: &Clean) -> Gear {
        let stopped = c.output_rpm < STANDSTILL_OUTPUT_RPM;
        match i.selector {
            Selector::P | Selector::N => Gear::N,
            // Reverse only from (near) standstill; otherwise stay in neutral.
            Selector::R if stopped || self.gear == Gear::R => Gear::R,
            Selector::R => Gear::N,
            Selector::D => {
                let request = i.gear_request.filter(|g| g.number() >= 1);
                if self.gear == Gear::N || self.gear == Gear::R {
                    return request
                        .unwrap_or_else(|| schedule::gear_for(cal, c.output_rpm, c.throttle_pct));
                }
                if let Some(req) = request {
                    return match req.number().cmp(&self.gear.number()) {
                        core::cmp::Ordering::Greater => self.gear.up().unwrap_or(self.gear),
                        core::cmp::Ordering::Less => self.gear.down().unwrap_or(self.gear),
                        core::cmp::Ordering::Equal => self.gear,
                    };
                }
                if (self.time_in_gear_ms as f32) < cal.schedule().min_gear_time_ms {
                    return self.gear;
                }
                schedule::decide(cal, self.gear, c.output_rpm, c.throttle_pct).unwrap_or(self.gear)
            }
        }
    }

    fn step(&mut self, cal: &Calibration, load: f32, trims: Trims, inputs: &Inputs) -> Outputs {
        self.time_ms = self.time_ms.saturating_add(self.period_ms);
        let c = self.clean(cal, inputs);
        self.last_clean = c;
        self.oil_temp_degc = c.oil_temp_degc;
        let (input_torque_nm, turbine_torque_nm) = torque_estimates(cal, &c);
        let tick = Tick {
            cal,
            dt_ms: self.period_ms,
            engine_rpm: c.engine_rpm,
            turbine_rpm: c.turbine_rpm,
            output_rpm: c.output_rpm,
            input_torque_nm,
            turbine_torque_nm,
            engine_torque_nm: c.engine_torque_nm,
            load,
            trims,
            oil_temp_degc: c.oil_temp_degc,
        };

        // A signal fault holds the gear (or runs on a substitute) while it lasts; a slip, a
        // flare or a tie-up latches limp-home or neutral until restart.
        let checks = self.gear_checks(cal, &c, inputs);
        if !matches!(
            self.fallback,
            Fallback::LimpHome(_) | Fallback::SafeNeutral(_)
        ) {
            let wanted = if checks.severity() >= c.fallback.severity() {
                checks
            } else {
                c.fallback
            };
            let reaction = match wanted {
                Fallback::LimpHome(f) | Fallback::SafeNeutral(f) => {
                    match self.limp_gear(cal, f, c.output_rpm) {
                        Some(g) => {
                            self.limp_gear = g;
                            Fallback::LimpHome(f)
                        }
                        None => Fallback::SafeNeutral(f),
                    }
                }
                other => other,
            };
            self.record(reaction, inputs);
            if matches!(reaction, Fallback::LimpHome(_)) {
                // A shift taken back re-clamps the old gear's element: it settles before the
                // gear's ratio is checked.
                self.time_in_gear_ms = 0;
            }
            self.set_fallback(reaction);
        }
        self.heal(inputs);

        let mut timeout = None;
        let mut torque_reduction_nm = 0.0;
        let pressure_bar = if let Fallback::LimpHome(_) = self.fallback {
            self.shift = None;
            let target = if inputs.selector == Selector::D {
                self.limp_gear
            } else {
                Gear::N
            };
            // The limp-home gear engages once its turbine speed is below LimpMaxSpd: until
            // then neutral, rather than a downshift that overspeeds the engine.
            let fits = cal
                .gear(target)
                .is_none_or(|g| c.output_rpm * abs(g.ratio) <= cal.plausibility().limp_max_rpm);
            if target == Gear::N || self.gear == target || fits {
                if self.gear != target {
                    // A gear that has just been applied settles before its ratio is checked.
                    self.time_in_gear_ms = 0;
                }
                self.gear = target;
            } else {
                self.gear = Gear::N;
            }
            gear_pressures(cal, self.gear)
        } else if let Fallback::SafeNeutral(_) = self.fallback {
            self.shift = None;
            self.gear = Gear::N;
            [0.0; 5]
        } else {
            let wanted = self.wanted(cal, inputs, &c);
            let hold = matches!(self.fallback, Fallback::HoldGear(_));
            // Selector to N/P: drop any shift and exhaust everything at once.
            if wanted == Gear::N && (self.gear != Gear::N || self.shift.is_some()) {
                self.shift = None;
                self.gear = Gear::N;
                self.time_in_gear_ms = 0;
            }
            if let Some(s) = self.shift {
                if hold {
                    // Signals lost mid-shift: up to the torque phase the old gear still holds,
                    // so go back; later — or once the off-going is let go ahead of the speed
                    // phase, the on-coming alone holding the torque — finish onto the new gear.
                    let back = s.phase <= Phase::Torque && !s.letting_go();
                    self.gear = if back { s.info.from } else { s.info.to };
                    (self.applied_last, self.released_last) = if back {
                        (None, None)
                    } else {
                        (s.info.on_coming, s.info.off_going)
                    };
                    self.shift = None;
                    self.time_in_gear_ms = 0;
                }
            } else if !hold && wanted != self.gear {
                let garage = self.gear == Gear::N || wanted == Gear::R || self.gear == Gear::R;
                let (kind, from) = if garage {
                    (ShiftKind::Garage, Gear::N)
                } else {
                    (self.kind(cal, wanted, &c, input_torque_nm), self.gear)
                };
                self.gear = from;
                self.shift = Some(Shift::start(kind, from, wanted, &tick));
            }
            match self.shift.as_mut() {
                Some(s) => {
                    s.step(&tick);
                    timeout = s.timeout;
                    self.t5_hit = s.timeout == Some(Timeout::SpeedPhase);
                    if let Some(t) = s.timeout {
                        crate::log::timeout(&s.info, t);
                    }
                    if s.phase != self.last_phase {
                        crate::log::phase(&s.info, s.phase);
                    }
                    torque_reduction_nm = s.torque_reduction_nm();
                    if s.done {
                        let to = s.info.to;
                        self.applied_last = s.info.on_coming;
                        self.released_last = s.info.off_going;
                        self.shift = None;
                        self.gear = to;
                        self.time_in_gear_ms = 0;
                        gear_pressures(cal, to)
                    } else {
                        s.pressures(&tick)
                    }
                }
                None => gear_pressures(cal, self.gear),
            }
        };
        self.time_in_gear_ms = self.time_in_gear_ms.saturating_add(self.period_ms);
        let shift = self.shift.map(|s| s.info);
        let phase = self.shift.map_or(Phase::Idle, |s| s.phase);
        self.last_phase = phase;
        let pressure_bar = sanitise(cal, pressure_bar);
        self.last_pressure_bar = pressure_bar;
        Outputs {
            pressure_bar,
            torque_reduction_nm: clamp(torque_reduction_nm, 0.0, 1000.0),
            gear: self.gear,
            target_gear: shift.map_or(self.gear, |s| s.to),
            shift,
            phase,
            timeout,
            fallback: self.fallback,
        }
    }
}

/// Speed ratio above which the pump-torque estimate moves from the converter's capacity
/// factor to the engine controller's estimate (the capacity is infinite at coupling, so near it
/// a small speed error would mean a large torque error), and the width of that blend.
const SR_BLEND_START: f32 = 0.9;
const SR_BLEND_WIDTH: f32 = 0.08;

/// The two turbine-torque estimates (N·m): `(input, dynamic)`.
///
/// - `input`: the engine controller's torque estimate times the converter's torque ratio
///   TR(SR) — the driver-demanded torque that holding pressures and the torque hand-over are
///   sized for. It does not follow the gear set's own disturbances, so an on-coming element
///   that takes capacity early shows as off-going slip rather than being hidden by it.
/// - `dynamic`: the pump torque from the converter's capacity factor, T_p = (n_e/K(SR))², times
///   TR(SR): it includes the engine's inertia torque when the turbine is pulled down in the
///   speed phase. Blended into `input` toward coupling, where K is infinite.
///
/// Coasting or overrunning, both are the engine torque estimate.
fn torque_estimates(cal: &Calibration, c: &Clean) -> (f32, f32) {
    let conv = cal.converter();
    let sr = if c.engine_rpm > 1.0 {
        clamp(c.turbine_rpm / c.engine_rpm, 0.0, 2.0)
    } else {
        0.0
    };
    let limit = |x: f32| clamp(x, -TURBINE_TORQUE_LIMIT_NM, TURBINE_TORQUE_LIMIT_NM);
    if c.engine_torque_nm <= 0.0 || sr >= 1.0 {
        return (limit(c.engine_torque_nm), limit(c.engine_torque_nm));
    }
    let tr = interp(&conv.sr_axis, &conv.torque_ratio, sr);
    let pump_from_speeds = pump_torque_nm(cal, c.engine_rpm, c.turbine_rpm);
    let w = clamp((sr - SR_BLEND_START) / SR_BLEND_WIDTH, 0.0, 1.0);
    let pump = pump_from_speeds * (1.0 - w) + c.engine_torque_nm * w;
    (limit(c.engine_torque_nm * tr), limit(pump * tr))
}

/// Full pressure on a gear's elements, none elsewhere.
fn gear_pressures(cal: &Calibration, g: Gear) -> [f32; 5] {
    let mut out = [0.0; 5];
    for e in g.elements() {
        *e.pick_mut(&mut out) = cal.element(*e).max_pressure_bar;
    }
    out
}

/// The last line of defence: finite and within [0, MaxP].
fn sanitise(cal: &Calibration, mut p: [f32; 5]) -> [f32; 5] {
    for e in Element::ALL {
        let v = e.pick_mut(&mut p);
        *v = clamp(*v, 0.0, cal.element(e).max_pressure_bar);
    }
    p
}
