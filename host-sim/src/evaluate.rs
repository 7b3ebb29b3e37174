//! Objective shift quality from a logged run (paper §4, Table 5; SPEC §6).
//!
//! A shift is the stretch of samples in which the controller reports it under way. Its phase
//! boundaries are taken from what the plant physically did, not from what the controller
//! commanded (the off-going lets go some tens of ms after its command says so):
//! - the **fill** runs from the shift command to the controller's torque-phase start (nothing
//!   is meant to happen in the driveline before it);
//! - the **torque phase** from there until the off-going element carries nothing any more —
//!   its torque handed over (below 2 % of what it carried at the torque phase's start), in an
//!   upshift its slip for good toward the new gear begun (the ratio changes from there), or its
//!   clamping gone for good (chamber at or below its return spring; for D1D2 the one-way
//!   clutch's last release, below), whichever comes first;
//! - the **speed phase** from the off-going's release (its clamping gone for good: its last
//!   release before the on-coming locks — a one-way clutch can overrun and catch again while
//!   the on-coming takes the reaction) until the on-coming element locks (synchronism).
//!
//! Definitions:
//! - **t_delay** (ms): shift command → the off-going's release.
//! - **t_sp** (ms): the off-going's release → the on-coming locked.
//! - **Δω_Turb-OG** (rpm): signed extreme of n_turbine − i_old·i_fd·n_wheel, the turbine speed
//!   the car's own speed (wheel speed, which a TCU receives over CAN) gives in the old gear,
//!   from the command until the off-going has released; + flare, − tie-up. The output shaft is
//!   no reference: while the off-going holds, n_output·i_old *is* the turbine speed. In an
//!   upshift a turbine above the car's old-gear speed later in the speed phase counts too: the
//!   turbine must only fall, so a flare that goes on after the release is still a flare.
//!   Beside it, the same extreme against the turbine's own pre-shift trend (a line fitted over
//!   [`PRE_S`] before the command): a second, independent reading.
//! - **fill dip** (m/s²): the largest fall of the vehicle's acceleration below its pre-shift
//!   level during the fill — what a driver feels when the on-coming grabs early.
//! - **fill late** (ms): how long after the torque phase began the on-coming's piston still
//!   needed to reach the plates (0 when it was there in time). The fill's purpose is to take up
//!   the clearance by then (paper §3); a fill that falls short leaves the torque phase handing
//!   torque to an element that cannot take it yet.
//! - **Δω_out** (rpm): peak-to-peak of the output-shaft speed about its least-squares line over
//!   the torque phase (paper Table 3's B4; SPEC §6). The same over the whole shift (command →
//!   end of the rapid ramp) is reported as a comfort figure with no Table 5 goal, with its split
//!   into the car's own speed about the line and the half-shafts' wind-up.
//! - **Δω_Turb-SP** (rpm): signed extreme of n_turbine − i_new·i_fd·n_wheel from synchronism
//!   (the on-coming locked) for [`SYNC_WINDOW_S`]: how far the lock-up makes the turbine swing
//!   about the car's speed in the new gear.
//! - **j** (m/s³): largest |da/dt| of the vehicle's longitudinal acceleration after a
//!   second-order Butterworth low-pass at [`JERK_FILTER_HZ`], run forward and backward (zero
//!   phase), over the shift and [`TAIL_S`] after it.
//! - **W_f** (kJ): sliding work ∫ T_c·|Δω| dt of all shift elements over the shift, including
//!   the energy of lock-up impacts (the plant books both exactly).
//!
//! Goals (Table 5): |Δω_Turb-OG| < 30 rpm, |Δω_out| < 10 rpm, |Δω_Turb-SP| < 250 rpm,
//! t_sp ≤ 250 ms; t_delay, j, W_f and the fill dip are to be minimised. Beside them the fill
//! phase's own requirement: the fill is complete when the torque phase begins.

