//! Objective shift quality from a logged run (paper §4, Table 5; SPEC §6).
//!
//! A shift is the stretch of samples in which the controller reports it under way; its phase
//! log gives the boundaries. Definitions:
//! - **t_delay** (ms): shift command (first tick of the shift) → first tick of the speed phase.
//! - **t_sp** (ms): speed-phase start → synchronism (shift end, SE) or, if T5 ran out, the
//!   rapid ramp (ER).
//! - **Δω_Turb-OG** (rpm): signed extreme of n_turbine − n_output·i_old over the fill and
//!   torque phases; + is flare, − is tie-up. In an upshift a flare in the speed phase counts
//!   too: the controller ends its torque phase when the off-going's command reaches the kiss
//!   pressure, and a flare from letting go too early starts just after that.
//! - **Δω_out** (rpm): peak-to-peak of the output-shaft speed about its least-squares line over
//!   the shift (command → end of the rapid ramp).
//! - **Δω_Turb-SP** (rpm): signed extreme of n_turbine − n_output·i_new from synchronism for
//!   [`SYNC_WINDOW_S`]: the overshoot or undershoot at synchronisation.
//! - **j** (m/s³): largest |da/dt| of the vehicle's longitudinal acceleration after a
//!   second-order Butterworth low-pass at [`JERK_FILTER_HZ`], run forward and backward (zero
//!   phase), over the shift and [`TAIL_S`] after it.
//! - **W_f** (kJ): sliding work ∫ T_c·|Δω| dt of all shift elements over the shift, including
//!   the energy of lock-up impacts (the plant books both exactly).
//!
//! Goals (Table 5): |Δω_Turb-OG| < 30 rpm, |Δω_out| < 10 rpm, |Δω_Turb-SP| < 250 rpm,
//! t_sp ≤ 250 ms; t_delay, j and W_f are to be minimised.

use calibration_map::{Calibration, Gear};
use firmware::{Phase, ShiftInfo, ShiftKind};
use serde::Serialize;

use crate::mil::Sample;

/// Cut-off of the jerk filter (Hz).
pub const JERK_FILTER_HZ: f64 = 10.0;
/// Time after synchronism over which Δω_Turb-SP is taken (s).
pub const SYNC_WINDOW_S: f64 = 0.3;
/// Time after the shift over which jerk is still taken (s): the shuffle that a shift end
/// excites belongs to the shift.
pub const TAIL_S: f64 = 0.3;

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
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Indicators {
    pub t_delay_ms: f64,
    pub t_sp_ms: f64,
    pub turbine_og_rpm: f64,
    pub output_pp_rpm: f64,
    pub turbine_sp_rpm: f64,
    pub jerk_m_s3: f64,
    pub friction_work_kj: f64,
    /// Δω_out over the torque phase alone (rpm), where the paper's Table 3 places it (B4);
    /// reported beside the SPEC's whole-shift value, not judged.
    pub output_pp_tp_rpm: f64,
    /// Δω_out with the half-shafts' wind-up taken out (rpm): the peak-to-peak of the
    /// wheel-referred output speed (wheel × final drive) about its own least-squares line over
    /// the shift, i.e. what Δω_out would be on a rigid driveline. It holds the change of
    /// acceleration from the old gear to the new one and the car's own response to the shift's
    /// torque sag and hump. Reported, not judged.
    pub output_rigid_pp_rpm: f64,
    /// Peak-to-peak of the half-shaft wind-up rate seen at the output shaft, n_out − i_fd·n_wheel,
    /// over the shift (rpm): the output-speed fluctuation with the vehicle's own motion taken
    /// out. Reported, not judged.
    pub output_windup_pp_rpm: f64,
    /// Command to end of the rapid ramp (ms).
    pub shift_time_ms: f64,
    /// Whether a hard limit (TPMaxTm, T5, ShiftMaxTm) closed a phase. KT ends every fill
    /// that shows no kiss point: it is the fill's normal end, not a timeout.
    pub timed_out: bool,
}

/// Pass/fail of each indicator that has a Table 5 limit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Goals {
    pub turbine_og_rpm: bool,
    pub output_pp_rpm: bool,
    pub turbine_sp_rpm: bool,
    pub t_sp_ms: bool,
}

