//! Adaptation over a population: per plant sample, a sequence of drive cycles with one power-on
//! upshift each, the controller starting every cycle on the adaptation region the last one
//! wrote (as a TCU does after ignition off), the plant wearing on the way (friction falling,
//! fill volume growing). What it measures: the share of samples meeting every goal at each
//! shift, the samples that got worse on a goal they met unadapted, and whether the offsets
//! settle.

use calibration_map::image::{ADAPT_REGION_SIZE, ERASED};
use calibration_map::{Calibration, Upshift};
use firmware::adaptation::{Learned, Observation, Step};
use rayon::prelude::*;
use serde::Serialize;

use crate::batch::{Prepared, ShiftCase};
use crate::evaluate::{Indicators, GOAL_NAMES};
use crate::mil::Sample;
use crate::plant::params::PlantParams;
use crate::scenario::{PlantVariation, Scenario};

/// Wear over a sequence: the friction coefficient falls and the fill volume grows by this
/// share from the first shift to the last (plates and their lining wear thinner, so the piston
/// travels further and grips less).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Wear {
    pub mu_loss: f64,
    pub fill_growth: f64,
}

impl Wear {
    pub const NONE: Wear = Wear {
        mu_loss: 0.0,
        fill_growth: 0.0,
    };
    /// The same share for both.
    pub fn of(share: f64) -> Wear {
        Wear {
            mu_loss: share,
            fill_growth: share,
        }
    }

    /// The plant at shift `k` of `n` (0-based).
    pub fn at(&self, p: &PlantVariation, k: usize, n: usize) -> PlantVariation {
        let x = if n > 1 {
            k as f64 / (n - 1) as f64
        } else {
            0.0
        };
        let mut v = p.clone();
        v.mu_scale = Some(p.mu_scale.unwrap_or(1.0) * (1.0 - self.mu_loss * x));
        v.fill_volume_scale =
            Some(p.fill_volume_scale.unwrap_or(1.0) * (1.0 + self.fill_growth * x));
        v
    }
}

/// The plant of drive cycle `k` (0-based) of `n`: worn by its share, and its tone wheels
/// standing where that cycle's start leaves them. A car parks at any angle, so the teeth a
/// shift's speed readings span — the pitch error its readings carry — differ from one drive
/// to the next; kept at one angle, every shift of a unit would carry the same error and the
/// controller would learn it as if it were the unit's. Deterministic: a hash of the unit's
/// own angle (none: 0) and the cycle, uniform over the revolution (a fixed step per cycle
/// would fall into step with the wheel's two-lobed runout).
pub fn cycle_plant(p: &PlantVariation, wear: Wear, k: usize, n: usize) -> PlantVariation {
    let mut v = wear.at(p, k, n);
    let base = p.tone_wheel_turns.unwrap_or(0.0);
    v.tone_wheel_turns = Some(if k == 0 { base } else { turns_of(base, k) });
    v
}

