//! Campaigns as plans of independent cases, run in shards anywhere and merged bit-exactly.
//!
//! - [`sweep_plan`], [`robust_plan`]: every case of a campaign, each a line of JSON with its
//!   place (`case`), its shift, plant and parameters, and the plan's id (a hash of all of it and
//!   of the base calibration), so that a record can never be merged into another plan's.
//! - [`exec`]: runs exactly the cases of shard K of N (case i belongs to shard i mod N + 1), in
//!   case order; the records are the campaign's own (the same function writes them) with the
//!   plan id and case number, then a trailer naming the shard and its cases. Deterministic, so
//!   re-running a shard gives the same bytes; written whole or not at all, and without its
//!   trailer a part is never taken as finished.
//! - [`merge`]: checks that the parts are of one plan, that every shard is there once and
//!   whole, every case exactly once, every line sound — naming the files, lines and case ids
//!   that are not — and writes the records in case order: the bytes of a single-process run
//!   (`exec --shard 1/1`).

use std::collections::BTreeMap;

use calibration_map::{values, Calibration, Param, Upshift};
use serde_json::{json, Value};

use crate::batch::ShiftCase;
use crate::scenario::PlantVariation;
use crate::search::campaign::{record, tagged, Campaign, RunResult};
use crate::search::design::latin_hypercube;
use crate::search::optimize::{design_tag, optimize_in, to_values, Aggregate};
use crate::search::{knob, Knob};

/// One case of a plan: a run of a shift with parameters set, or one optimiser start.
#[derive(Clone, Debug)]
pub struct Case {
    pub index: usize,
    pub shift: ShiftCase,
    pub params: Vec<(Param, f32)>,
    pub start: Option<Start>,
    /// Fields the case's record carries besides the run's (a design point's stage and box, a
    /// campaign's stage), as the single-process command tags its records.
    pub tag: Option<Value>,
}

/// An independent start of the optimiser: its box, budget and seed (`optimize --seed`).
#[derive(Clone, Debug)]
pub struct Start {
    pub knobs: Vec<Knob>,
    pub budget: usize,
    pub seed: u64,
}

/// A plan: its id, the base calibration's changed values and its cases.
#[derive(Clone, Debug)]
pub struct Plan {
    pub id: String,
    pub base: Calibration,
    pub cases: Vec<Case>,
}

/// FNV-1a (64 bit): a stable id of a plan's text, the same on every machine.
fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn base_json(base: &Calibration) -> Value {
    let m: serde_json::Map<String, Value> = values::diff(&Calibration::DEFAULT, base)
        .into_iter()
        .map(|(p, _, v)| {
            let x = if v.len() == 1 { json!(v[0]) } else { json!(v) };
            (p.to_string(), x)
        })
        .collect();
    Value::Object(m)
}

fn case_json(c: &Case) -> Value {
    let params: serde_json::Map<String, Value> = c
        .params
        .iter()
        .map(|(p, v)| (p.to_string(), json!(v)))
        .collect();
    let mut v = json!({
        "case": c.index,
        "shift": c.shift.upshift.name(),
        "throttle_pct": c.shift.throttle_pct,
        "period_ms": c.shift.period_ms,
        "plant": c.shift.plant,
        "params": params,
    });
    if let Some(st) = &c.start {
        let bx: Vec<Value> = st
            .knobs
            .iter()
            .map(|k| json!([k.param.to_string(), k.lo, k.hi]))
            .collect();
        v["optimize"] = json!({"budget": st.budget, "seed": st.seed, "box": bx});
    }
    if let Some(t) = &c.tag {
        v["tag"] = t.clone();
    }
    v
}

/// A record with its plan, case and the case's tag.
fn plan_record(plan: &Plan, i: usize, r: &RunResult) -> Value {
    let case = &plan.cases[i];
    let mut v = tagged(record(&case.shift, r, i), case.tag.as_ref());
    v["plan"] = json!(plan.id);
    v["case"] = json!(i);
    v
}

impl Plan {
    fn new(base: Calibration, cases: Vec<Case>) -> Plan {
        let mut text = base_json(&base).to_string();
        for c in &cases {
            text.push('\n');
            text.push_str(&case_json(c).to_string());
        }
        Plan {
            id: format!("{:016x}-{:08x}", fnv1a(&text), calibration_map::LAYOUT_ID),
            base,
            cases,
        }
    }

