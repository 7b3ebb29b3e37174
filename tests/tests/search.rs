//! Calibration search on our plant: the tendencies the paper reports, the joint optimum, the
//! loop to a flashable image, determinism across thread counts.
use calibration_map::{values, Calibration, Upshift};
use host_sim::batch::ShiftCase;
use host_sim::search::campaign::Campaign;
use host_sim::search::optimize::{optimize, Aggregate};
use host_sim::search::robust::{summarise, variations};
use host_sim::search::sweep::{sweep, Sweep};
use host_sim::search::{knob, values_file};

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

fn run_sweep(base: Calibration, short: &str, from: f32, to: f32, step: f32) -> Sweep {
    let c = campaign(base, 0);
    let k = knob(Upshift::D2D3, short).unwrap();
    sweep(&c, 0, &base, &k, from, to, step)
}

/// The paper's final D2D3 calibration (§6), as printed: the base of the paper's own sweeps.
fn papers_final() -> Calibration {
    values::parse(
        "paper",
        "scmwf_bar_D2D3FillOC1FP = 2.3\nscmwf_ms_D2D3FillOC1FT = 200\nscmwf_bar_D2D3FillOC1KP = 1.3\n\
         scmwf_ms_D2D3FillOC1KT = 300\nscmwf_bardt_D2D3TPOG1P1Ramp = 0.0075\n\
         scmwf_bardt_D2D3SPOC1Ramp = -0.00125\nscmwf_ms_D2D3SPOC1HoldTm = 250\n",
    )
    .unwrap()
}

fn point(s: &Sweep, value: f32) -> host_sim::evaluate::Indicators {
    s.points
        .iter()
        .min_by(|a, b| (a.value - value).abs().total_cmp(&(b.value - value).abs()))
        .unwrap()
        .indicators
        .unwrap()
}

/// The paper's method on our unit (§5, Fig. 9): FP at 0.2 bar and FT at 10 ms over Table 6's box
/// around the paper's final calibration. Too much fill strokes the piston while the fast-fill
/// pressure is still on: the on-coming drags against the off-going and the car's speed — and
/// the turbine, locked to it — falls: a tie-up beyond 30 rpm. Too little leaves the piston
/// short of its kiss point when the torque phase begins (KP 1.3 bar is below this unit's
/// C3 spring, so the kiss stage cannot finish the stroke). Both sweeps narrow the box from both
/// sides. (That the FT interval lands on the paper's is by construction: C3's stroke is
/// identified from it, docs/plant.md; the two sides are not.)
#[test]
fn fp_and_ft_sweeps_narrow_the_box_from_both_sides_as_the_papers_do() {
    let base = papers_final();
    for (short, lo, hi, step) in [("FP", 1.8f32, 3.0f32, 0.2f32), ("FT", 160.0, 250.0, 10.0)] {
        let s = run_sweep(base, short, lo, hi, step);
        let (low, high) = (point(&s, lo), point(&s, hi));
        assert!(
            high.turbine_og_rpm < -30.0 && high.fill_late_ms == 0.0,
            "{short} {hi}: overfill ties up: {high:?}"
        );
        assert!(
            high.fill_dip_m_s2 > 0.3,
            "{short} {hi}: the car feels the drag: {} m/s²",
            high.fill_dip_m_s2
        );
        assert!(
            low.fill_late_ms > 50.0 || low.turbine_og_rpm > 30.0,
            "{short} {lo}: underfill: {low:?}"
        );
        let r = s.refined.expect("a refined interval");
        assert!(
            r[0] > lo && r[1] < hi,
            "{short}: {r:?} strictly inside [{lo}, {hi}]"
        );
        // The tie-up grows with the overfill, monotonically past the interval.
        let past: Vec<f64> = s
            .points
            .iter()
            .filter(|p| p.value > r[1])
            .map(|p| p.indicators.unwrap().turbine_og_rpm)
            .collect();
        assert!(
            past.windows(2).all(|w| w[1] <= w[0] + 0.5),
            "{short}: {past:?}"
        );
    }
}