use calibration_map::{Calibration, Element, Gear};
use firmware::{Phase, ShiftInfo, ShiftKind};
use serde::Serialize;

use crate::mil::Sample;
use crate::plant::friction::Mode;

/// The goals a shift is judged on, by name: Table 5's four, the fill complete, no phase limit.
pub const GOAL_NAMES: [&str; 6] = [
    "turbine_og_rpm",
    "output_pp_rpm",
    "turbine_sp_rpm",
    "t_sp_ms",
    "fill_complete",
    "no_timeout",
];

/// Cut-off of the jerk filter (Hz).
pub const JERK_FILTER_HZ: f64 = 10.0;
/// Time after synchronism over which Δω_Turb-SP is taken (s).
pub const SYNC_WINDOW_S: f64 = 0.3;
/// Time after the shift over which jerk is still taken (s): the shuffle that a shift end
/// excites belongs to the shift.
pub const TAIL_S: f64 = 0.3;
/// Time before the shift command that gives the pre-shift references (s): the turbine's trend
/// and the vehicle's acceleration.
pub const PRE_S: f64 = 0.2;
/// Log the jerk filter reads before the shift and after its tail (s), so that its forward and
/// backward passes have settled where jerk is taken.
pub const JERK_MARGIN_S: f64 = 0.3;
/// Of that, the last part over which the pre-shift acceleration is averaged (s).
const PRE_ACCEL_S: f64 = 0.1;
/// The off-going's torque is gone below this share of what it carried when the torque phase
/// began, or below [`TORQUE_GONE_MIN_NM`], for [`TORQUE_GONE_DWELL_S`]: the hand-over is complete
/// (a shuffle's zero crossing of its reaction lasts a millisecond or two). An off-going that
/// carries less than [`TORQUE_TO_HAND_OVER_NM`] at the torque phase's start (a power-off
/// upshift) has nothing to hand over: its torque phase runs until it lets go.
const TORQUE_GONE: f64 = 0.02;
const TORQUE_GONE_MIN_NM: f64 = 1.0;
const TORQUE_GONE_DWELL_S: f64 = 0.005;
const TORQUE_TO_HAND_OVER_NM: f64 = 10.0;

/// A fill that takes up the clearance within this of the torque phase's start (ms) is in
/// time: the on-coming's command has only just begun to rise from its kiss pressure, and its
/// valve lags it by 25 ms.
pub const FILL_LATE_TOL_MS: f64 = 10.0;

/// Table 5 goals.
pub const GOAL_TURBINE_OG_RPM: f64 = 30.0;
pub const GOAL_OUTPUT_PP_RPM: f64 = 10.0;
pub const GOAL_TURBINE_SP_RPM: f64 = 250.0;
pub const GOAL_T_SP_MS: f64 = 250.0;

/// Where a shift sits in the log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShiftSpan {
    pub info: ShiftInfo,
    /// First sample of the shift.
    pub start: usize,
    /// Last sample of the shift.
    pub end: usize,
}