    /// The plan file: a header line (plan id, case count, base values), then one line per case.
    pub fn jsonl(&self) -> String {
        let mut s = json!({
            "plan": self.id,
            "cases": self.cases.len(),
            "base": base_json(&self.base),
        })
        .to_string();
        s.push('\n');
        for c in &self.cases {
            let mut v = case_json(c);
            v["plan"] = json!(self.id);
            s.push_str(&v.to_string());
            s.push('\n');
        }
        s
    }

    /// Reads a plan file, checking every line and the id.
    pub fn parse(file: &str, text: &str) -> Result<Plan, String> {
        let mut lines = text.lines().enumerate();
        let (_, head) = lines.next().ok_or(format!("{file}: empty plan"))?;
        let head: Value =
            serde_json::from_str(head).map_err(|e| format!("{file}:1: not a plan header: {e}"))?;
        let id = head["plan"]
            .as_str()
            .ok_or(format!("{file}:1: no plan id"))?
            .to_string();
        let n = head["cases"]
            .as_u64()
            .ok_or(format!("{file}:1: no case count"))? as usize;
        crate::limits::at_most("cases", n, MAX_CASES, "cases in a plan")?;
        let mut base_text = String::new();
        if let Some(m) = head["base"].as_object() {
            for (k, v) in m {
                base_text.push_str(&format!("{k} = {v}\n"));
            }
        }
        let base =
            values::parse(&format!("{file}:1 base"), &base_text).map_err(|e| e.to_string())?;
        let mut cases = Vec::with_capacity(n);
        for (k, line) in lines {
            let at = |m: String| format!("{file}:{}: {m}", k + 1);
            let v: Value =
                serde_json::from_str(line).map_err(|e| at(format!("not a case: {e}")))?;
            if v["plan"].as_str() != Some(id.as_str()) {
                return Err(at(format!("a case of another plan ({})", v["plan"])));
            }
            let index = v["case"].as_u64().ok_or(at("no case number".into()))? as usize;
            if index != cases.len() {
                return Err(at(format!(
                    "case {index} where case {} belongs",
                    cases.len()
                )));
            }
            let u = v["shift"]
                .as_str()
                .and_then(|s| Upshift::ALL.iter().copied().find(|u| u.name() == s))
                .ok_or(at("no shift".into()))?;
            let plant: PlantVariation = serde_json::from_value(v["plant"].clone())
                .map_err(|e| at(format!("plant: {e}")))?;
            let mut params = Vec::new();
            if let Some(m) = v["params"].as_object() {
                for (name, x) in m {
                    let p = calibration_map::find(name)
                        .ok_or(at(format!("unknown parameter {name}")))?;
                    let x = x.as_f64().ok_or(at(format!("{name}: not a number")))? as f32;
                    if !p.accepts(x) {
                        return Err(at(format!(
                            "{name} = {x}: outside the allowed range [{}, {}]",
                            p.item.min, p.item.max
                        )));
                    }
                    params.push((p, x));
                }
            }
            let start = match v.get("optimize") {
                None => None,
                Some(o) => {
                    let mut knobs = Vec::new();
                    for b in o["box"].as_array().ok_or(at("optimize: no box".into()))? {
                        let name = b[0]
                            .as_str()
                            .ok_or(at("optimize: a box entry without a name".into()))?;
                        let mut k = knob(u, name).map_err(at)?;
                        k.lo = b[1].as_f64().ok_or(at(format!("{name}: no lower bound")))? as f32;
                        k.hi = b[2].as_f64().ok_or(at(format!("{name}: no upper bound")))? as f32;
                        knobs.push(k);
                    }
                    let budget = o["budget"]
                        .as_u64()
                        .ok_or(at("optimize: no budget".into()))?
                        as usize;
                    crate::limits::at_most(
                        "budget",
                        budget,
                        crate::limits::MAX_BUDGET,
                        "evaluations",
                    )?;
                    Some(Start {
                        knobs,
                        budget,
                        seed: o["seed"].as_u64().ok_or(at("optimize: no seed".into()))?,
                    })
                }
            };
            let tag = match v.get("tag") {
                None => None,
                Some(Value::Object(m)) => {
                    // A tag labels a record (its stage, a design's box); it may not stand in for
                    // what the run measured.
                    if let Some(k) = m.keys().find(|k| !TAG_KEYS.contains(&k.as_str())) {
                        return Err(at(format!(
                            "tag: {k} is not a tag (allowed: {})",
                            TAG_KEYS.join(", ")
                        )));
                    }
                    Some(Value::Object(m.clone()))
                }
                Some(_) => return Err(at("tag: not an object".into())),
            };
            cases.push(Case {
                index,
                start,
                tag,
                shift: ShiftCase {
                    upshift: u,
                    throttle_pct: v["throttle_pct"].as_f64().ok_or(at("no throttle".into()))?,
                    period_ms: v["period_ms"].as_u64().ok_or(at("no period".into()))? as u32,
                    plant,
                },
                params,
            });
        }
        if cases.len() != n {
            return Err(format!(
                "{file}: {} cases where the header says {n}",
                cases.len()
            ));
        }
        let plan = Plan::new(base, cases);
        if plan.id != id {
            return Err(format!(
                "{file}: the cases do not hash to the plan id {id} (edited?)"
            ));
        }
        Ok(plan)
    }
}

