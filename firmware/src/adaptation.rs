//! Adaptation: the controller learns its own unit from its own shifts.
//!
//! A unit's return springs, fill volumes and friction differ from the drawing the calibration
//! was made on, and its oil changes with temperature and age. Over every power-on upshift the
//! [`Monitor`] measures, from the speeds the controller already reads (the output shaft's slope
//! over 20 ms windows, or over whole revolutions where the tone wheel's pitch errors cancel;
//! the turbine against the old gear):
//! - the **fast-fill dip**: the slope falling below its level before the shift while the
//!   fast fill runs — the piston reached the plates at FP (fill time too long);
//! - the **kiss dip**: its fall over the kiss stage's end — the kiss pressure presses the
//!   plates (kiss point above the spring);
//! - the **torque-phase dip**: its deepest fall in the torque phase — a piston still stroking
//!   when the torque phase began bites with a step (the fill was short);
//! - the **hand-over's end**: the lowest slope over the torque phase's last quarter — an
//!   on-coming taking more than the input torque pulls the gear set against an off-going that
//!   still holds (the gain, where the speed phase cannot see it, and the off-going's release);
//! - the **flare**: the turbine above the old gear's speed — the off-going let go first;
//! - the **fast-fill sag**: the turbine below the old gear's speed in the fast fill and the
//!   kiss stage's start — the on-coming gripped at FP and the off-going slipped (too long);
//! - the **fill's tie-up**: the output below the line its pre-shift level drew, times the old
//!   ratio, over the fill — the turbine held back against the car while the off-going holds,
//!   the fill's share of Δω_Turb-OG (a fast fill that reached the plates as its stroke ended);
//! - the **speed phase**: its length against T5 and the closed loop's trim — the torque gain;
//!   where the off-going is a one-way clutch, also how long the ratio change ran before the
//!   phase saw it (the **lag**: past AdptLagPress the kiss pressure pressed the plates);
//! - the **approach**: the slip's fall toward synchronism at the speed phase's end — how hard
//!   the on-coming locks up (past AdptSyncRate, no gain step toward more pressure, and on a
//!   phase on plan half a step toward less).
//!
//! [`learn`] turns one [`Observation`] into bounded steps of the [`Learned`] offsets, kept
//! per load cell (the points of AdptLoadAxis; between them a shift runs on the cells'
//! offsets interpolated by its throttle, and teaches each cell its share of the step):
//! fill time per upshift and oil-temperature band, kiss point per element (a spring belongs to
//! the element, a fill's speed to the upshift's oil path and viscosity), torque gain per
//! upshift on its on-coming (two upshifts that share an on-coming run it at other pressures
//! and torque shares; elsewhere the element runs on the lowest of its upshifts' gains), and per
//! clutch-to-clutch upshift and oil band how far below its kiss point the off-going's ramp
//! ends (the release, stepped down only in oil below AdptRelOilMax: cold oil slows the
//! exhaust; the element's kiss point is its own upshifts' to fill to). Only a
//! shift fit to teach does: adaptation and its upshift on in
//! a load cell it runs on, no fault, throttle steady and within its window, oil within its
//! window, the shift finished; a shift that ran into a limit teaches only a conservative step, one taken
//! back on a flare a bounded step of the flare's (and of the gain after a speed phase run to T5).
//!
//! The offsets reach the shifts through [`Learned::apply_to`] (and the per-upshift gains and
//! releases through [`Learned::trims`]), on the controller's own copy of
//! the flashed calibration, taken over only between shifts (with the oil band and high-load
//! share of the moment). The flashed calibration itself is
//! never written; the offsets live in their own flash region ([`encode_region`],
//! [`decode_region`]). docs/adaptation.md has the readings' calibration and the figures.

use calibration_map::desc::ItemDesc;
use calibration_map::image::{ADAPT_REGION_SIZE, ERASED};
use calibration_map::{crc32, AdaptCal, Calibration, Element, ElementCal, Upshift, UpshiftCal};

use crate::io::{Phase, ShiftInfo, ShiftKind};
use crate::math::{abs, clamp};
use heapless::Deque;

/// Oil-temperature bands of the learned fill time and off-going release, and their names (below
/// AdptOilBand's first edge, between, above the second).
pub const BANDS: usize = 3;
pub const BAND_NAMES: [&str; BANDS] = ["Cold", "Warm", "Hot"];
/// Load cells of the learned offsets (AdptLoadAxis's points), and their names.
pub const LOADS: usize = 3;
pub const LOAD_NAMES: [&str; LOADS] = ["LightLoad", "PartLoad", "HighLoad"];
/// The same in words, for text.
pub const LOAD_WORDS: [&str; LOADS] = ["light load", "part load", "high load"];
/// The output slope's pre-shift level is taken over the whole revolutions nearest this (ms)
/// before the shift began, or over the fill's first this long where they are not kept (the
/// piston is still stroking, nothing in the driveline has changed yet).
const LEVEL_WINDOW_MS: u32 = 60;
/// The fast fill's dip is taken until this long after the fast fill (ms): an overfilled piston
/// reaches the plates at the fast-fill pressure, and the driveline answers a little later.
const FAST_DIP_TAIL_MS: u32 = 40;
/// The kiss stage's last part, over which a dip that persists is averaged (ms): a kiss
/// pressure above the spring presses the plates until the torque phase, a fast fill's
/// overshoot has died away by then.
const HOLD_WINDOW_MS: u32 = 80;

/// Output-speed slopes over back-to-back windows of [`SLOPE_WINDOW_MS`] (or the first tick
/// past it at task periods that do not divide it).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Window {
    from_rpm: f32,
    from_ms: u32,
}

/// Window of the fill's and torque phase's slopes (ms): short against a dip, long against the
/// tone wheel's pitch errors.
const SLOPE_WINDOW_MS: u32 = 20;
/// Span of the speed phase's end over which the slip's approach to synchronism is read (ms):
/// the last stretch before the lock, long against the sensors' noise.
const APPROACH_MS: u32 = 20;
/// Slips kept for it: [`APPROACH_MS`] and one at a 1 ms task, the whole span at any slower.
const APPROACH_TICKS: usize = APPROACH_MS as usize + 1;
// The bounds `approach_rate` clamps to are ordered (clamp's one panic, ruled out when compiling).
const _: () = assert!(APPROACH_TICKS >= 2);
/// Span of a one-way-clutch speed phase's start over which the slip's growth is read (ms):
/// the turbine leaves the old gear from rest, so the time it ran before the phase saw it is
/// about twice the slip at the start over that rate (`detection_lag_ms`).
const LAG_RATE_MS: u32 = 10;
/// The longest such lag read (ms): past it the slip hardly grew, and the reading says only
/// that the speed change hung.
const LAG_MAX_MS: f32 = 100.0;

/// How long the speed change ran before the phase saw it (ms), from the slip against the old
/// gear at the phase's start and at least [`LAG_RATE_MS`] later: twice the first over the
/// rate between them, the slip's rate at the phase's start read as its mean over that span —
/// exact for a slip that grew at a steady acceleration from zero to the phase's start and at
/// the rate it had reached after (one that kept accelerating reads short: 16 ms for 20). At most
/// [`LAG_MAX_MS`]; 0 on a slip that did not grow, a start at or below the old gear, or one not
/// a number.
fn detection_lag_ms(from_rpm: f32, to_rpm: f32, span_ms: u32) -> f32 {
    let rate_rpm_per_ms = (to_rpm - from_rpm) / span_ms.max(1) as f32;
    let lag = 2.0 * from_rpm.max(0.0) / rate_rpm_per_ms;
    if rate_rpm_per_ms > 0.0 && !lag.is_nan() {
        lag.min(LAG_MAX_MS)
    } else {
        0.0
    }
}

/// The slip's fall over the last [`APPROACH_MS`] of `slips` (one per `period_ms`; the first
/// tick at or past it at periods that do not divide it), in rpm/s; 0 unless the whole span is
/// kept (a shorter one multiplies the sensors' noise).
fn approach_rate(slips: &Deque<f32, APPROACH_TICKS>, period_ms: u32) -> f32 {
    let back = APPROACH_MS.div_ceil(period_ms.max(1)) as usize;
    let back = back.clamp(1, APPROACH_TICKS - 1);
    match (slips.iter().rev().nth(back), slips.back()) {
        (Some(from), Some(to)) => {
            let span_ms = (back as u32).saturating_mul(period_ms.max(1));
            let rate = (from - to) / span_ms as f32 * 1000.0;
            if rate.is_finite() {
                rate
            } else {
                0.0
            }
        }
        _ => 0.0,
    }
}

/// Torque-phase slopes kept (20 ms windows): the last quarter of a torque phase up to 2.5 s.
const TP_SLOPES: usize = 32;
// The bounds `tp_end_slope` clamps to are ordered (clamp's one panic, ruled out when compiling).
const _: () = assert!(TP_SLOPES >= 1);

/// The lowest of the latest quarter of `windows` slopes kept in `slopes` (at least one; NaN
/// when there are none).
fn tp_end_slope(slopes: &Deque<f32, TP_SLOPES>, windows: usize) -> f32 {
    let quarter = windows.div_ceil(4).clamp(1, TP_SLOPES);
    slopes
        .iter()
        .rev()
        .take(quarter)
        .copied()
        .fold(f32::NAN, f32::min)
}

impl Window {
    fn tick(&mut self, t_ms: u32, rpm: f32) -> Option<f32> {
        let span = t_ms.saturating_sub(self.from_ms);
        if span < SLOPE_WINDOW_MS {
            return None;
        }
        let x = slope(self.from_rpm, rpm, span);
        self.from_rpm = rpm;
        self.from_ms = t_ms;
        Some(x)
    }
}

/// Slope between two speed readings `span_ms` apart (rpm/s; 0 over no time).
fn slope(from_rpm: f32, to_rpm: f32, span_ms: u32) -> f32 {
    if span_ms == 0 {
        0.0
    } else {
        (to_rpm - from_rpm) * 1000.0 / span_ms as f32
    }
}

/// Output-speed readings kept for slopes over whole revolutions (ticks): one revolution of
/// the output shaft, with its ends' [`TURN_END_TICKS`], down to 242 rpm at a 1 ms task.
const HISTORY_TICKS: usize = 256;

/// The last output-speed readings, one per tick. A tone wheel's teeth are not evenly spaced,
/// and the error a reading carries depends on the teeth its span covers: it repeats every
/// revolution of the shaft. Two readings a whole revolution apart carry the same error, and a
/// slope between them none of it; a slope over a fixed time carries the difference of two
/// errors, which changes with the angle the shift began at (measured on D2D3's 64 units at
/// 30 % in drives, against a run without pitch error: the kiss dip over its fixed 80 ms off
/// by −19 … +20 rpm/s from unit to unit, against a tolerance of 15).
#[derive(Clone, Debug, PartialEq)]
struct History {
    rpm: [f32; HISTORY_TICKS],
    /// Where the next reading goes, and how many are kept.
    next: usize,
    len: usize,
}

impl Default for History {
    fn default() -> History {
        History {
            rpm: [0.0; HISTORY_TICKS],
            next: 0,
            len: 0,
        }
    }
}

impl History {
    fn push(&mut self, rpm: f32) {
        if let Some(x) = self.rpm.get_mut(self.next) {
            *x = rpm;
        }
        self.next = self.next.wrapping_add(1) % HISTORY_TICKS;
        self.len = self.len.saturating_add(1).min(HISTORY_TICKS);
    }

    /// The reading `k` ticks before the latest.
    fn ago(&self, k: usize) -> Option<f32> {
        if k >= self.len {
            return None;
        }
        // k < len ≤ HISTORY_TICKS and next < HISTORY_TICKS: no wrap below zero.
        let i = self
            .next
            .wrapping_add(HISTORY_TICKS)
            .wrapping_sub(1)
            .wrapping_sub(k)
            % HISTORY_TICKS;
        self.rpm.get(i).copied()
    }

    /// The mean of the `n` readings ending `k` ticks before the latest.
    fn mean_ago(&self, k: usize, n: usize) -> Option<f32> {
        let mut sum = 0.0;
        for j in 0..n {
            sum += self.ago(k.saturating_add(j))?;
        }
        Some(sum / n.max(1) as f32)
    }

    /// The mean of the readings over the whole revolution up to the latest, and how many
    /// they are: the tone wheel's pitch errors cancel over it.
    fn turn_mean(&self, dt_ms: u32) -> Option<(f32, usize)> {
        let ticks = turn_ticks(self.ago(0)?, dt_ms.max(1), 0)?.max(1);
        Some((self.mean_ago(0, ticks)?, ticks))
    }

    /// The output's slope (rpm/s) over the whole revolutions nearest `want_ms` (at least one)
    /// up to the latest reading, if they are kept and span at most `most_ms` (`dt_ms` a tick).
    /// Each end is the mean of
    /// [`TURN_END_TICKS`] readings: a revolution in whole ticks misses the shaft's by up to half
    /// a tick, and a reading held between edges jumps at each edge (measured on D3D4 at 30 %,
    /// 1 117 rpm: single readings one revolution apart −21 … +2 rpm/s off the true slope).
    fn whole_turns_slope(&self, dt_ms: u32, want_ms: u32, most_ms: u32) -> Option<f32> {
        let dt = dt_ms.max(1);
        let late = self.mean_ago(0, TURN_END_TICKS)?;
        // The revolution at the latest speed first, then at the mean over the span: a shaft
        // gaining speed turns less than that in the time (at 150 rpm/s from 600 rpm, 1 % of
        // a revolution short, 3 rpm/s off on a two-lobed runout of ±3 rpm).
        let first = turn_ticks(late, dt, want_ms)?;
        let early = self.mean_ago(first, TURN_END_TICKS)?;
        let ticks = turn_ticks(0.5 * (late + early), dt, want_ms).unwrap_or(first);
        let early = self.mean_ago(ticks, TURN_END_TICKS)?;
        let span_ms = (ticks as u32)
            .saturating_add(TURN_END_TICKS as u32)
            .saturating_mul(dt);
        if span_ms > most_ms {
            return None;
        }
        let x = slope(early, late, (ticks as u32).saturating_mul(dt));
        x.is_finite().then_some(x)
    }
}

/// Ticks of the whole revolutions nearest `want_ms` (at least one) at `rpm`; none for a shaft
/// that hardly turns.
fn turn_ticks(rpm: f32, dt_ms: u32, want_ms: u32) -> Option<usize> {
    if rpm.is_nan() || rpm <= 1.0 {
        return None;
    }
    let turn_ms = 60_000.0 / rpm;
    let turns = (want_ms as f32 / turn_ms + 0.5).max(1.0) as u32;
    Some((turns as f32 * turn_ms / dt_ms.max(1) as f32 + 0.5) as usize)
}

/// Readings averaged at each end of a slope over whole revolutions (ticks).
const TURN_END_TICKS: usize = 8;

/// Learning steps: the share of the per-shift step size taken per tolerance of error.
const GAIN_PER_TOL: f32 = 0.5;
/// A shift that ran into a phase limit steps the fill back by this share of the step size.
const TIMEOUT_STEP_SHARE: f32 = 0.5;
/// A speed phase longer than this share of T5 says the on-coming carries less per bar than
/// believed.
const SP_SLOW_SHARE: f32 = 0.9;
/// A one-way-clutch upshift's ratio change (its phase timer plus the lag before the phase saw
/// it) longer than this share of T5 is slow too: the sum reads the evaluation's t_sp to a few
/// ms but spreads by ±10 (D1D2 at 15 %, p5–p95), and T5 stands at t_sp's goal.
const CHANGE_SLOW_SHARE: f32 = 0.95;
/// How near T5 a speed phase with its confirmation of synchronism may come before a hard
/// lock-up no longer holds the gain's step toward more pressure (ms).
const SYNC_CONFIRM_MARGIN_MS: f32 = 2.0;

/// What the monitor measured over one power-on upshift.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Observation {
    pub upshift: Option<Upshift>,
    /// The oil-temperature band and the position on AdptLoadAxis (0 at its light-load point and
    /// below, 1 at its part-load point, 2 at its high-load point and above: [`load_share`]) the
    /// shift ran on.
    pub band: usize,
    pub load: f32,
    pub oil_temp_degc: f32,
    /// Throttle when the shift began, and its range over the shift (largest minus smallest, %).
    pub throttle_pct: f32,
    pub throttle_span_pct: f32,
    /// A signal or gear fault was pending or active during the shift (other than the flare
    /// below).
    pub fault: bool,
    /// The shift was taken back on the shift flare check (FlareTol, or a speed phase that
    /// could not synchronise) — the one fault a shift still teaches from, by a bounded step.
    pub flared_out: bool,
    /// A phase limit fired, and whether it was the speed phase's T5.
    pub timeout: bool,
    pub sp_timeout: bool,
    /// The shift did not run to its end (dropped, taken back, the selector moved).
    pub aborted: bool,
    /// Output acceleration before the shift (rpm/s).
    pub level_rpm_s: f32,
    /// Largest fall below it during the fast fill (and just after), and its fall at the kiss
    /// stage's end (over the whole revolutions nearest [`HOLD_WINDOW_MS`], rpm/s).
    pub fast_dip_rpm_s: f32,
    pub kiss_dip_rpm_s: f32,
    /// Largest fall of the turbine below the car in the old gear during the fill (rpm), as the
    /// output shaft against its pre-shift line sees it: the off-going holds, so the turbine is
    /// the output times the old ratio, and the car keeps its acceleration while the on-coming
    /// only fills — a fill that reaches the plates shows as the driveline's answer here, and
    /// this is the fill's share of the evaluation's Δω_Turb-OG. 0 where the line is not known
    /// (no level over whole revolutions: the shaft too slow for them, or the last shift ended
    /// less than a revolution before).
    pub fill_tie_rpm: f32,
    /// Largest turbine speed above the old gear's during the fill and torque phase (rpm).
    pub flare_rpm: f32,
    /// Largest turbine speed below the old gear's during the fill up to the kiss stage's last
    /// [`HOLD_WINDOW_MS`] (rpm): the fast fill grips and the off-going slips under it —
    /// shaft-referred, so the half-shafts' wind-up is not in it.
    pub fast_sag_rpm: f32,
    /// Largest fall of the output's slope in the torque phase below its slope at the kiss
    /// stage's end (rpm/s): the driveline's answer to the on-coming taking torque — a ramp
    /// from a filled piston, a step from one that reaches the plates with the pressure already
    /// past its kiss point.
    pub tp_dip_rpm_s: f32,
    /// Fall of the output's slope at the hand-over's end below its level before the shift
    /// (rpm/s): the lowest 20 ms slope over the torque phase's last quarter, where an
    /// on-coming that takes more than the input torque pulls the gear set against the
    /// off-going (NaN: no window in the torque phase).
    pub tp_end_dip_rpm_s: f32,
    /// Speed-phase duration (ms); 0 if the phase was not reached.
    pub sp_ms: u32,
    /// The slip's rate of fall toward synchronism over the speed phase's last
    /// [`APPROACH_MS`] (rpm/s; 0 if the phase was not reached): how hard the on-coming
    /// locks up, which the driveline answers with a swing of the turbine against the car. 0 if
    /// the phase did not end in synchronism.
    pub approach_rpm_s: f32,
    /// How long the turbine had been leaving the old gear when the speed phase saw it, on an
    /// upshift whose off-going is the one-way clutch (ms; 0 on the others, where the phase
    /// begins with the hand-over): the phase timer plus this is the ratio change's length.
    pub sp_lag_ms: f32,
    /// Speed-phase target SPOC1TrgTm and limit T5 (ms).
    pub sp_target_ms: f32,
    pub sp_hold_ms: f32,
    /// Mean closed-loop trim over the speed phase and mean feed-forward pressure above the
    /// kiss point (bar): the trim's share of it is the torque model's error.
    pub sp_trim_bar: f32,
    pub sp_ff_bar: f32,
}

impl Observation {
    /// The speed phase's mean closed-loop trim as a share of its feed-forward (%), or `None`
    /// when there was too little feed-forward to compare with.
    pub fn sp_trim_pct(&self) -> Option<f32> {
        (self.sp_ff_bar > 0.05).then(|| self.sp_trim_bar / self.sp_ff_bar * 100.0)
    }
}

/// The learned offsets, as they are kept in the adaptation region: one [`Cell`] per load cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Learned {
    pub cell: [Cell; LOADS],
}

/// One load cell's learned offsets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cell {
    /// Fill-time offset on FT per upshift and oil band (ms).
    pub fill_time_ms: [[f32; BANDS]; 5],
    /// Kiss-point offset per element (bar): on the fill's KP and on the element's KissP.
    pub kiss_bar: [f32; 5],
    /// Torque-gain correction per upshift, on its on-coming element (% of TrqGain). Per
    /// upshift and not per element: two upshifts that share an on-coming (B1: D1D2 and D5D6;
    /// C3: D2D3 and D4D5) run it at different pressures and torque shares, and each needs its
    /// own — one gain between them was stepped up by one and down by the other. Where the
    /// element holds or carries torque otherwise (an off-going, a downshift, a garage shift) it
    /// runs on the lowest of its upshifts' (the most pressure per N·m).
    pub gain_pct: [f32; 5],
    /// Per upshift and quantity (fill time, kiss point, gain): the last step's direction
    /// (the sign) and the share of the step size in use (the magnitude, 0 before any step).
    /// A step against the last one halves the share, one along it lets it grow back: the
    /// offsets settle instead of cycling about the boundary the measurements see.
    pub memory: [[f32; 3]; 5],
    /// Per clutch-to-clutch upshift and oil band, how far below its off-going's kiss point the
    /// off-going's torque-phase ramp ends (bar, ≤ 0, at most AdptRelLim): where the hand-over's
    /// end pulled the gear set against an off-going that still held, the off-going lets go
    /// sooner in this upshift, without moving the element's kiss point that its own upshifts
    /// fill to. Per band, as the fill time, and used at every temperature of its band: the
    /// exhaust's lag is the oil's (cold oil, a slow chamber). Only a shift in oil below
    /// AdptRelOilMax steps it down; a flare, at any temperature, back up.
    pub release_bar: [[f32; BANDS]; 5],
    /// Shifts learned from, per upshift.
    pub shifts: [u32; 5],
}