/// The indicators of one shift.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Indicators {
    pub t_delay_ms: f64,
    pub t_sp_ms: f64,
    /// Δω_Turb-OG against the car's speed in the old gear (judged).
    pub turbine_og_rpm: f64,
    /// Δω_Turb-OG against the turbine's pre-shift trend: the second reading (not judged).
    pub turbine_og_trend_rpm: f64,
    /// Fill-phase disturbance: the vehicle acceleration's largest fall below its pre-shift
    /// level during the fill (m/s², ≥ 0).
    pub fill_dip_m_s2: f64,
    /// Fill shortfall: torque-phase start → the on-coming stroked (ms, 0 when it was in time).
    pub fill_late_ms: f64,
    /// Δω_out over the torque phase (judged, Table 5).
    pub output_pp_rpm: f64,
    /// Δω_out over the whole shift: a comfort figure, not judged.
    pub output_pp_shift_rpm: f64,
    pub turbine_sp_rpm: f64,
    pub jerk_m_s3: f64,
    pub friction_work_kj: f64,
    /// The whole-shift Δω_out with the half-shafts' wind-up taken out (rpm): the peak-to-peak
    /// of the wheel-referred output speed (wheel × final drive) about its own least-squares
    /// line over the shift, i.e. what it would be on a rigid driveline. Reported, not judged.
    pub output_rigid_pp_rpm: f64,
    /// Peak-to-peak of the half-shaft wind-up rate seen at the output shaft, n_out − i_fd·n_wheel,
    /// over the shift (rpm). Reported, not judged.
    pub output_windup_pp_rpm: f64,
    /// Torque phase as the plant did it: torque-phase command → the off-going's torque gone or
    /// its clamping released (ms).
    pub torque_phase_ms: f64,
    /// Command to end of the rapid ramp (ms).
    pub shift_time_ms: f64,
    /// Whether a hard limit (TPMaxTm, T5, ShiftMaxTm) closed a phase.
    pub timed_out: bool,
}

/// Pass/fail of each indicator that has a Table 5 limit, and of the fill's completeness.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Goals {
    pub turbine_og_rpm: bool,
    pub output_pp_rpm: bool,
    pub turbine_sp_rpm: bool,
    pub t_sp_ms: bool,
    /// The on-coming at its kiss point when the torque phase begins.
    pub fill_complete: bool,
}

impl Goals {
    /// The four Table 5 limits.
    pub fn table5(&self) -> bool {
        self.turbine_og_rpm && self.output_pp_rpm && self.turbine_sp_rpm && self.t_sp_ms
    }
}

impl Indicators {
    pub fn goals(&self) -> Goals {
        Goals {
            turbine_og_rpm: self.turbine_og_rpm.abs() < GOAL_TURBINE_OG_RPM,
            output_pp_rpm: self.output_pp_rpm.abs() < GOAL_OUTPUT_PP_RPM,
            turbine_sp_rpm: self.turbine_sp_rpm.abs() < GOAL_TURBINE_SP_RPM,
            t_sp_ms: self.t_sp_ms <= GOAL_T_SP_MS,
            fill_complete: self.fill_late_ms <= FILL_LATE_TOL_MS,
        }
    }

