//! Calibration search on our plant: the tendencies the paper reports, the joint optimum, the
//! loop to a flashable image, determinism across thread counts.
use calibration_map::{values, Calibration, Upshift};
use host_sim::batch::ShiftCase;
use host_sim::search::campaign::Campaign;
use host_sim::search::optimize::{optimize, Aggregate};
use host_sim::search::robust::{summarise, variations};
use host_sim::search::sweep::{sweep, Sweep};
use host_sim::search::{apply, knob, values_file};

fn campaign(base: Calibration, threads: usize) -> Campaign {
    Campaign::new(
        "test",
        vec![ShiftCase::new(Upshift::D2D3, 30.0)],
        base,
        threads,
        false,
    )
    .unwrap()
}

fn with(base: &Calibration, pairs: &[(&str, f32)]) -> Calibration {
    let v: Vec<_> = pairs
        .iter()
        .map(|(n, x)| (knob(Upshift::D2D3, n).unwrap().param, *x))
        .collect();
    apply(base, &v).unwrap()
}

fn run_sweep(base: Calibration, short: &str, from: f32, to: f32, step: f32) -> Sweep {
    let c = campaign(base, 0);
    let k = knob(Upshift::D2D3, short).unwrap();
    sweep(&c, 0, &base, &k, from, to, step)
}

fn og(s: &Sweep, value: f32) -> f64 {
    let p = s
        .points
        .iter()
        .min_by(|a, b| (a.value - value).abs().total_cmp(&(b.value - value).abs()))
        .unwrap();
    p.indicators.unwrap().turbine_og_rpm
}

#[test]
fn too_much_fill_ties_up_and_too_little_flares() {
    // Overfill: the highest fast fill at the longest fast-fill time of Table 6 strokes the
    // piston early; the on-coming's drag overloads the off-going at its holding pressure, which
    // slips backward: the turbine drops below the old gear's speed.
    let s = run_sweep(
        with(&Calibration::DEFAULT, &[("FT", 250.0)]),
        "FP",
        1.8,
        3.0,
        0.2,
    );
    assert!(og(&s, 3.0) < -30.0, "FP 3.0 at FT 250: {}", og(&s, 3.0));
    assert!(og(&s, 2.4).abs() < 30.0);
    let out: Vec<f64> = s
        .points
        .iter()
        .map(|p| p.indicators.unwrap().output_pp_rpm)
        .collect();
    assert!(
        out.last().unwrap() > &(out[0] + 20.0),
        "overfill shakes the output: {out:?}"
    );
    // Underfill: a short fast fill at low pressure with a short kiss limit leaves the piston
    // short of the kiss point when the off-going lets go: the turbine flares.
    let short_kiss = with(&Calibration::DEFAULT, &[("KT", 100.0), ("FT", 160.0)]);
    let s = run_sweep(short_kiss, "FP", 1.8, 3.0, 0.2);
    assert!(
        og(&s, 1.8) > 30.0,
        "FP 1.8 at FT 160, KT 100: {}",
        og(&s, 1.8)
    );
    assert!(og(&s, 2.6).abs() < 30.0);
}

/// With the kiss stage cut to 100 ms (the optimiser's own choice is ≈ 100 ms) nothing makes up
/// for a wrong fast fill, and one FP sweep at FT 200 ms narrows FP from both sides, as the
/// paper's sweeps do: too little strokes the piston short and the turbine flares as the
/// off-going lets go; too much strokes it early, the on-coming's drag sets the driveline
/// swinging, and the off-going, held for the steady torque, slips on the swing.
#[test]
fn with_a_short_kiss_stage_one_fp_sweep_is_bounded_on_both_sides() {
    let base = with(&Calibration::DEFAULT, &[("KT", 100.0), ("FT", 200.0)]);
    let s = run_sweep(base, "FP", 1.8, 3.0, 0.2);
    assert!(og(&s, 1.8) > 30.0, "underfill at 1.8 bar: {}", og(&s, 1.8));
    assert!(
        og(&s, 3.0).abs() > 30.0,
        "overfill at 3.0 bar: {}",
        og(&s, 3.0)
    );
    assert!(og(&s, 2.4).abs() < 30.0, "2.4 bar: {}", og(&s, 2.4));
    let r = s.refined.expect("a refined interval");
    assert!(r[0] > 1.8 && r[1] < 3.0, "narrowed from both ends: {r:?}");
}

#[test]
fn a_kiss_pressure_below_the_return_spring_flares_one_above_it_matters_little() {
    let s = run_sweep(Calibration::DEFAULT, "KP", 0.8, 2.0, 0.2);
    assert!(
        og(&s, 0.8) > og(&s, 1.0) && og(&s, 1.0) > og(&s, 1.2) && og(&s, 1.2) > 30.0,
        "flare grows as KP falls"
    );
    let above: Vec<f64> = s
        .points
        .iter()
        .filter(|p| p.value >= 1.3)
        .map(|p| p.indicators.unwrap().output_pp_rpm)
        .collect();
    let (lo, hi) = above
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(*x), b.max(*x)));
    assert!(
        hi - lo < 0.25 * hi,
        "KP above the spring: output p-p {lo:.1}..{hi:.1}"
    );
    assert!(s.points.iter().filter(|p| p.value >= 1.3).all(|p| p
        .indicators
        .unwrap()
        .turbine_og_rpm
        .abs()
        < 30.0));
    assert_eq!(s.refined.map(|r| r[1]), Some(2.0));
    assert!(
        s.refined.unwrap()[0] > 1.2 && s.refined.unwrap()[0] <= 1.3,
        "{:?}",
        s.refined
    );
}