/// What a shift takes from the learned offsets beside the calibration they are applied to:
/// per upshift, its on-coming's gain over the element's and its off-going's release offset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trims {
    /// Its on-coming's learned gain over the one the calibration gives the element (1: the
    /// same).
    pub gain: [f32; 5],
    /// Its on-coming's learned gain over the flashed calibration's (1: the same): what the kiss
    /// stage's pressure above the spring is divided by.
    pub own_gain: [f32; 5],
    /// [`Cell::release_bar`] in the shift's oil band (bar, ≤ 0).
    pub release_bar: [f32; 5],
}

impl Trims {
    /// Nothing learned.
    pub const NONE: Trims = Trims {
        gain: [1.0; 5],
        own_gain: [1.0; 5],
        release_bar: [0.0; 5],
    };
}

impl Learned {
    pub const ZERO: Learned = Learned {
        cell: [Cell::ZERO; LOADS],
    };

    /// Every offset finite and within the calibration's limits.
    pub fn within(&self, a: &AdaptCal) -> bool {
        self.cell.iter().all(|c| c.within(a))
    }

    /// The offsets of load cell `load` (the first for an index beyond the cells).
    pub fn at(&self, load: usize) -> &Cell {
        self.cell.get(load).unwrap_or(&self.cell[0])
    }

    /// [`Learned::at`], to change.
    fn at_mut(&mut self, load: usize) -> &mut Cell {
        let [first, rest @ ..] = &mut self.cell;
        match load.checked_sub(1).and_then(|k| rest.get_mut(k)) {
            Some(c) => c,
            None => first,
        }
    }

    /// The calibration a shift in oil band `band` at load-axis position `load` runs on: `base`
    /// with the cells' offsets interpolated there ([`load_share`]) added, each result
    /// kept inside its parameter's declared range. At an axis point, that cell's alone.
    pub fn apply(&self, base: &Calibration, band: usize, load: f32) -> Calibration {
        let mut c = *base;
        self.apply_to(&mut c, band, load);
        c
    }

    /// [`Learned::apply`] in place: `c` holds the flashed calibration and gets the offsets.
    pub fn apply_to(&self, c: &mut Calibration, band: usize, load: f32) {
        self.mixed(load).apply_to(c, band);
    }

    /// Per upshift, in oil band `band` at load-axis position `load`: its on-coming's learned
    /// gain over the one [`Learned::apply`] gives the element (1 where the two are the same,
    /// and with the adaptation off; a power-on upshift's on-coming runs on the element's gain ×
    /// this) and the off-going's release offset.
    pub fn trims(&self, cal: &Calibration, band: usize, load: f32) -> Trims {
        self.mixed(load).trims(cal, band)
    }

    /// [`Learned::apply_to`] and [`Learned::trims`] from one mix of the cells.
    pub fn apply_with_trims(&self, c: &mut Calibration, band: usize, load: f32) -> Trims {
        let m = self.mixed(load);
        let trims = m.trims(c, band);
        m.apply_to(c, band);
        trims
    }

    /// The offsets at load-axis position `load`: each cell's weighted by [`weights`] (the step
    /// memory and shift counts are the nearest cell's: they are not applied).
    pub fn mixed(&self, load: f32) -> Cell {
        fn add(sum: &mut [f32], x: &[f32], w: f32) {
            for (v, a) in sum.iter_mut().zip(x) {
                *v += w * a;
            }
        }
        let mut m = *self.at(nearest(load));
        m.fill_time_ms = [[0.0; BANDS]; 5];
        m.kiss_bar = [0.0; 5];
        m.gain_pct = [0.0; 5];
        m.release_bar = [[0.0; BANDS]; 5];
        for (c, w) in self.cell.iter().zip(weights(load)) {
            for (row, x) in m.fill_time_ms.iter_mut().zip(&c.fill_time_ms) {
                add(row, x, w);
            }
            for (row, x) in m.release_bar.iter_mut().zip(&c.release_bar) {
                add(row, x, w);
            }
            add(&mut m.kiss_bar, &c.kiss_bar, w);
            add(&mut m.gain_pct, &c.gain_pct, w);
        }
        m
    }
}

impl Cell {
    pub const ZERO: Cell = Cell {
        fill_time_ms: [[0.0; BANDS]; 5],
        kiss_bar: [0.0; 5],
        gain_pct: [0.0; 5],
        memory: [[0.0; 3]; 5],
        release_bar: [[0.0; BANDS]; 5],
        shifts: [0; 5],
    };

    /// Every offset finite and within the calibration's limits.
    pub fn within(&self, a: &AdaptCal) -> bool {
        let ok = |x: f32, lim: f32| x.is_finite() && abs(x) <= lim;
        self.fill_time_ms
            .iter()
            .flatten()
            .all(|x| ok(*x, a.fill_limit_ms))
            && self.kiss_bar.iter().all(|x| ok(*x, a.kiss_limit_bar))
            && self.gain_pct.iter().all(|x| ok(*x, a.gain_limit_pct))
            && self.memory.iter().flatten().all(|x| ok(*x, 1.0))
            && self
                .release_bar
                .iter()
                .flatten()
                .all(|x| ok(*x, a.release_limit_bar.min(a.kiss_limit_bar)) && *x <= 0.0)
    }

    /// [`Trims::gain`] for this cell.
    fn on_coming_trims(&self, cal: &Calibration) -> [f32; 5] {
        let mut out = [1.0; 5];
        if cal.adapt().enabled < 0.5 {
            return out;
        }
        for (u, trim) in Upshift::ALL.iter().zip(out.iter_mut()) {
            let own = 1.0 + *u.pick(&self.gain_pct) / 100.0;
            let element = 1.0 + element_gain_pct(&self.gain_pct, u.on_coming()) / 100.0;
            if own != element && element > 0.0 {
                *trim = own / element;
            }
        }
        out
    }

    /// [`Learned::trims`] for this cell.
    fn trims(&self, cal: &Calibration, band: usize) -> Trims {
        if cal.adapt().enabled < 0.5 {
            return Trims::NONE;
        }
        let mut release_bar = [0.0; 5];
        for (r, per_band) in release_bar.iter_mut().zip(&self.release_bar) {
            *r = per_band.get(band).copied().unwrap_or(0.0);
        }
        let mut own_gain = [1.0; 5];
        for (g, pct) in own_gain.iter_mut().zip(&self.gain_pct) {
            *g = 1.0 + pct / 100.0;
        }
        Trims {
            gain: self.on_coming_trims(cal),
            own_gain,
            release_bar,
        }
    }

    /// [`Learned::apply_to`] for this cell.
    fn apply_to(&self, c: &mut Calibration, band: usize) {
        if c.adapt().enabled < 0.5 {
            return;
        }
        let (ft_range, kp_range, kiss_range, gain_range) =
            (FT_RANGE, KP_RANGE, KISS_RANGE, GAIN_RANGE);
        for u in Upshift::ALL {
            let e = u.on_coming();
            let set = u.pick_mut(&mut c.upshift);
            let ft = u.pick(&self.fill_time_ms).get(band).copied().unwrap_or(0.0);
            let kp = *e.pick(&self.kiss_bar);
            // At every load point: the offsets are already this load's.
            for v in &mut set.fill_fast_time_ms {
                *v = within(*v + ft, ft_range);
            }
            for v in &mut set.fill_kiss_pressure_bar {
                *v = within(*v + kp, kp_range);
            }
        }
        for e in Element::ALL {
            let el = e.pick_mut(&mut c.element);
            // Below MaxP too, as every image must have it.
            let (lo, hi) = kiss_range;
            el.kiss_pressure_bar = within(
                el.kiss_pressure_bar + *e.pick(&self.kiss_bar),
                (lo, hi.min(el.max_pressure_bar - KISS_BELOW_MAX_BAR)),
            );
            el.torque_gain_nm_per_bar = within(
                el.torque_gain_nm_per_bar * (1.0 + element_gain_pct(&self.gain_pct, e) / 100.0),
                gain_range,
            );
        }
    }
}

/// The gain correction an element runs on outside its upshifts' own on-coming control: the
/// lowest its upshifts learned (most pressure per N·m, the holding side); 0 for an element
/// that is no upshift's on-coming.
pub fn element_gain_pct(per_upshift: &[f32; 5], e: Element) -> f32 {
    let mut lowest: Option<f32> = None;
    for u in Upshift::ALL {
        if u.on_coming() == e {
            let g = *u.pick(per_upshift);
            lowest = Some(lowest.map_or(g, |l| l.min(g)));
        }
    }
    lowest.unwrap_or(0.0)
}

/// How far below MaxP a learned kiss point stays (bar).
const KISS_BELOW_MAX_BAR: f32 = 0.1;

/// The declared ranges of the parameters the offsets move: the table's own (one source of
/// truth), found when compiling.
const FT_RANGE: (f32, f32) = range_of(UpshiftCal::ITEMS, "fill_fast_time_ms");
const KP_RANGE: (f32, f32) = range_of(UpshiftCal::ITEMS, "fill_kiss_pressure_bar");
const KISS_RANGE: (f32, f32) = range_of(ElementCal::ITEMS, "kiss_pressure_bar");
const GAIN_RANGE: (f32, f32) = range_of(ElementCal::ITEMS, "torque_gain_nm_per_bar");
/// The deepest release a shift takes (bar): AdptRelLim's largest allowed value.
pub const RELEASE_MAX_BAR: f32 = range_of(AdaptCal::ITEMS, "release_limit_bar").1;

/// The declared range of a field of a group (the widest range if the table has no such
/// field; the tests check that each does).
// Loop indices stay below the lengths; evaluated when compiling only.
#[allow(clippy::indexing_slicing, clippy::arithmetic_side_effects)]
const fn range_of(items: &[ItemDesc], field: &str) -> (f32, f32) {
    let mut k = 0;
    while k < items.len() {
        let f = items[k].field.as_bytes();
        let want = field.as_bytes();
        if f.len() == want.len() {
            let mut i = 0;
            let mut same = true;
            while i < f.len() {
                if f[i] != want[i] {
                    same = false;
                }
                i += 1;
            }
            if same {
                return (items[k].min, items[k].max);
            }
        }
        k += 1;
    }
    (f32::MIN, f32::MAX)
}

fn within(x: f32, (lo, hi): (f32, f32)) -> f32 {
    clamp(x, lo, hi)
}

/// The oil-temperature band of `t_degc`.
pub fn band(a: &AdaptCal, t_degc: f32) -> usize {
    let [b1, b2] = a.oil_band_degc;
    if t_degc < b1 {
        0
    } else if t_degc < b2 {
        1
    } else {
        2
    }
}

/// Steps of a load share per span between two points: the share is rounded to them, so that a throttle
/// held steady between shifts keeps the shifts' calibration, and one that wanders rebuilds it
/// at most this many times across the axis.
const LOAD_SHARE_STEPS: f32 = 16.0;

/// Where throttle `throttle_pct` stands on AdptLoadAxis, in cells: k at its k-th point (0 at
/// or below the first, LOADS − 1 at or above the last), linear between two points (rounded to
/// 1/16 of the span); 0 for a reading that is not a number.
pub fn load_share(a: &AdaptCal, throttle_pct: f32) -> f32 {
    let p = a.load_axis_pct;
    p.iter()
        .zip(p.iter().skip(1))
        .map(|(lo, hi)| share_on([*lo, *hi], throttle_pct))
        .sum()
}

/// The second point's share at `throttle_pct` between two points of a load axis (UpLoadAxis,
/// or a span of AdptLoadAxis): 0 at or below its first point, 1 at or above its second, linear between
/// (rounded to 1/16); 0 for a reading that is not a number.
pub fn share_on(axis: [f32; 2], throttle_pct: f32) -> f32 {
    let [lo, hi] = axis;
    let span = hi - lo;
    let x = if span > 0.0 {
        clamp((throttle_pct - lo) / span, 0.0, 1.0)
    } else {
        0.0
    };
    // x ≥ 0, so the cast rounds to nearest; casts saturate.
    ((x * LOAD_SHARE_STEPS + 0.5) as u32) as f32 / LOAD_SHARE_STEPS
}

/// The cell a position on the load axis is nearest (the lower at an even share): where a
/// shift is filed for the host's per-cell figures and its step reported.
pub fn load(a: &AdaptCal, throttle_pct: f32) -> usize {
    nearest(load_share(a, throttle_pct))
}

/// [`load`] of a position.
pub fn nearest(load: f32) -> usize {
    (1..LOADS).filter(|k| load > *k as f32 - 0.5).count()
}

/// Each cell's weight at position `load` on the load axis (clamped to the axis; not a
/// number: the first cell): linear between the two cells it lies between, 0 elsewhere.
pub fn weights(load: f32) -> [f32; LOADS] {
    let x = clamp(load, 0.0, (LOADS - 1) as f32);
    let mut w = [0.0; LOADS];
    for (k, wk) in w.iter_mut().enumerate() {
        *wk = (1.0 - abs(x - k as f32)).max(0.0);
    }
    w
}

/// A curve over AdptLoadAxis at position `load`: its points interpolated.
fn on_axis(v: &[f32; LOADS], load: f32) -> f32 {
    weights(load).iter().zip(v).map(|(w, x)| w * x).sum()
}

/// What one shift taught.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Step {
    pub upshift: Option<Upshift>,
    pub band: usize,
    pub load: usize,
    pub fill_time_ms: f32,
    pub kiss_bar: f32,
    pub gain_pct: f32,
    /// The off-going's release step (bar).
    pub release_bar: f32,
    /// Why nothing was learned, if so.
    pub skipped: Option<Skip>,
}

impl Step {
    /// Whether any offset moved: the region is to be written and the shifts' calibration
    /// rebuilt. Every learned quantity counts, the release alone too.
    pub fn moved(&self) -> bool {
        [
            self.fill_time_ms,
            self.kiss_bar,
            self.gain_pct,
            self.release_bar,
        ]
        .iter()
        .any(|x| *x != 0.0)
    }
}

/// Why a shift taught nothing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Skip {
    Disabled,
    UpshiftOff,
    ThrottleWindow,
    NotPowerOnUpshift,
    Fault,
    Aborted,
    ThrottleMoved,
    OilTemperature,
}

impl Skip {
    pub const fn name(self) -> &'static str {
        match self {
            Skip::Disabled => "adaptation off",
            Skip::UpshiftOff => "adaptation off for this upshift",
            Skip::ThrottleWindow => "throttle outside the window",
            Skip::NotPowerOnUpshift => "not a power-on upshift",
            Skip::Fault => "a fault during the shift",
            Skip::Aborted => "the shift did not finish",
            Skip::ThrottleMoved => "throttle not steady",
            Skip::OilTemperature => "oil outside the window",
        }
    }
}

/// One bounded step toward `-error` (error in tolerances; a step of `max` at most).
fn step_of(error_tols: f32, max: f32) -> f32 {
    if !error_tols.is_finite() {
        return 0.0;
    }
    clamp(-error_tols * GAIN_PER_TOL * max, -max, max)
}

