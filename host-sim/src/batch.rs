//! Batch runs of one shift under many calibrations: the engine behind sweeps, designs,
//! optimisation and robustness.
//!
//! A [`ShiftCase`] is a forced power-on upshift at a throttle on a (possibly varied) plant.
//! [`Prepared`] settles the car in the old gear once and keeps that state with the last
//! `LEAD_S` of its log (the evaluation's pre-shift references and the jerk filter's lead); every run clones it, swaps in
//! its calibration and runs only the shift. The settled state does not depend on the
//! Table 2 parameters (the old gear is held at line pressure), so this is exact for runs that
//! change only the upshift group; any other change settles afresh.
//!
//! Runs are independent and deterministic: spread over threads with rayon, their results are
//! the same whatever the thread count.

use calibration_map::{Calibration, Upshift};
use firmware::CalSource;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::evaluate::{evaluate, shifts, Indicators, JERK_MARGIN_S, PRE_S};
use crate::mil::{Loop, Sample};
use crate::plant::params::PlantParams;
use crate::scenario::{PlantVariation, Scenario};

/// After the shift has ended, keep recording this long (s): Δω_Turb-SP and jerk look past it
/// (the evaluation's tail), and the jerk filter past that (its margin) — with as much log as a
/// whole run has there, the batch run's figures are the whole run's, bit for bit.
const TAIL_S: f64 = crate::evaluate::TAIL_S + JERK_MARGIN_S;
/// The log kept before the shift command (s): the pre-shift references' and the jerk filter's.
const LEAD_S: f64 = if PRE_S > JERK_MARGIN_S {
    PRE_S
} else {
    JERK_MARGIN_S
};

/// One shift condition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShiftCase {
    pub upshift: Upshift,
    pub throttle_pct: f64,
    pub period_ms: u32,
    pub plant: PlantVariation,
}

impl ShiftCase {
    pub fn new(upshift: Upshift, throttle_pct: f64) -> ShiftCase {
        ShiftCase {
            upshift,
            throttle_pct,
            period_ms: 1,
            plant: PlantVariation::default(),
        }
    }

    fn scenario(&self, cal: &Calibration) -> Scenario {
        let mut s = Scenario::forced_upshift(self.upshift, self.throttle_pct, cal);
        s.period_ms = self.period_ms;
        s.plant = self.plant.clone();
        s
    }
}

/// A shift case settled and ready to run.
#[derive(Clone, Debug)]
pub struct Prepared {
    pub case: ShiftCase,
    scenario: Scenario,
    base: Calibration,
    settled: Loop,
    /// The log of the last [`LEAD_S`] before the command (the old gear held, the calibration's
    /// upshift group not yet in use).
    pre: Vec<Sample>,
    plant: PlantParams,
}

fn same_outside_upshifts(a: &Calibration, b: &Calibration) -> bool {
    let mut x = *a;
    x.upshift = b.upshift;
    x == *b
}

impl Prepared {
    /// Settles the case on `base` (its non-Table-2 groups are what every run shares).
    pub fn new(case: ShiftCase, base: Calibration) -> Prepared {
        let plant = PlantParams::default();
        let scenario = case.scenario(&base);
        let (settled, pre) = Self::settle(&scenario, base, &plant);
        Prepared {
            case,
            scenario,
            base,
            settled,
            pre,
            plant,
        }
    }

    fn settle(scenario: &Scenario, cal: Calibration, plant: &PlantParams) -> (Loop, Vec<Sample>) {
        let mut l = Loop::new(scenario, cal, CalSource::Flash, plant);
        l.advance(scenario, Scenario::SETTLE_S - LEAD_S);
        let mut pre = Vec::new();
        l.run_until(scenario, Scenario::SETTLE_S, &mut pre);
        (l, pre)
    }

    /// Runs the shift with `cal` and returns its log from [`LEAD_S`] before the shift command on.
    pub fn trace(&self, cal: &Calibration) -> Vec<Sample> {
        self.trace_adapted(cal, None).0
    }

    /// As [`Prepared::trace`], the controller starting on an adaptation region; returns the
    /// loop at the end too (the controller's learned state after the shift).
    pub fn trace_adapted(&self, cal: &Calibration, region: Option<&[u8]>) -> (Vec<Sample>, Loop) {
        let (mut l, mut out) = if same_outside_upshifts(cal, &self.base) {
            (
                self.settled
                    .with_calibration_and_adaptation(*cal, &self.scenario, region),
                self.pre.clone(),
            )
        } else {
            let (l, pre) = Self::settle(&self.scenario, *cal, &self.plant);
            (
                l.with_calibration_and_adaptation(*cal, &self.scenario, region),
                pre,
            )
        };
        let end = self.scenario.duration_s;
        let h = self.plant.step_s;
        out.reserve(((end - Scenario::SETTLE_S) / h) as usize + 1);
        let mut done_at: Option<f64> = None;
        let mut started = false;
        while l.time_s() + 0.5 * h < end {
            let s = l.step(&self.scenario);
            started |= s.shift.is_some();
            out.push(s);
            if started && s.shift.is_none() && done_at.is_none() {
                done_at = Some(s.t_s);
            }
            if done_at.is_some_and(|t| s.t_s >= t + TAIL_S) {
                break;
            }
        }
        (out, l)
    }

    /// Runs the shift with `cal` and evaluates it.
    pub fn run(&self, cal: &Calibration) -> Result<Indicators, String> {
        self.evaluate(&self.trace(cal), cal)
    }

    /// Evaluates this case's shift in a log.
    pub fn evaluate(&self, log: &[Sample], cal: &Calibration) -> Result<Indicators, String> {
        let u = self.case.upshift;
        let span = shifts(log)
            .into_iter()
            .find(|s| s.info.from == u.from_gear() && s.info.to == u.to_gear())
            .ok_or_else(|| format!("{}: no shift in the run", u.name()))?;
        evaluate(log, &span, cal)
            .ok_or_else(|| format!("{}: the shift has no speed phase", u.name()))
    }

    /// Runs every calibration, in parallel, results in input order.
    pub fn run_all(
        &self,
        cals: &[Calibration],
        progress: Option<&(dyn Fn() + Sync)>,
    ) -> Vec<Result<Indicators, String>> {
        cals.par_iter()
            .map(|c| {
                let r = self.run(c);
                if let Some(p) = progress {
                    p();
                }
                r
            })
            .collect()
    }
}