/// The fields a case's tag may add to its record.
pub const TAG_KEYS: [&str; 2] = ["stage", "box"];

/// Most cases in one plan.
pub const MAX_CASES: usize = 1_000_000;

/// A sweep of one parameter over `values` on one shift case.
pub fn sweep_plan(base: Calibration, shift: ShiftCase, param: Param, values: &[f32]) -> Plan {
    let cases = values
        .iter()
        .enumerate()
        .map(|(index, v)| Case {
            index,
            shift: shift.clone(),
            params: vec![(param, *v)],
            start: None,
            tag: None,
        })
        .collect();
    Plan::new(base, cases)
}

/// One case per plant variant.
pub fn robust_plan(base: Calibration, shift: &ShiftCase, plants: &[PlantVariation]) -> Plan {
    let cases = plants
        .iter()
        .enumerate()
        .map(|(index, p)| Case {
            index,
            shift: ShiftCase {
                plant: p.clone(),
                ..shift.clone()
            },
            params: Vec::new(),
            start: None,
            tag: None,
        })
        .collect();
    Plan::new(base, cases)
}

/// `starts` independent optimiser starts over `knobs` (seeds `seed`, `seed` + 1, …), each of
/// `budget` evaluations: the multi-start search, a start per case.
pub fn optimize_plan(
    base: Calibration,
    shift: ShiftCase,
    knobs: &[Knob],
    budget: usize,
    starts: usize,
    seed: u64,
) -> Plan {
    let cases = (0..starts)
        .map(|index| Case {
            index,
            shift: shift.clone(),
            params: Vec::new(),
            start: Some(Start {
                knobs: knobs.to_vec(),
                budget,
                seed: seed.wrapping_add(index as u64),
            }),
            tag: None,
        })
        .collect();
    Plan::new(base, cases)
}

/// A space-filling design: `points` Latin-hypercube points over `knobs` (seed `seed`), a case
/// each — the design `optimize --seed` starts from, its records tagged with their stage and box
/// so that the merged runs give the sensitivity.
pub fn design_plan(
    base: Calibration,
    shift: ShiftCase,
    knobs: &[Knob],
    points: usize,
    seed: u64,
) -> Plan {
    Plan::new(base, design_cases(&[shift], knobs, points, seed, 0))
}

/// The design's cases on each shift case in turn (the same points on every one).
fn design_cases(
    shifts: &[ShiftCase],
    knobs: &[Knob],
    points: usize,
    seed: u64,
    first: usize,
) -> Vec<Case> {
    let tag = design_tag(knobs);
    let units = latin_hypercube(points, knobs.len(), seed);
    let mut cases = Vec::new();
    for shift in shifts {
        for u in &units {
            cases.push(Case {
                index: first + cases.len(),
                shift: shift.clone(),
                params: to_values(knobs, u),
                start: None,
                tag: Some(tag.clone()),
            });
        }
    }
    cases
}

/// What `plan all` holds for every power-on upshift at every throttle.
#[derive(Clone, Debug)]
pub struct AllSpec {
    pub throttles: Vec<f64>,
    /// Design points per upshift (the same at every throttle; 0: none).
    pub points: usize,
    /// Plant variants of the base calibration per upshift and throttle (0: none).
    pub samples: usize,
    pub seed: u64,
    /// The paper's one-at-a-time sweeps of Table 2's parameters (Table 6's intervals and steps).
    pub sweeps: bool,
}

