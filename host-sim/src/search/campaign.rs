//! A campaign: batches of runs of one or more shift cases, spread over a fixed number of
//! threads, with a progress bar, every run recorded and saved as JSON Lines at the end.

use std::sync::Mutex;

use calibration_map::{Calibration, Param};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde_json::{json, Value};

use super::{apply, Objective};
use crate::batch::{Prepared, ShiftCase};
use crate::evaluate::Indicators;

/// One run's outcome.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub values: Vec<(Param, f32)>,
    pub indicators: Result<Indicators, String>,
    pub objective: Objective,
}

/// Runs, threads, progress and the record of every run.
pub struct Campaign {
    pub cases: Vec<Prepared>,
    pool: rayon::ThreadPool,
    records: Mutex<Vec<Value>>,
    /// Fields added to every record from now on (e.g. an optimiser's stage and box).
    tag: Mutex<Option<Value>>,
    progress: bool,
    label: String,
}

impl Campaign {
    /// Settles every case on `base`; `threads` 0 means all cores.
    pub fn new(
        label: &str,
        cases: Vec<ShiftCase>,
        base: Calibration,
        threads: usize,
        progress: bool,
    ) -> Result<Campaign, String> {
        crate::limits::at_most("--threads", threads, crate::limits::MAX_THREADS, "threads")?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| format!("thread pool: {e}"))?;
        let cases = pool.install(|| {
            cases
                .into_par_iter()
                .map(|c| Prepared::new(c, base))
                .collect()
        });
        Ok(Campaign {
            cases,
            pool,
            records: Mutex::new(Vec::new()),
            tag: Mutex::new(None),
            progress,
            label: label.to_string(),
        })
    }

    /// Adds `fields` (an object) to every record from now on; `None` stops.
    pub fn tag(&self, fields: Option<Value>) {
        *self.tag.lock().unwrap_or_else(|e| e.into_inner()) = fields;
    }

    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    fn bar(&self, n: usize) -> ProgressBar {
        let pb = ProgressBar::new(n as u64);
        if !self.progress || n < 2 {
            pb.set_draw_target(ProgressDrawTarget::hidden());
        }
        if let Ok(style) =
            ProgressStyle::with_template("{msg} [{bar:32}] {pos}/{len} runs, {per_sec}, ETA {eta}")
        {
            pb.set_style(style.progress_chars("=> "));
        }
        pb.set_message(self.label.clone());
        pb
    }

    /// Runs every point on case `k` (parameters applied onto `base`), in parallel; results in
    /// the order of `points`, identical whatever the thread count.
    pub fn run_case(
        &self,
        k: usize,
        base: &Calibration,
        points: &[Vec<(Param, f32)>],
    ) -> Vec<RunResult> {
        let Some(case) = self.cases.get(k) else {
            return Vec::new();
        };
        let pb = self.bar(points.len());
        let out: Vec<RunResult> = self.pool.install(|| {
            points
                .par_iter()
                .map(|values| {
                    let indicators = apply(base, values).and_then(|cal| case.run(&cal));
                    let objective = indicators
                        .as_ref()
                        .map_or(Objective::failed(), Objective::of);
                    pb.inc(1);
                    RunResult {
                        values: values.clone(),
                        indicators,
                        objective,
                    }
                })
                .collect()
        });
        pb.finish_and_clear();
        let tag = self.tag.lock().unwrap_or_else(|e| e.into_inner()).clone();
        let mut rec = self.records.lock().unwrap_or_else(|e| e.into_inner());
        for r in &out {
            let n = rec.len();
            rec.push(tagged(record(&case.case, r, n), tag.as_ref()));
        }
        out
    }

    /// Runs every point on every case; `out[i][k]` is point i on case k.
    pub fn run_all_cases(
        &self,
        base: &Calibration,
        points: &[Vec<(Param, f32)>],
    ) -> Vec<Vec<RunResult>> {
        let per_case: Vec<Vec<RunResult>> = (0..self.cases.len())
            .map(|k| self.run_case(k, base, points))
            .collect();
        (0..points.len())
            .map(|i| per_case.iter().map(|c| c[i].clone()).collect())
            .collect()
    }

    /// Number of runs so far.
    pub fn runs(&self) -> usize {
        self.records.lock().map(|r| r.len()).unwrap_or(0)
    }

    /// Every recorded run as JSON Lines.
    pub fn jsonl(&self) -> String {
        let rec = self.records.lock().unwrap_or_else(|e| e.into_inner());
        let mut text = String::new();
        for r in rec.iter() {
            text.push_str(&r.to_string());
            text.push('\n');
        }
        text
    }
}

/// A record with the fields of `tag` (an object) added.
pub fn tagged(mut v: Value, tag: Option<&Value>) -> Value {
    if let (Some(Value::Object(fields)), Value::Object(m)) = (tag, &mut v) {
        for (k, x) in fields {
            m.insert(k.clone(), x.clone());
        }
    }
    v
}

/// The record of one run, as every runs file holds it (`n`: its place).
pub fn record(case: &ShiftCase, r: &RunResult, n: usize) -> Value {
    let params: serde_json::Map<String, Value> = r
        .values
        .iter()
        .map(|(p, v)| (p.to_string(), json!(v)))
        .collect();
    let mut v = json!({
        "run": n,
        "shift": case.upshift.name(),
        "throttle_pct": case.throttle_pct,
        "period_ms": case.period_ms,
        "plant": case.plant,
        "params": params,
        "objective": r.objective.value,
        "score": r.objective.score,
        "violation": r.objective.violation,
    });
    match &r.indicators {
        Ok(i) => {
            v["indicators"] = crate::report::json(i);
        }
        Err(e) => v["error"] = json!(e),
    }
    v
}