/// Learns from one shift, in the load cells it ran on (each its share): returns the step taken
/// in the nearest (zero and the reason if none). Only a shift fit to teach does: adaptation and
/// the upshift's own on in a cell it ran on, no fault, throttle steady and within the window
/// the thresholds were calibrated in, oil within its window, the shift run to its end (or taken back on a flare: the flare's
/// bounded step).
pub fn learn(l: &mut Learned, o: &Observation, cal: &Calibration) -> Step {
    let a = cal.adapt();
    // Not a number: the first cell (clamp's low end), as `weights` has it.
    let load = clamp(o.load, 0.0, (LOADS - 1) as f32);
    let mut s = Step {
        upshift: o.upshift,
        band: o.band,
        load: nearest(load),
        ..Step::default()
    };
    let Some(u) = o.upshift else {
        s.skipped = Some(Skip::NotPowerOnUpshift);
        return s;
    };
    let us = cal.adapt_shift(u);
    // Between the axis points the thresholds are the curves' interpolation, and each cell in
    // which the upshift learns takes a share of the step: its weight over the sum of squared
    // weights (at least 1/2), at most the whole step. The offsets the shift runs on (the cells'
    // weighted sum) then move by 0.85-1 of the step when both cells learn (the whole step at
    // the points and halfway, where each cell takes it); a cell that does not learn keeps its
    // offsets, and the other moves them by its weight's part only.
    let kiss_dip_tol = on_axis(&us.kiss_dip_tol_rpm_s, load);
    let tp_dip_tol = on_axis(&us.tp_dip_tol_rpm_s, load);
    let tp_end_tol_rpm_s = on_axis(&us.tp_end_tol_rpm_s, load);
    let trim_ref = on_axis(&us.sp_trim_ref_pct, load);
    let sync_rate_rpm_s = on_axis(&us.sync_rate_rpm_s, load);
    let mut taught = weights(load);
    let norm: f32 = taught.iter().map(|w| w * w).sum();
    for (w, on) in taught.iter_mut().zip(us.enabled) {
        *w = if on >= 0.5 && norm > 0.0 {
            (*w / norm).min(1.0)
        } else {
            0.0
        };
    }
    let mut l = Teach {
        learned: l,
        weights: taught,
        report: s.load,
        probe: false,
        spent_flare_gain: None,
        release_bar: 0.0,
    };
    let [oil_lo, oil_hi] = a.oil_window_degc;
    let [thr_lo, thr_hi] = a.throttle_window_pct;
    // The switch is a curve too: on where it reads at least 1/2 (an upshift on in one cell
    // only learns from halfway towards it on, and there in that cell alone).
    let skip = if a.enabled < 0.5 {
        Some(Skip::Disabled)
    } else if on_axis(&us.enabled, load) < 0.5 || taught.iter().all(|w| *w <= 0.0) {
        Some(Skip::UpshiftOff)
    } else if o.fault {
        Some(Skip::Fault)
    } else if o.throttle_span_pct.is_nan() || o.throttle_span_pct > a.throttle_band_pct {
        Some(Skip::ThrottleMoved)
    } else if !(o.throttle_pct >= thr_lo && o.throttle_pct <= thr_hi) {
        Some(Skip::ThrottleWindow)
    } else if !(o.oil_temp_degc >= oil_lo && o.oil_temp_degc <= oil_hi) {
        Some(Skip::OilTemperature)
    } else if o.aborted && !o.flared_out {
        Some(Skip::Aborted)
    } else {
        None
    };
    if skip.is_some() {
        s.skipped = skip;
        return s;
    }
    // A flare the monitor measured in the fill and torque phase — the turbine above the old
    // gear, before any limit or take-back acted — is read the same whatever ended the shift:
    // its sign is unambiguous (the on-coming could not take the torque: its fill or kiss point
    // is short), and the step it asks for, bounded per shift, is toward more capacity.
    let flare = excess(o.flare_rpm, us.flare_tol_rpm.max(1.0));
    // A speed phase that ran to T5, or near it: the element carries less per bar than
    // believed; one gain step down.
    let timed = o.sp_ms > 0 && o.sp_target_ms > 0.0;
    let limit_ms = o.sp_hold_ms.max(o.sp_target_ms);
    let long = timed && (o.sp_timeout || o.sp_ms as f32 > SP_SLOW_SHARE * limit_ms);
    // For the torque gain, a phase that came near T5 is not slow while the loop took pressure
    // off all along (a trim far below the reference): the element carried more per bar than
    // believed, and the feed-forward the loop fought is what stretched the phase (D5D6 at 30 %
    // on a 200 ms plan: μ +14 %, trim −27 %, t_sp 262 ms with the gain held by this rule
    // against the trim's, 229 ms on a unit whose gain could follow). One that ran to T5 is.
    let tol = a.sp_tol_pct.max(0.5);
    // At most the other way's: wider, a phase near T5 with its trim between the two would be
    // neither slow nor fast and teach nothing.
    let tol_low = a.sp_tol_low_pct.max(0.5).min(tol);
    let trim_pct = o.sp_trim_pct().unwrap_or(trim_ref);
    // Where the off-going is the one-way clutch the ratio change begins before the phase sees
    // it, by more at light load (D1D2: 24 ms at 15 %, 16 at 30 %; the lag is read there only,
    // within the monitor's bounds, and the phase timer alone is the change elsewhere). Past
    // CHANGE_SLOW_SHARE of T5 it is slow too, unless the trim asks the gain toward less
    // pressure (below the reference by AdptSpTrimTolLo): there the torque phase took the
    // reaction early — too much pressure — and the turbine drifted off the old gear before the
    // speed phase began (seed 3's D1D2 #8 at 15 %: lag 40–100 ms, trim −3 %; its gain stepped
    // toward less pressure brings t_sp 260 → 240 ms).
    let lag_ms = if u.off_going().is_none() && o.sp_lag_ms.is_finite() {
        clamp(o.sp_lag_ms, 0.0, LAG_MAX_MS)
    } else {
        0.0
    };
    let change_ms = o.sp_ms as f32 + lag_ms;
    let change_long = timed && change_ms > CHANGE_SLOW_SHARE * limit_ms;
    // Near slow (below): past SP_SLOW_SHARE of T5, the trim not below its reference by more
    // than AdptSpTrimTol.
    let near_slow = timed && trim_pct >= trim_ref - tol && change_ms > SP_SLOW_SHARE * limit_ms;
    let slow = (long && (o.sp_timeout || trim_pct >= trim_ref - tol))
        || (change_long && trim_pct >= trim_ref - tol_low);
    let slow_step = -a.gain_step_pct * GAIN_PER_TOL;
    if o.flared_out {
        // Taken back on a flare after a slow speed phase, with none in the fill and torque
        // phase: the hand-over was on time, the on-coming could not carry the speed phase's
        // torque (units of low friction at high load: D3D4 at 50 %, μ −15…−20 %) — a gain step,
        // and nothing on the fill, which was not short.
        if flare <= 0.0 && long {
            return l.apply(o, a, u, [0.0, 0.0, slow_step], false, s);
        }
        // Taken back on a flare: the fill was far too short. The flare's own step up of the
        // kiss point and fill time, at least the conservative one after a phase limit; and
        // the gain's step too if the speed phase was slow as well.
        let least = TIMEOUT_STEP_SHARE * GAIN_PER_TOL;
        let dkp = step_of(-flare, a.kiss_step_bar).max(least * a.kiss_step_bar);
        let dft = (0.25 * step_of(-flare, a.fill_step_ms)).max(least * a.fill_step_ms);
        let dg = if long { slow_step } else { 0.0 };
        return l.apply(o, a, u, [dft, dkp, dg], true, s);
    }
    // What a well-filled shift looks like to the controller: the fast fill stops short of the
    // plates (no dip), the kiss pressure finishes the stroke without pressing them (no drag at
    // the kiss stage's end), and the output feels the on-coming soon after the torque phase
    // begins. Each error below is in tolerances, > 0 when it shows.
    // The fast fill reached the plates (touch), or pressed them at FP: too long.
    let [touch, overfill] = us.fast_dip_rpm_s;
    // Or the turbine fell below the old gear in the fast fill: the on-coming gripped at FP
    // and the off-going slipped under it (at light load the output hardly shows it).
    let pressed_at_fp = excess(o.fast_dip_rpm_s, overfill.max(1.0));
    // The kiss pressure presses the plates: above the return spring by more than the seals.
    let pressing = excess(o.kiss_dip_rpm_s, kiss_dip_tol.max(1.0));
    // Or the fill tied the turbine up against the car past AdptTieTol with the kiss pressure
    // not pressing: the fast fill reached the plates. Not on a flare: an off-going that slips
    // lets the output fall below its line too, and the reading assumes it holds.
    let tied = if pressing > 0.0 || flare > 0.0 {
        0.0
    } else {
        excess(o.fill_tie_rpm, us.fill_tie_tol_rpm.max(1.0))
    };
    let overfilled = pressed_at_fp
        .max(excess(o.fast_sag_rpm, us.sag_tol_rpm.max(1.0)))
        .max(tied);
    // The piston still stroking when the torque phase began: it bites with the pressure past
    // its kiss point, and the driveline answers the step deeper than a ramp — read only on a
    // fill that showed no early sign (an on-coming already gripping deepens the torque phase's
    // dip too). Or the off-going letting go before the on-coming could take the torque.
    let early = overfilled > 0.0 || pressing > 0.0;
    // Nor after a kiss stage that ended at the plates: the stroke was done before the torque
    // phase began (the reading's bound per load cell, AdptBiteTouch). A kiss dip that is not a
    // number says nothing, and the dip is read (a late fill missed costs more than one read).
    let bite_touch_rpm_s = on_axis(&us.bite_touch_rpm_s, load);
    let touched = o.kiss_dip_rpm_s >= bite_touch_rpm_s;
    let bite = if early || touched {
        0.0
    } else {
        excess(o.tp_dip_rpm_s, tp_dip_tol.max(1.0))
    };
    // The fast fill at the plates (its dip, not the sag: a sag is an on-coming gripping) and
    // still a bite past AdptFallBack, with the kiss stage's end clear of the plates (below
    // AdptBiteTouch; a kiss dip that is not a number shows nothing): the spring pushed the
    // piston back off the plates in the kiss stage (its kiss pressure below the unit's spring),
    // so it stroked again in the torque phase.
    let clear_at_kiss_end = o.kiss_dip_rpm_s < bite_touch_rpm_s;
    let fall_back_rpm_s = on_axis(&us.fall_back_dip_rpm_s, load);
    let fell_back = if pressed_at_fp > 0.0 && clear_at_kiss_end && o.tp_dip_rpm_s > fall_back_rpm_s
    {
        (o.tp_dip_rpm_s - fall_back_rpm_s) / tp_dip_tol.max(1.0)
    } else {
        0.0
    };
    let late = bite.max(flare);
    // Kiss point: it decides whether the kiss stage finishes the stroke (too low, the spring
    // pushes the piston back) and whether it then presses the plates (too high).
    // Or a one-way-clutch upshift's ratio change began long before the speed phase saw it
    // (past AdptLagPress): the on-coming took the reaction in the kiss stage, which at part
    // load the output hardly shows. Only on a phase that kept its plan with no limit: a slip
    // that grows slowly (low friction, a fill late by 150 ms) reads a long lag too, and there
    // it stepped the kiss points of strong springs down (0.16–0.18 bar strong, to −0.11 bar).
    let on_plan = !o.timeout && o.sp_ms > 0 && o.sp_ms as f32 <= o.sp_target_ms;
    let lag_pressing = if on_plan {
        excess(lag_ms, a.lag_press_ms.max(1.0))
    } else {
        0.0
    };
    let mut dkp = if pressing > 0.0 || lag_pressing > 0.0 {
        // The drag is small beside the dips of a fill's timing: at least half a step.
        step_of(pressing.max(lag_pressing).max(1.0), a.kiss_step_bar)
    } else if late > 0.0 || fell_back > 0.0 {
        step_of(-late.max(fell_back).max(0.5), a.kiss_step_bar)
    } else {
        0.0
    };
    // Fill time: shorter while the fast fill reaches the plates; longer while the fill is short
    // (a larger volume than believed) — the whole step on a bite past AdptBiteSure after a fast
    // fill that stayed clear of the plates (it has room to grow, and past that value the bite
    // was measured to be a late fill's), else a quarter as fast as the kiss point (a flare, or
    // a bite an on-time fill's as often as a late one's).
    let sure = bite > 0.0
        && flare <= 0.0
        && o.fast_dip_rpm_s < touch
        && o.tp_dip_rpm_s > on_axis(&us.bite_sure_rpm_s, load);
    let mut dft = if overfilled > 0.0 {
        // At least AdptFtBack: a reading that lags the touch (D1D2's blind probes).
        step_of(overfilled.max(0.5), a.fill_step_ms).min(-us.fill_back_ms)
    } else if late > 0.0 && pressing <= 0.0 {
        let share = if sure { 1.0 } else { 0.25 };
        share * step_of(-late.max(0.5), a.fill_step_ms)
    } else if o.fast_dip_rpm_s < touch
        && pressing <= 0.0
        && o.kiss_dip_rpm_s < us.kiss_touch_rpm_s
        && o.fill_tie_rpm < us.fill_tie_touch_rpm
    {
        // Nothing wrong, the fast fill stopped clear of the plates, and the kiss stage did not
        // end at them: probe toward the touch, so that the fast fill takes up as much of the
        // clearance as it can (what is left the kiss stage must fill, at its low pressure,
        // slowly). Not after a step down (the last fill-time step was an overfill's; each cell
        // by its own memory, in `Teach::apply`): the touch once found is not sought again —
        // each return to it costs a shift with a tie-up — until a reading moves the fill time
        // up again.
        l.probe = true;
        us.fill_probe_ms
    } else {
        0.0
    };
    // Torque gain: from the speed phase — one near T5 (the element carries less per bar than
    // believed), or a trim off its reference: above it by more than AdptSpTrimTol, below it
    // by more than AdptSpTrimTolLo, each error counted in its own tolerances.
    let mut dg = 0.0;
    if o.sp_ms > 0 && o.sp_target_ms > 0.0 {
        if slow {
            dg = slow_step;
        } else if trim_pct > trim_ref + tol {
            dg = step_of(excess(trim_pct - trim_ref, tol).max(0.5), a.gain_step_pct);
        } else if trim_pct < trim_ref - tol_low {
            // Toward less pressure on less evidence: a gain too low ties the hand-over's end
            // up unseen, one too high shows (a slow speed phase, a flare) and steps back.
            dg = step_of(
                -excess(trim_ref - trim_pct, tol_low).max(0.5),
                a.gain_step_pct,
            );
        }
    }
    // The hand-over's end: a clutch-to-clutch fill not late (no bite, flare or fall-back)
    // whose on-coming pulled the output's slope down past the tolerance as the torque phase
    // ended took more than the input torque — the torque estimate high, or the element
    // stronger in the hand-over than the speed phase shows. A gain step toward less pressure —
    // the whole step with the speed phase's trim below its reference, half between it and
    // AdptSpTrimTol above it, where the trim by itself teaches nothing — unless the speed phase
    // says the gain is high already: a trim past that tolerance (its own step down), or a
    // phase near T5 — the gain's other readings win, and any step they ask for toward more
    // pressure comes with one of those. With no trim read, nothing. Not after a phase limit.
    // An early fill (overfill, drag) steps it too, beside the fill's own step: kept out, D2D3
    // at 50 % gained on seed 3 (78 / 77 → 80 / 78 %) and lost a unit to T5 on seed 2 with wear.
    let pulling = u.off_going().is_some()
        && late <= 0.0
        && fell_back <= 0.0
        && !o.timeout
        && excess(o.tp_end_dip_rpm_s, tp_end_tol_rpm_s.max(1.0)) > 0.0;
    if let (true, false, Some(trim)) = (pulling, long, o.sp_trim_pct()) {
        if trim < trim_ref {
            dg = dg.max(a.gain_step_pct);
        } else if trim <= trim_ref + tol {
            dg = dg.max(GAIN_PER_TOL * a.gain_step_pct);
        }
    }
    // A ratio change past SP_SLOW_SHARE of T5 is near slow: no step toward less pressure,
    // unless the trim is below its reference by more than AdptSpTrimTol (the loop took
    // pressure off all along). So past it, with the trim between AdptSpTrimTol and
    // AdptSpTrimTolLo below its reference, the gain rests: a slow step that left the trim just
    // under its guard was stepped back by the trim's step toward less pressure on the next
    // shift, and the two took turns (D1D2 at 30 % before this band, seeds 1–4: 8–18 of 64 units
    // a population alternating ±0.25 … 0.75 % over shifts 10–20). On a clutch-to-clutch
    // upshift (no lag) a phase this long with such a trim is slow already.
    if dg > 0.0 && near_slow {
        dg = 0.0;
    }
    // A lock-up already as hard as the driveline takes (the slip's approach to synchronism
    // past AdptSyncRate): no step toward more pressure, which would make it harder still —
    // unless T5 fired (after synchronism the slip can leave SyncSlip again and the phase run
    // into the limit), or the phase with its confirmation of synchronism (SyncTm) came within
    // 2 ms of T5: held there, a unit whose friction wears runs into the limit. A flare with
    // the kiss point at its limit still takes its gain step (`Teach::apply`): the capacity
    // is short, whatever the lock-up.
    let hard = o.approach_rpm_s >= sync_rate_rpm_s;
    let confirmed_ms = o.sp_ms as f32 + cal.shift_ctl().sync_ms;
    if dg < 0.0 && hard && !o.sp_timeout && confirmed_ms < o.sp_hold_ms - SYNC_CONFIRM_MARGIN_MS {
        dg = 0.0;
    }
    // And on a phase that kept its plan (no longer than SPOC1TrgTm, no limit) with a ratio
    // change not near slow, a fill not late and a trim not past its tolerance above the
    // reference (the loop adding pressure says the gain is high already), half a step toward
    // less: the lock-up's swing is the goal the unit misses first.
    if hard
        && !long
        && !near_slow
        && !o.timeout
        && late <= 0.0
        && trim_pct <= trim_ref + tol
        && o.sp_ms > 0
        && o.sp_ms as f32 <= o.sp_target_ms
    {
        dg = dg.max(GAIN_PER_TOL * a.gain_step_pct);
    }
    // The off-going still held as the hand-over ended (the gear set pulled against it): in
    // this upshift and oil band it lets go sooner, half a step at least — in oil colder than
    // AdptRelOilMax only. Cold oil slows the off-going's exhaust after its ramp; warmer, a
    // pull is the gain's or the torque estimate's, and read as the release it crept on the
    // reading's noise (D2D3 at 50 % with every band learning: median −0.04 bar by shift 40,
    // following the torque estimate's error more than the spring).
    if pulling && o.oil_temp_degc < a.release_oil_max_degc {
        l.release_bar = step_of(
            excess(o.tp_end_dip_rpm_s, tp_end_tol_rpm_s.max(1.0)).max(1.0),
            a.kiss_step_bar,
        );
    }
    if o.timeout && flare <= 0.0 {
        // A shift that hit a limit says little about how far the fill is off: only its sign,
        // by a fraction of a step (unless it flared, above).
        dft = sign_or_zero(dft) * TIMEOUT_STEP_SHARE * a.fill_step_ms * GAIN_PER_TOL;
        dkp = sign_or_zero(dkp) * TIMEOUT_STEP_SHARE * a.kiss_step_bar * GAIN_PER_TOL;
    }
    // A flare that asks the kiss point up, in a cell whose on-coming kiss point stands at its
    // limit: there the kiss step that answers a flare is spent (`Teach::apply`, per cell).
    if flare > 0.0 && dkp > 0.0 {
        l.spent_flare_gain = Some(slow_step);
    }
    l.apply(o, a, u, [dft, dkp, dg], flare > 0.0, s)
}

/// How near its limit a kiss point counts as at it (bar): a thousandth of a bar, below any
/// step's share that moves it.
const KISS_AT_LIMIT_BAR: f32 = 0.001;

/// The cells a shift teaches, with their shares of its step (0 for a cell it does not teach),
/// and the cell whose applied step it reports (the nearest).
struct Teach<'a> {
    learned: &'a mut Learned,
    weights: [f32; LOADS],
    report: usize,
    /// The fill-time step is a probe toward the touch: not taken in a cell whose last
    /// fill-time step was down.
    probe: bool,
    /// The shift flared and asks the kiss point up: in a cell whose on-coming kiss point is at
    /// its limit, no fill-time step down and, unless the gain's own step is toward less
    /// pressure, this gain step (toward more pressure).
    spent_flare_gain: Option<f32>,
    /// The off-going's release step (bar): down on a pulling hand-over's end.
    release_bar: f32,
}

impl Teach<'_> {
    /// [`apply_step`] in each cell that learns, its step scaled by the cell's share; returns
    /// the reported cell's (the other's if the reported cell does not learn).
    fn apply(
        &mut self,
        o: &Observation,
        a: &AdaptCal,
        u: Upshift,
        step: [f32; 3],
        flared: bool,
        s: Step,
    ) -> Step {
        let mut out = s;
        let mut got = false;
        for (k, w) in self.weights.into_iter().enumerate() {
            if w <= 0.0 {
                continue;
            }
            let cell = self.learned.at_mut(k);
            let mut scaled = step.map(|x| x * w);
            if self.probe && u.pick(&cell.memory)[0] < 0.0 {
                scaled[0] = 0.0;
            }
            // The kiss step is spent: the fast-fill dip a flaring shift reads beside its flare
            // is no overfill to act on — stepped down on it, the fill time deepened the flare
            // shift after shift (D3D4 at 50 %, μ −18 % and wearing, torque estimate −9 %: +125
            // → +154 rpm over five shifts, the fill time 30 ms shorter each). What is left is
            // the capacity per bar. A gain step toward less pressure (a trim far below its
            // reference) is kept: the speed phase measured the capacity, the flare did not.
            let kiss = *u.on_coming().pick(&cell.kiss_bar);
            if let (Some(g), true) = (
                self.spent_flare_gain,
                kiss >= a.kiss_limit_bar - KISS_AT_LIMIT_BAR,
            ) {
                scaled[0] = scaled[0].max(0.0);
                if scaled[2] <= 0.0 {
                    scaled[2] = scaled[2].min(g * w);
                }
            }
            let mut r = apply_step(cell, o, a, u, scaled, flared, s);
            // The release, in the shift's band: down by its step's share; back up on a flare
            // by the kiss step the flare asked (the off-going let go too soon; asked, not
            // applied: an on-coming kiss point at its limit takes no step, the release must),
            // never above the kiss point.
            let up = if flared { scaled[1].max(0.0) } else { 0.0 };
            if u.off_going().is_some() {
                if let Some(rel) = u.pick_mut(&mut cell.release_bar).get_mut(o.band) {
                    let lim = a.release_limit_bar.min(a.kiss_limit_bar);
                    let new = clamp(*rel + self.release_bar * w + up, -lim, 0.0);
                    r.release_bar = new - *rel;
                    *rel = new;
                }
            }
            if k == self.report || !got {
                out = r;
                got = true;
            }
        }
        out
    }
}

/// Adds one step (fill time, kiss point, gain) to the offsets, each kept within its limit;
/// returns what was applied. After a flare the off-going element's kiss point takes the kiss
/// point's step up too: the turbine ran above the old gear because the off-going let go before
/// the on-coming had the torque — a short on-coming, or an off-going whose return spring is
/// stronger than drawn, so that it opens while its ramp still plans capacity. An off-going
/// that opens early and is cured only by the on-coming leaves the torque with an on-coming that
/// carries little more than the load: the speed change hangs after the release (measured on
/// D4D5: t_sp 254–276 ms with the controller's own speed phase at 183–197 ms). An element that
/// is no upshift's on-coming (C1) learns its kiss point only this way.
fn apply_step(
    l: &mut Cell,
    o: &Observation,
    a: &AdaptCal,
    u: Upshift,
    [dft, dkp, dg]: [f32; 3],
    flared: bool,
    mut s: Step,
) -> Step {
    let e = u.on_coming();
    let [m_ft, m_kp, m_g] = u.pick_mut(&mut l.memory);
    let mut dft = settle(m_ft, dft);
    let mut dkp = settle(m_kp, dkp);
    let mut dg = settle(m_g, dg);
    let slot = u.pick_mut(&mut l.fill_time_ms);
    if let Some(ft) = slot.get_mut(o.band) {
        let new = clamp(*ft + dft, -a.fill_limit_ms, a.fill_limit_ms);
        dft = new - *ft;
        *ft = new;
    }
    let kp = e.pick_mut(&mut l.kiss_bar);
    let new = clamp(*kp + dkp, -a.kiss_limit_bar, a.kiss_limit_bar);
    dkp = new - *kp;
    *kp = new;
    if let (true, Some(og)) = (flared && dkp > 0.0, u.off_going()) {
        let k = og.pick_mut(&mut l.kiss_bar);
        *k = clamp(*k + dkp, -a.kiss_limit_bar, a.kiss_limit_bar);
    }
    let g = u.pick_mut(&mut l.gain_pct);
    let new = clamp(*g + dg, -a.gain_limit_pct, a.gain_limit_pct);
    dg = new - *g;
    *g = new;
    let n = u.pick_mut(&mut l.shifts);
    *n = n.saturating_add(1);
    s.fill_time_ms = dft;
    s.kiss_bar = dkp;
    s.gain_pct = dg;
    s
}

/// Smallest share of the step size a quantity settles to.
const MIN_STEP_SHARE: f32 = 0.25;
/// Growth of the share per step along the last one.
const STEP_SHARE_GROWTH: f32 = 1.25;

/// Scales a step by its quantity's share, halved when the step reverses the last one and
/// grown back when it follows it; `m` keeps the direction and share.
fn settle(m: &mut f32, step: f32) -> f32 {
    if !step.is_finite() || step == 0.0 {
        return 0.0;
    }
    let last = *m;
    let share = if last == 0.0 || !last.is_finite() {
        1.0
    } else if (last > 0.0) != (step > 0.0) {
        (abs(last) * 0.5).max(MIN_STEP_SHARE)
    } else {
        (abs(last) * STEP_SHARE_GROWTH).min(1.0)
    };
    *m = if step > 0.0 { share } else { -share };
    step * share
}

/// How far `x` is beyond `tol`, in tolerances (0 within; NaN counts as nothing measured).
fn excess(x: f32, tol: f32) -> f32 {
    if x.is_finite() && x > tol {
        (x - tol) / tol
    } else {
        0.0
    }
}

fn sign_or_zero(x: f32) -> f32 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// What the monitor reads each tick.
#[derive(Clone, Copy, Debug)]
pub struct Seen {
    pub shift: Option<ShiftInfo>,
    pub phase: Phase,
    pub turbine_rpm: f32,
    pub output_rpm: f32,
    pub throttle_pct: f32,
    pub oil_temp_degc: f32,
    /// The oil band and load-axis position the shifts' calibration was built for this tick.
    pub band: usize,
    pub load: f32,
    /// The Table 2 sets' high-load share (UpLoadAxis) the shift runs on.
    pub set_load: f32,
    /// A signal or gear check pending or qualified, or a fallback active (other than a
    /// shift taken back on a flare).
    pub fault: bool,
    /// The shift flare check took the shift back (and no signal was at fault).
    pub flare_out: bool,
    /// A phase limit fired, and whether it was the speed phase's T5.
    pub timeout: bool,
    pub sp_timeout: bool,
    /// The speed phase's trim and the feed-forward above the kiss point (bar).
    pub sp_trim_bar: f32,
    pub sp_ff_bar: f32,
    pub dt_ms: u32,
}