/// The whole campaign: for every power-on upshift at every throttle its design (Table 6's box),
/// its plant variants and, if asked, the paper's sweeps; each case tagged with its stage.
pub fn all_plan(base: Calibration, spec: &AllSpec) -> Result<Plan, String> {
    let variants = crate::search::robust::variations(spec.samples, spec.seed);
    let mut cases: Vec<Case> = Vec::new();
    for u in Upshift::ALL {
        let shifts: Vec<ShiftCase> = spec
            .throttles
            .iter()
            .map(|t| ShiftCase::new(u, *t))
            .collect();
        let knobs = crate::search::search_box(u, &[])?;
        cases.extend(design_cases(
            &shifts,
            &knobs,
            spec.points,
            spec.seed,
            cases.len(),
        ));
        for shift in &shifts {
            for p in &variants {
                cases.push(Case {
                    index: cases.len(),
                    shift: ShiftCase {
                        plant: p.clone(),
                        ..shift.clone()
                    },
                    params: Vec::new(),
                    start: None,
                    tag: Some(json!({"stage": "robust"})),
                });
            }
            if spec.sweeps {
                for k in &knobs {
                    for v in crate::search::sweep::grid(k.lo, k.hi, k.step) {
                        cases.push(Case {
                            index: cases.len(),
                            shift: shift.clone(),
                            params: vec![(k.param, v)],
                            start: None,
                            tag: Some(json!({"stage": "sweep"})),
                        });
                    }
                }
            }
        }
    }
    crate::limits::at_most("cases", cases.len(), MAX_CASES, "cases in a plan")?;
    Ok(Plan::new(base, cases))
}

/// `K/N` with 1 ≤ K ≤ N.
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("--shard {s}: expected K/N with 1 <= K <= N (e.g. 3/8)");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n) = (
        k.trim().parse::<usize>().map_err(|_| bad())?,
        n.trim().parse::<usize>().map_err(|_| bad())?,
    );
    if k == 0 || n == 0 || k > n || n > MAX_CASES {
        return Err(bad());
    }
    Ok((k, n))
}

/// The cases of shard `k` of `n` (1-based): case i where i mod n = k − 1.
pub fn shard_cases(total: usize, k: usize, n: usize) -> Vec<usize> {
    (0..total).filter(|i| i % n + 1 == k).collect()
}

/// Runs the cases of shard `k` of `n`; returns the part's text (records, then the trailer).
pub fn exec(
    plan: &Plan,
    k: usize,
    n: usize,
    threads: usize,
    progress: bool,
) -> Result<String, String> {
    let mine = shard_cases(plan.cases.len(), k, n);
    let mut records: BTreeMap<usize, Value> = BTreeMap::new();
    // An optimiser start runs alone: its record is its optimum's run, with the start.
    for &i in &mine {
        let case = &plan.cases[i];
        let Some(st) = &case.start else { continue };
        let c = Campaign::new(
            "start",
            vec![case.shift.clone()],
            plan.base,
            threads,
            progress,
        )?;
        let o = optimize_in(
            &c,
            &plan.base,
            &st.knobs,
            st.budget,
            st.seed,
            Aggregate::Mean,
        )?;
        let best = o
            .best
            .per_case
            .first()
            .ok_or("the optimiser evaluated nothing")?;
        let mut v = plan_record(plan, i, best);
        v["start"] = json!({"seed": st.seed, "budget": st.budget, "evaluations": o.evaluations});
        records.insert(i, v);
    }
    // Cases that share a shift case run as one campaign batch; records keep case order.
    let mut groups: Vec<(ShiftCase, Vec<usize>)> = Vec::new();
    for &i in mine.iter().filter(|i| plan.cases[**i].start.is_none()) {
        let sc = &plan.cases[i].shift;
        match groups.iter_mut().find(|(s, _)| s == sc) {
            Some((_, v)) => v.push(i),
            None => groups.push((sc.clone(), vec![i])),
        }
    }
    let shifts: Vec<ShiftCase> = groups.iter().map(|(s, _)| s.clone()).collect();
    let c = Campaign::new("exec", shifts, plan.base, threads, progress)?;
    for (g, (_, idx)) in groups.iter().enumerate() {
        let points: Vec<Vec<(Param, f32)>> =
            idx.iter().map(|i| plan.cases[*i].params.clone()).collect();
        let results = c.run_case(g, &plan.base, &points);
        for (i, r) in idx.iter().zip(&results) {
            records.insert(*i, plan_record(plan, *i, r));
        }
    }
    let mut s = String::new();
    for v in records.values() {
        s.push_str(&v.to_string());
        s.push('\n');
    }
    s.push_str(
        &json!({
            "plan": plan.id,
            "shard": format!("{k}/{n}"),
            "cases": plan.cases.len(),
            "done": mine,
        })
        .to_string(),
    );
    s.push('\n');
    Ok(s)
}