    /// Each goal by name ([`GOAL_NAMES`]): Table 5's four, the fill's, no phase limit.
    pub fn goal_list(&self) -> [(&'static str, bool); 6] {
        let g = self.goals();
        let met = [
            g.turbine_og_rpm,
            g.output_pp_rpm,
            g.turbine_sp_rpm,
            g.t_sp_ms,
            g.fill_complete,
            !self.timed_out,
        ];
        core::array::from_fn(|k| (GOAL_NAMES[k], met[k]))
    }

    /// Every goal met (Table 5's and the fill's) and no phase limit fired.
    pub fn all_goals(&self) -> bool {
        let g = self.goals();
        g.table5() && g.fill_complete && !self.timed_out
    }

    /// Indicator values in the order of [`INDICATORS`], for tables and convergence.
    pub fn values(&self) -> [f64; 9] {
        INDICATORS.map(|d| (d.get)(self))
    }
}

/// One indicator with a goal or a score: its JSON key, its resolution, and how to read it.
#[derive(Clone, Copy, Debug)]
pub struct IndicatorDesc {
    pub name: &'static str,
    /// Differences below it are not the calibration's but the model's and the instrument's
    /// (float noise, the 1 ms step, the sample at which a threshold is crossed):
    /// normalisation never stretches a smaller spread over 0…1.
    pub resolution: f64,
    pub get: fn(&Indicators) -> f64,
}

/// The indicators Table 5 and the fill judge, in table order.
pub const INDICATORS: [IndicatorDesc; 9] = [
    IndicatorDesc {
        name: "t_delay_ms",
        resolution: 1.0,
        get: |i| i.t_delay_ms,
    },
    IndicatorDesc {
        name: "t_sp_ms",
        resolution: 1.0,
        get: |i| i.t_sp_ms,
    },
    IndicatorDesc {
        name: "turbine_og_rpm",
        resolution: 1.0,
        get: |i| i.turbine_og_rpm,
    },
    IndicatorDesc {
        name: "fill_dip_m_s2",
        resolution: 0.01,
        get: |i| i.fill_dip_m_s2,
    },
    IndicatorDesc {
        name: "fill_late_ms",
        resolution: 1.0,
        get: |i| i.fill_late_ms,
    },
    IndicatorDesc {
        name: "output_pp_rpm",
        resolution: 0.5,
        get: |i| i.output_pp_rpm,
    },
    IndicatorDesc {
        name: "turbine_sp_rpm",
        resolution: 1.0,
        get: |i| i.turbine_sp_rpm,
    },
    IndicatorDesc {
        name: "jerk_m_s3",
        resolution: 0.1,
        get: |i| i.jerk_m_s3,
    },
    IndicatorDesc {
        name: "friction_work_kj",
        resolution: 0.01,
        get: |i| i.friction_work_kj,
    },
];

/// The JSON keys of [`INDICATORS`].
pub const NAMES: [&str; 9] = {
    let mut out = [""; 9];
    let mut k = 0;
    while k < 9 {
        out[k] = INDICATORS[k].name;
        k += 1;
    }
    out
};

/// The resolution of an indicator by its key (0 for an unknown key).
pub fn resolution(name: &str) -> f64 {
    INDICATORS
        .iter()
        .find(|d| d.name == name)
        .map_or(0.0, |d| d.resolution)
}

/// Every shift in a log, in order (garage engagements included).
pub fn shifts(samples: &[Sample]) -> Vec<ShiftSpan> {
    let mut out = Vec::new();
    let mut open: Option<ShiftSpan> = None;
    for (i, s) in samples.iter().enumerate() {
        match (s.shift, open.as_mut()) {
            (Some(info), Some(span)) if span.info == info => span.end = i,
            (Some(info), _) => {
                if let Some(span) = open.take() {
                    out.push(span);
                }
                open = Some(ShiftSpan {
                    info,
                    start: i,
                    end: i,
                });
            }
            (None, _) => {
                if let Some(span) = open.take() {
                    out.push(span);
                }
            }
        }
    }
    out.extend(open);
    out
}

/// Second-order Butterworth low-pass (bilinear transform), forward then backward.
pub fn zero_phase_lowpass(x: &[f64], cutoff_hz: f64, dt_s: f64) -> Vec<f64> {
    let k = (std::f64::consts::PI * cutoff_hz * dt_s).tan();
    let q = std::f64::consts::SQRT_2;
    let norm = 1.0 / (1.0 + q * k + k * k);
    let (b0, b1, b2) = (k * k * norm, 2.0 * k * k * norm, k * k * norm);
    let (a1, a2) = (2.0 * (k * k - 1.0) * norm, (1.0 - q * k + k * k) * norm);
    let pass = |input: &mut dyn Iterator<Item = f64>| -> Vec<f64> {
        let mut out = Vec::new();
        let (mut x1, mut x2, mut y1, mut y2) = (f64::NAN, 0.0, 0.0, 0.0);
        for v in input {
            if x1.is_nan() {
                // Start in steady state at the first value: no start-up transient.
                x1 = v;
                x2 = v;
                y1 = v;
                y2 = v;
            }
            let y = b0 * v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
            x2 = x1;
            x1 = v;
            y2 = y1;
            y1 = y;
            out.push(y);
        }
        out
    };
    let fwd = pass(&mut x.iter().copied());
    let mut back = pass(&mut fwd.iter().rev().copied());
    back.reverse();
    back
}

fn ratio(cal: &Calibration, g: Gear) -> f64 {
    cal.gear(g).map_or(0.0, |c| f64::from(c.ratio))
}

/// Least-squares line of `y(sample)` over time: (mean time, mean value, slope); `None` for
/// fewer than two samples.
fn line<'a>(
    samples: impl Iterator<Item = &'a Sample> + Clone,
    y: impl Fn(&Sample) -> f64 + Copy,
) -> Option<(f64, f64, f64)> {
    let n = samples.clone().count();
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    let (st, sy) = samples
        .clone()
        .fold((0.0, 0.0), |(a, b), s| (a + s.t_s, b + y(s)));
    let (mt, my) = (st / nf, sy / nf);
    let (sxy, sxx) = samples.fold((0.0, 0.0), |(a, b), s| {
        (a + (s.t_s - mt) * (y(s) - my), b + (s.t_s - mt).powi(2))
    });
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    Some((mt, my, slope))
}