/// A kiss pressure below the return spring lets the piston back off during the kiss stage: the
/// off-going lets go with nothing to take over, and the turbine flares — more, the lower KP.
/// Above the spring the kiss stage clamps the plates and drags, so the interval closes above
/// as well.
#[test]
fn a_kiss_pressure_below_the_spring_flares_and_one_far_above_it_drags() {
    let s = run_sweep(papers_final(), "KP", 0.8, 2.0, 0.2);
    let (a, b) = (point(&s, 0.8), point(&s, 1.0));
    assert!(
        a.turbine_og_rpm > b.turbine_og_rpm && b.turbine_og_rpm > 30.0,
        "flare grows as KP falls: {} {}",
        a.turbine_og_rpm,
        b.turbine_og_rpm
    );
    assert!(a.fill_late_ms > 0.0 && b.fill_late_ms > 0.0);
    let top = point(&s, 2.0);
    assert!(
        top.turbine_og_rpm < -30.0 && top.fill_dip_m_s2 > 0.5,
        "{top:?}"
    );
    let r = s.refined.expect("a refined interval");
    assert!(
        r[0] > 1.2 && r[0] < 1.4 && r[1] > 1.4 && r[1] < 2.0,
        "{r:?}"
    );
}

/// Ramp 2 steeper than the on-coming's take-over lets the off-going go before the on-coming
/// has the torque: the output shaft shakes beyond Table 5's 10 rpm over the torque phase.
#[test]
fn a_too_steep_off_going_ramp_shakes_the_output() {
    let s = run_sweep(Calibration::DEFAULT, "DP5", 0.005, 0.05, 0.005);
    let r = s.refined.expect("a refined interval");
    assert!(r[0] == 0.005 && r[1] < 0.05, "{r:?}");
    for p in s.points.iter().filter(|p| p.value > r[1] + 1e-6) {
        let i = p.indicators.unwrap();
        assert!(
            i.output_pp_rpm > 10.0 || i.turbine_og_rpm > 30.0,
            "DP5 {}: {i:?}",
            p.value
        );
    }
    let out: Vec<f64> = s
        .points
        .iter()
        .map(|p| p.indicators.unwrap().output_pp_rpm)
        .collect();
    assert!(out.last().unwrap() > &(3.0 * out[0]), "{out:?}");
}