/// Merges parts of one plan into its runs file, refusing anything but every case exactly once.
pub fn merge(parts: &[(String, String)]) -> Result<String, String> {
    let mut plan_id: Option<(String, String)> = None;
    let mut n_shards: Option<(usize, String)> = None;
    let mut total: Option<usize> = None;
    let mut shards: BTreeMap<usize, String> = BTreeMap::new();
    let mut records: BTreeMap<usize, (String, String)> = BTreeMap::new();
    let mut errors: Vec<String> = Vec::new();
    for (file, text) in parts {
        let lines: Vec<&str> = text.lines().collect();
        let Some((last, body)) = lines.split_last() else {
            errors.push(format!("{file}: empty"));
            continue;
        };
        let trailer: Option<Value> = serde_json::from_str::<Value>(last)
            .ok()
            .filter(|v| v.get("shard").is_some());
        let Some(trailer) = trailer else {
            errors.push(format!(
                "{file}:{}: no shard trailer: the part is unfinished or truncated",
                lines.len()
            ));
            continue;
        };
        let pid = trailer["plan"].as_str().unwrap_or("").to_string();
        match &plan_id {
            None => plan_id = Some((pid.clone(), file.clone())),
            Some((p, f)) if *p != pid => {
                errors.push(format!(
                    "{file}: plan {pid}, but {f} is of plan {p}: mixed plans"
                ));
                continue;
            }
            _ => {}
        }
        let Some((k, n)) = trailer["shard"].as_str().and_then(|s| parse_shard(s).ok()) else {
            errors.push(format!("{file}: a trailer without a shard K/N"));
            continue;
        };
        match &n_shards {
            None => n_shards = Some((n, file.clone())),
            Some((m, f)) if *m != n => {
                errors.push(format!("{file}: shard {k}/{n}, but {f} is of {m} shards"));
                continue;
            }
            _ => {}
        }
        let t = trailer["cases"].as_u64().unwrap_or(0) as usize;
        total.get_or_insert(t);
        if let Some(f) = shards.insert(k, file.clone()) {
            errors.push(format!(
                "{file}: shard {k}/{n} again (also {f}): a duplicated shard"
            ));
            continue;
        }
        let expected = shard_cases(t, k, n);
        let mut seen = Vec::new();
        for (j, line) in body.iter().enumerate() {
            let at = format!("{file}:{}", j + 1);
            let v: Value = match serde_json::from_str(line) {
                Ok(v) => v,
                Err(e) => {
                    errors.push(format!("{at}: corrupted line ({e})"));
                    continue;
                }
            };
            if v["plan"].as_str() != Some(pid.as_str()) {
                errors.push(format!("{at}: a record of another plan ({})", v["plan"]));
                continue;
            }
            let Some(i) = v["case"].as_u64().map(|i| i as usize) else {
                errors.push(format!("{at}: a record without its case"));
                continue;
            };
            if let Some((f, _)) = records.get(&i) {
                errors.push(format!("{at}: case {i} again (also in {f})"));
                continue;
            }
            seen.push(i);
            records.insert(i, (file.clone(), (*line).to_string()));
        }
        let missing: Vec<usize> = expected
            .iter()
            .copied()
            .filter(|i| !seen.contains(i))
            .collect();
        let foreign: Vec<usize> = seen
            .iter()
            .copied()
            .filter(|i| !expected.contains(i))
            .collect();
        if !missing.is_empty() {
            errors.push(format!(
                "{file}: shard {k}/{n} lacks cases {}",
                ids(&missing)
            ));
        }
        if !foreign.is_empty() {
            errors.push(format!(
                "{file}: cases {} are not shard {k}/{n}'s",
                ids(&foreign)
            ));
        }
    }
    if let (Some((n, _)), Some(t)) = (n_shards, total) {
        for k in 1..=n {
            if !shards.contains_key(&k) {
                errors.push(format!(
                    "shard {k}/{n} is missing: cases {}",
                    ids(&shard_cases(t, k, n))
                ));
            }
        }
    }
    if !errors.is_empty() {
        return Err(errors.join("\n"));
    }
    let mut out = String::new();
    for (_, line) in records.values() {
        out.push_str(line);
        out.push('\n');
    }
    Ok(out)
}