/// Peak-to-peak of `y(sample)` about its least-squares line over time (0 for < 2 samples).
fn pp_about_trend<'a>(
    samples: impl Iterator<Item = &'a Sample> + Clone,
    y: impl Fn(&Sample) -> f64 + Copy,
) -> f64 {
    let Some((mt, my, slope)) = line(samples.clone(), y) else {
        return 0.0;
    };
    pp(samples, |s| y(s) - (my + slope * (s.t_s - mt)))
}

/// Peak-to-peak of `y(sample)` (0 for no samples).
fn pp<'a>(samples: impl Iterator<Item = &'a Sample>, y: impl Fn(&Sample) -> f64) -> f64 {
    let (lo, hi) = samples
        .map(y)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
            (a.min(r), b.max(r))
        });
    if hi >= lo {
        hi - lo
    } else {
        0.0
    }
}

/// The value of largest magnitude, keeping its sign (0 for none).
fn signed_extreme(xs: impl Iterator<Item = f64>) -> f64 {
    xs.fold(0.0, |m: f64, d| if d.abs() > m.abs() { d } else { m })
}

/// Whether the off-going of this shift still has capacity (it holds, or slips under clamping
/// pressure): its chamber above the return spring, or for D1D2 the one-way clutch locked.
fn off_going_engaged(s: &Sample, og: Option<Element>) -> bool {
    match og {
        Some(e) => *e.pick(&s.mode) != Mode::Open,
        None => s.owc_locked,
    }
}