impl Goals {
    pub fn all(&self) -> bool {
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
        }
    }

    /// Indicator values in a fixed order, for tables and normalisation.
    pub fn values(&self) -> [f64; 7] {
        [
            self.t_delay_ms,
            self.t_sp_ms,
            self.turbine_og_rpm,
            self.output_pp_rpm,
            self.turbine_sp_rpm,
            self.jerk_m_s3,
            self.friction_work_kj,
        ]
    }
}

/// Names that go with [`Indicators::values`] (the JSON keys).
pub const NAMES: [&str; 7] = [
    "t_delay_ms",
    "t_sp_ms",
    "turbine_og_rpm",
    "output_pp_rpm",
    "turbine_sp_rpm",
    "jerk_m_s3",
    "friction_work_kj",
];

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

/// Peak-to-peak of `y(sample)` about its least-squares line over time (0 for < 2 samples).
fn pp_about_trend<'a>(
    samples: impl Iterator<Item = &'a Sample> + Clone,
    y: impl Fn(&Sample) -> f64 + Copy,
) -> f64 {
    let n = samples.clone().count();
    if n < 2 {
        return 0.0;
    }
    let nf = n as f64;
    let (st, sy) = samples
        .clone()
        .fold((0.0, 0.0), |(a, b), s| (a + s.t_s, b + y(s)));
    let (mt, my) = (st / nf, sy / nf);
    let (sxy, sxx) = samples.clone().fold((0.0, 0.0), |(a, b), s| {
        (a + (s.t_s - mt) * (y(s) - my), b + (s.t_s - mt).powi(2))
    });
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let (lo, hi) = samples
        .map(|s| y(s) - (my + slope * (s.t_s - mt)))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
            (a.min(r), b.max(r))
        });
    hi - lo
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

/// Evaluates one shift. `None` for shifts without a speed phase (garage engagements).
pub fn evaluate(samples: &[Sample], span: &ShiftSpan, cal: &Calibration) -> Option<Indicators> {
    if span.info.kind == ShiftKind::Garage {
        return None;
    }
    let w = samples.get(span.start..=span.end)?;
    let dt = samples
        .get(1)
        .zip(samples.first())
        .map_or(1e-3, |(b, a)| b.t_s - a.t_s);
    let t_cmd = w.first()?.t_s;
    let sp = w.iter().position(|s| s.phase == Phase::Speed)?;
    let sp_end = w
        .iter()
        .skip(sp)
        .position(|s| s.phase != Phase::Speed)
        .map_or(w.len() - 1, |k| sp + k);
    let (r_old, r_new) = (ratio(cal, span.info.from), ratio(cal, span.info.to));
    // Flare/tie-up over the fill and torque phases.
    let dev_og = |s: &Sample| s.turbine_rpm - s.output_rpm * r_old;
    let before_sp = w
        .iter()
        .take_while(|s| matches!(s.phase, Phase::Fill | Phase::Torque))
        .map(dev_og);
    // In an upshift the turbine must fall from the old gear's speed to the new one's: above
    // the old gear's speed it flares, whatever the controller calls the phase. A flare that
    // starts as the off-going lets go falls just after the torque phase's end; it belongs to
    // the separation all the same.
    let upshift = r_new < r_old;
    let flare_in_sp = w
        .get(sp..=sp_end)
        .filter(|_| upshift)
        .into_iter()
        .flatten()
        .map(dev_og)
        .filter(|d| *d > 0.0);
    let turbine_og = before_sp
        .chain(flare_in_sp)
        .fold(0.0, |m: f64, d| if d.abs() > m.abs() { d } else { m });
    // Output speed about its trend, over the shift and over the torque phase.
    let output = |s: &Sample| s.output_rpm;
    let output_pp = pp_about_trend(w.iter(), output);
    let output_pp_tp = pp_about_trend(w.iter().filter(|s| s.phase == Phase::Torque), output);
    // Δω_out split: the car's own motion about the line, and the driveline's wind-up.
    let rigid_pp = pp_about_trend(w.iter(), |s| s.wheel_output_rpm);
    let windup = pp(w.iter(), |s| s.output_rpm - s.wheel_output_rpm);
    // Turbine at synchronism, taken into the samples after the shift as well.
    let sync_idx = span.start + sp_end;
    let sync_t = samples.get(sync_idx).map_or(t_cmd, |s| s.t_s);
    let turbine_sp = samples
        .iter()
        .skip(sync_idx)
        .take_while(|s| s.t_s <= sync_t + SYNC_WINDOW_S)
        .map(|s| s.turbine_rpm - s.output_rpm * r_new)
        .fold(0.0, |m: f64, d| if d.abs() > m.abs() { d } else { m });
    // Jerk of the filtered acceleration, with margins so the filter has settled.
    let margin = (0.3 / dt) as usize;
    let a0 = span.start.saturating_sub(margin);
    let tail_end = (span.end + (TAIL_S / dt) as usize).min(samples.len() - 1);
    let a1 = (tail_end + margin).min(samples.len() - 1);
    let acc: Vec<f64> = samples[a0..=a1].iter().map(|s| s.accel_m_s2).collect();
    let filt = zero_phase_lowpass(&acc, JERK_FILTER_HZ, dt);
    let jerk = (span.start - a0..=tail_end - a0)
        .filter_map(|i| Some((filt.get(i + 1)? - filt.get(i.checked_sub(1)?)?) / (2.0 * dt)))
        .fold(0.0, |m: f64, j| m.max(j.abs()));
    let friction = w.last()?.friction_j - w.first()?.friction_j;
    let timed_out = w.iter().any(|s| s.timeout.is_some());
    // Times are whole plant steps: round away the float noise of t_s differences.
    let ms = |dt_s: f64| (dt_s * 1e6).round() / 1e3;
    Some(Indicators {
        t_delay_ms: ms(w[sp].t_s - t_cmd),
        t_sp_ms: ms(w[sp_end].t_s - w[sp].t_s),
        turbine_og_rpm: turbine_og,
        output_pp_rpm: output_pp,
        output_pp_tp_rpm: output_pp_tp,
        output_rigid_pp_rpm: rigid_pp,
        output_windup_pp_rpm: windup,
        turbine_sp_rpm: turbine_sp,
        jerk_m_s3: jerk,
        friction_work_kj: friction / 1e3,
        shift_time_ms: ms(w.last()?.t_s - t_cmd + dt),
        timed_out,
    })
}