/// One upshift's best parameter set: its first record, its mean objective and the number of
/// throttles the mean is taken over.
#[derive(Clone, Debug)]
pub struct Best {
    pub record: Value,
    pub mean_objective: f64,
    pub throttles: usize,
}

/// The best of merged runs, per upshift: among the parameter sets its records evaluated at every
/// throttle the plan holds for it (an optimiser start's optimum, a sweep's or a design's point),
/// the one of lowest mean objective — as `optimize --all` aggregates its throttles — put on the
/// plan's base; the earliest wins a tie. Returns the calibration and each upshift's choice.
/// Upshifts left out (none of their parameter sets ran at every throttle) are named in the
/// third part.
pub fn best(plan: &Plan, merged: &str) -> Result<(Calibration, Vec<Best>, Vec<String>), String> {
    // Per upshift: the throttles the plan runs it at, and per parameter set (in order of first
    // appearance) its records' objectives by throttle.
    type Set = (String, Vec<(String, f64)>, Value);
    let mut throttles: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for c in &plan.cases {
        let t = throttles
            .entry(c.shift.upshift.name().to_string())
            .or_default();
        let thr = c.shift.throttle_pct.to_string();
        if !t.contains(&thr) {
            t.push(thr);
        }
    }
    let mut sets: BTreeMap<String, Vec<Set>> = BTreeMap::new();
    for (k, line) in merged.lines().enumerate() {
        let v: Value = serde_json::from_str(line).map_err(|e| format!("merged runs: {e}"))?;
        if v["plan"].as_str() != Some(plan.id.as_str()) {
            return Err(format!(
                "merged runs:{}: a record of plan {}, not of the plan given ({})",
                k + 1,
                v["plan"],
                plan.id
            ));
        }
        let Some(m) = v["params"].as_object().filter(|m| !m.is_empty()) else {
            continue;
        };
        let key = Value::Object(m.clone()).to_string();
        let shift = v["shift"].as_str().unwrap_or("").to_string();
        let thr = v["throttle_pct"].as_f64().unwrap_or(f64::NAN).to_string();
        let o = v["objective"].as_f64().unwrap_or(f64::INFINITY);
        let list = sets.entry(shift).or_default();
        match list.iter_mut().find(|(k, _, _)| *k == key) {
            Some((_, objs, _)) => objs.push((thr, o)),
            None => list.push((key, vec![(thr, o)], v)),
        }
    }
    let mut values = Vec::new();
    let mut chosen = Vec::new();
    let mut dropped = Vec::new();
    for (shift, list) in &sets {
        let want = throttles.get(shift).map_or(1, Vec::len);
        let mut best: Option<(f64, &Value)> = None;
        for (_, objs, v) in list {
            let mut seen: Vec<&String> = objs.iter().map(|(t, _)| t).collect();
            seen.sort();
            seen.dedup();
            if seen.len() < want {
                continue;
            }
            let mean = objs.iter().map(|(_, o)| o).sum::<f64>() / objs.len() as f64;
            if best.as_ref().is_none_or(|(b, _)| mean.total_cmp(b).is_lt()) {
                best = Some((mean, v));
            }
        }
        let Some((mean, v)) = best else {
            dropped.push(format!(
                "{shift} (no parameter set run at all {want} throttles)"
            ));
            continue;
        };
        for (name, x) in v["params"].as_object().into_iter().flatten() {
            let p = calibration_map::find(name).ok_or(format!("unknown parameter {name}"))?;
            values.push((p, x.as_f64().unwrap_or(f64::NAN) as f32));
        }
        chosen.push(Best {
            record: v.clone(),
            mean_objective: mean,
            throttles: want,
        });
    }
    if chosen.is_empty() {
        return Err(format!(
            "no record of the merged runs sets a parameter{}",
            if dropped.is_empty() {
                String::new()
            } else {
                format!(" at every throttle: {}", dropped.join(", "))
            }
        ));
    }
    let cal = crate::search::apply(&plan.base, &values)?;
    Ok((cal, chosen, dropped))
}

/// Case ids for a message: at most 20 of them.
fn ids(v: &[usize]) -> String {
    let shown: Vec<String> = v.iter().take(20).map(|i| i.to_string()).collect();
    if v.len() > 20 {
        format!("{} … ({} in all)", shown.join(", "), v.len())
    } else {
        shown.join(", ")
    }
}