/// A uniform fraction of a revolution from a unit's angle and a cycle number (SplitMix64's
/// finaliser over both).
fn turns_of(base: f64, k: usize) -> f64 {
    let mut z = base.to_bits() ^ (k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// One drive cycle of a sequence.
#[derive(Clone, Debug)]
pub struct Cycle {
    pub indicators: Result<Indicators, String>,
    /// What the controller measured and learned in this cycle's shift.
    pub observation: Option<Observation>,
    pub step: Option<Step>,
    /// The offsets at the end of the cycle, and the load-axis position of the cycle's shift (its
    /// throttle's, [`firmware::adaptation::load_share`]: known whether or not the shift taught).
    pub learned: Learned,
    pub share: f32,
}

impl Cycle {
    pub fn all_goals(&self) -> bool {
        self.indicators.as_ref().is_ok_and(|i| i.all_goals())
    }

    /// Table 5's four goals met (the target figure).
    pub fn table5(&self) -> bool {
        self.indicators.as_ref().is_ok_and(|i| i.goals().table5())
    }
}

/// A sample's sequence.
#[derive(Clone, Debug)]
pub struct Sequence {
    pub plant: PlantVariation,
    pub cycles: Vec<Cycle>,
    /// The last cycle's shift once more on an erased region: the same unit, wear and tone-wheel
    /// angle, nothing learned — what the adapted last shift is judged against (`None` with no
    /// cycles). A whole drive runs it with adaptation off too: its upshifts learn within the
    /// drive, and the later ones run on what the earlier taught.
    pub unadapted_last: Option<Result<Indicators, String>>,
}

/// Where a sequence drives and where it is judged: each drive cycle's upshift at `throttle`
/// (the one it learns from); with `also_at`, an upshift at that throttle first in every cycle,
/// which teaches too (a unit driven at two loads); with `judged_at`, each cycle's indicators
/// from a shift at that throttle on the offsets the cycle's own shift starts on (`also_at`'s
/// already learned), which writes nothing back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drive {
    pub throttle: f64,
    pub judged_at: Option<f64>,
    pub also_at: Option<f64>,
}

impl Drive {
    /// Learns and is judged at `throttle`.
    pub fn at(throttle: f64) -> Drive {
        Drive {
            throttle,
            judged_at: None,
            also_at: None,
        }
    }
}

/// Cycle `k`'s shift of `u` at `throttle` of a sequence of `n` on one plant sample: the one
/// construction [`sequence`] and [`trace_cycle`] share, so that a traced cycle is the
/// sequence's own.
fn cycle_case(
    u: Upshift,
    throttle: f64,
    cal: &Calibration,
    plant: &PlantVariation,
    wear: Wear,
    k: usize,
    n: usize,
) -> Prepared {
    Prepared::new(
        ShiftCase {
            plant: cycle_plant(plant, wear, k, n),
            ..ShiftCase::new(u, throttle)
        },
        *cal,
    )
}

/// Runs `shifts` drive cycles of a forced upshift on one plant sample.
pub fn sequence(
    u: Upshift,
    drive: Drive,
    cal: &Calibration,
    plant: &PlantVariation,
    shifts: usize,
    wear: Wear,
) -> Sequence {
    let mut region = [ERASED; ADAPT_REGION_SIZE];
    let mut cycles = Vec::with_capacity(shifts);
    let mut unadapted_last = None;
    for k in 0..shifts {
        let at = |throttle: f64| cycle_case(u, throttle, cal, plant, wear, k, shifts);
        // The other load's upshift of the same drive cycle, learning (its controller writes
        // the region as the cycle's shift will start on it).
        if let Some(t) = drive.also_at {
            let (_, mut l) = at(t).trace_adapted(cal, Some(&region));
            l.controller.write_adaptation(&mut region);
        }
        let on = |q: &Prepared, region: &[u8]| {
            let (log, _) = q.trace_adapted(cal, Some(region));
            q.evaluate(&log, cal)
        };
        // The judging shift runs on the offsets this cycle starts on and writes nothing back.
        let judging = drive.judged_at.map(at);
        let judged = judging.as_ref().map(|q| on(q, &region));
        let p = at(drive.throttle);
        if k + 1 == shifts {
            unadapted_last = Some(on(
                judging.as_ref().unwrap_or(&p),
                &[ERASED; ADAPT_REGION_SIZE],
            ));
        }
        let (log, mut l) = p.trace_adapted(cal, Some(&region));
        let indicators = judged.unwrap_or_else(|| p.evaluate(&log, cal));
        let last = l.controller.last_adaptation().copied();
        // Ignition off: the controller writes the region if it learned anything.
        l.controller.write_adaptation(&mut region);
        cycles.push(Cycle {
            indicators,
            observation: last.map(|x| x.0),
            step: last.map(|x| x.1),
            learned: *l.controller.learned(),
            share: firmware::adaptation::load_share(cal.adapt(), drive.throttle as f32),
        });
    }
    Sequence {
        plant: plant.clone(),
        cycles,
        unadapted_last,
    }
}

/// One shift of a sequence looked at closely ([`trace_cycle`]).
#[derive(Clone, Debug)]
pub struct Traced {
    /// The shift's trace, tick by tick.
    pub samples: Vec<Sample>,
    /// The cycle as [`sequence`] has it: indicators, what the monitor measured and what the
    /// shift taught, the offsets after it.
    pub cycle: Cycle,
    /// The offsets the shift started on: what the cycles before it wrote.
    pub ran_on: Learned,
    /// The same shift on an erased region: the unit, its wear and tone-wheel angle, nothing
    /// learned.
    pub unadapted: Result<Indicators, String>,
    /// The plant of that cycle (worn, its tone wheels at that cycle's angle).
    pub plant: PlantVariation,
}

/// Cycle `k` (0-based) of [`sequence`]'s `shifts` cycles of upshift `u` at `throttle` on one
/// plant sample, with its trace: the cycles before it learn and write the region as there, so
/// the shift and its indicators are that cycle's, and the cycles after it are not run.
pub fn trace_cycle(
    u: Upshift,
    throttle: f64,
    cal: &Calibration,
    plant: &PlantVariation,
    k: usize,
    shifts: usize,
    wear: Wear,
) -> Traced {
    let at = |j: usize| cycle_case(u, throttle, cal, plant, wear, j, shifts);
    let mut region = [ERASED; ADAPT_REGION_SIZE];
    for j in 0..k {
        let (_, mut l) = at(j).trace_adapted(cal, Some(&region));
        l.controller.write_adaptation(&mut region);
    }
    let p = at(k);
    let ran_on = firmware::adaptation::decode_region(&region, cal.adapt()).0;
    let (samples, l) = p.trace_adapted(cal, Some(&region));
    let indicators = p.evaluate(&samples, cal);
    let (log, _) = p.trace_adapted(cal, Some(&[ERASED; ADAPT_REGION_SIZE]));
    let unadapted = p.evaluate(&log, cal);
    let last = l.controller.last_adaptation().copied();
    Traced {
        samples,
        cycle: Cycle {
            indicators,
            observation: last.map(|x| x.0),
            step: last.map(|x| x.1),
            learned: *l.controller.learned(),
            share: firmware::adaptation::load_share(cal.adapt(), throttle as f32),
        },
        ran_on,
        unadapted,
        plant: cycle_plant(plant, wear, k, shifts),
    }
}

/// Every sample's sequence, in parallel, in sample order.
pub fn population(
    u: Upshift,
    drive: Drive,
    cal: &Calibration,
    plants: &[PlantVariation],
    shifts: usize,
    wear: Wear,
    pool: &rayon::ThreadPool,
) -> Vec<Sequence> {
    pool.install(|| {
        plants
            .par_iter()
            .map(|p| sequence(u, drive, cal, p, shifts, wear))
            .collect()
    })
}

/// A whole drive's length (s): NP→D from standstill at constant throttle, up through D6 on
/// the schedule (at 50 % the car reaches D6 after about 25 s).
pub const DRIVE_S: f64 = 40.0;

/// Runs `cycles` whole drives on one plant sample — NP→D and up through D6 on the schedule at
/// `throttle`, every power-on upshift teaching, the region carried from one drive to the next —
/// and returns, per upshift (D1D2 … D5D6), the sequence of its shifts in those drives. Unlike
/// [`sequence`]'s one forced upshift per cycle, the upshifts share their elements' kiss points
/// and gains within a drive (C3: D2D3's and D4D5's on-coming, D3D4's and D5D6's off-going). An
/// upshift a drive did not reach, or that had no speed phase, is an error in its cycle.
pub fn drive_sequences(
    cal: &Calibration,
    plant: &PlantVariation,
    throttle: f64,
    cycles: usize,
    wear: Wear,
) -> Vec<Sequence> {
    let mut region = vec![ERASED; ADAPT_REGION_SIZE];
    let mut per: Vec<Vec<Cycle>> = Upshift::ALL.iter().map(|_| Vec::new()).collect();
    let drive = |k: usize, region: &[u8], cal: &Calibration| {
        let mut sc = Scenario::launch(throttle, DRIVE_S);
        sc.plant = cycle_plant(plant, wear, k, cycles);
        crate::mil::run_adapted(
            &sc,
            *cal,
            firmware::CalSource::Flash,
            &PlantParams::default(),
            Some(region),
        )
    };
    for k in 0..cycles {
        let run = drive(k, &region, cal);
        let spans = crate::evaluate::shifts(&run.samples);
        for (u, cycles) in Upshift::ALL.into_iter().zip(per.iter_mut()) {
            let taught = run
                .adaptation
                .steps
                .iter()
                .find(|(_, _, st)| st.upshift == Some(u));
            cycles.push(Cycle {
                indicators: drive_indicators(u, &run.samples, &spans, cal),
                observation: taught.map(|x| x.1),
                step: taught.map(|x| x.2),
                learned: run.adaptation.learned,
                share: firmware::adaptation::load_share(cal.adapt(), throttle as f32),
            });
        }
        region = run.adaptation.region;
    }
    // The last drive once more on an erased region and with adaptation off (AdptOn 0): the
    // same unit, wear and angle, nothing learned — on, each upshift's learning would reach the
    // drive's later upshifts through the elements they share. Judged on `cal`'s goals.
    let unadapted = cycles.checked_sub(1).map(|k| {
        let mut off = *cal;
        for a in &mut off.adapt {
            a.enabled = 0.0;
        }
        let run = drive(k, &[ERASED; ADAPT_REGION_SIZE], &off);
        (crate::evaluate::shifts(&run.samples), run.samples)
    });
    per.into_iter()
        .zip(Upshift::ALL)
        .map(|(cycles, u)| Sequence {
            plant: plant.clone(),
            cycles,
            unadapted_last: unadapted
                .as_ref()
                .map(|(spans, samples)| drive_indicators(u, samples, spans, cal)),
        })
        .collect()
}

/// An upshift's indicators in a whole drive: an error if the drive did not reach it or it had
/// no speed phase.
fn drive_indicators(
    u: Upshift,
    samples: &[crate::mil::Sample],
    spans: &[crate::evaluate::ShiftSpan],
    cal: &Calibration,
) -> Result<Indicators, String> {
    let span = spans.iter().find(|s| {
        s.info.kind == firmware::ShiftKind::PowerOnUpshift
            && s.info.from == u.from_gear()
            && s.info.to == u.to_gear()
    });
    match span {
        Some(s) => crate::evaluate::evaluate(samples, s, cal)
            .ok_or_else(|| format!("{}: the shift has no speed phase", u.name())),
        None => Err(format!("{}: the drive did not reach it", u.name())),
    }
}

/// Every sample's whole-drive sequences, in parallel; per upshift (D1D2 … D5D6), the samples'
/// sequences in sample order.
pub fn drive_population(
    cal: &Calibration,
    plants: &[PlantVariation],
    throttle: f64,
    cycles: usize,
    wear: Wear,
    pool: &rayon::ThreadPool,
) -> Vec<Vec<Sequence>> {
    let per_unit: Vec<Vec<Sequence>> = pool.install(|| {
        plants
            .par_iter()
            .map(|p| drive_sequences(cal, p, throttle, cycles, wear))
            .collect()
    });
    (0..Upshift::ALL.len())
        .map(|k| per_unit.iter().map(|seqs| seqs[k].clone()).collect())
        .collect()
}

/// Summary over the population.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub samples: usize,
    pub shifts: usize,
    /// Share of samples meeting every goal, per shift (index 0 = the first, unadapted shift).
    pub all_goals: Vec<f64>,
    /// Share of samples meeting Table 5's four goals, per shift.
    pub table5: Vec<f64>,
    /// Share meeting each goal at the first and at the last shift.
    pub per_goal_first: Vec<(&'static str, f64)>,
    pub per_goal_last: Vec<(&'static str, f64)>,
    /// Samples whose last shift fails a goal their first shift met, with the goals.
    pub regressions: Vec<(usize, Vec<&'static str>)>,
    /// Samples whose last shift fails a goal the same shift met unadapted (the last cycle's
    /// plant, wear and tone-wheel angle on an erased region), with the goals: adaptation's own
    /// loss, without what wear or a cycle's angle moves between the first shift and the last.
    pub regressions_unadapted: Vec<(usize, Vec<&'static str>)>,
    /// Samples whose offsets settled over the last five shifts (each offset's range there
    /// within one step size, or its steps shrinking).
    pub settled: usize,
    /// The samples not settled; of them, those whose every offset not settled stepped one way
    /// only over the last five shifts: an approach still under way, no limit cycle (the
    /// convergence target's parenthesis), which a longer sequence settles or not.
    pub unsettled: Vec<usize>,
    /// Of [`Summary::unsettled`], those approaching one way ([`approaching`]).
    pub approaching: Vec<usize>,
    /// Samples an offset of which alternates: its steps over the last ten shifts reversed
    /// direction [`REVERSALS`] times or more — a limit cycle (two rules taking turns) or a
    /// walk on the readings' noise, either of which the settled check passes when it stays
    /// within one step size.
    pub alternating: Vec<usize>,
    /// Learned offsets at the last shift: smallest and largest over the samples, of the
    /// upshift's fill time (its oil band), its on-coming's kiss point and gain.
    pub fill_time_ms: (f32, f32),
    pub kiss_bar: (f32, f32),
    pub gain_pct: (f32, f32),
    /// Its off-going's release offset (0..0 on D1D2, which has none).
    pub release_bar: (f32, f32),
}

/// The offsets a sequence's upshift moves: fill time in the shift's band, its on-coming's kiss
/// point, its own gain on it and its off-going's release offset in the shift's band, as its
/// shifts run on them (the cells interpolated at the shift's throttle); `None` for a cycle whose
/// shift the monitor did not see (a drive that did not reach it: no band to read the fill time
/// in).
fn offsets(u: Upshift, c: &Cycle) -> Option<[f32; OFFSETS]> {
    let e = u.on_coming();
    let band = c.step?.band;
    let l = c.learned.mixed(c.share);
    Some([
        u.pick(&l.fill_time_ms).get(band).copied().unwrap_or(0.0),
        *e.pick(&l.kiss_bar),
        *u.pick(&l.gain_pct),
        u.pick(&l.release_bar).get(band).copied().unwrap_or(0.0),
    ])
}

/// How many offsets [`offsets`] reads.
const OFFSETS: usize = 4;

/// Whether every offset settled over the last five cycles.
pub fn settled(u: Upshift, s: &Sequence, cal: &Calibration) -> bool {
    settling(u, s, cal).iter().all(|q| q.settled)
}

/// Not [`settled`], and every offset that did not settle stepped one way only over the last
/// five cycles (steps of no more than 1e-6 skipped).
pub fn approaching(u: Upshift, s: &Sequence, cal: &Calibration) -> bool {
    let q = settling(u, s, cal);
    !q.iter().all(|q| q.settled) && q.iter().all(|q| q.settled || q.one_way)
}

/// One offset over the last five cycles: settled, and whether its steps went one way only.
#[derive(Clone, Copy, Debug)]
struct Settling {
    settled: bool,
    one_way: bool,
}

/// [`Settling`] per offset (fill time, kiss point, gain, release); settled with fewer than six
/// cycles.
fn settling(u: Upshift, s: &Sequence, cal: &Calibration) -> [Settling; OFFSETS] {
    let n = s.cycles.len();
    if n < 6 {
        return [Settling {
            settled: true,
            one_way: true,
        }; OFFSETS];
    }
    let a = cal.adapt();
    let steps = [
        a.fill_step_ms,
        a.kiss_step_bar,
        a.gain_step_pct,
        a.kiss_step_bar,
    ];
    // Over the last six cycles, those whose shift the monitor saw (a drive that did not reach
    // the upshift reads none).
    let tail: Vec<[f32; OFFSETS]> = s.cycles[n - 6..]
        .iter()
        .filter_map(|c| offsets(u, c))
        .collect();
    core::array::from_fn(|q| {
        let v: Vec<f32> = tail.iter().map(|o| o[q]).collect();
        let (lo, hi) = v
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), x| {
                (a.min(*x), b.max(*x))
            });
        let within = hi - lo <= steps[q] + 1e-6;
        let d: Vec<f32> = v.windows(2).map(|w| w[1] - w[0]).collect();
        let shrinking = d.windows(2).all(|w| w[1].abs() <= w[0].abs() + 1e-6);
        let moved: Vec<f32> = d.iter().copied().filter(|x| x.abs() > 1e-6).collect();
        let one_way = moved.iter().all(|x| *x > 0.0) || moved.iter().all(|x| *x < 0.0);
        Settling {
            settled: within || shrinking,
            one_way,
        }
    })
}

/// Shifts over which [`alternating`] counts reversals.
const ALTERNATION_SHIFTS: usize = 10;
/// Reversals of an offset's step over them from which it alternates.
pub const REVERSALS: usize = 3;

/// How often the steps of `v` reverse direction (steps of no more than 1e-6 skipped: a shift
/// that taught nothing neither continues nor reverses a direction).
fn reversals(v: &[f32]) -> usize {
    let steps: Vec<f32> = v
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| d.abs() > 1e-6)
        .collect();
    steps.windows(2).filter(|d| d[0] * d[1] < 0.0).count()
}

/// Whether an offset's steps reversed [`REVERSALS`] times or more over the last
/// [`ALTERNATION_SHIFTS`] shifts the monitor saw.
pub fn alternating(u: Upshift, s: &Sequence) -> bool {
    let seen: Vec<[f32; OFFSETS]> = s.cycles.iter().filter_map(|c| offsets(u, c)).collect();
    let tail = &seen[seen.len().saturating_sub(ALTERNATION_SHIFTS + 1)..];
    (0..OFFSETS).any(|q| {
        let v: Vec<f32> = tail.iter().map(|o| o[q]).collect();
        reversals(&v) >= REVERSALS
    })
}

impl Summary {
    /// The samples worse at the last shift on one of Table 5's four goals they met at the
    /// first, with those goals.
    pub fn table5_regressions(&self) -> Vec<(usize, Vec<&'static str>)> {
        table5_only(&self.regressions)
    }

    /// The same against the last shift unadapted.
    pub fn table5_regressions_unadapted(&self) -> Vec<(usize, Vec<&'static str>)> {
        table5_only(&self.regressions_unadapted)
    }
}

/// The entries with a Table 5 goal, with those goals only.
fn table5_only(r: &[(usize, Vec<&'static str>)]) -> Vec<(usize, Vec<&'static str>)> {
    r.iter()
        .filter_map(|(k, g)| {
            let t5: Vec<&'static str> = g
                .iter()
                .copied()
                .filter(|n| GOAL_NAMES[..4].contains(n))
                .collect();
            (!t5.is_empty()).then_some((*k, t5))
        })
        .collect()
}

/// The goals a reference shift met and a later one does not; every goal the reference met if
/// the later one could not be judged; none if the reference could not be.
fn lost(
    reference: Option<[(&'static str, bool); 6]>,
    last: Option<[(&'static str, bool); 6]>,
) -> Vec<&'static str> {
    match (reference, last) {
        (Some(f), Some(l)) => f
            .iter()
            .zip(l.iter())
            .filter(|(a, b)| a.1 && !b.1)
            .map(|(a, _)| a.0)
            .collect(),
        (Some(f), None) => f.iter().filter(|a| a.1).map(|a| a.0).collect(),
        _ => Vec::new(),
    }
}

/// Summarises a population's sequences.
pub fn summarise(u: Upshift, seqs: &[Sequence], cal: &Calibration) -> Summary {
    let samples = seqs.len();
    let shifts = seqs.iter().map(|s| s.cycles.len()).min().unwrap_or(0);
    let n = samples.max(1) as f64;
    let share = |met: fn(&Cycle) -> bool| -> Vec<f64> {
        (0..shifts)
            .map(|k| seqs.iter().filter(|s| met(&s.cycles[k])).count() as f64 / n)
            .collect()
    };
    let all_goals = share(Cycle::all_goals);
    let table5 = share(Cycle::table5);
    let per_goal = |k: usize| -> Vec<(&'static str, f64)> {
        GOAL_NAMES
            .iter()
            .enumerate()
            .map(|(g, name)| {
                let met = seqs
                    .iter()
                    .filter(|s| {
                        s.cycles
                            .get(k)
                            .and_then(|c| c.indicators.as_ref().ok())
                            .is_some_and(|i| i.goal_list()[g].1)
                    })
                    .count();
                (*name, met as f64 / n)
            })
            .collect()
    };
    let goals = |i: Option<&Result<Indicators, String>>| {
        i.and_then(|r| r.as_ref().ok()).map(Indicators::goal_list)
    };
    let lost_by = |reference: fn(&Sequence) -> Option<&Result<Indicators, String>>| {
        seqs.iter()
            .enumerate()
            .filter_map(|(k, s)| {
                let last = goals(s.cycles.last().map(|c| &c.indicators));
                let lost = lost(goals(reference(s)), last);
                (!lost.is_empty()).then_some((k, lost))
            })
            .collect::<Vec<_>>()
    };
    let regressions = lost_by(|s| s.cycles.first().map(|c| &c.indicators));
    let regressions_unadapted = lost_by(|s| s.unadapted_last.as_ref());
    let range = |q: usize| {
        seqs.iter()
            .filter_map(|s| s.cycles.last().and_then(|c| offsets(u, c)).map(|o| o[q]))
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), x| {
                (a.min(x), b.max(x))
            })
    };
    let fix = |r: (f32, f32)| if r.0.is_finite() { r } else { (0.0, 0.0) };
    let unsettled: Vec<usize> = (0..seqs.len())
        .filter(|&k| !settled(u, &seqs[k], cal))
        .collect();
    Summary {
        samples,
        shifts,
        all_goals,
        table5,
        per_goal_first: per_goal(0),
        per_goal_last: per_goal(shifts.saturating_sub(1)),
        regressions,
        regressions_unadapted,
        settled: seqs.len() - unsettled.len(),
        unsettled,
        approaching: (0..seqs.len())
            .filter(|&k| approaching(u, &seqs[k], cal))
            .collect(),
        alternating: (0..seqs.len())
            .filter(|&k| alternating(u, &seqs[k]))
            .collect(),
        fill_time_ms: fix(range(0)),
        kiss_bar: fix(range(1)),
        gain_pct: fix(range(2)),
        release_bar: fix(range(3)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_offset_alternates_when_its_steps_reverse_three_times_whatever_their_size() {
        // D1D2's gain at 30 % before the ratio change was read (seed 1's #25): −9.69, −10.19,
        // −9.94, −10.44, −10.19, −9.88, −10.38: within one step (4 %), so settled, and
        // reversing four times.
        assert_eq!(
            reversals(&[-9.69, -10.19, -9.94, -10.44, -10.19, -9.88, -10.38]),
            4
        );
        // A walk one way, with rests, never reverses; a single return reverses once.
        assert_eq!(reversals(&[0.0, 1.0, 1.0, 2.0, 2.0, 3.5]), 0);
        assert_eq!(reversals(&[0.0, 1.0, 2.0, 2.0, 1.5, 1.5]), 1);
        // Rests between the reversals do not hide them.
        assert_eq!(reversals(&[0.0, 0.5, 0.5, 0.0, 0.0, 0.5, 0.5, 0.0]), 3);
        assert_eq!(reversals(&[]), 0);
        // Steps of a millionth or less neither continue nor reverse a direction.
        assert_eq!(reversals(&[0.0, 5.0, 4.999_999_5, 5.0]), 0);
    }

    #[test]
    fn alternation_is_read_over_the_last_ten_shifts_the_monitor_saw() {
        let u = Upshift::D1D2;
        // A cycle with D1D2's gain at `gain_pct`, seen by the monitor or not.
        let cycle = |gain_pct: f32, seen: bool| {
            let mut learned = Learned::ZERO;
            *u.pick_mut(&mut learned.cell[0].gain_pct) = gain_pct;
            Cycle {
                indicators: Err("not run".to_string()),
                observation: None,
                step: seen.then(Step::default),
                learned,
                share: 0.0,
            }
        };
        let of = |cycles: Vec<Cycle>| Sequence {
            plant: PlantVariation::default(),
            cycles,
            unadapted_last: None,
        };
        let seq = |gains: &[f32]| of(gains.iter().map(|g| cycle(*g, true)).collect());
        // Over the last eleven readings two reversals; the twelfth from the end would add a
        // third.
        let window = [
            0.0, 0.0, 0.0, 0.0, 2.0, 1.0, 2.0, 3.0, 2.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0,
        ];
        assert!(!alternating(u, &seq(&window)));
        // Back and forth all along: four reversals over them.
        assert!(alternating(u, &seq(&window[4..8].repeat(3))));
        // The shifts the monitor did not see are skipped, not read: a walk one way with unseen
        // shifts between (whose offsets read zero) does not alternate.
        let walk: Vec<Cycle> = (0..16)
            .flat_map(|k| [cycle(k as f32, true), cycle(0.0, false)])
            .collect();
        assert!(!alternating(u, &of(walk)));
        assert!(!alternating(u, &of(Vec::new())));
    }

    #[test]
    fn an_unsettled_offset_still_approaching_steps_one_way() {
        let u = Upshift::D5D6;
        let cal = Calibration::default();
        let step = cal.adapt().gain_step_pct;
        let seq = |gains: &[f32]| Sequence {
            plant: PlantVariation::default(),
            cycles: gains
                .iter()
                .map(|g| {
                    let mut learned = Learned::ZERO;
                    *u.pick_mut(&mut learned.cell[0].gain_pct) = *g;
                    Cycle {
                        indicators: Err("not run".to_string()),
                        observation: None,
                        step: Some(Step::default()),
                        learned,
                        share: 0.0,
                    }
                })
                .collect(),
            unadapted_last: None,
        };
        // Seed 1's D5D6 #51 at 30 %: its gain up 1.8 % on every other shift, 15.7 → 21.1 % over
        // the last six — beyond one step (4 %), the steps not shrinking, all one way.
        let walk = seq(&[13.9, 15.7, 15.7, 17.5, 17.5, 19.3, 19.3, 21.1]);
        assert!(!settled(u, &walk, &cal) && approaching(u, &walk, &cal));
        // A return past one step is not one way.
        let back = seq(&[0.0, 0.0, 0.0, 3.0, 6.0, 9.0, 4.0, 0.0]);
        assert!(!settled(u, &back, &cal) && !approaching(u, &back, &cal));
        // Settled is neither; too short a sequence is settled.
        let flat = seq(&[5.0, 5.0, 5.0 + step, 5.0, 5.0, 5.0 + step, 5.0]);
        assert!(settled(u, &flat, &cal) && !approaching(u, &flat, &cal));
        assert!(settled(u, &seq(&[0.0, 9.0, 18.0]), &cal));
    }

    #[test]
    fn wear_moves_friction_down_and_fill_volume_up_linearly_over_the_sequence() {
        let p = PlantVariation {
            mu_scale: Some(1.1),
            fill_volume_scale: Some(0.9),
            ..PlantVariation::default()
        };
        let w = Wear::of(0.05);
        let first = w.at(&p, 0, 11);
        let last = w.at(&p, 10, 11);
        assert_eq!(first.mu_scale, Some(1.1));
        assert!((last.mu_scale.unwrap() - 1.1 * 0.95).abs() < 1e-12);
        assert!((last.fill_volume_scale.unwrap() - 0.9 * 1.05).abs() < 1e-12);
        assert_eq!(
            Wear::NONE.at(&p, 10, 11),
            PlantVariation {
                mu_scale: Some(1.1),
                fill_volume_scale: Some(0.9),
                ..PlantVariation::default()
            }
        );
    }

    #[test]
    fn adaptation_is_judged_against_the_last_cycle_run_again_on_an_erased_region() {
        // The known answer: with adaptation off nothing is learned, so the last shift is its
        // own unadapted reference bit for bit — while wear (5 %) still moves it from the
        // first shift's indicators, which is why the first shift is no such reference.
        let p = PlantVariation {
            fill_volume_scale: Some(1.15),
            ..PlantVariation::default()
        };
        let wear = Wear::of(0.05);
        let off = calibration_map::values::parse("test", "scmwf_fac_AdptOn = 0\n").unwrap();
        let s = sequence(Upshift::D2D3, Drive::at(30.0), &off, &p, 3, wear);
        assert_eq!(s.cycles[2].learned, Learned::ZERO);
        assert_eq!(s.unadapted_last.as_ref(), Some(&s.cycles[2].indicators));
        assert_ne!(s.cycles[0].indicators, s.cycles[2].indicators);
        let sum = summarise(Upshift::D2D3, std::slice::from_ref(&s), &off);
        assert!(sum.regressions_unadapted.is_empty(), "{sum:?}");
        // Learning (a fill 15 % over the drawing is late and teaches every cycle): the
        // reference is that last cycle's shift with nothing learned, not the adapted one.
        let cal = Calibration::default();
        let on = sequence(Upshift::D2D3, Drive::at(30.0), &cal, &p, 3, wear);
        assert_ne!(on.cycles[2].learned, Learned::ZERO);
        let q = Prepared::new(
            ShiftCase {
                plant: cycle_plant(&p, wear, 2, 3),
                ..ShiftCase::new(Upshift::D2D3, 30.0)
            },
            cal,
        );
        let (log, _) = q.trace_adapted(&cal, None);
        assert_eq!(on.unadapted_last, Some(q.evaluate(&log, &cal)));
        assert_ne!(on.unadapted_last.as_ref(), Some(&on.cycles[2].indicators));
    }

    #[test]
    fn a_shift_judged_where_it_learns_is_the_learning_shift_and_teaches_nothing_itself() {
        // A unit with a fill volume 15 % over the drawing: it learns every cycle.
        let p = PlantVariation {
            fill_volume_scale: Some(1.15),
            ..PlantVariation::default()
        };
        let cal = Calibration::default();
        let run = |d: Drive| sequence(Upshift::D2D3, d, &cal, &p, 3, Wear::NONE);
        let plain = run(Drive::at(30.0));
        let same = run(Drive {
            judged_at: Some(30.0),
            ..Drive::at(30.0)
        });
        let other = run(Drive {
            judged_at: Some(50.0),
            ..Drive::at(30.0)
        });
        // Judged at 50 %, the high-load cell: the offsets learned at 30 % do not reach it, each
        // cycle's shift there is the unadapted one (its tone wheels at that cycle's angle).
        for k in 0..3 {
            let unadapted = at_50_unadapted(&cal, &cycle_plant(&p, Wear::NONE, k, 3));
            assert_eq!(plain.cycles[k].indicators, same.cycles[k].indicators, "{k}");
            assert_eq!(other.cycles[k].indicators, unadapted, "{k}");
            // Judged elsewhere: other indicators, the same offsets (the judging shift writes
            // nothing back).
            assert_ne!(
                plain.cycles[k].indicators, other.cycles[k].indicators,
                "{k}"
            );
            assert_eq!(plain.cycles[k].learned, other.cycles[k].learned, "{k}");
        }
        assert_ne!(plain.cycles[2].learned, Learned::ZERO);
        // Judged elsewhere, the reference is the last cycle's judging shift unadapted.
        assert_eq!(
            other.unadapted_last,
            Some(at_50_unadapted(&cal, &cycle_plant(&p, Wear::NONE, 2, 3)))
        );
    }

    #[test]
    fn a_whole_drive_is_judged_against_the_last_drive_with_nothing_learned_in_it() {
        // Adaptation off: the reference drive is the last drive, every upshift's indicators
        // bit for bit. On, a unit whose fills are late learns from the first drive on, and the
        // reference is still that unlearned last drive — not one whose earlier upshifts teach
        // its later ones through the elements they share.
        let p = PlantVariation {
            fill_volume_scale: Some(1.15),
            ..PlantVariation::default()
        };
        let off = calibration_map::values::parse("test", "scmwf_fac_AdptOn = 0\n").unwrap();
        let unlearned = drive_sequences(&off, &p, 30.0, 2, Wear::NONE);
        for s in &unlearned {
            assert_eq!(s.unadapted_last.as_ref(), Some(&s.cycles[1].indicators));
        }
        let cal = Calibration::default();
        let on = drive_sequences(&cal, &p, 30.0, 2, Wear::NONE);
        assert_ne!(on[4].cycles[1].learned, Learned::ZERO);
        for (s, u) in on.iter().zip(&unlearned) {
            assert_eq!(s.unadapted_last.as_ref(), Some(&u.cycles[1].indicators));
        }
        assert!(on
            .iter()
            .any(|s| s.unadapted_last.as_ref() != Some(&s.cycles[1].indicators)));
    }

    /// D2D3 at 50 % on erased adaptation memory.
    fn at_50_unadapted(cal: &Calibration, p: &PlantVariation) -> Result<Indicators, String> {
        let prepared = Prepared::new(
            ShiftCase {
                plant: p.clone(),
                ..ShiftCase::new(Upshift::D2D3, 50.0)
            },
            *cal,
        );
        let (log, _) = prepared.trace_adapted(cal, None);
        prepared.evaluate(&log, cal)
    }

    #[test]
    fn d1d2_at_15_and_at_30_percent_learn_each_in_a_cell_of_its_own() {
        // D1D2's gain learned at 15 % is not the one 30 % needs (its population's median at
        // shift 20: -2 against +4 %). With the light-load cell, a unit driven at both throttles
        // shifts at each exactly as one driven at that throttle alone. Seed 3's #25 (spring
        // weak, μ high): sharing one cell, its 30 % lock-up went past Δω_Turb-SP's goal.
        let p = &crate::search::robust::variations(64, 3)[25];
        let cal = Calibration::default();
        let run = |d: Drive| sequence(Upshift::D1D2, d, &cal, p, 6, Wear::NONE);
        for (main, other) in [(30.0, 15.0), (15.0, 30.0)] {
            let alone = run(Drive::at(main));
            let mixed = run(Drive {
                also_at: Some(other),
                ..Drive::at(main)
            });
            for k in 0..6 {
                assert_eq!(
                    alone.cycles[k].indicators, mixed.cycles[k].indicators,
                    "{main} % beside {other} %, shift {k}"
                );
            }
            let cell = |thr: f64| firmware::adaptation::load(cal.adapt(), thr as f32);
            assert_ne!(cell(main), cell(other));
            assert_ne!(
                mixed.cycles[5].learned.at(cell(other)),
                &firmware::adaptation::Cell::ZERO
            );
        }
    }

    #[test]
    fn what_a_unit_learns_at_one_load_leaves_its_shifts_at_the_other_as_they_were() {
        // D3D4 learns in both load cells; a unit of low friction and a strong spring learns in
        // every cycle at both loads.
        let p = PlantVariation {
            mu_scale: Some(0.85),
            spring_offset_bar: Some(0.15),
            fill_volume_scale: Some(1.1),
            ..PlantVariation::default()
        };
        let cal = Calibration::default();
        let run = |d: Drive| sequence(Upshift::D3D4, d, &cal, &p, 4, Wear::NONE);
        for (main, other) in [(30.0, 50.0), (50.0, 30.0)] {
            let alone = run(Drive::at(main));
            let mixed = run(Drive {
                also_at: Some(other),
                ..Drive::at(main)
            });
            let load = |s: &Sequence| s.cycles[3].step.unwrap().load;
            assert_ne!(
                load(&alone),
                firmware::adaptation::load(cal.adapt(), other as f32)
            );
            for k in 0..4 {
                assert_eq!(
                    alone.cycles[k].indicators, mixed.cycles[k].indicators,
                    "{main} {k}"
                );
            }
            // The other load learned in its own cell.
            let l = mixed.cycles[3].learned;
            assert_ne!(l.cell[1], firmware::adaptation::Cell::ZERO, "{main}");
            assert_ne!(l.cell[2], firmware::adaptation::Cell::ZERO, "{main}");
            assert_eq!(alone.cycles[3].learned.at(load(&alone)), l.at(load(&alone)));
        }
    }
}