/// Paper Table 3/4 phase weights. Speed phase: B6 Δω_Turb-SP, B7 j, B8 t_sp, B9 W_f from the
/// AHP of Table 4 (row-sum method, as the paper).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PhaseWeights {
    pub speed: [f64; 4],
}

impl Default for PhaseWeights {
    fn default() -> Self {
        let w = crate::ahp::table4()
            .weights(crate::ahp::Method::RowSum)
            .weights;
        PhaseWeights {
            speed: [w[0], w[1], w[2], w[3]],
        }
    }
}

/// Normalised, weighted phase scores of one run within a batch (lower is better).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Scores {
    /// 0.5·B1 (|Δω_Turb-OG|) + 0.5·B2 (t_delay).
    pub fill: f64,
    /// 0.5·B3 (|Δω_Turb-OG|) + 0.5·B4 (Δω_out).
    pub torque: f64,
    /// AHP-weighted B6..B9.
    pub speed: f64,
    /// Mean of the three phase scores.
    pub total: f64,
}

/// Scores a batch by the paper's eq. (2) (min–max over the batch) and the phase weights.
pub fn score_batch(batch: &[Indicators], w: &PhaseWeights) -> Vec<Scores> {
    use crate::ahp::normalise;
    let col = |f: &dyn Fn(&Indicators) -> f64| normalise(&batch.iter().map(f).collect::<Vec<_>>());
    let og = col(&|i| i.turbine_og_rpm.abs());
    let delay = col(&|i| i.t_delay_ms);
    let out = col(&|i| i.output_pp_rpm.abs());
    let tsp_dev = col(&|i| i.turbine_sp_rpm.abs());
    let jerk = col(&|i| i.jerk_m_s3);
    let tsp = col(&|i| i.t_sp_ms);
    let wf = col(&|i| i.friction_work_kj);
    (0..batch.len())
        .map(|k| {
            let fill = 0.5 * og[k] + 0.5 * delay[k];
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