/// Watches power-on upshifts and hands over one [`Observation`] when each ends.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Monitor {
    active: Option<Active>,
    history: History,
    /// Time since the last shift ended (ms, saturating): the level before a shift must not
    /// reach back into the one before it.
    quiet_ms: u32,
}

#[derive(Clone, Debug, PartialEq)]
struct Active {
    info: ShiftInfo,
    o: Observation,
    t_ms: u32,
    fast_ms: u32,
    period_ms: u32,
    /// Output speed at the fill's start (rpm).
    level_from_rpm: f32,
    /// End of the kiss stage (ms), and the output speed and time where its last
    /// [`HOLD_WINDOW_MS`] began.
    fill_ms: u32,
    hold_from_rpm: f32,
    hold_from_ms: u32,
    sp_n: u32,
    /// The output's slope over the kiss stage's end (rpm/s): the torque phase's reference.
    kiss_rate_rpm_s: f32,
    window: Window,
    throttle_min: f32,
    throttle_max: f32,
    phase: Phase,
    phase_start_ms: u32,
    /// The speed phase's latest slips against the new gear (rpm), one per tick.
    slips: Deque<f32, APPROACH_TICKS>,
    /// The slip against the old gear at the speed phase's start (rpm), kept until the lag is
    /// read (None: not a one-way-clutch upshift, or read).
    lag_from_rpm: Option<f32>,
    reached_end: bool,
    /// The torque phase's 20 ms slopes, the latest [`TP_SLOPES`] (rpm/s), and how many
    /// windows it had: its last quarter is read when it ends.
    tp_slopes_rpm_s: Deque<f32, TP_SLOPES>,
    tp_windows: usize,
    /// The output's slope over the whole revolutions before the shift began (None: not yet
    /// kept, or the shaft too slow): the level, free of the tone wheel's pitch errors.
    level_turns: Option<f32>,
    /// The line the output would follow with nothing engaging (None with no level over whole
    /// revolutions).
    line: Option<Line>,
}

/// A straight line of the output's speed through the mean over the whole revolution up to a
/// shift's first tick, at the level's slope.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Line {
    /// The mean (rpm), and that revolution's middle (ms on the shift's clock, whose first tick
    /// is one period).
    from_rpm: f32,
    from_ms: f32,
    rpm_per_s: f32,
}

impl Line {
    fn at(&self, t_ms: u32) -> f32 {
        self.from_rpm + self.rpm_per_s * (t_ms as f32 - self.from_ms) * 1e-3
    }
}

impl Monitor {
    /// Takes over another monitor's output-speed readings (its shift, if any, stays its own).
    pub fn carry_history(&mut self, from: &Monitor) {
        self.history = from.history.clone();
        self.quiet_ms = from.quiet_ms;
    }

    /// One tick; returns the observation of a shift that has just ended.
    pub fn tick(&mut self, cal: &Calibration, s: &Seen) -> Option<Observation> {
        self.history.push(s.output_rpm);
        let out = self.track(cal, s);
        self.quiet_ms = if s.shift.is_some() {
            0
        } else {
            self.quiet_ms.saturating_add(s.dt_ms)
        };
        out
    }

    fn track(&mut self, cal: &Calibration, s: &Seen) -> Option<Observation> {
        match (self.active.as_mut(), s.shift) {
            (Some(a), Some(info)) if a.info == info => {
                a.update(cal, s, &self.history);
                None
            }
            (Some(a), _) => {
                // The tick that ended it may carry why (a fault's reaction drops the shift).
                a.o.fault |= s.fault;
                a.o.flared_out |= s.flare_out;
                let done = self.active.take().map(|a| a.finish());
                if let Some(info) = s.shift {
                    self.start(cal, info, s);
                }
                done
            }
            (None, Some(info)) => {
                self.start(cal, info, s);
                None
            }
            (None, None) => None,
        }
    }

    fn start(&mut self, cal: &Calibration, info: ShiftInfo, s: &Seen) {
        let upshift = match info.kind {
            ShiftKind::PowerOnUpshift
                if info.to.number() == info.from.number().saturating_add(1) =>
            {
                Upshift::from(info.from)
            }
            _ => None,
        };
        // The set this shift runs on: the Table 2 curves at its load.
        let set = |f: fn(&UpshiftCal) -> &[f32; 2]| {
            upshift.map_or(0.0, |u| {
                calibration_map::on_load(f(cal.upshift(u)), s.set_load)
            })
        };
        let fast_ms = crate::shift::ms(set(|u| &u.fill_fast_time_ms));
        let fill_ms = fast_ms.saturating_add(crate::shift::ms(set(|u| &u.fill_kiss_time_ms)));
        let mut act = Active {
            info,
            o: Observation {
                upshift,
                band: s.band,
                load: s.load,
                oil_temp_degc: s.oil_temp_degc,
                throttle_pct: s.throttle_pct,
                sp_target_ms: set(|u| &u.sp_target_time_ms),
                sp_hold_ms: set(|u| &u.sp_hold_time_ms),
                // Not measured until the torque phase ends (a shift ending inside it reads none).
                tp_end_dip_rpm_s: f32::NAN,
                ..Observation::default()
            },
            t_ms: 0,
            fast_ms,
            period_ms: s.dt_ms.max(1),
            level_from_rpm: s.output_rpm,
            fill_ms,
            hold_from_rpm: s.output_rpm,
            hold_from_ms: 0,
            sp_n: 0,
            kiss_rate_rpm_s: 0.0,
            window: Window {
                from_rpm: s.output_rpm,
                from_ms: 0,
            },
            throttle_min: s.throttle_pct,
            throttle_max: s.throttle_pct,
            phase: s.phase,
            phase_start_ms: 0,
            slips: Deque::new(),
            lag_from_rpm: None,
            reached_end: false,
            tp_slopes_rpm_s: Deque::new(),
            tp_windows: 0,
            // Back to the last shift's end at most (this tick is the new shift's first).
            level_turns: self.history.whole_turns_slope(
                s.dt_ms,
                LEVEL_WINDOW_MS,
                self.quiet_ms.saturating_add(s.dt_ms.max(1)),
            ),
            line: None,
        };
        if let Some(rpm_per_s) = act.level_turns {
            act.line = self.history.turn_mean(s.dt_ms).map(|(from_rpm, ticks)| {
                // This tick is the shift's first, at one period on its clock; the mean's
                // readings go back one period each.
                let mid_ticks = 1.0 - 0.5 * ticks.saturating_sub(1) as f32;
                Line {
                    from_rpm,
                    from_ms: mid_ticks * s.dt_ms.max(1) as f32,
                    rpm_per_s,
                }
            });
        }
        act.update(cal, s, &self.history);
        self.active = Some(act);
    }
}

impl Active {
    fn update(&mut self, cal: &Calibration, s: &Seen, history: &History) {
        self.t_ms = self.t_ms.saturating_add(s.dt_ms);
        let o = &mut self.o;
        if s.throttle_pct.is_finite() {
            self.throttle_min = self.throttle_min.min(s.throttle_pct);
            self.throttle_max = self.throttle_max.max(s.throttle_pct);
        } else {
            o.fault = true;
        }
        o.fault |= s.fault;
        o.flared_out |= s.flare_out;
        o.timeout |= s.timeout;
        o.sp_timeout |= s.sp_timeout;
        if s.phase != self.phase {
            let lasted = self.t_ms.saturating_sub(self.phase_start_ms);
            if self.phase == Phase::Speed {
                o.sp_ms = lasted;
                // Only a phase that ended in synchronism locked in it: one closed by T5's
                // rapid ramp was still mid-change.
                if s.phase == Phase::ShiftEnd {
                    o.approach_rpm_s = approach_rate(&self.slips, self.period_ms);
                }
            }
            if self.phase == Phase::Torque {
                o.tp_end_dip_rpm_s =
                    o.level_rpm_s - tp_end_slope(&self.tp_slopes_rpm_s, self.tp_windows);
            }
            self.reached_end |= matches!(s.phase, Phase::ShiftEnd | Phase::RapidRamp);
            self.phase = s.phase;
            self.phase_start_ms = self.t_ms;
        }
        let old_ratio = cal.gear(self.info.from).map_or(0.0, |g| abs(g.ratio));
        let old_rpm = old_ratio * s.output_rpm;
        if s.phase == Phase::Speed && o.upshift.is_some_and(|u| u.off_going().is_none()) {
            let slip = old_rpm - s.turbine_rpm;
            let span_ms = self.t_ms.saturating_sub(self.phase_start_ms);
            match self.lag_from_rpm {
                _ if span_ms == 0 => self.lag_from_rpm = Some(slip),
                Some(from) if span_ms >= LAG_RATE_MS => {
                    o.sp_lag_ms = detection_lag_ms(from, slip, span_ms);
                    self.lag_from_rpm = None;
                }
                _ => {}
            }
        }
        if matches!(s.phase, Phase::Fill | Phase::Torque) {
            o.flare_rpm = o.flare_rpm.max(s.turbine_rpm - old_rpm);
        }
        if s.phase == Phase::Speed {
            let new_rpm = cal.gear(self.info.to).map_or(0.0, |g| abs(g.ratio)) * s.output_rpm;
            if self.slips.is_full() {
                self.slips.pop_front();
            }
            // Not full after the pop: the push cannot fail.
            let _ = self.slips.push_back(s.turbine_rpm - new_rpm);
        }
        // Before the kiss stage's last window (and at least as long as the fast-fill dip is
        // read): a fast fill that grips pulls the turbine down and lets it recover while the
        // kiss pressure holds (measured: the sag is back at the sensors' 1-2 rpm by the window
        // on every unit of D4D5 and D5D6 at 15 and 30 %; a kiss pressure that drags shows in
        // the window's kiss dip, not here).
        let sag_until = self
            .fill_ms
            .saturating_sub(HOLD_WINDOW_MS)
            .max(self.fast_ms.saturating_add(FAST_DIP_TAIL_MS));
        if s.phase == Phase::Fill && self.t_ms <= sag_until {
            o.fast_sag_rpm = o.fast_sag_rpm.max(old_rpm - s.turbine_rpm);
        }
        if let (Phase::Fill, Some(line)) = (s.phase, self.line) {
            o.fill_tie_rpm = o
                .fill_tie_rpm
                .max((line.at(self.t_ms) - s.output_rpm) * old_ratio);
        }
        // The output's slopes come from speed differences over windows: they need no filter
        // to settle and average the tone wheel's pitch errors.
        let slope20 = self.window.tick(self.t_ms, s.output_rpm);
        if s.phase == Phase::Fill {
            if self.t_ms <= LEVEL_WINDOW_MS {
                o.level_rpm_s = self.level_turns.unwrap_or_else(|| {
                    slope(
                        self.level_from_rpm,
                        s.output_rpm,
                        self.t_ms.saturating_sub(self.period_ms),
                    )
                });
            } else if let Some(x) = slope20 {
                if self.t_ms <= self.fast_ms.saturating_add(FAST_DIP_TAIL_MS) {
                    o.fast_dip_rpm_s = o.fast_dip_rpm_s.max(o.level_rpm_s - x);
                }
            }
            let hold_from = self.fill_ms.saturating_sub(HOLD_WINDOW_MS);
            if self.t_ms <= hold_from.max(LEVEL_WINDOW_MS) {
                self.hold_from_rpm = s.output_rpm;
                self.hold_from_ms = self.t_ms;
            } else {
                // Over whole revolutions where they fit after the fast fill's dip has been
                // read (its overshoot must not reach the kiss stage's slope), else over time.
                let clear_ms = self
                    .t_ms
                    .saturating_sub(self.fast_ms.saturating_add(FAST_DIP_TAIL_MS));
                let span = self.t_ms.saturating_sub(self.hold_from_ms);
                self.kiss_rate_rpm_s = history
                    .whole_turns_slope(s.dt_ms, HOLD_WINDOW_MS, clear_ms)
                    .unwrap_or_else(|| slope(self.hold_from_rpm, s.output_rpm, span));
                o.kiss_dip_rpm_s = o.level_rpm_s - self.kiss_rate_rpm_s;
            }
        }
        // The torque phase: how long until the output feels the on-coming take torque — a
        // filled piston at once, one still stroking only when it reaches the plates.
        if s.phase == Phase::Speed && s.sp_trim_bar.is_finite() && s.sp_ff_bar.is_finite() {
            // Running means.
            self.sp_n = self.sp_n.saturating_add(1);
            let k = 1.0 / self.sp_n as f32;
            o.sp_trim_bar += (s.sp_trim_bar - o.sp_trim_bar) * k;
            o.sp_ff_bar += (s.sp_ff_bar - o.sp_ff_bar) * k;
        }
        if s.phase == Phase::Torque {
            if let Some(x) = slope20 {
                if self.tp_slopes_rpm_s.is_full() {
                    self.tp_slopes_rpm_s.pop_front();
                }
                // Not full after the pop: the push cannot fail.
                let _ = self.tp_slopes_rpm_s.push_back(x);
                self.tp_windows = self.tp_windows.saturating_add(1);
                o.tp_dip_rpm_s = o.tp_dip_rpm_s.max(self.kiss_rate_rpm_s - x);
            }
        }
    }

    fn finish(self) -> Observation {
        let mut o = self.o;
        // Ended inside the speed phase (taken back there): its length so far.
        if self.phase == Phase::Speed && o.sp_ms == 0 {
            o.sp_ms = self.t_ms.saturating_sub(self.phase_start_ms);
        }
        o.throttle_span_pct = self.throttle_max - self.throttle_min;
        o.aborted = !self.reached_end;
        let nan_free = |x: f32| if x.is_finite() { x } else { 0.0 };
        o.fast_dip_rpm_s = nan_free(o.fast_dip_rpm_s);
        o.kiss_dip_rpm_s = nan_free(o.kiss_dip_rpm_s);
        o.fill_tie_rpm = nan_free(o.fill_tie_rpm);
        o.flare_rpm = nan_free(o.flare_rpm);
        o.fast_sag_rpm = nan_free(o.fast_sag_rpm);
        o.tp_dip_rpm_s = nan_free(o.tp_dip_rpm_s);
        // The hand-over's end keeps its NaN: "not measured" (learn reads it as nothing).
        o
    }
}

/// The adaptation region's header: magic, layout id, payload length, write counter, CRC-32
/// over header and payload.
pub const MAGIC: u32 = u32::from_le_bytes(*b"SADP");
pub const HEADER_LEN: usize = 20;
/// Payload: per load cell, fill times (5 × 3), kiss points (5), gains (5), step memory (5 × 3),
/// release offsets (5 × 3) as f32 and shift counts (5) as u32.
const CELL_WORDS: usize = 5 * BANDS + 5 + 5 + 5 * 3 + 5 * BANDS + 5;
pub const PAYLOAD_LEN: usize = 4 * LOADS * CELL_WORDS;
pub const IMAGE_LEN: usize = HEADER_LEN + PAYLOAD_LEN;
/// Layout id: CRC-32 of the payload's description, so that a region written by another
/// layout is recognised as foreign.
pub const LAYOUT_ID: u32 = crc32::update(
    crc32::INIT,
    b"cell[3] { fill_time_ms[5][3] f32; kiss_bar[5] f32; gain_pct_per_upshift[5] f32; memory[5][3] f32; release_bar[5][3] f32; shifts[5] u32 }",
);
const _: () = assert!(IMAGE_LEN <= ADAPT_REGION_SIZE);
// The layout id's text names three cells.
const _: () = assert!(LOADS == 3);

/// Byte offsets in the region (for the A2L and tools): the write counter, and each learned
/// value by load cell, upshift, oil band and element index.
pub const WRITES_OFFSET: usize = 12;
/// Byte offset of word `word` of load cell `load`'s payload.
const fn word_offset(load: usize, word: usize) -> usize {
    HEADER_LEN.saturating_add(
        load.saturating_mul(CELL_WORDS)
            .saturating_add(word)
            .saturating_mul(4),
    )
}
pub const fn fill_time_offset(load: usize, upshift: usize, band: usize) -> usize {
    word_offset(load, upshift.saturating_mul(BANDS).saturating_add(band))
}
pub const fn kiss_offset(load: usize, element: usize) -> usize {
    word_offset(load, (5 * BANDS).saturating_add(element))
}
pub const fn gain_offset(load: usize, upshift: usize) -> usize {
    word_offset(load, (5 * BANDS + 5).saturating_add(upshift))
}
pub const fn release_offset(load: usize, upshift: usize, band: usize) -> usize {
    word_offset(
        load,
        (5 * BANDS + 5 + 5 + 5 * 3)
            .saturating_add(upshift.saturating_mul(BANDS))
            .saturating_add(band),
    )
}
pub const fn shifts_offset(load: usize, upshift: usize) -> usize {
    word_offset(
        load,
        (5 * BANDS + 5 + 5 + 5 * 3 + 5 * BANDS).saturating_add(upshift),
    )
}
const _: () = assert!(shifts_offset(LOADS - 1, 4) + 4 == IMAGE_LEN);

/// Why the region was not taken: offsets start from zero.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum AdaptReset {
    /// Erased flash: nothing learned yet.
    Erased,
    /// Not an adaptation region.
    BadMagic,
    /// Written by another layout.
    Foreign,
    /// Region or payload length wrong.
    Length,
    /// Header and payload do not match their CRC.
    Crc,
    /// An offset beyond the calibration's limits, or not finite.
    OutOfRange,
    /// Reset on request.
    Requested,
}

impl AdaptReset {
    pub const fn name(self) -> &'static str {
        match self {
            AdaptReset::Erased => "erased (nothing learned yet)",
            AdaptReset::BadMagic => "not an adaptation region",
            AdaptReset::Foreign => "written by another layout",
            AdaptReset::Length => "wrong length",
            AdaptReset::Crc => "CRC mismatch",
            AdaptReset::OutOfRange => "an offset beyond its limit",
            AdaptReset::Requested => "reset on request",
        }
    }
}

/// Where the learned offsets came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum AdaptSource {
    /// The region, written `writes` times.
    Flash { writes: u32 },
    /// Zero, and why.
    Zero(AdaptReset),
}

fn put(out: &mut [u8], at: usize, v: u32) {
    if let Some(b) = out.get_mut(at..at.saturating_add(4)) {
        b.copy_from_slice(&v.to_le_bytes());
    }
}

fn get(b: &[u8], at: usize) -> u32 {
    match b.get(at..at.saturating_add(4)) {
        Some([a, b, c, d]) => u32::from_le_bytes([*a, *b, *c, *d]),
        _ => 0,
    }
}

fn words(l: &Learned) -> [u32; PAYLOAD_LEN / 4] {
    let mut w = [0u32; PAYLOAD_LEN / 4];
    let all = l.cell.iter().flat_map(|c| {
        c.fill_time_ms
            .iter()
            .flatten()
            .chain(c.kiss_bar.iter())
            .chain(c.gain_pct.iter())
            .chain(c.memory.iter().flatten())
            .chain(c.release_bar.iter().flatten())
            .map(|x| x.to_bits())
            .chain(c.shifts.iter().copied())
    });
    for (slot, v) in w.iter_mut().zip(all) {
        *slot = v;
    }
    w
}

fn from_words(w: &[u32; PAYLOAD_LEN / 4]) -> Learned {
    let mut l = Learned::ZERO;
    let mut it = w.iter().copied();
    for c in l.cell.iter_mut() {
        for x in c
            .fill_time_ms
            .iter_mut()
            .flatten()
            .chain(c.kiss_bar.iter_mut())
            .chain(c.gain_pct.iter_mut())
            .chain(c.memory.iter_mut().flatten())
            .chain(c.release_bar.iter_mut().flatten())
        {
            *x = f32::from_bits(it.next().unwrap_or(0));
        }
        for x in c.shifts.iter_mut() {
            *x = it.next().unwrap_or(0);
        }
    }
    l
}

/// The region's bytes for `l` after `writes` writes (erased flash after the image).
pub fn encode_region(l: &Learned, writes: u32) -> [u8; ADAPT_REGION_SIZE] {
    let mut out = [ERASED; ADAPT_REGION_SIZE];
    put(&mut out, 0, MAGIC);
    put(&mut out, 4, LAYOUT_ID);
    put(&mut out, 8, PAYLOAD_LEN as u32);
    put(&mut out, 12, writes);
    for (k, w) in words(l).iter().enumerate() {
        put(&mut out, HEADER_LEN.saturating_add(k.saturating_mul(4)), *w);
    }
    let crc = crc_of(&out);
    put(&mut out, 16, crc);
    out
}

fn crc_of(region: &[u8]) -> u32 {
    let head = region.get(..16).unwrap_or(&[]);
    let payload = region.get(HEADER_LEN..IMAGE_LEN).unwrap_or(&[]);
    crc32::finish(crc32::update(crc32::update(crc32::INIT, head), payload))
}