/// Evaluates one shift. `None` for shifts without a speed phase (garage engagements).
pub fn evaluate(samples: &[Sample], span: &ShiftSpan, cal: &Calibration) -> Option<Indicators> {
    if span.info.kind == ShiftKind::Garage {
        return None;
    }
    let w = samples.get(span.start..=span.end)?;
    // The step, to the nanosecond: a difference of two times carries their rounding, which
    // would make the figures depend on where the log starts (a batch run's log starts at its
    // settled state, a fresh run's at zero).
    let dt = samples
        .get(1)
        .zip(samples.first())
        .map_or(1e-3, |(b, a)| ((b.t_s - a.t_s) * 1e9).round() / 1e9);
    if !(dt > 0.0 && dt.is_finite()) {
        return None;
    }
    let t_cmd = w.first()?.t_s;
    // Phase boundaries by physics: the fill ends with the torque-phase command; the torque
    // phase when the off-going's torque is handed over; the speed phase begins when the
    // off-going lets go and ends with the on-coming locked.
    let tp = w.iter().position(|s| s.phase != Phase::Fill)?;
    // A shift the controller never took into a speed phase (dropped to neutral, a fault) has
    // no indicators.
    w.iter().position(|s| s.phase == Phase::Speed)?;
    let og = span.info.off_going;
    // The off-going lets go when it does — an early grab of the on-coming can overrun the
    // one-way clutch in the fill.
    let first_release = w
        .iter()
        .position(|s| !off_going_engaged(s, og))
        .unwrap_or(w.len() - 1);
    let lock = span.info.on_coming.and_then(|e| {
        samples
            .get(span.start + first_release..=span.end)?
            .iter()
            .position(|s| *e.pick(&s.mode) == Mode::Locked)
            .map(|k| span.start + first_release + k)
    });
    let lock = lock.unwrap_or(span.end);
    // It has let go for good at its last release before the lock-up: a one-way clutch whose
    // torque crosses zero while the on-coming takes the reaction overruns and catches again
    // (the turbine a few rpm off the old gear and back), and while it holds the old gear the
    // ratio has not begun to change.
    let release = (first_release..lock - span.start)
        .rev()
        .find(|&k| off_going_engaged(&w[k], og))
        .map_or(first_release, |k| k + 1);
    let (r_old, r_new) = (ratio(cal, span.info.from), ratio(cal, span.info.to));
    let upshift = r_new < r_old;
    let dwell = ((TORQUE_GONE_DWELL_S / dt).round() as usize).max(1);
    let transfer_end = match og {
        Some(e) if *e.pick(&w[tp].torque_nm) >= TORQUE_TO_HAND_OVER_NM => {
            let gone = (TORQUE_GONE * *e.pick(&w[tp].torque_nm)).max(TORQUE_GONE_MIN_NM);
            let below = |s: &Sample| *e.pick(&s.torque_nm) <= gone || !off_going_engaged(s, og);
            // Or, in an upshift (its hand-over comes first), its slip for good toward the new
            // gear: the speed phase has begun, and the output shaft feels its inertia torque
            // (one that slips from its last lock on, before its release, with the turbine on
            // the new gear's side of the old gear's speed as it lets go; a flare is the
            // hand-over still under way). The output shaft, not the car, is the reference
            // here: turbine − n_out·i_old is the off-going's slip itself, whatever the
            // half-shafts do. Without this the window hangs on the torque's last newton-metre:
            // D2D3's #45 (seed 3, 15 %, wear 5 %) hands over to 0.3 N·m in one shift and to 1.8
            // the next, and its Δω_out read 0.8 and 9.1 rpm. (A power-on downshift slips its
            // off-going first and hands over at the end: its window stays as it was.)
            let toward_new = upshift
                && w.get(release)
                    .is_some_and(|s| s.output_rpm * r_old - s.turbine_rpm > 0.0);
            let slipping = (tp..release)
                .rev()
                .find(|&k| *e.pick(&w[k].mode) == Mode::Locked)
                .filter(|_| toward_new)
                .map_or(release, |k| k + 1);
            (tp..w.len())
                .find(|&k| w.get(k..k + dwell).is_some_and(|r| r.iter().all(below)))
                .unwrap_or(release)
                .min(slipping)
                .min(release.max(tp))
        }
        _ => release,
    };
    // At least two samples in the torque-phase window.
    let transfer_end = transfer_end.max(tp + 1).min(w.len() - 1);
    // The car's speed at the output shaft's side of the final drive: wheel speed × i_fd.
    let car = |s: &Sample| s.wheel_output_rpm;
    let pre: Vec<&Sample> = samples
        .get(..span.start)
        .unwrap_or(&[])
        .iter()
        .rev()
        .take_while(|s| s.t_s > t_cmd - PRE_S - 0.5 * dt)
        .collect();
    // Δω_Turb-OG: the fill and the torque phase until the release, and in an upshift any rise
    // above the old gear's speed until synchronism.
    let og_window = |dev: &dyn Fn(&Sample) -> f64| {
        let held = w.get(..=release).into_iter().flatten().map(dev);
        let flare = samples
            .get(span.start + release..=lock)
            .filter(|_| upshift)
            .into_iter()
            .flatten()
            .map(dev)
            .filter(|d| *d > 0.0);
        signed_extreme(held.chain(flare))
    };
    let turbine_og = og_window(&|s| s.turbine_rpm - car(s) * r_old);
    let trend = line(pre.iter().copied(), |s| s.turbine_rpm)
        .or_else(|| w.first().map(|s| (s.t_s, s.turbine_rpm, 0.0)));
    let turbine_og_trend = trend.map_or(0.0, |(mt, my, slope)| {
        og_window(&|s| s.turbine_rpm - (my + slope * (s.t_s - mt)))
    });
    // Fill dip: the acceleration's fall below its pre-shift level while the on-coming fills.
    let pre_accel: Vec<f64> = pre
        .iter()
        .take_while(|s| s.t_s > t_cmd - PRE_ACCEL_S - 0.5 * dt)
        .map(|s| s.accel_m_s2)
        .collect();
    let a_ref = if pre_accel.is_empty() {
        w.first()?.accel_m_s2
    } else {
        pre_accel.iter().sum::<f64>() / pre_accel.len() as f64
    };
    let fill_dip = w
        .get(..tp)
        .into_iter()
        .flatten()
        .map(|s| a_ref - s.accel_m_s2)
        .fold(0.0, f64::max);
    // Fill shortfall: the on-coming not yet at its kiss point when the torque phase begins.
    let fill_late = span.info.on_coming.map_or(0.0, |e| {
        let t_tp = w[tp].t_s;
        w.iter()
            .skip(tp)
            .find(|s| *e.pick(&s.stroked))
            .map_or(w.last().map_or(0.0, |s| s.t_s) - t_tp, |s| s.t_s - t_tp)
    });
    // Output speed about its trend: over the torque phase (judged) and over the shift.
    let output = |s: &Sample| s.output_rpm;
    let output_pp = pp_about_trend(w.get(tp..=transfer_end)?.iter(), output);
    let output_pp_shift = pp_about_trend(w.iter(), output);
    // The whole-shift figure split: the car's own motion about the line, and the wind-up.
    let rigid_pp = pp_about_trend(w.iter(), car);
    let windup = pp(w.iter(), |s| s.output_rpm - s.wheel_output_rpm);
    // Synchronism: the turbine's swing about the car's new-gear speed after the lock-up.
    let sync_t = samples.get(lock).map_or(t_cmd, |s| s.t_s);
    let turbine_sp = signed_extreme(
        samples
            .iter()
            .skip(lock)
            .take_while(|s| s.t_s <= sync_t + SYNC_WINDOW_S + 0.5 * dt)
            .map(|s| s.turbine_rpm - car(s) * r_new),
    );
    // Jerk of the filtered acceleration, with margins so the filter has settled.
    let margin = (JERK_MARGIN_S / dt) as usize;
    let a0 = span.start.saturating_sub(margin);
    let tail_end = span
        .end
        .saturating_add((TAIL_S / dt) as usize)
        .min(samples.len() - 1);
    let a1 = tail_end.saturating_add(margin).min(samples.len() - 1);
    let acc: Vec<f64> = samples[a0..=a1].iter().map(|s| s.accel_m_s2).collect();
    let filt = zero_phase_lowpass(&acc, JERK_FILTER_HZ, dt);
    let jerk = (span.start - a0..=tail_end - a0)
        .filter_map(|i| Some((filt.get(i + 1)? - filt.get(i.checked_sub(1)?)?) / (2.0 * dt)))
        .fold(0.0, |m: f64, j| m.max(j.abs()));
    let friction = w.last()?.friction_j - w.first()?.friction_j;
    let timed_out = w.iter().any(|s| s.timeout.is_some());
    // Times are whole plant steps: round away the float noise of t_s differences.
    let ms = |dt_s: f64| (dt_s * 1e6).round() / 1e3;
    let t_release = w[release].t_s;
    Some(Indicators {
        t_delay_ms: ms(t_release - t_cmd),
        t_sp_ms: ms(sync_t - t_release),
        turbine_og_rpm: turbine_og,
        turbine_og_trend_rpm: turbine_og_trend,
        fill_dip_m_s2: fill_dip,
        fill_late_ms: ms(fill_late),
        output_pp_rpm: output_pp,
        output_pp_shift_rpm: output_pp_shift,
        turbine_sp_rpm: turbine_sp,
        jerk_m_s3: jerk,
        friction_work_kj: friction / 1e3,
        output_rigid_pp_rpm: rigid_pp,
        output_windup_pp_rpm: windup,
        torque_phase_ms: ms(w[transfer_end].t_s - w[tp].t_s),
        shift_time_ms: ms(w.last()?.t_s - t_cmd + dt),
        timed_out,
    })
}