#[test]
fn the_joint_optimum_improves_on_the_defaults_and_closes_the_loop_to_an_image() {
    let base = Calibration::DEFAULT;
    let c = campaign(base, 0);
    let defaults = c.run_case(0, &base, &[vec![]]).remove(0);
    let o = optimize(&c, &base, Upshift::D2D3, 160, 1, Aggregate::Mean).unwrap();
    let best = o.best.per_case[0].indicators.clone().unwrap();
    assert!(best.all_goals(), "{best:?}");
    assert!(
        o.best.value < defaults.objective.value,
        "{} vs defaults {}",
        o.best.value,
        defaults.objective.value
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

/// `optimize --all`, as a calibration engineer runs it: one set per upshift, judged at 15, 30
/// and 50 % throttle. D2D3 to D5D6 meet every goal at all three within Table 6's box. D1D2's
/// speed phase takes the turbine 1 500–2 000 rpm down while the open converter pours the
/// engine's inertia into it; with a box that lets its ramp ease the lock-up further (DP8 down
/// to −0.01 bar/ms) and plans its speed phase (SPOC1TrgTm up to 250 ms) it meets every goal at
/// 15 and 30 %. At 50 % the lock-up's swing about the car's speed stays beyond 250 rpm within
/// t_sp ≤ 250 ms (docs/search.md has the measurement); everything else holds there.
#[test]
fn every_upshift_optimises_to_every_goal_at_15_30_and_50_percent_but_d1d2_at_50() {
    use host_sim::search::optimize::optimize_in;
    use host_sim::search::{parse_box, search_box};
    let base = Calibration::DEFAULT;
    let d1d2_box = parse_box(
        "box",
        "scmwf_bardt_D1D2SPOC1Ramp = [-0.01, 0.002]\nscmwf_ms_D1D2SPOC1TrgTm = [150, 250]\n",
    )
    .unwrap();
    for u in Upshift::ALL {
        let cases = [15.0, 30.0, 50.0]
            .iter()
            .map(|t| ShiftCase::new(u, *t))
            .collect();
        let c = Campaign::new("t", cases, base, 0, false).unwrap();
        let knobs = search_box(u, &d1d2_box).unwrap();
        let o = optimize_in(&c, &base, &knobs, 400, 1, Aggregate::Mean).unwrap();
        for (r, th) in o.best.per_case.iter().zip([15, 30, 50]) {
            let i = r.indicators.clone().unwrap();
            if u != Upshift::D1D2 || th < 50 {
                assert!(i.all_goals(), "{u:?} at {th} %: {i:?}");
            } else {
                let g = i.goals();
                assert!(
                    g.t_sp_ms && g.output_pp_rpm && g.fill_complete && !i.timed_out,
                    "{u:?} at {th} %: {i:?}"
                );
                assert!(i.turbine_sp_rpm < -250.0, "{u:?} at {th} %: {i:?}");
            }
        }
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
    // Each share is the count of samples meeting that goal, counted here from the indicators
    // against Table 5's limits written out (30, 10, 250 rpm; 250 ms), over the six samples.
    let ok: Vec<_> = r.iter().map(|x| x.as_ref().unwrap()).collect();
    let count = |f: &dyn Fn(&host_sim::evaluate::Indicators) -> bool| {
        ok.iter().filter(|i| f(i)).count() as f64 / 6.0
    };
    let want = [
        ("turbine_og_rpm", count(&|i| i.turbine_og_rpm.abs() < 30.0)),
        ("output_pp_rpm", count(&|i| i.output_pp_rpm.abs() < 10.0)),
        ("turbine_sp_rpm", count(&|i| i.turbine_sp_rpm.abs() < 250.0)),
        ("t_sp_ms", count(&|i| i.t_sp_ms <= 250.0)),
        ("fill_complete", count(&|i| i.fill_late_ms <= 10.0)),
        ("no_timeout", count(&|i| !i.timed_out)),
    ];
    assert_eq!(s.per_goal.to_vec(), want.to_vec());
    assert_eq!(s.all_goals, count(&|i| i.all_goals()));
}

/// The batch engine's claim, "exact": a run from the cloned settled state gives the very
/// indicators a whole fresh run of the same scenario gives, bit for bit.
#[test]
fn a_batch_run_from_the_settled_state_equals_a_fresh_run() {
    use host_sim::batch::Prepared;
    let base = Calibration::DEFAULT;
    let case = ShiftCase::new(Upshift::D2D3, 30.0);
    let prepared = Prepared::new(case, base);
    let mut cal = base;
    let [_, d2d3, ..] = &mut cal.upshift;
    d2d3.fill_fast_pressure_bar = [2.3; 2];
    let batch = prepared.run(&cal).unwrap();
    let (_, fresh) = host_sim::cli::run_shift(Upshift::D2D3, 30.0, cal, 1).unwrap();
    assert_eq!(format!("{batch:?}"), format!("{fresh:?}"));
    // And a second run from the same clone is not disturbed by the first.
    assert_eq!(
        format!("{:?}", prepared.run(&cal).unwrap()),
        format!("{fresh:?}")
    );
}

/// DP8 acts (paper Fig. 13): a negative speed-phase ramp eases the on-coming toward
/// synchronism — less jerk and less swing at the lock-up, a longer speed phase; positive, the
/// reverse. The closed loop's trim (SPTrimLim) only makes up for the controller's model errors.
#[test]
fn a_negative_speed_phase_ramp_lowers_jerk_and_the_lock_up_swing_and_lengthens_the_phase() {
    let s = run_sweep(papers_final(), "DP8", -0.002, 0.002, 0.0005);
    let i: Vec<_> = s.points.iter().map(|p| p.indicators.unwrap()).collect();
    let (first, last) = (i[0], i[i.len() - 1]);
    assert!(
        first.jerk_m_s3 < last.jerk_m_s3 - 1.0,
        "jerk {} at -2e-3 vs {} at +2e-3",
        first.jerk_m_s3,
        last.jerk_m_s3
    );
    assert!(first.turbine_sp_rpm.abs() < last.turbine_sp_rpm.abs());
    assert!(
        first.t_sp_ms > last.t_sp_ms + 15.0,
        "a negative ramp lengthens the speed phase: {} vs {}",
        first.t_sp_ms,
        last.t_sp_ms
    );
    // Monotone over the whole of Table 6's interval: the ramp is not cancelled by the loop.
    assert!(i.windows(2).all(|w| w[1].t_sp_ms <= w[0].t_sp_ms + 1.0));
    assert!(i
        .windows(2)
        .all(|w| w[1].jerk_m_s3 >= w[0].jerk_m_s3 - 0.05));
}