/// Reads the region: the offsets and where they came from. Anything but a sound region of this
/// layout whose offsets are within `limits` gives zero offsets and the reason.
pub fn decode_region(region: &[u8], limits: &AdaptCal) -> (Learned, AdaptSource) {
    let zero = |r| (Learned::ZERO, AdaptSource::Zero(r));
    if region.len() != ADAPT_REGION_SIZE {
        return zero(AdaptReset::Length);
    }
    if region.iter().all(|b| *b == ERASED) {
        return zero(AdaptReset::Erased);
    }
    if get(region, 0) != MAGIC {
        return zero(AdaptReset::BadMagic);
    }
    if get(region, 4) != LAYOUT_ID {
        return zero(AdaptReset::Foreign);
    }
    if get(region, 8) != PAYLOAD_LEN as u32 {
        return zero(AdaptReset::Length);
    }
    if get(region, 16) != crc_of(region) {
        return zero(AdaptReset::Crc);
    }
    let mut w = [0u32; PAYLOAD_LEN / 4];
    for (k, slot) in w.iter_mut().enumerate() {
        *slot = get(region, HEADER_LEN.saturating_add(k.saturating_mul(4)));
    }
    let l = from_words(&w);
    if !l.within(limits) {
        return zero(AdaptReset::OutOfRange);
    }
    (
        l,
        AdaptSource::Flash {
            writes: get(region, 12),
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cal() -> Calibration {
        Calibration::default()
    }

    fn zero() -> Learned {
        Learned::ZERO
    }

    /// A shift fit to teach, with nothing wrong.
    fn clean() -> Observation {
        Observation {
            upshift: Some(Upshift::D2D3),
            band: 1,
            oil_temp_degc: 60.0,
            level_rpm_s: 150.0,
            throttle_pct: 30.0,
            fast_dip_rpm_s: 100.0,
            kiss_dip_rpm_s: 5.0,
            flare_rpm: 4.0,
            tp_dip_rpm_s: 100.0,
            sp_ms: 180,
            sp_target_ms: 200.0,
            sp_hold_ms: 250.0,
            sp_trim_bar: 0.1,
            sp_ff_bar: 1.0,
            ..Observation::default()
        }
    }

    /// One tick of `shift` in `phase` as the monitor reads it, nothing at fault: the output
    /// at 1000 rpm, the oil at 60 °C.
    fn seen(
        shift: Option<ShiftInfo>,
        phase: Phase,
        turbine_rpm: f32,
        throttle_pct: f32,
        load: f32,
    ) -> Seen {
        Seen {
            shift,
            phase,
            turbine_rpm,
            output_rpm: 1000.0,
            throttle_pct,
            oil_temp_degc: 60.0,
            band: 1,
            load,
            set_load: load,
            fault: false,
            flare_out: false,
            timeout: false,
            sp_timeout: false,
            sp_trim_bar: 0.0,
            sp_ff_bar: 1.0,
            dt_ms: 1,
        }
    }

    #[test]
    fn a_shift_with_nothing_wrong_teaches_nothing() {
        let mut l = Learned::ZERO;
        let s = learn(&mut l, &clean(), &cal());
        assert_eq!(s.skipped, None);
        assert_eq!((s.fill_time_ms, s.kiss_bar, s.gain_pct), (0.0, 0.0, 0.0));
        assert_eq!(l.cell[0].shifts[1], 1);
    }

    #[test]
    fn each_sign_moves_its_own_offset_the_way_the_physics_says() {
        let c = cal();
        let probe_ms = c.adapt_shift(Upshift::D2D3).fill_probe_ms;
        let mut o = clean();
        // The fast fill pressed the plates: shorter.
        o.fast_dip_rpm_s = 400.0;
        let s = learn(&mut zero(), &o, &c);
        assert!(s.fill_time_ms < 0.0 && s.kiss_bar == 0.0, "{s:?}");
        // The kiss pressure drags: lower.
        let mut o = clean();
        o.kiss_dip_rpm_s = 40.0;
        let s = learn(&mut zero(), &o, &c);
        assert!(s.kiss_bar < 0.0, "{s:?}");
        // A late bite in the torque phase: the kiss point up, the fill time with it.
        let mut o = clean();
        o.tp_dip_rpm_s = 400.0;
        let s = learn(&mut zero(), &o, &c);
        assert!(s.kiss_bar > 0.0 && s.fill_time_ms > 0.0, "{s:?}");
        // A flare: the same.
        let mut o = clean();
        o.flare_rpm = 80.0;
        let s = learn(&mut zero(), &o, &c);
        assert!(s.kiss_bar > 0.0, "{s:?}");
        // A fast fill that stops clear of the plates: probed longer.
        let mut o = clean();
        o.fast_dip_rpm_s = 40.0;
        let s = learn(&mut zero(), &o, &c);
        assert_eq!(s.fill_time_ms, probe_ms);
        // The same output, but the turbine sagged below the old gear in the fast fill: it
        // gripped at FP and the off-going slipped under it — shorter, the kiss point left.
        let sag_tol = c.adapt_shift(Upshift::D2D3).sag_tol_rpm;
        o.fast_sag_rpm = 3.0 * sag_tol;
        let s = learn(&mut zero(), &o, &c);
        assert!(s.fill_time_ms < 0.0 && s.kiss_bar == 0.0, "{s:?}");
        // A sag inside the tolerance (the sensors' noise) is no sign: probed as before.
        o.fast_sag_rpm = 0.9 * sag_tol;
        let s = learn(&mut zero(), &o, &c);
        assert_eq!(s.fill_time_ms, probe_ms);
        // A speed phase that ran into T5: the gain down.
        let mut o = clean();
        o.timeout = true;
        o.sp_timeout = true;
        o.sp_ms = 251;
        let s = learn(&mut zero(), &o, &c);
        assert!(s.gain_pct < 0.0, "{s:?}");
    }

    #[test]
    fn d1d2_s_overfill_after_its_blind_probes_hands_back_at_least_a_probe() {
        // D1D2 probes 10 ms a shift and reads the overfill only well past the touch: its step
        // back is at least AdptFtBack (20 ms) before the steps' memory scales it — whole from
        // a fresh memory, halved after a run of probes (one probe back, not a third of one).
        let c = cal();
        let us = *c.adapt_shift(Upshift::D1D2);
        assert_eq!((us.fill_probe_ms, us.fill_back_ms), (10.0, 20.0));
        let [touch, overfill] = us.fast_dip_rpm_s;
        assert_eq!((touch, overfill), (90.0, 95.0));
        let d1d2 = |fast_dip_rpm_s: f32| Observation {
            upshift: Some(Upshift::D1D2),
            fast_dip_rpm_s,
            ..clean()
        };
        let s = learn(&mut zero(), &d1d2(overfill + 10.0), &c);
        assert_eq!(s.fill_time_ms, -us.fill_back_ms);
        let mut l = zero();
        for _ in 0..4 {
            let s = learn(&mut l, &d1d2(40.0), &c);
            assert!(s.fill_time_ms > 0.0, "{s:?}");
        }
        let s = learn(&mut l, &d1d2(overfill + 10.0), &c);
        assert_eq!(s.fill_time_ms, -0.5 * us.fill_back_ms);
        // Between the touch and the overfill: the probe stops, nothing steps back.
        let s = learn(&mut zero(), &d1d2(0.5 * (touch + overfill)), &c);
        assert_eq!(s.fill_time_ms, 0.0);
        // The other upshifts (0): the reading's own step, half a tolerance's at least.
        assert!(Upshift::ALL[1..]
            .iter()
            .all(|u| c.adapt_shift(*u).fill_back_ms == 0.0));
        let mut o = clean();
        o.fast_dip_rpm_s = 1.05 * c.adapt_shift(Upshift::D2D3).fast_dip_rpm_s[1];
        let s = learn(&mut zero(), &o, &c);
        assert_eq!(s.fill_time_ms, -0.5 * GAIN_PER_TOL * c.adapt().fill_step_ms);
    }

    #[test]
    fn a_flare_with_the_kiss_point_at_its_limit_steps_no_fill_time_down_but_the_gain() {
        // A flaring shift reads a fast-fill dip past the overfill's bound beside it. While the
        // kiss point can still rise, the flare's kiss step answers it and the fill time steps
        // back on the dip (the flares of units gripping in the fast fill, which resolve so).
        // At the kiss point's limit, stepping the fill back deepened the flare shift after
        // shift: the fill time stays, and the gain steps toward more pressure.
        let c = cal();
        let a = *c.adapt();
        let mut o = clean();
        o.flare_rpm = 120.0;
        o.fast_dip_rpm_s = 600.0;
        let s = learn(&mut zero(), &o, &c);
        assert!(s.fill_time_ms < 0.0 && s.kiss_bar > 0.0, "{s:?}");
        assert_eq!(s.gain_pct, 0.0, "{s:?}");
        // At its limit in the light- and part-load cells, not at high load.
        let mut at_limit = zero();
        for k in [0, 1] {
            *Upshift::D2D3
                .on_coming()
                .pick_mut(&mut at_limit.cell[k].kiss_bar) = a.kiss_limit_bar;
        }
        let s = learn(&mut at_limit, &o, &c);
        assert_eq!((s.fill_time_ms, s.kiss_bar), (0.0, 0.0), "{s:?}");
        assert!(s.gain_pct < 0.0, "{s:?}");
        // A flare's own step up of the fill time (no dip past the overfill's bound) is kept.
        let mut up = o;
        up.fast_dip_rpm_s = 40.0;
        let s = learn(&mut at_limit.clone(), &up, &c);
        assert!(s.fill_time_ms > 0.0 && s.gain_pct < 0.0, "{s:?}");
        // A kiss stage that pressed asks the kiss point down: not spent, the dip steps back.
        let mut pressed = o;
        pressed.kiss_dip_rpm_s = 10.0 * c.adapt_shift(Upshift::D2D3).kiss_dip_tol_rpm_s[0];
        let s = learn(&mut at_limit.clone(), &pressed, &c);
        assert!(s.fill_time_ms < 0.0 && s.gain_pct == 0.0, "{s:?}");
        // Between the load points each cell goes by its own kiss point: the part-load cell at
        // the limit keeps its fill time and steps its gain, the high-load cell steps back.
        let mut between = o;
        between.load = 1.5;
        let mut l = at_limit;
        learn(&mut l, &between, &c);
        let ft = |k: usize| Upshift::D2D3.pick(&l.cell[k].fill_time_ms)[o.band];
        let g = |k: usize| *Upshift::D2D3.pick(&l.cell[k].gain_pct);
        assert_eq!(ft(1), 0.0);
        assert!(g(1) < 0.0, "{l:?}");
        assert!(ft(2) < 0.0 && g(2) == 0.0, "{l:?}");
        // Without the flare the same dip at the limit is an overfill as before.
        o.flare_rpm = 0.0;
        let s = learn(&mut at_limit.clone(), &o, &c);
        assert!(s.fill_time_ms < 0.0 && s.gain_pct == 0.0, "{s:?}");
    }

    #[test]
    fn a_slow_speed_phase_the_loop_took_pressure_off_in_teaches_the_gain_up_not_down() {
        // The feed-forward was too much all along (trim far below the reference): the element
        // carries more per bar than believed, whatever made the phase long.
        let c = cal();
        let us = *c.adapt_shift(Upshift::D2D3);
        let a = *c.adapt();
        let mut o = clean();
        o.sp_ms = 240;
        o.sp_trim_bar = (us.sp_trim_ref_pct[0] - 3.0 * a.sp_tol_pct) / 100.0;
        let s = learn(&mut zero(), &o, &c);
        assert!(s.gain_pct > 0.0, "{s:?}");
        // With a trim at the reference the same phase is slow: the gain down.
        o.sp_trim_bar = us.sp_trim_ref_pct[0] / 100.0;
        let s = learn(&mut zero(), &o, &c);
        assert!(s.gain_pct < 0.0, "{s:?}");
        // One that ran into T5 is slow whatever the trim: the gain down.
        o.sp_trim_bar = (us.sp_trim_ref_pct[0] - 3.0 * a.sp_tol_pct) / 100.0;
        o.sp_ms = 251;
        o.sp_timeout = true;
        o.timeout = true;
        let s = learn(&mut zero(), &o, &c);
        assert!(s.gain_pct < 0.0, "{s:?}");
    }

    #[test]
    fn the_gain_steps_toward_less_pressure_on_a_smaller_trim_error_than_toward_more() {
        // A gain too low ties the hand-over's end up where no speed shows it; one too high
        // shows as a slow speed phase or a flare. So a trim below the reference teaches from
        // AdptSpTrimTolLo on, one above it only from AdptSpTrimTol.
        let c = cal();
        let us = *c.adapt_shift(Upshift::D2D3);
        let a = *c.adapt();
        assert!(a.sp_tol_low_pct < a.sp_tol_pct, "{a:?}");
        let between = 0.5 * (a.sp_tol_low_pct + a.sp_tol_pct);
        let mut o = clean();
        o.sp_trim_bar = (us.sp_trim_ref_pct[0] - between) / 100.0;
        let s = learn(&mut zero(), &o, &c);
        assert!(s.gain_pct > 0.0, "below by {between} %: {s:?}");
        o.sp_trim_bar = (us.sp_trim_ref_pct[0] + between) / 100.0;
        let s = learn(&mut zero(), &o, &c);
        assert_eq!(s.gain_pct, 0.0, "above by {between} %: {s:?}");
        // Within the low tolerance nothing moves either way.
        let within = 0.5 * a.sp_tol_low_pct;
        for d in [-within, within] {
            o.sp_trim_bar = (us.sp_trim_ref_pct[0] + d) / 100.0;
            let s = learn(&mut zero(), &o, &c);
            assert_eq!(s.gain_pct, 0.0, "off by {d} %: {s:?}");
        }
        // A phase near T5 with its trim between the two tolerances below the reference is
        // slow (the loop did not take pressure off by more than AdptSpTrimTol): the gain down.
        o.sp_ms = 240;
        o.sp_trim_bar = (us.sp_trim_ref_pct[0] - between) / 100.0;
        let s = learn(&mut zero(), &o, &c);
        assert!(s.gain_pct < 0.0, "near T5, below by {between} %: {s:?}");
        // A low tolerance set wider than the other is read as the other: no band in which a
        // phase near T5 teaches nothing.
        let mut wide = c;
        wide.adapt[0].sp_tol_low_pct = 2.0 * a.sp_tol_pct;
        let gap = 1.5 * a.sp_tol_pct;
        o.sp_trim_bar = (us.sp_trim_ref_pct[0] - gap) / 100.0;
        let s = learn(&mut zero(), &o, &wide);
        assert!(s.gain_pct > 0.0, "near T5, below by {gap} %: {s:?}");
        o.sp_ms = 180;
        let s = learn(&mut zero(), &o, &wide);
        assert!(s.gain_pct > 0.0, "below by {gap} %: {s:?}");
    }

    /// The power-on upshift `u` as the controller reports it under way.
    fn power_on(u: Upshift) -> ShiftInfo {
        ShiftInfo {
            kind: ShiftKind::PowerOnUpshift,
            from: u.from_gear(),
            to: u.to_gear(),
            off_going: u.off_going(),
            on_coming: Some(u.on_coming()),
        }
    }

    #[test]
    fn the_fast_fill_sag_is_read_before_the_kiss_stage_s_last_window_only() {
        let c = cal();
        let u = c.upshift(Upshift::D2D3);
        let fill_ms = crate::shift::ms(u.fill_fast_time_ms[0] + u.fill_kiss_time_ms[0]);
        let info = power_on(Upshift::D2D3);
        let old_rpm = c.gear(info.from).map_or(0.0, |g| g.ratio) * 1000.0;
        let seen = |phase: Phase, below_rpm: f32, shift: Option<ShiftInfo>| {
            seen(shift, phase, old_rpm - below_rpm, 30.0, 0.0)
        };
        let mut m = Monitor::default();
        for t in 1..=fill_ms + 100 {
            // 40 rpm below in the fast fill, 90 in the kiss stage's last window (the window's
            // own reading), 200 in the torque phase (the hand-over's, not the fill's).
            let (phase, below) = if t + HOLD_WINDOW_MS <= fill_ms {
                (Phase::Fill, if t == 150 { 40.0 } else { 1.0 })
            } else if t <= fill_ms {
                (Phase::Fill, 90.0)
            } else {
                (Phase::Torque, 200.0)
            };
            assert_eq!(m.tick(&c, &seen(phase, below, Some(info))), None);
        }
        let o = m.tick(&c, &seen(Phase::Idle, 0.0, None)).unwrap();
        assert!((o.fast_sag_rpm - 40.0).abs() < 0.01, "{o:?}");
        // A turbine reading of −∞ (NaN never wins `max`) leaves a finite figure.
        let mut m = Monitor::default();
        let mut bad = seen(Phase::Fill, 0.0, Some(info));
        bad.turbine_rpm = f32::NEG_INFINITY;
        assert_eq!(m.tick(&c, &bad), None);
        let o = m.tick(&c, &seen(Phase::Idle, 0.0, None)).unwrap();
        assert!(o.fast_sag_rpm.is_finite(), "{o:?}");
    }

    /// A D2D3 shift's fill as the monitor reads it at a task of `dt_ms` after 300 ms on the
    /// pre-shift line (600 rpm gaining `level` rpm/s, with a runout of 1 rpm twice per
    /// revolution): the output `dip(t)` rpm below that line at `t` ms into the fill. Returns
    /// the fill's tie-up reading (`history` false: the monitor starts with the shift).
    fn fill_tie_of(dt_ms: u32, level: f32, dip: &dyn Fn(u32) -> f32, history: bool) -> f32 {
        let c = cal();
        let u = c.upshift(Upshift::D2D3);
        let fill_ms = crate::shift::ms(u.fill_fast_time_ms[0] + u.fill_kiss_time_ms[0]);
        let info = power_on(Upshift::D2D3);
        let ratio = c.gear(info.from).map_or(0.0, |g| g.ratio);
        // At `k` ms; the shaft turns 10 rev/s at the start.
        let line = |k: u32| {
            let t_s = k as f32 / 1000.0;
            let turns = 10.0 * t_s + level / 120.0 * t_s * t_s;
            let angle = 2.0 * core::f32::consts::PI * turns;
            600.0 + level * t_s + micromath::F32Ext::sin(2.0 * angle)
        };
        let at = |phase: Phase, shift: Option<ShiftInfo>, out_rpm: f32| {
            let mut x = seen(shift, phase, out_rpm * ratio, 30.0, 0.0);
            x.output_rpm = out_rpm;
            x.dt_ms = dt_ms;
            x
        };
        let mut m = Monitor::default();
        let from = if history { 0 } else { 300 };
        for k in (from..300).step_by(dt_ms as usize) {
            assert_eq!(m.tick(&c, &at(Phase::Idle, None, line(k))), None);
        }
        // The shift's first tick is one period on its clock, the next after the last idle one.
        let clock = |t: u32| line(t.saturating_add(300).saturating_sub(dt_ms));
        for t in (dt_ms..=fill_ms).step_by(dt_ms as usize) {
            let x = at(Phase::Fill, Some(info), clock(t) - dip(t));
            assert_eq!(m.tick(&c, &x), None);
        }
        let end = fill_ms.saturating_add(dt_ms);
        m.tick(&c, &at(Phase::Idle, None, clock(end)))
            .map_or(f32::NAN, |o| o.fill_tie_rpm)
    }

    #[test]
    fn the_fill_s_tie_up_is_the_output_s_fall_below_its_pre_shift_line_times_the_old_ratio() {
        let ratio = cal()
            .gear(Upshift::D2D3.from_gear())
            .map_or(0.0, |g| g.ratio);
        // A fast fill at the plates: the output 8 rpm below its line at the worst, 40 ms
        // wide, a little after the fast fill — 8 × the second gear's ratio at the turbine.
        let bump = |t: u32| {
            let x = (t as f32 - 250.0) / 20.0;
            if x.abs() < 1.0 {
                4.0 * (1.0 + micromath::F32Ext::cos(core::f32::consts::PI * x))
            } else {
                0.0
            }
        };
        // The runout's 1 rpm (× the ratio at the turbine) is cancelled in the line's start,
        // not at the worst tick; gaining speed or losing it (uphill), at a 1 or a 10 ms task.
        for (dt_ms, level) in [(1, 150.0), (1, -150.0), (10, 150.0), (10, -150.0)] {
            let tie = fill_tie_of(dt_ms, level, &bump, true);
            assert!(
                (tie - 8.0 * ratio).abs() < 1.1 * ratio,
                "{dt_ms} ms, {level} rpm/s: {tie} against {}",
                8.0 * ratio
            );
            // On its line the fill reads the runout alone.
            let flat = fill_tie_of(dt_ms, level, &|_| 0.0, true);
            assert!(flat < 1.1 * ratio, "{dt_ms} ms, {level} rpm/s: {flat}");
        }
        // Without a whole revolution before the shift, no line and no reading.
        assert_eq!(fill_tie_of(1, 150.0, &bump, false), 0.0);
    }

    #[test]
    fn a_fill_that_ties_the_turbine_up_stops_the_probe_and_past_its_tolerance_steps_down() {
        let mut c = cal();
        c.adapt_shift[1].fill_tie_touch_rpm = 22.0;
        c.adapt_shift[1].fill_tie_tol_rpm = 26.0;
        // Nothing else wrong, the fast fill clear of the plates: probed toward the touch.
        let mut o = clean();
        o.fast_dip_rpm_s = 50.0;
        o.fill_tie_rpm = 15.0;
        let probe = c.adapt_shift(Upshift::D2D3).fill_probe_ms;
        assert_eq!(learn(&mut zero(), &o, &c).fill_time_ms, probe);
        // Tied up past AdptTieTouch: no further.
        o.fill_tie_rpm = 24.0;
        assert_eq!(learn(&mut zero(), &o, &c).fill_time_ms, 0.0);
        // Past AdptTieTol: shorter, as on an overfill (half a tolerance's step at least).
        o.fill_tie_rpm = 30.0;
        let s = learn(&mut zero(), &o, &c);
        assert_eq!(s.fill_time_ms, -0.5 * GAIN_PER_TOL * c.adapt().fill_step_ms);
        assert_eq!(s.kiss_bar, 0.0, "{s:?}");
        // With the kiss pressure pressing the tie-up is the kiss point's: it steps, the fill
        // time does not.
        o.kiss_dip_rpm_s = 2.0 * c.adapt_shift(Upshift::D2D3).kiss_dip_tol_rpm_s[0];
        let s = learn(&mut zero(), &o, &c);
        assert!(s.kiss_bar < 0.0 && s.fill_time_ms == 0.0, "{s:?}");
        // The same tie-up where the thresholds stand at 5000 (never): the probe goes on.
        let mut never = c;
        never.adapt_shift[1].fill_tie_touch_rpm = 5000.0;
        never.adapt_shift[1].fill_tie_tol_rpm = 5000.0;
        let mut o = clean();
        o.fast_dip_rpm_s = 50.0;
        o.fill_tie_rpm = 30.0;
        assert_eq!(learn(&mut zero(), &o, &never).fill_time_ms, probe);
        // Nor on a flare: an off-going that slips lets the output fall below its line too, and
        // the flare's own step (the fill up) stands.
        let mut o = clean();
        o.fill_tie_rpm = 30.0;
        o.flare_rpm = 2.0 * c.adapt_shift(Upshift::D2D3).flare_tol_rpm;
        assert!(learn(&mut zero(), &o, &c).fill_time_ms > 0.0);
        // D1D2 steps nothing down on it: its line runs ahead of a first gear whose converter's
        // multiplication falls as the car gathers speed (11 rpm at 30 %, docs/adaptation.md);
        // only its probe stops, at a reading its complete fills give.
        let d1d2 = Calibration::DEFAULT.adapt_shift(Upshift::D1D2);
        assert_eq!(
            (d1d2.fill_tie_touch_rpm, d1d2.fill_tie_tol_rpm),
            (33.0, 5000.0)
        );
        let o = Observation {
            upshift: Some(Upshift::D1D2),
            fast_dip_rpm_s: 50.0,
            kiss_dip_rpm_s: 10.0,
            ..clean()
        };
        let tied = |fill_tie_rpm: f32| Observation { fill_tie_rpm, ..o };
        assert_eq!(
            learn(&mut zero(), &tied(30.0), &c).fill_time_ms,
            d1d2.fill_probe_ms
        );
        assert_eq!(learn(&mut zero(), &tied(40.0), &c).fill_time_ms, 0.0);
        assert_eq!(learn(&mut zero(), &tied(400.0), &c).fill_time_ms, 0.0);
    }

    #[test]
    fn a_faulty_or_unsteady_shift_teaches_nothing() {
        let c = cal();
        type Spoil = fn(&mut Observation);
        let cases: [(Spoil, Skip); 8] = [
            (|o| o.fault = true, Skip::Fault),
            (|o| o.throttle_span_pct = 30.0, Skip::ThrottleMoved),
            (|o| o.throttle_span_pct = f32::NAN, Skip::ThrottleMoved),
            (|o| o.throttle_pct = 80.0, Skip::ThrottleWindow),
            (|o| o.oil_temp_degc = -20.0, Skip::OilTemperature),
            (|o| o.oil_temp_degc = f32::NAN, Skip::OilTemperature),
            (|o| o.aborted = true, Skip::Aborted),
            // D1D2 is off at high load in the built-in calibration.
            (
                |o| {
                    o.upshift = Some(Upshift::D1D2);
                    o.load = 2.0;
                },
                Skip::UpshiftOff,
            ),
        ];
        for (spoil, why) in cases {
            let mut o = clean();
            o.tp_dip_rpm_s = 900.0;
            spoil(&mut o);
            let mut l = Learned::ZERO;
            let s = learn(&mut l, &o, &c);
            assert_eq!(s.skipped, Some(why));
            assert_eq!(l, Learned::ZERO);
        }
        let mut off = c;
        off.adapt[0].enabled = 0.0;
        let mut o = clean();
        o.tp_dip_rpm_s = 900.0;
        assert_eq!(learn(&mut zero(), &o, &off).skipped, Some(Skip::Disabled));
        // The switch is a curve: D1D2's [0.5, 0.5, 0] teaches at the part-load point and below,
        // and not a quarter of the way to the high-load point (35 %).
        assert_eq!(c.adapt_shift(Upshift::D1D2).enabled, [0.5, 0.5, 0.0]);
        o.upshift = Some(Upshift::D1D2);
        for load in [0.0, 0.5, 1.0] {
            o.load = load;
            assert_eq!(learn(&mut zero(), &o, &c).skipped, None);
        }
        o.load = 1.25;
        let mut l = Learned::ZERO;
        let s = learn(&mut l, &o, &c);
        assert_eq!(s.skipped, Some(Skip::UpshiftOff));
        assert_eq!(l, Learned::ZERO);
    }

    #[test]
    fn a_shift_taken_back_on_a_flare_steps_the_fill_up_by_the_flare_it_measured() {
        let c = cal();
        let a = *c.adapt();
        let tol = c.adapt_shift(Upshift::D2D3).flare_tol_rpm;
        let mut o = clean();
        o.aborted = true;
        o.flared_out = true;
        // Taken back with no flare of its own on record: the conservative step.
        o.flare_rpm = 0.0;
        let s = learn(&mut zero(), &o, &c);
        assert!(s.kiss_bar > 0.0 && s.kiss_bar < a.kiss_step_bar, "{s:?}");
        assert!(
            s.fill_time_ms > 0.0 && s.fill_time_ms < a.fill_step_ms,
            "{s:?}"
        );
        // A flare of ten tolerances before the take-back: the flare's full step.
        o.flare_rpm = 10.0 * tol;
        let big = learn(&mut zero(), &o, &c);
        assert_eq!(big.kiss_bar, a.kiss_step_bar, "{big:?}");
        assert_eq!(big.fill_time_ms, 0.25 * a.fill_step_ms, "{big:?}");
    }

    #[test]
    fn a_flare_steps_the_off_goings_kiss_point_up_with_the_on_comings() {
        // D4D5: C1 lets go, C3 takes over. C1 is no upshift's on-coming: a flare is the one
        // reading that says its spring is stronger than drawn.
        let cal = cal();
        let (og, oc) = (Element::C1, Element::C3);
        let learned = |set: fn(&mut Observation)| {
            let mut o = clean();
            o.upshift = Some(Upshift::D4D5);
            set(&mut o);
            let mut l = zero();
            let s = learn(&mut l, &o, &cal);
            assert!(s.kiss_bar > 0.0, "{s:?}");
            l
        };
        let l = learned(|o| o.flare_rpm = 60.0);
        assert_eq!(*og.pick(&l.cell[0].kiss_bar), *oc.pick(&l.cell[0].kiss_bar));
        // A late fill seen in the torque phase's dip, without a flare, is the on-coming's alone.
        let l = learned(|o| o.tp_dip_rpm_s = 600.0);
        assert_eq!(*og.pick(&l.cell[0].kiss_bar), 0.0);
        // Bounded like every offset: an off-going at its limit stays there.
        let mut o = clean();
        o.upshift = Some(Upshift::D4D5);
        o.flare_rpm = 60.0;
        let lim = cal.adapt().kiss_limit_bar;
        let mut l = zero();
        *og.pick_mut(&mut l.cell[0].kiss_bar) = lim;
        learn(&mut l, &o, &cal);
        assert_eq!(*og.pick(&l.cell[0].kiss_bar), lim);
        // A kiss point stepped down (a drag that shows with the flare) leaves the off-going.
        o.kiss_dip_rpm_s = 200.0;
        let mut l = zero();
        let s = learn(&mut l, &o, &cal);
        assert!(s.kiss_bar < 0.0, "{s:?}");
        assert_eq!(*og.pick(&l.cell[0].kiss_bar), 0.0);
    }

    #[test]
    fn a_phase_limit_teaches_only_a_sign_unless_the_shift_flared() {
        let c = cal();
        let a = *c.adapt();
        let us = *c.adapt_shift(Upshift::D2D3);
        let mut o = clean();
        o.timeout = true;
        o.tp_dip_rpm_s = 10.0 * us.tp_dip_tol_rpm_s[0].max(us.tp_dip_tol_rpm_s[1]);
        let s = learn(&mut zero(), &o, &c);
        assert_eq!(
            s.kiss_bar,
            TIMEOUT_STEP_SHARE * GAIN_PER_TOL * a.kiss_step_bar
        );
        o.tp_dip_rpm_s = 0.0;
        o.flare_rpm = 10.0 * us.flare_tol_rpm;
        let s = learn(&mut zero(), &o, &c);
        assert_eq!(s.kiss_bar, a.kiss_step_bar, "{s:?}");
    }

    #[test]
    fn a_step_against_the_last_one_is_halved_down_to_a_quarter() {
        let mut m = 0.0;
        assert_eq!(settle(&mut m, 1.0), 1.0);
        assert_eq!(settle(&mut m, -1.0), -0.5);
        assert_eq!(settle(&mut m, 1.0), 0.25);
        assert_eq!(settle(&mut m, -1.0), -0.25);
        assert_eq!(settle(&mut m, -1.0), -0.3125);
        assert_eq!(settle(&mut m, f32::NAN), 0.0);
    }

    #[test]
    fn offsets_stay_within_their_limits_however_often_the_same_error_shows() {
        let c = cal();
        let a = *c.adapt();
        let mut l = Learned::ZERO;
        let mut o = clean();
        o.tp_dip_rpm_s = 5000.0;
        o.flare_rpm = 1e30;
        for _ in 0..500 {
            learn(&mut l, &o, &c);
        }
        assert!(l.within(&a));
        assert_eq!(l.cell[0].kiss_bar[Element::C3.index()], a.kiss_limit_bar);
    }

    #[test]
    fn the_region_round_trips_and_anything_else_gives_zero_and_the_reason() {
        let a = *cal().adapt();
        let mut l = Learned::ZERO;
        for (k, c) in l.cell.iter_mut().enumerate() {
            let k = k as f32;
            c.fill_time_ms[1] = [-20.0, 12.5 + k, 3.0];
            c.kiss_bar[2] = 0.05 + 0.01 * k;
            c.gain_pct[2] = -4.0 - k;
            c.memory[1] = [0.5, -1.0, 0.25];
            c.release_bar[1] = [-0.06, -0.01 * k, -0.02];
            c.release_bar[4][2] = -0.1;
            c.shifts[1] = 17 + k as u32;
        }
        let r = encode_region(&l, 3);
        assert_eq!(decode_region(&r, &a), (l, AdaptSource::Flash { writes: 3 }));
        // The offsets the A2L describes are where the codec puts the values, cell by cell.
        let f32_at = |o: usize| f32::from_le_bytes([r[o], r[o + 1], r[o + 2], r[o + 3]]);
        let u32_at = |o: usize| u32::from_le_bytes([r[o], r[o + 1], r[o + 2], r[o + 3]]);
        for (k, c) in l.cell.iter().enumerate() {
            assert_eq!(f32_at(fill_time_offset(k, 1, 1)), c.fill_time_ms[1][1]);
            assert_eq!(f32_at(kiss_offset(k, 2)), c.kiss_bar[2]);
            assert_eq!(f32_at(gain_offset(k, 2)), c.gain_pct[2]);
            for b in 0..BANDS {
                assert_eq!(f32_at(release_offset(k, 1, b)), c.release_bar[1][b]);
            }
            assert_eq!(f32_at(release_offset(k, 4, 2)), c.release_bar[4][2]);
            assert_eq!(u32_at(shifts_offset(k, 1)), c.shifts[1]);
        }
        assert_eq!(u32_at(WRITES_OFFSET), 3);
        let zero = |x| (Learned::ZERO, AdaptSource::Zero(x));
        assert_eq!(
            decode_region(&[ERASED; ADAPT_REGION_SIZE], &a),
            zero(AdaptReset::Erased)
        );
        assert_eq!(decode_region(&r[..100], &a), zero(AdaptReset::Length));
        let mut bad = r;
        bad[HEADER_LEN + 5] ^= 0x10;
        assert_eq!(decode_region(&bad, &a), zero(AdaptReset::Crc));
        let mut bad = r;
        bad[12] ^= 1; // the write counter is under the CRC too
        assert_eq!(decode_region(&bad, &a), zero(AdaptReset::Crc));
        let mut bad = r;
        bad[4] ^= 1;
        assert_eq!(decode_region(&bad, &a), zero(AdaptReset::Foreign));
        let mut bad = r;
        bad[0] = b'X';
        assert_eq!(decode_region(&bad, &a), zero(AdaptReset::BadMagic));
        // Sound bytes, but an offset the limits of this calibration forbid.
        let mut far = l;
        far.cell[0].kiss_bar[2] = 0.9;
        assert_eq!(
            decode_region(&encode_region(&far, 1), &a),
            zero(AdaptReset::OutOfRange)
        );
        let mut nan = l;
        nan.cell[1].gain_pct[0] = f32::NAN;
        assert_eq!(
            decode_region(&encode_region(&nan, 1), &a),
            zero(AdaptReset::OutOfRange)
        );
        // A release above the kiss point, past AdptRelLim, or not a number: not this
        // firmware's.
        for x in [0.01, -(a.release_limit_bar + 0.01), f32::NAN] {
            let mut rel = l;
            rel.cell[2].release_bar[3][0] = x;
            assert_eq!(
                decode_region(&encode_region(&rel, 1), &a),
                zero(AdaptReset::OutOfRange),
                "{x}"
            );
        }
    }

    #[test]
    fn the_ranges_are_the_tables() {
        assert_eq!(FT_RANGE, (0.0, 1500.0));
        assert_eq!(KP_RANGE, (0.5, 3.0));
        assert_eq!(KISS_RANGE, (0.2, 3.0));
        assert_eq!(GAIN_RANGE, (5.0, 1000.0));
    }

    #[test]
    fn applied_offsets_stay_inside_every_parameter_range() {
        let base = cal();
        let mut l = Learned::ZERO;
        l.cell[1].fill_time_ms = [[-500.0; BANDS]; 5];
        l.cell[1].kiss_bar = [1.0; 5];
        l.cell[1].gain_pct = [50.0; 5];
        let c = l.apply(&base, 0, 1.0);
        let region = calibration_map::encode_region(&c);
        assert!(calibration_map::validate_region(&region).is_ok());
        // Each load cell runs on its own offsets.
        assert_eq!(l.apply(&base, 0, 0.0), base);
        assert_eq!(Learned::ZERO.apply(&base, 2, 1.0), base);
        let mut off = base;
        off.adapt[0].enabled = 0.0;
        assert_eq!(l.apply(&off, 0, 1.0), off);
    }

    #[test]
    fn a_shift_at_an_axis_point_learns_in_its_cell_and_leaves_the_other() {
        let c = cal();
        let a = *c.adapt();
        // AdptLoadAxis 15 / 30 / 50 %: the light-load cell alone at and below 15 %, the
        // part-load one at 30 %, the high-load one at and above 50 %, the two either side
        // between (1/16 steps of each span); nearest at 40 %: part load.
        for (thr, share) in [
            (10.0, 0.0),
            (15.0, 0.0),
            (22.5, 0.5),
            (30.0, 1.0),
            (35.0, 1.25),
            (40.0, 1.5),
            (41.0, 1.5625),
            (50.0, 2.0),
            (100.0, 2.0),
            (f32::NAN, 0.0),
            (f32::INFINITY, 2.0),
        ] {
            assert_eq!(load_share(&a, thr), share, "{thr} %");
        }
        assert_eq!((load(&a, 40.0), load(&a, 41.0)), (1, 2));
        assert_eq!((load(&a, 22.5), load(&a, 23.0)), (0, 1));
        assert_eq!(weights(1.25), [0.0, 0.75, 0.25]);
        assert_eq!(weights(0.5), [0.5, 0.5, 0.0]);
        assert_eq!(weights(f32::NAN), [1.0, 0.0, 0.0]);
        let mut o = clean();
        o.upshift = Some(Upshift::D3D4);
        o.throttle_pct = 50.0;
        o.load = 2.0;
        o.fast_dip_rpm_s = 400.0;
        let mut l = zero();
        let s = learn(&mut l, &o, &c);
        assert_eq!(s.load, 2);
        assert!(s.fill_time_ms < 0.0, "{s:?}");
        assert!(*Upshift::D3D4.pick(&l.cell[2].fill_time_ms) != [0.0; BANDS]);
        assert_eq!((l.cell[0], l.cell[1]), (Cell::ZERO, Cell::ZERO));
    }

    #[test]
    fn a_hand_over_whose_end_pulls_the_output_down_steps_the_gain_toward_less_pressure() {
        let c = cal();
        let whole = c.adapt().gain_step_pct;
        let half = GAIN_PER_TOL * whole;
        // D2D3 at high load, a fill on time, the speed phase's trim 7.5 % (below the
        // reference of 8.5, inside AdptSpTrimTolLo: the speed phase alone teaches nothing).
        let high = |end: f32, trim_pct: f32| {
            let mut o = clean();
            o.load = 2.0;
            o.throttle_pct = 50.0;
            o.sp_trim_bar = trim_pct / 100.0;
            o.tp_end_dip_rpm_s = end;
            o
        };
        let gain = |o: &Observation| learn(&mut zero(), o, &c).gain_pct;
        assert_eq!(gain(&high(100.0, 7.5)), 0.0, "inside AdptTpEndTol (148)");
        assert!(
            (gain(&high(200.0, 7.5)) - whole).abs() < 1e-6,
            "past it, the speed phase's trim below its reference: the whole step up"
        );
        // The trim above its reference but inside AdptSpTrimTol (4 %), where the speed phase
        // by itself teaches nothing: half a step.
        assert!((gain(&high(200.0, 9.0)) - half).abs() < 1e-6);
        assert!((gain(&high(200.0, 12.4)) - half).abs() < 1e-6);
        // Past the trim's tolerance the speed phase says the gain is high already: its reading
        // (a step down) wins.
        assert!(gain(&high(200.0, 13.0)) < 0.0);
        // A late fill's bite pulls the output down too: not the hand-over's end.
        let mut late = high(200.0, 7.5);
        late.tp_dip_rpm_s = 400.0;
        assert_eq!(gain(&late), 0.0);
        // Nor one that fell back (the fast fill at the plates, the stroke again in the torque
        // phase): the kiss point steps, the gain does not.
        let mut fell = late;
        fell.fast_dip_rpm_s = 500.0;
        fell.kiss_dip_rpm_s = 0.0;
        let s = learn(&mut zero(), &fell, &c);
        assert!(s.kiss_bar > 0.0 && s.gain_pct == 0.0, "{s:?}");
        // With no trim read (no speed-phase feed-forward to share it), nothing.
        let mut unread = high(200.0, 7.5);
        unread.sp_ff_bar = 0.0;
        assert_eq!(gain(&unread), 0.0);
        // Nothing measured; and at part load, where no value separates (5000).
        assert_eq!(gain(&high(f32::NAN, 7.5)), 0.0);
        let mut part = high(200.0, 7.5);
        part.load = 1.0;
        part.throttle_pct = 30.0;
        part.sp_trim_bar = 0.09;
        assert_eq!(gain(&part), 0.0);
    }

    /// The off-going still held as the hand-over ended, in oil colder than AdptRelOilMax: in
    /// this upshift and oil band its ramp ends lower (half a kiss step a tolerance past
    /// AdptTpEndTol, more further out, at most a whole step), whatever the gain does; in warmer
    /// oil nothing; a flare takes it back up by the kiss point's step, never above the kiss
    /// point; the element's kiss point, which its own upshifts fill to, stays.
    #[test]
    fn a_cold_hand_over_whose_end_pulls_against_the_off_going_lets_it_go_sooner_in_that_band() {
        let c = cal();
        let a = c.adapt();
        let (kp, lim) = (a.kiss_step_bar, a.release_limit_bar);
        assert!(lim <= a.kiss_limit_bar);
        assert_eq!(
            a.release_oil_max_degc, a.oil_band_degc[0],
            "the cold band learns"
        );
        let at = |oil_degc: f32, end: f32, trim_pct: f32| {
            let mut o = clean();
            o.load = 2.0;
            o.throttle_pct = 50.0;
            o.sp_trim_bar = trim_pct / 100.0;
            o.tp_end_dip_rpm_s = end;
            o.oil_temp_degc = oil_degc;
            o.band = band(a, oil_degc);
            o
        };
        let high = |end: f32, trim_pct: f32| at(30.0, end, trim_pct);
        let release = |l: &Learned| Upshift::D2D3.pick(&l.cell[2].release_bar)[0];
        let mut l = zero();
        assert_eq!(learn(&mut l, &high(100.0, 7.5), &c).release_bar, 0.0);
        assert_eq!(release(&l), 0.0, "inside AdptTpEndTol: nothing");
        // 200 rpm/s is 0.35 of a tolerance past 148: half a step. The gain steps too.
        let s = learn(&mut l, &high(200.0, 7.5), &c);
        assert!((s.release_bar + 0.5 * kp).abs() < 1e-6, "{s:?}");
        assert!((release(&l) + 0.5 * kp).abs() < 1e-6);
        assert!(s.gain_pct > 0.0);
        // Only in the cold band, and only D2D3's.
        assert_eq!(
            Upshift::D2D3.pick(&l.cell[2].release_bar)[1..],
            [0.0; BANDS - 1]
        );
        let trims = |l: &Learned, b: usize| l.trims(&c, b, 2.0).release_bar;
        assert!((Upshift::D2D3.pick(&trims(&l, 0)) + 0.5 * kp).abs() < 1e-6);
        assert_eq!(
            trims(&l, 1),
            [0.0; 5],
            "a warm shift runs on the warm band's"
        );
        // A step of the release alone moves the offsets (the region is written, the shifts'
        // calibration rebuilt), as any other offset's does; a step of nothing does not.
        let alone = Step {
            release_bar: -0.5 * kp,
            ..Step::default()
        };
        assert!(alone.moved() && !Step::default().moved());
        // The same pull in oil at or above AdptRelOilMax teaches the gain but no release.
        for oil in [a.release_oil_max_degc, 60.0, 90.0] {
            let mut warm = zero();
            let s = learn(&mut warm, &at(oil, 200.0, 7.5), &c);
            assert!(s.gain_pct > 0.0 && s.release_bar == 0.0, "{oil} °C: {s:?}");
            assert_eq!(warm.cell[2].release_bar, [[0.0; BANDS]; 5]);
        }
        // With the speed phase's trim past its tolerance (its own gain step down): still.
        let s = learn(&mut l, &high(200.0, 13.0), &c);
        assert!(s.gain_pct < 0.0 && s.release_bar < 0.0, "{s:?}");
        // Far past: a whole step at most; and never past AdptRelLim.
        let mut far = zero();
        assert!((learn(&mut far, &high(5000.0, 7.5), &c).release_bar + kp).abs() < 1e-6);
        for _ in 0..40 {
            learn(&mut far, &high(5000.0, 7.5), &c);
        }
        assert!((release(&far) + lim).abs() < 1e-6);
        assert!(far.within(a));
        assert_eq!(
            far.cell[2].kiss_bar, [0.0; 5],
            "the elements' kiss points stay"
        );
        // A flare (the off-going let go too soon) takes it back up with the kiss point, to
        // zero at most.
        let mut flare = high(100.0, 7.5);
        flare.flare_rpm = 60.0;
        let before = release(&l);
        let s = learn(&mut l, &flare, &c);
        assert!(s.kiss_bar > 0.0 && s.release_bar > 0.0, "{s:?}");
        assert!((release(&l) - (before + s.kiss_bar).min(0.0)).abs() < 1e-6);
        for _ in 0..10 {
            learn(&mut l, &flare, &c);
        }
        assert_eq!(release(&l), 0.0);
        // Not measured, a late fill's bite, or an upshift with no off-going: nothing.
        let mut late = high(200.0, 7.5);
        late.tp_dip_rpm_s = 400.0;
        for o in [high(f32::NAN, 7.5), late] {
            assert_eq!(learn(&mut zero(), &o, &c).release_bar, 0.0, "{o:?}");
        }
        let mut d1d2 = high(5000.0, 7.5);
        d1d2.upshift = Some(Upshift::D1D2);
        let mut l = zero();
        learn(&mut l, &d1d2, &c);
        assert_eq!(l.cell[2].release_bar, [[0.0; BANDS]; 5]);
        // A region holding a release above the kiss point is not this firmware's.
        let mut bad = zero();
        bad.cell[1].release_bar[1][2] = 0.05;
        assert!(!bad.within(a));
        // Nor one past AdptRelLim.
        let mut deep = zero();
        deep.cell[0].release_bar[2][0] = -(lim + 0.01);
        assert!(!deep.within(a));
    }

    #[test]
    fn the_hand_over_s_end_is_the_lowest_slope_of_the_torque_phase_s_last_quarter() {
        let mut d: Deque<f32, TP_SLOPES> = Deque::new();
        assert!(tp_end_slope(&d, 0).is_nan());
        // Eight windows: the last two; the dip in the first half is not the end's.
        for x in [50.0, 120.0, 130.0, 140.0, 150.0, 90.0, 110.0, 100.0] {
            let _ = d.push_back(x);
        }
        assert_eq!(tp_end_slope(&d, 8), 100.0);
        // Forty windows, the latest 32 kept: the last ten.
        let mut d: Deque<f32, TP_SLOPES> = Deque::new();
        for k in 0..40 {
            if d.is_full() {
                d.pop_front();
            }
            let _ = d.push_back(if k == 29 {
                10.0
            } else if k == 31 {
                60.0
            } else {
                200.0
            });
        }
        assert_eq!(tp_end_slope(&d, 40), 60.0);
    }

    #[test]
    fn each_load_cell_has_its_own_thresholds() {
        let c = cal();
        // D3D4's kiss dip at high load reads 15-20 rpm/s on every unit: 30 rpm/s presses the
        // plates at part load, not at high load.
        let mut o = clean();
        o.upshift = Some(Upshift::D3D4);
        o.kiss_dip_rpm_s = 30.0;
        let s = learn(&mut zero(), &o, &c);
        assert!(s.kiss_bar < 0.0, "{s:?}");
        o.load = 2.0;
        o.throttle_pct = 50.0;
        let s = learn(&mut zero(), &o, &c);
        assert_eq!(s.kiss_bar, 0.0, "{s:?}");
        // D2D3's on-time fills dip deeper in the torque phase at high load (a larger output
        // torque step): 140 rpm/s is a bite at part load, not at high load.
        let mut o = clean();
        o.tp_dip_rpm_s = 140.0;
        let s = learn(&mut zero(), &o, &c);
        assert!(s.kiss_bar > 0.0, "{s:?}");
        o.load = 2.0;
        o.throttle_pct = 50.0;
        let s = learn(&mut zero(), &o, &c);
        assert_eq!(s.kiss_bar, 0.0, "{s:?}");
        // An upshift off in one cell only learns in the others.
        let mut c1 = c;
        c1.adapt_shift[1].enabled = [1.0, 1.0, 0.0];
        let mut o = clean();
        o.load = 2.0;
        o.throttle_pct = 50.0;
        o.fast_dip_rpm_s = 400.0;
        assert_eq!(learn(&mut zero(), &o, &c1).skipped, Some(Skip::UpshiftOff));
        o.load = 1.0;
        o.throttle_pct = 30.0;
        assert_eq!(learn(&mut zero(), &o, &c1).skipped, None);
        // Between the points the switch reads as a curve: on from halfway towards the cell
        // that learns, and then only that cell takes its share.
        o.load = 1.75;
        o.throttle_pct = 45.0;
        assert_eq!(learn(&mut zero(), &o, &c1).skipped, Some(Skip::UpshiftOff));
        o.load = 1.25;
        o.throttle_pct = 35.0;
        let mut l = zero();
        let s = learn(&mut l, &o, &c1);
        assert_eq!((s.skipped, s.load), (None, 1), "{s:?}");
        assert_ne!(l.cell[1], Cell::ZERO);
        assert_eq!((l.cell[0], l.cell[2]), (Cell::ZERO, Cell::ZERO));
        // A share that is not a number is the first cell's; one beyond the cells, the last's.
        o.load = f32::NAN;
        o.throttle_pct = 30.0;
        let mut l = zero();
        assert_eq!(learn(&mut l, &o, &c).load, 0);
        assert_ne!(l.cell[0], Cell::ZERO);
        assert_eq!((l.cell[1], l.cell[2]), (Cell::ZERO, Cell::ZERO));
        for beyond in [7.0, f32::INFINITY] {
            o.load = beyond;
            let mut l = zero();
            assert_eq!(learn(&mut l, &o, &c).load, 2);
            assert_eq!((l.cell[0], l.cell[1]), (Cell::ZERO, Cell::ZERO));
        }
    }

    #[test]
    fn a_torque_phase_dip_after_a_kiss_stage_that_ended_at_the_plates_is_no_bite_at_part_load() {
        let c = cal();
        let us = *c.adapt_shift(Upshift::D2D3);
        let mut o = clean();
        o.tp_dip_rpm_s = 2.0 * us.tp_dip_tol_rpm_s[0];
        // The kiss stage ended short of the plates: the dip is the piston's bite.
        let s = learn(&mut zero(), &o, &c);
        assert!(s.kiss_bar > 0.0 && s.fill_time_ms > 0.0, "{s:?}");
        // It ended at them (the touch, below the drag the kiss-dip tolerance reads): the
        // stroke was done, nothing moves.
        o.kiss_dip_rpm_s = 0.5 * (us.bite_touch_rpm_s[0] + us.kiss_dip_tol_rpm_s[0]);
        let s = learn(&mut zero(), &o, &c);
        assert_eq!((s.kiss_bar, s.fill_time_ms), (0.0, 0.0), "{s:?}");
        // At high load the kiss dip of late fills reaches the same values: the dip is read.
        o.load = 2.0;
        o.throttle_pct = 50.0;
        o.tp_dip_rpm_s = 2.0 * us.tp_dip_tol_rpm_s[2];
        let s = learn(&mut zero(), &o, &c);
        assert!(s.kiss_bar > 0.0, "{s:?}");
        // A kiss dip that is not a number hides nothing.
        let mut o = clean();
        o.tp_dip_rpm_s = 2.0 * us.tp_dip_tol_rpm_s[0];
        o.kiss_dip_rpm_s = f32::NAN;
        let s = learn(&mut zero(), &o, &c);
        assert!(s.kiss_bar > 0.0, "{s:?}");
    }

    #[test]
    fn a_bite_past_bite_sure_after_a_fast_fill_clear_of_the_plates_grows_the_fill_time_by_the_whole_step(
    ) {
        let c = cal();
        let us = *c.adapt_shift(Upshift::D2D3);
        // D2D3 at part load: the fast fill stopped clear of the plates, the kiss stage short of
        // them, and the torque phase's dip past AdptBiteSure (195).
        let mut o = clean();
        o.fast_dip_rpm_s = 60.0;
        o.tp_dip_rpm_s = 250.0;
        assert!(o.tp_dip_rpm_s > us.bite_sure_rpm_s[0]);
        let sure = learn(&mut zero(), &o, &c);
        // The same reading with no value certain (AdptBiteSure 5000): a quarter as fast.
        let mut never = c;
        never.adapt_shift[1].bite_sure_rpm_s = [5000.0; 3];
        let unsure = learn(&mut zero(), &o, &never);
        assert!(unsure.fill_time_ms > 0.0, "{unsure:?}");
        assert!(
            (sure.fill_time_ms - 4.0 * unsure.fill_time_ms).abs() < 1e-4,
            "{sure:?} {unsure:?}"
        );
        // The kiss point takes its step either way.
        assert_eq!(sure.kiss_bar, unsure.kiss_bar);
        assert!(sure.kiss_bar > 0.0);
        // Below AdptBiteSure, or after a fast fill at the plates (touch, below the overfill),
        // a quarter.
        let quarter = |o: &Observation| {
            let a = learn(&mut zero(), o, &c).fill_time_ms;
            let b = learn(&mut zero(), o, &never).fill_time_ms;
            a > 0.0 && (a - b).abs() < 1e-6
        };
        let mut below = o;
        below.tp_dip_rpm_s = 180.0;
        assert!(quarter(&below));
        let mut touch = o;
        touch.fast_dip_rpm_s = 100.0;
        assert!(quarter(&touch));
        // At high load AdptBiteSure is 5 rpm/s past the cell's tolerance (150): a dip just
        // past it is a late fill as often as not there, and fills left late stay late for many
        // shifts. Between the tolerance and it, a quarter.
        let mut high = o;
        high.load = 2.0;
        high.throttle_pct = 50.0;
        high.tp_dip_rpm_s = us.bite_sure_rpm_s[2] + 5.0;
        assert!(us.bite_sure_rpm_s[2] - us.tp_dip_tol_rpm_s[2] <= 5.0);
        let a = learn(&mut zero(), &high, &c).fill_time_ms;
        let b = learn(&mut zero(), &high, &never).fill_time_ms;
        assert!(b > 0.0 && (a - 4.0 * b).abs() < 1e-4, "{a} {b}");
        high.tp_dip_rpm_s = us.bite_sure_rpm_s[2] - 2.0;
        assert!(quarter(&high));
    }

    #[test]
    fn a_fast_fill_at_the_plates_that_still_bites_past_adpt_fall_back_fell_back_the_kiss_point_steps_up(
    ) {
        let c = cal();
        let us = *c.adapt_shift(Upshift::D2D3);
        let [light, part, high] = us.fall_back_dip_rpm_s;
        assert_eq!(light, part);
        // The fast fill pressed the plates (an overfill), the kiss stage's end clear of them,
        // and the torque phase's dip just past AdptFallBack (280 at part load): the spring
        // pushed the piston back in the kiss stage.
        let mut o = clean();
        o.fast_dip_rpm_s = 3.0 * us.fast_dip_rpm_s[1];
        o.kiss_dip_rpm_s = 0.0;
        o.tp_dip_rpm_s = part + 5.0;
        let s = learn(&mut zero(), &o, &c);
        assert!(s.kiss_bar > 0.0, "kiss point up: {s:?}");
        assert!(s.fill_time_ms < 0.0, "the overfill's fill time down: {s:?}");
        // Just below it — the dips of on-time fills whose on-coming gripped at FP reach 272
        // rpm/s — the kiss point stays.
        o.tp_dip_rpm_s = part - 5.0;
        let s = learn(&mut zero(), &o, &c);
        assert_eq!(s.kiss_bar, 0.0, "{s:?}");
        // At high load its own value (240).
        let mut h = o;
        h.load = 2.0;
        h.throttle_pct = 50.0;
        h.tp_dip_rpm_s = high + 5.0;
        assert!(learn(&mut zero(), &h, &c).kiss_bar > 0.0);
        h.tp_dip_rpm_s = high - 5.0;
        assert_eq!(learn(&mut zero(), &h, &c).kiss_bar, 0.0);
        // Not with a kiss stage that ended at the plates (the stroke was done), nor with a
        // kiss dip that is not a number (nothing shows the kiss stage's end clear).
        o.tp_dip_rpm_s = 4.0 * part;
        o.kiss_dip_rpm_s = us.bite_touch_rpm_s[0] + 1.0;
        assert_eq!(learn(&mut zero(), &o, &c).kiss_bar, 0.0);
        o.kiss_dip_rpm_s = f32::NAN;
        assert_eq!(learn(&mut zero(), &o, &c).kiss_bar, 0.0);
        // Nor after a fast fill that sagged the turbine without a dip (the on-coming gripping
        // at FP): the sag is an overfill, not a fast fill at the plates.
        o.kiss_dip_rpm_s = 0.0;
        o.fast_dip_rpm_s = 60.0;
        o.fast_sag_rpm = 3.0 * us.sag_tol_rpm;
        assert_eq!(learn(&mut zero(), &o, &c).kiss_bar, 0.0);
        // Another upshift, where no value was measured (5000): never.
        let mut d34 = clean();
        d34.upshift = Some(Upshift::D3D4);
        d34.fast_dip_rpm_s = 3.0 * us.fast_dip_rpm_s[1];
        d34.kiss_dip_rpm_s = 0.0;
        d34.tp_dip_rpm_s = 1000.0;
        assert_eq!(
            c.adapt_shift(Upshift::D3D4).fall_back_dip_rpm_s,
            [5000.0; 3]
        );
        assert_eq!(learn(&mut zero(), &d34, &c).kiss_bar, 0.0);
    }

    #[test]
    fn upshifts_sharing_an_on_coming_each_run_on_their_own_gain_and_the_element_holds_on_the_lowest(
    ) {
        let c = cal();
        let base = c.element(Element::B1).torque_gain_nm_per_bar;
        // B1 is D1D2's and D5D6's on-coming: D1D2 learned it +20 %, D5D6 −10 %.
        let mut l = zero();
        *Upshift::D1D2.pick_mut(&mut l.cell[0].gain_pct) = 20.0;
        *Upshift::D5D6.pick_mut(&mut l.cell[0].gain_pct) = -10.0;
        *Upshift::D3D4.pick_mut(&mut l.cell[0].gain_pct) = 6.0;
        let eff = l.apply(&c, 1, 0.0);
        // B1 holds and carries torque outside those two upshifts on the lowest, −10 %; C2, only
        // D3D4's on-coming, on D3D4's; C1 and B2, no upshift's on-coming, on none.
        let gain = |e: Element| eff.element(e).torque_gain_nm_per_bar;
        assert!(
            (gain(Element::B1) - base * 0.9).abs() < 1e-4,
            "{}",
            gain(Element::B1)
        );
        let c2 = c.element(Element::C2).torque_gain_nm_per_bar;
        assert!((gain(Element::C2) - c2 * 1.06).abs() < 1e-4);
        for e in [Element::C1, Element::B2] {
            assert_eq!(gain(e), c.element(e).torque_gain_nm_per_bar);
        }
        // Each upshift's on-coming on its own gain: D1D2's B1 at +20 %, D5D6's at −10 %.
        let trims = l.trims(&c, 1, 0.0).gain;
        let own = |u: Upshift| gain(u.on_coming()) * *u.pick(&trims);
        assert!((own(Upshift::D1D2) - base * 1.2).abs() < 1e-3, "{trims:?}");
        assert_eq!(*Upshift::D5D6.pick(&trims), 1.0);
        assert_eq!(*Upshift::D3D4.pick(&trims), 1.0);
        // Against the flashed gain (what the kiss stage's pressure above its spring is divided
        // by), each upshift its own: ×1.2, ×0.9, ×1.06, whatever the element holds.
        let own_gain = l.trims(&c, 1, 0.0).own_gain;
        for (u, want) in [
            (Upshift::D1D2, 1.2),
            (Upshift::D5D6, 0.9),
            (Upshift::D3D4, 1.06),
        ] {
            assert!(
                (*u.pick(&own_gain) - want).abs() < 1e-6,
                "{u:?}: {own_gain:?}"
            );
            assert!(
                (gain(u.on_coming()) * *u.pick(&trims) - base_of(&c, u) * want).abs() < 1e-3,
                "{u:?}"
            );
        }
        // Off, nothing learned applies: the element's gain and no trim.
        let mut off = c;
        off.adapt[0].enabled = 0.0;
        assert_eq!(l.trims(&off, 1, 0.0).gain, [1.0; 5]);
        assert_eq!(l.trims(&off, 1, 0.0).own_gain, [1.0; 5]);
        assert_eq!(zero().trims(&c, 1, 0.5).gain, [1.0; 5]);
        assert_eq!(zero().trims(&c, 1, 0.5).own_gain, [1.0; 5]);
    }

    /// The flashed gain of `u`'s on-coming (N·m/bar).
    fn base_of(c: &Calibration, u: Upshift) -> f32 {
        c.element(u.on_coming()).torque_gain_nm_per_bar
    }

    #[test]
    fn between_the_axis_points_a_shift_runs_on_the_cells_interpolated_and_teaches_each_its_share() {
        let c = cal();
        // Two cells that learned differently.
        let mut l = zero();
        l.cell[0].kiss_bar = [0.1; 5];
        l.cell[1].kiss_bar = [-0.1; 5];
        l.cell[0].gain_pct = [4.0; 5];
        l.cell[1].gain_pct = [8.0; 5];
        *Upshift::D2D3.pick_mut(&mut l.cell[1].fill_time_ms) = [-20.0; BANDS];
        // At the points, each cell's offsets alone (bit for bit); between, the interpolation,
        // so that throttles either side of the middle run on nearly the same kiss point.
        let alone = |cell: &Cell| {
            let mut x = c;
            cell.apply_to(&mut x, 1);
            x
        };
        assert_eq!(l.apply(&c, 1, 0.0), alone(&l.cell[0]));
        assert_eq!(l.apply(&c, 1, 1.0), alone(&l.cell[1]));
        let m = l.mixed(0.25);
        assert!(
            (m.kiss_bar[0] - 0.05).abs() < 1e-6 && (m.gain_pct[2] - 5.0).abs() < 1e-6,
            "{m:?}"
        );
        assert!(
            (Upshift::D2D3.pick(&m.fill_time_ms)[1] + 5.0).abs() < 1e-6,
            "{m:?}"
        );
        let kiss = |share: f32| l.apply(&c, 1, share).element[2].kiss_pressure_bar;
        assert!((kiss(0.5) - kiss(0.5625)).abs() <= 0.2 / 16.0 + 1e-6);
        // A shift teaches each cell its weight over the sum of squared weights of its step, at
        // most the whole step (each from a fresh step memory): halfway, both cells the whole
        // step, so the offsets it runs on move by the step; a quarter of the way, the part-load
        // cell the whole step (0.75 / 0.625 capped at 1) and the high-load one 0.4 of it.
        let mut o = clean();
        o.fast_dip_rpm_s = 400.0;
        o.throttle_pct = 35.0;
        let full = learn(&mut zero(), &o, &c);
        assert!(full.fill_time_ms < 0.0, "{full:?}");
        for (share, parts) in [(0.5, [1.0, 1.0]), (0.25, [1.0, 0.4])] {
            o.load = share;
            let mut l = zero();
            let s = learn(&mut l, &o, &c);
            assert_eq!(s.load, 0, "{s:?}");
            let ft = |k: usize| Upshift::D2D3.pick(&l.cell[k].fill_time_ms)[1];
            for (k, part) in parts.into_iter().enumerate() {
                assert!(
                    (ft(k) - part * full.fill_time_ms).abs() < 1e-4,
                    "{share}: {}",
                    ft(k)
                );
            }
            assert_eq!(s.fill_time_ms, ft(0));
        }
    }

    #[test]
    fn a_flare_after_a_slow_speed_phase_with_none_before_teaches_the_gain_alone() {
        // The controller took the shift back on a flare, but the monitor saw none in the fill
        // and torque phase and the speed phase ran to T5: the on-coming lacked capacity, not
        // fill.
        let c = cal();
        let a = *c.adapt();
        let mut o = clean();
        o.flared_out = true;
        o.timeout = true;
        o.sp_timeout = true;
        o.sp_ms = 251;
        o.flare_rpm = 3.0;
        let s = learn(&mut zero(), &o, &c);
        assert_eq!((s.fill_time_ms, s.kiss_bar), (0.0, 0.0), "{s:?}");
        assert_eq!(s.gain_pct, -a.gain_step_pct * GAIN_PER_TOL, "{s:?}");
        // The same after a phase near T5 that did not reach it, whatever the trim said: a
        // take-back is read by the phase's length alone.
        let mut low = o;
        (low.timeout, low.sp_timeout, low.sp_ms) = (false, false, 240);
        low.sp_trim_bar = -0.5;
        assert_eq!(learn(&mut zero(), &low, &c), s);
        // A flare in the hand-over as well: the fill's step too, with the gain's.
        o.flare_rpm = 60.0;
        let s = learn(&mut zero(), &o, &c);
        assert!(
            s.fill_time_ms > 0.0 && s.kiss_bar > 0.0 && s.gain_pct < 0.0,
            "{s:?}"
        );
        // After a torque-phase limit and a speed phase on time: not slow — the conservative
        // fill step, no gain.
        o.flare_rpm = 3.0;
        o.sp_timeout = false;
        o.sp_ms = 150;
        let s = learn(&mut zero(), &o, &c);
        assert!(
            s.fill_time_ms > 0.0 && s.kiss_bar > 0.0 && s.gain_pct == 0.0,
            "{s:?}"
        );
        // Taken back before the speed phase: the conservative fill step, no gain.
        o.sp_ms = 0;
        o.timeout = false;
        let s = learn(&mut zero(), &o, &c);
        assert!(
            s.fill_time_ms > 0.0 && s.kiss_bar > 0.0 && s.gain_pct == 0.0,
            "{s:?}"
        );
    }

    /// A D3→D4 power-on upshift as the controller announces it.
    fn d3d4() -> ShiftInfo {
        ShiftInfo {
            kind: ShiftKind::PowerOnUpshift,
            from: calibration_map::Gear::D3,
            to: calibration_map::Gear::D4,
            off_going: Some(Element::B1),
            on_coming: Some(Element::C3),
        }
    }

    #[test]
    fn a_shift_taken_back_in_its_speed_phase_reports_how_long_that_phase_ran() {
        // The controller drops the shift on the tick its take-back qualifies: the monitor
        // sees the shift end while still in the speed phase.
        let c = cal();
        let info = d3d4();
        let seen = |phase: Phase, shift: Option<ShiftInfo>| Seen {
            flare_out: shift.is_none(),
            ..seen(shift, phase, 2000.0, 50.0, 1.0)
        };
        let mut m = Monitor::default();
        let mut phases = [Phase::Fill; 600];
        phases[500..560].fill(Phase::Torque);
        phases[560..].fill(Phase::Speed);
        for p in phases {
            assert_eq!(m.tick(&c, &seen(p, Some(info))), None);
        }
        let o = m.tick(&c, &seen(Phase::Speed, None)).unwrap();
        assert!(o.flared_out && o.aborted, "{o:?}");
        assert_eq!((o.band, o.load), (1, 1.0));
        // 40 ticks in the speed phase, timed from its first tick to its last (as a phase that
        // ends by itself is).
        assert_eq!(o.sp_ms, 39, "{o:?}");
    }

    #[test]
    fn a_hard_lock_up_holds_the_gain_s_step_toward_more_pressure_and_on_plan_steps_it_back() {
        // D1D2 at part load: Δω_Turb-SP follows the slip's approach to synchronism (r = −0.93
        // over 1 200 shifts at 30 %), and its goal is the one its units miss first.
        let c = cal();
        let us = *c.adapt_shift(Upshift::D1D2);
        let hard = on_axis(&us.sync_rate_rpm_s, 0.0);
        assert!(hard < 50_000.0, "D1D2's part-load cell reads it: {hard}");
        let mut o = clean();
        o.upshift = Some(Upshift::D1D2);
        (o.sp_target_ms, o.sp_hold_ms) = (208.0, 247.0);
        o.sp_trim_bar = us.sp_trim_ref_pct[0] / 100.0;
        let gain = |o: &Observation| learn(&mut zero(), o, &c).gain_pct;
        // Slow (past 0.9 × T5) with the trim at its reference: the gain down, unless the
        // lock-up is already that hard.
        o.sp_ms = 224;
        o.approach_rpm_s = hard - 500.0;
        assert!(gain(&o) < 0.0);
        o.approach_rpm_s = hard + 500.0;
        assert_eq!(gain(&o), 0.0);
        // Within SyncTm and 2 ms of T5 the limit wins: the gain down.
        o.sp_ms = 226;
        assert!(gain(&o) < 0.0);
        // On plan (no longer than SPOC1TrgTm): a hard lock-up steps the gain toward less
        // pressure, half a step; a soft one teaches nothing.
        o.sp_ms = 200;
        assert_eq!(gain(&o), GAIN_PER_TOL * c.adapt().gain_step_pct);
        o.approach_rpm_s = hard - 500.0;
        assert_eq!(gain(&o), 0.0);
        // Between the plan and 0.9 × T5: neither rule, the trim at its reference teaches
        // nothing.
        o.approach_rpm_s = hard + 500.0;
        o.sp_ms = 215;
        assert_eq!(gain(&o), 0.0);
        // A trim past its tolerance above the reference says the gain is high already: its
        // step toward more pressure is held, and nothing toward less.
        o.sp_ms = 200;
        let a = *c.adapt();
        o.sp_trim_bar = (us.sp_trim_ref_pct[0] + 2.0 * a.sp_tol_pct) / 100.0;
        assert_eq!(gain(&o), 0.0);
        // A trim far below it keeps its own, larger step toward less.
        o.sp_trim_bar = (us.sp_trim_ref_pct[0] - 3.0 * a.sp_tol_low_pct) / 100.0;
        assert!(gain(&o) > GAIN_PER_TOL * a.gain_step_pct, "{}", gain(&o));
        o.sp_trim_bar = us.sp_trim_ref_pct[0] / 100.0;
        // A phase that ran into T5 (the slip left SyncSlip after synchronism): its step toward
        // more pressure stands.
        (o.sp_ms, o.timeout, o.sp_timeout) = (200, true, true);
        assert!(gain(&o) < 0.0);
        // After another phase limit, nothing toward less.
        o.sp_timeout = false;
        assert_eq!(gain(&o), 0.0);
        o.timeout = false;
        // A late fill (a flare) is no hard lock-up's to answer.
        o.flare_rpm = 3.0 * us.flare_tol_rpm;
        assert_eq!(gain(&o), 0.0);
        o.flare_rpm = 4.0;
        // The high-load cell: never.
        assert_eq!(on_axis(&us.sync_rate_rpm_s, 2.0), 50_000.0);
        // Another upshift: never.
        o.upshift = Some(Upshift::D2D3);
        let d2d3 = *c.adapt_shift(Upshift::D2D3);
        o.sp_trim_bar = d2d3.sp_trim_ref_pct[0] / 100.0;
        assert_eq!(on_axis(&d2d3.sync_rate_rpm_s, 0.0), 50_000.0);
        assert_eq!(gain(&o), 0.0);
    }

    #[test]
    fn the_approach_is_the_slip_s_fall_over_the_speed_phase_s_last_20_ms_if_it_synchronised() {
        let c = cal();
        let info = d3d4();
        let new_rpm = c
            .gear(calibration_map::Gear::D4)
            .map_or(0.0, |g| abs(g.ratio))
            * 1000.0;
        // The slip (rpm) at `t_ms` into the speed phase: 2 rpm/ms for 95 ms, 4 rpm/ms for
        // 10 ms, then 12 rpm/ms down to SyncSlip's 30 rpm at 115 ms — 8000 rpm/s over the last
        // 20 ms (12000 over the last 10, 5667 over 30).
        let slip = |t_ms: u32| match t_ms {
            0..95 => 380.0 - 2.0 * t_ms as f32,
            95..105 => 190.0 - 4.0 * (t_ms - 95) as f32,
            _ => 150.0 - 12.0 * (t_ms - 105) as f32,
        };
        let run = |period_ms: u32, speed_ms: u32, end: Phase| {
            let at = |shift, phase, t| Seen {
                dt_ms: period_ms,
                ..seen(shift, phase, t, 30.0, 0.0)
            };
            let mut m = Monitor::default();
            for _ in 0..500 / period_ms {
                m.tick(&c, &at(Some(info), Phase::Fill, 2000.0));
            }
            for _ in 0..60 / period_ms {
                m.tick(&c, &at(Some(info), Phase::Torque, 2000.0));
            }
            let first = 115 - speed_ms;
            for k in 0..=speed_ms / period_ms {
                let t = new_rpm + slip(first + k * period_ms);
                m.tick(&c, &at(Some(info), Phase::Speed, t));
            }
            m.tick(&c, &at(Some(info), end, new_rpm));
            m.tick(&c, &at(None, Phase::Idle, new_rpm)).unwrap()
        };
        let o = run(1, 115, Phase::ShiftEnd);
        assert!((o.approach_rpm_s - 8000.0).abs() < 1.0, "{o:?}");
        // At a 10 ms task, over the same 20 ms.
        let o = run(10, 110, Phase::ShiftEnd);
        assert!((o.approach_rpm_s - 8000.0).abs() < 1.0, "{o:?}");
        // Closed by T5's rapid ramp: still mid-change, nothing read; and a phase shorter than
        // the span reads nothing either.
        assert_eq!(run(1, 115, Phase::RapidRamp).approach_rpm_s, 0.0);
        assert_eq!(run(1, 15, Phase::ShiftEnd).approach_rpm_s, 0.0);
    }

    #[test]
    fn the_lag_is_how_long_the_turbine_had_been_leaving_the_old_gear_when_the_phase_saw_it() {
        let c = cal();
        let d1d2 = ShiftInfo {
            kind: ShiftKind::PowerOnUpshift,
            from: calibration_map::Gear::D1,
            to: calibration_map::Gear::D2,
            off_going: None,
            on_coming: Some(Element::B1),
        };
        let old_rpm = c
            .gear(calibration_map::Gear::D1)
            .map_or(0.0, |g| abs(g.ratio))
            * 1000.0;
        // The one-way clutch lets go at 0 ms and the slip grows at 0.1 rpm/ms² to SPDetSlip's
        // 20 rpm at 20 ms, where the phase sees it; then by 1 rpm/ms for 5 ms, 3 for 5 and 6
        // after: 2 rpm/ms over the phase's first 10 ms, and twice 20 rpm over it is the 20 ms
        // the slip ran unseen (over 5 ms it would read 40 ms, over 20 ms 10). `grow` scales the
        // slip's growth in the phase (a hang: it hardly grows).
        let slip = |t_ms: u32, grow: f32| {
            let t = t_ms as f32;
            let over = match t_ms {
                0..=20 => return 0.05 * t * t,
                21..=25 => t - 20.0,
                26..=30 => 5.0 + 3.0 * (t - 25.0),
                _ => 20.0 + 6.0 * (t - 30.0),
            };
            20.0 + grow * over
        };
        let run =
            |info: ShiftInfo, period_ms: u32, grow: f32, speed_ms: u32, nan_at_start: bool| {
                let at = |shift, phase, t| Seen {
                    dt_ms: period_ms,
                    ..seen(shift, phase, t, 15.0, 0.0)
                };
                let mut m = Monitor::default();
                for _ in 0..500 / period_ms {
                    m.tick(&c, &at(Some(info), Phase::Fill, old_rpm));
                }
                for k in 0..20 / period_ms {
                    let t = old_rpm - slip(k * period_ms, grow);
                    m.tick(&c, &at(Some(info), Phase::Torque, t));
                }
                for k in 0..=speed_ms / period_ms {
                    let t = if nan_at_start && k == 0 {
                        f32::NAN
                    } else {
                        old_rpm - slip(20 + k * period_ms, grow)
                    };
                    m.tick(&c, &at(Some(info), Phase::Speed, t));
                }
                m.tick(&c, &at(Some(info), Phase::ShiftEnd, old_rpm - 300.0));
                m.tick(&c, &at(None, Phase::Idle, old_rpm - 300.0)).unwrap()
            };
        let lag = |period_ms, grow, speed_ms| run(d1d2, period_ms, grow, speed_ms, false).sp_lag_ms;
        for period_ms in [1, 10] {
            assert!(
                (lag(period_ms, 1.0, 100) - 20.0).abs() < 0.01,
                "{period_ms} ms"
            );
        }
        // At a 4 ms task the first tick at or past 10 ms is at 12 ms: 32 rpm over it, 15 ms.
        assert!((lag(4, 1.0, 100) - 15.0).abs() < 0.01);
        // A slip that hardly grows reads the longest lag; one that does not grow, a phase
        // shorter than the span and a start that is not a number, none.
        assert_eq!(lag(1, 0.01, 100), LAG_MAX_MS);
        assert_eq!(lag(1, 0.0, 100), 0.0);
        assert_eq!(lag(1, 1.0, 5), 0.0);
        assert_eq!(run(d1d2, 1, 1.0, 100, true).sp_lag_ms, 0.0);
        // A clutch-to-clutch upshift's phase begins with the hand-over: no lag is read.
        assert_eq!(run(d3d4(), 1, 1.0, 100, false).sp_lag_ms, 0.0);
    }

    #[test]
    fn a_one_way_clutch_shift_s_ratio_change_is_its_phase_and_the_lag_before_it() {
        // D1D2's part-load set: SPOC1TrgTm 208 ms, T5 247 ms; slow past 0.95 × T5 (234.65 ms)
        // for the ratio change, near slow past 0.9 × T5 (222.3 ms).
        let c = cal();
        let us = *c.adapt_shift(Upshift::D1D2);
        let a = *c.adapt();
        let trim_ref = us.sp_trim_ref_pct[0];
        let mut o = clean();
        o.upshift = Some(Upshift::D1D2);
        o.throttle_pct = 15.0;
        (o.sp_target_ms, o.sp_hold_ms) = (208.0, 247.0);
        let gain = |o: &Observation, trim_pct: f32, lag_ms: f32| {
            let o = Observation {
                sp_trim_bar: trim_pct / 100.0,
                sp_lag_ms: lag_ms,
                ..*o
            };
            learn(&mut zero(), &o, &c).gain_pct
        };
        // On plan by the phase timer, 241 ms by the ratio change, the trim at its reference:
        // slow, the gain toward more pressure; without the lag, nothing.
        o.sp_ms = 206;
        assert!(gain(&o, trim_ref, 35.0) < 0.0);
        assert_eq!(gain(&o, trim_ref, 0.0), 0.0);
        // The trim below its reference by more than AdptSpTrimTolLo asks for less pressure:
        // with the ratio change slow the gain rests, unless the trim is below it by more than
        // AdptSpTrimTol (the torque phase took the reaction early and the turbine drifted).
        let between = trim_ref - 0.5 * (a.sp_tol_low_pct + a.sp_tol_pct);
        assert!(gain(&o, between, 0.0) > 0.0);
        assert_eq!(gain(&o, between, 35.0), 0.0);
        let far = trim_ref - 2.0 * a.sp_tol_pct;
        assert!(gain(&o, far, 35.0) > 0.0);
        // Near slow (228 ms): no step toward less pressure with the trim within AdptSpTrimTol
        // of its reference, and none toward more.
        assert_eq!(gain(&o, between, 22.0), 0.0);
        assert_eq!(gain(&o, trim_ref, 22.0), 0.0);
        assert!(gain(&o, far, 22.0) > 0.0);
        // The slow share pinned: 233 ms is near slow, 236 slow.
        assert_eq!(gain(&o, trim_ref, 27.0), 0.0);
        assert!(gain(&o, trim_ref, 30.0) < 0.0);
        // A lock-up as hard as AdptSyncRate on a phase timer on plan takes half a step toward
        // less pressure — not with the ratio change near slow.
        let hard = Observation {
            approach_rpm_s: us.sync_rate_rpm_s[0] + 500.0,
            ..o
        };
        assert!(gain(&hard, trim_ref, 0.0) > 0.0);
        assert_eq!(gain(&hard, trim_ref, 22.0), 0.0);
        // Past 0.9 × T5 by the timer alone the old rule holds: slow with the trim within
        // AdptSpTrimTol below its reference.
        o.sp_ms = 224;
        assert!(gain(&o, between, 0.0) < 0.0);
        // A lag on a clutch-to-clutch upshift is no reading: its phase begins with the
        // hand-over.
        let d2d3 = Observation {
            upshift: Some(Upshift::D2D3),
            sp_ms: 206,
            ..o
        };
        let d2d3_between = c.adapt_shift(Upshift::D2D3).sp_trim_ref_pct[0]
            - 0.5 * (a.sp_tol_low_pct + a.sp_tol_pct);
        assert!(gain(&d2d3, d2d3_between, 0.0) > 0.0);
        assert_eq!(
            gain(&d2d3, d2d3_between, 35.0),
            gain(&d2d3, d2d3_between, 0.0)
        );
    }

    #[test]
    fn a_ratio_change_begun_long_before_its_speed_phase_steps_the_kiss_point_down() {
        // D1D2 at 15 %, the phase on plan: B1 took the reaction in the kiss stage when the
        // turbine had been leaving the old gear for more than AdptLagPress (50 ms) as the
        // phase saw it. Seed 4's #29 read 54–100 ms, its spring 0.18 bar weak.
        let c = cal();
        let a = *c.adapt();
        let mut o = clean();
        o.upshift = Some(Upshift::D1D2);
        o.throttle_pct = 15.0;
        (o.sp_target_ms, o.sp_hold_ms, o.sp_ms) = (208.0, 247.0, 180);
        // The fast fill clear of the plates (#29: 10–39 rpm/s).
        o.fast_dip_rpm_s = 20.0;
        let kiss = |o: &Observation, lag_ms: f32| {
            let o = Observation {
                sp_lag_ms: lag_ms,
                ..*o
            };
            learn(&mut zero(), &o, &c).kiss_bar
        };
        assert_eq!(a.lag_press_ms, 50.0);
        // Past it, half a step down, as on a pressing kiss dip (at least half a step).
        assert_eq!(kiss(&o, 75.0), -0.5 * a.kiss_step_bar);
        assert_eq!(kiss(&o, 100.0), -0.5 * a.kiss_step_bar);
        // A lag up to it (D1D2's median at 15 % is 22 ms), or one that is not a number, says
        // nothing.
        assert_eq!(kiss(&o, 50.0), 0.0);
        assert_eq!(kiss(&o, 21.0), 0.0);
        assert_eq!(kiss(&o, f32::NAN), 0.0);
        // Nor on a phase past its plan (SPOC1TrgTm) or one that ran into a limit: a slip that
        // grows slowly reads a long lag as well.
        let slow = Observation { sp_ms: 228, ..o };
        assert_eq!(kiss(&slow, 75.0), kiss(&slow, 0.0));
        let limit = Observation { timeout: true, ..o };
        assert_eq!(kiss(&limit, 75.0), kiss(&limit, 0.0));
        // It wins over a late fill's bite, which would step the kiss point up: the bite of a
        // pressing kiss stage is no stroke left to finish (the fill time still grows on it).
        let bite = Observation {
            tp_dip_rpm_s: 2.0 * c.adapt_shift(Upshift::D1D2).tp_dip_tol_rpm_s[0],
            ..o
        };
        assert!(kiss(&bite, 0.0) > 0.0);
        assert!(kiss(&bite, 75.0) < 0.0);
        let with_bite = Observation {
            sp_lag_ms: 75.0,
            ..bite
        };
        assert!(learn(&mut zero(), &with_bite, &c).fill_time_ms > 0.0);
        // A clutch-to-clutch upshift reads no lag: its phase begins with the hand-over.
        let d2d3 = Observation {
            upshift: Some(Upshift::D2D3),
            ..o
        };
        assert_eq!(kiss(&d2d3, 75.0), 0.0);
    }

    /// A reading whose error repeats every revolution of the shaft, as a tone wheel's pitch
    /// errors do: rpm at tick `k` (1 ms) of a shaft at 600 rpm gaining 150 rpm/s.
    fn with_runout(k: u32) -> f32 {
        let t_s = k as f32 / 1000.0;
        let turns = 10.0 * t_s + 1.25 * t_s * t_s;
        let angle = 2.0 * core::f32::consts::PI * turns;
        600.0 + 150.0 * t_s + 3.0 * micromath::F32Ext::sin(2.0 * angle)
    }

    #[test]
    fn a_slope_over_whole_revolutions_cancels_an_error_that_repeats_with_the_shaft() {
        let mut h = History::default();
        for k in 0..300 {
            h.push(with_runout(k));
        }
        // One revolution at ≈ 645 rpm is 93 ms: the whole revolutions nearest 80 ms.
        let whole = h.whole_turns_slope(1, 80, 1000).unwrap();
        assert!((whole - 150.0).abs() < 2.0, "{whole}");
        // The same readings 80 ms apart carry two different errors.
        let fixed = slope(h.ago(80).unwrap(), h.ago(0).unwrap(), 80);
        assert!((fixed - 150.0).abs() > 20.0, "{fixed}");
        // Not kept far enough back, or reaching past `most_ms`: no slope (the caller falls
        // back to its fixed window).
        assert_eq!(h.whole_turns_slope(1, 80, 50), None);
        let mut short = History::default();
        for k in 0..50 {
            short.push(with_runout(k));
        }
        assert_eq!(short.whole_turns_slope(1, 80, 1000), None);
        // A stopped shaft has no revolution.
        let mut stopped = History::default();
        for _ in 0..HISTORY_TICKS {
            stopped.push(0.0);
        }
        assert_eq!(stopped.whole_turns_slope(1, 80, 1000), None);
        // Nor do readings that are not a number, at either end.
        let mut bad = h.clone();
        bad.push(f32::NAN);
        assert_eq!(bad.whole_turns_slope(1, 80, 1000), None);
        let mut bad = History::default();
        for k in 0..300 {
            bad.push(if k == 300 - 96 {
                f32::NAN
            } else {
                with_runout(k)
            });
        }
        assert_eq!(bad.whole_turns_slope(1, 80, 1000), None);
    }
}