/// Paper Table 3/4 phase weights. Fill: B1 Δω_Turb-OG and B2 t_delay weigh half each (Table 3);
/// we split B1's half between the turbine's and the vehicle's view of the same disturbance
/// (Δω_Turb-OG and the fill dip), so smoothness and response still weigh alike. Torque phase:
/// B3 Δω_Turb-OG and B4 Δω_out, half each. Speed phase: B6 Δω_Turb-SP, B7 j, B8 t_sp, B9 W_f
/// from the AHP of Table 4 (row-sum method, as the paper).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PhaseWeights {
    /// Δω_Turb-OG, fill dip, t_delay.
    pub fill: [f64; 3],
    pub speed: [f64; 4],
}

impl Default for PhaseWeights {
    fn default() -> Self {
        let w = crate::ahp::table4()
            .weights(crate::ahp::Method::RowSum)
            .weights;
        PhaseWeights {
            fill: [0.25, 0.25, 0.5],
            speed: [w[0], w[1], w[2], w[3]],
        }
    }
}

/// Normalised, weighted phase scores of one run within a batch (lower is better).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Scores {
    /// 0.25·B1 (|Δω_Turb-OG|) + 0.25·(fill dip) + 0.5·B2 (t_delay).
    pub fill: f64,
    /// 0.5·B3 (|Δω_Turb-OG|) + 0.5·B4 (Δω_out).
    pub torque: f64,
    /// AHP-weighted B6..B9.
    pub speed: f64,
    /// Mean of the three phase scores.
    pub total: f64,
}