#[test]
fn a_too_steep_off_going_ramp_flares_and_shakes_the_output() {
    let s = run_sweep(Calibration::DEFAULT, "DP5", 0.005, 0.05, 0.005);
    let out: Vec<f64> = s
        .points
        .iter()
        .map(|p| p.indicators.unwrap().output_pp_rpm)
        .collect();
    assert!(out.last().unwrap() > &(out[0] * 1.3), "{out:?}");
    // Within Table 6's interval the on-coming keeps up; at five times its upper end the
    // off-going lets go before the on-coming's pressure has followed, and the turbine flares.
    for v in [0.005, 0.0075, 0.01] {
        assert!(og(&s, v).abs() < 30.0, "DP5 {v}: {}", og(&s, v));
    }
    assert!(og(&s, 0.05) > 30.0, "DP5 0.05: {}", og(&s, 0.05));
    let flares: Vec<f64> = s
        .points
        .iter()
        .map(|p| p.indicators.unwrap().turbine_og_rpm)
        .collect();
    assert!(
        flares.windows(2).all(|w| w[1] >= w[0] - 0.5),
        "the flare grows with the ramp: {flares:?}"
    );
}

#[test]
fn the_joint_optimum_improves_on_the_defaults_and_closes_the_loop_to_an_image() {
    let base = Calibration::DEFAULT;
    let c = campaign(base, 0);
    let defaults = c
        .run_case(0, &base, &[vec![]])
        .remove(0)
        .indicators
        .unwrap();
    let o = optimize(&c, &base, Upshift::D2D3, 160, 1, Aggregate::Mean).unwrap();
    let best = o.best.per_case[0].indicators.clone().unwrap();
    let g = best.goals();
    assert!(
        g.turbine_og_rpm && g.t_sp_ms && g.turbine_sp_rpm && !best.timed_out,
        "{best:?}"
    );
    assert!(
        best.output_pp_rpm < defaults.output_pp_rpm,
        "{} vs defaults {}",
        best.output_pp_rpm,
        defaults.output_pp_rpm
    );
    assert!(o.sensitivity.is_some() || o.design.len() < 60);
    // The values file parses with the same validation `cargo xtask calib hex` applies and
    // reproduces the optimum exactly.
    let text = values_file(&o.calibration, "test");
    let back = values::parse("opt.toml", &text).unwrap();
    assert_eq!(back, o.calibration);
    let region = calibration_map::encode_region(&back);
    assert_eq!(calibration_map::validate_region(&region), Ok(o.calibration));
}

#[test]
fn the_same_seed_gives_the_same_optimum_on_one_and_two_threads() {
    let base = Calibration::DEFAULT;
    let a = optimize(
        &campaign(base, 1),
        &base,
        Upshift::D2D3,
        60,
        7,
        Aggregate::Mean,
    )
    .unwrap();
    let b = optimize(
        &campaign(base, 2),
        &base,
        Upshift::D2D3,
        60,
        7,
        Aggregate::Mean,
    )
    .unwrap();
    assert_eq!(a.best.value.to_bits(), b.best.value.to_bits());
    assert_eq!(a.calibration, b.calibration);
    assert_eq!(a.evaluations, b.evaluations);
}

#[test]
fn every_other_upshift_optimises_to_its_attainable_goals() {
    let base = Calibration::DEFAULT;
    for u in [Upshift::D1D2, Upshift::D3D4, Upshift::D4D5, Upshift::D5D6] {
        let c = Campaign::new("t", vec![ShiftCase::new(u, 30.0)], base, 0, false).unwrap();
        let o = optimize(&c, &base, u, 60, 1, Aggregate::Mean).unwrap();
        let i = o.best.per_case[0].indicators.clone().unwrap();
        let g = i.goals();
        assert!(
            g.turbine_og_rpm && g.t_sp_ms && g.turbine_sp_rpm && !i.timed_out,
            "{u:?}: {i:?}"
        );
    }
}

#[test]
fn robustness_is_summarised_over_plant_samples() {
    let base = Calibration::DEFAULT;
    let cases: Vec<ShiftCase> = variations(6, 1)
        .into_iter()
        .map(|v| ShiftCase {
            plant: v,
            ..ShiftCase::new(Upshift::D2D3, 30.0)
        })
        .collect();
    let c = Campaign::new("t", cases, base, 0, false).unwrap();
    let r: Vec<_> = c
        .run_all_cases(&base, &[vec![]])
        .remove(0)
        .into_iter()
        .map(|x| x.indicators)
        .collect();
    let s = summarise(&r);
    assert_eq!(s.samples, 6);
    assert_eq!(s.failed_runs, 0);
    let w = s.worst.unwrap();
    for i in r.iter().map(|x| x.as_ref().unwrap()) {
        assert!(
            w.output_pp_rpm >= i.output_pp_rpm && w.turbine_sp_rpm.abs() >= i.turbine_sp_rpm.abs()
        );
    }
    assert!(s.per_goal.iter().all(|(_, f)| (0.0..=1.0).contains(f)));
}

#[test]
fn a_negative_speed_phase_ramp_lowers_jerk_and_output_jitter() {
    let s = run_sweep(Calibration::DEFAULT, "DP8", -0.002, 0.002, 0.0005);
    let first = s.points.first().unwrap().indicators.unwrap();
    let last = s.points.last().unwrap().indicators.unwrap();
    assert!(
        first.jerk_m_s3 < last.jerk_m_s3,
        "jerk {} at -2e-3 vs {} at +2e-3",
        first.jerk_m_s3,
        last.jerk_m_s3
    );
    assert!(first.output_pp_rpm < last.output_pp_rpm);
    assert!(
        first.t_sp_ms > last.t_sp_ms,
        "a negative ramp lengthens the speed phase"
    );
}