/// Scores a batch by the paper's eq. (2) (min–max over the batch, the span floored at each
/// indicator's resolution, [`INDICATORS`]) and the phase weights.
pub fn score_batch(batch: &[Indicators], w: &PhaseWeights) -> Vec<Scores> {
    use crate::ahp::normalise;
    let col = |name: &str, f: &dyn Fn(&Indicators) -> f64| {
        normalise(&batch.iter().map(f).collect::<Vec<_>>(), resolution(name))
    };
    let delay = col("t_delay_ms", &|i| i.t_delay_ms);
    let tsp = col("t_sp_ms", &|i| i.t_sp_ms);
    let og = col("turbine_og_rpm", &|i| i.turbine_og_rpm.abs());
    let dip = col("fill_dip_m_s2", &|i| i.fill_dip_m_s2);
    let out = col("output_pp_rpm", &|i| i.output_pp_rpm.abs());
    let tsp_dev = col("turbine_sp_rpm", &|i| i.turbine_sp_rpm.abs());
    let jerk = col("jerk_m_s3", &|i| i.jerk_m_s3);
    let wf = col("friction_work_kj", &|i| i.friction_work_kj);
    (0..batch.len())
        .map(|k| {
            let fill = w.fill[0] * og[k] + w.fill[1] * dip[k] + w.fill[2] * delay[k];
            let torque = 0.5 * og[k] + 0.5 * out[k];
            let speed = w.speed[0] * tsp_dev[k]
                + w.speed[1] * jerk[k]
                + w.speed[2] * tsp[k]
                + w.speed[3] * wf[k];
            Scores {
                fill,
                torque,
                speed,
                total: (fill + torque + speed) / 3.0,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests;
