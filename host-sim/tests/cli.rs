//! `host-sim` as a new user runs it: the main job on defaults, machine-readable output, and
//! clear refusals of bad input that leave no partial files.
mod common;

use std::fs;
use std::path::{Path, PathBuf};

use common::{err, host_sim, ok_line, scratch};

#[test]
fn the_main_job_prints_every_indicator_and_writes_its_plot_and_trace() {
    let d = scratch("main");
    let o = host_sim(
        &[
            "shift",
            "D2D3",
            "--throttle",
            "30",
            "--plot",
            "p.svg",
            "--csv",
            "t.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", err(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    for name in [
        "t_delay",
        "t_sp",
        "dw_Turb-OG",
        "dw_out",
        "dw_Turb-SP",
        "jerk",
        "W_f",
    ] {
        assert!(out.contains(name), "{name} missing:\n{out}");
    }
    let svg = fs::read_to_string(d.join("p.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("turbine"));
    let csv = fs::read_to_string(d.join("t.csv")).unwrap();
    assert!(csv.lines().count() > 2000 && csv.starts_with("t_s,"));
}

#[test]
fn json_has_the_named_keys_and_goal_verdicts() {
    let d = scratch("json");
    let o = host_sim(&["shift", "D2D3", "--throttle", "30", "--json"], &d);
    assert!(o.status.success(), "{}", err(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in host_sim::evaluate::NAMES {
        assert!(v[k].is_f64(), "{k}: {v}");
    }
    for k in [
        "t_sp_ms",
        "turbine_og_rpm",
        "output_pp_rpm",
        "turbine_sp_rpm",
        "fill_complete",
    ] {
        assert!(v["goals"][k].is_boolean(), "goals.{k}: {v}");
    }
    for k in [
        "turbine_og_trend_rpm",
        "fill_late_ms",
        "output_pp_shift_rpm",
        "output_rigid_pp_rpm",
        "output_windup_pp_rpm",
        "torque_phase_ms",
    ] {
        assert!(v[k].is_f64(), "{k}: {v}");
    }
    // The old torque-phase key is gone: it is output_pp_rpm now.
    assert!(v.get("output_pp_torque_phase_rpm").is_none(), "{v}");
    assert_eq!(v["all_goals"], true, "{v}");
}

#[test]
fn converge_shows_every_indicator_at_four_steps_and_each_within_its_tolerance() {
    let d = scratch("converge");
    let o = host_sim(&["converge", "D2D3", "--throttle", "30"], &d);
    assert!(o.status.success(), "{}", err(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    for k in host_sim::evaluate::NAMES {
        let line = out
            .lines()
            .find(|l| l.starts_with(k))
            .unwrap_or_else(|| panic!("{k} missing:\n{out}"));
        assert!(line.ends_with(" ok"), "{line}");
    }
    assert!(out.contains("0.1 ms") && out.contains("0.25 ms"), "{out}");
    let o = host_sim(&["converge", "D2D3", "--json"], &d);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v.as_array().map(Vec::len), Some(4));
}

#[test]
fn gears_json_lists_every_gear_with_both_ratios() {
    let d = scratch("gears");
    let o = host_sim(&["gears", "--json"], &d);
    assert!(o.status.success(), "{}", err(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let gears: Vec<&str> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["gear"].as_str().unwrap())
        .collect();
    assert_eq!(gears, ["R", "N", "D1", "D2", "D3", "D4", "D5", "D6"]);
    for g in v.as_array().unwrap() {
        if g["gear"] == "N" {
            assert!(g["ratio_kinematic"].is_null() && g["elements"].as_array().unwrap().is_empty());
            continue;
        }
        let (k, s) = (
            g["ratio_kinematic"].as_f64().unwrap(),
            g["ratio_simulated"].as_f64().unwrap(),
        );
        assert!((k - s).abs() < 1e-6, "{g}");
    }
}

#[test]
fn bad_input_is_refused_with_a_reason_and_nothing_written() {
    let d = scratch("bad");
    fs::write(d.join("bad.toml"), "scmwf_bar_D2D3FillOC1FP = 99\n").unwrap();
    fs::write(d.join("broken.toml"), "name = \n").unwrap();
    let cases: [(&[&str], &str); 6] = [
        (
            &["shift", "D2D4", "--plot", "x.svg"],
            "unknown shift \"D2D4\": expected one of D1D2, D2D3, D3D4, D4D5, D5D6",
        ),
        (
            &["shift", "D2D3", "--throttle", "150", "--plot", "x.svg"],
            "--throttle 150: must be a number within 0..=100 %",
        ),
        (
            &["shift", "D2D3", "--throttle", "NaN", "--plot", "x.svg"],
            "--throttle NaN",
        ),
        (
            &["shift", "D2D3", "--values", "bad.toml", "--plot", "x.svg"],
            "bad.toml:1: scmwf_bar_D2D3FillOC1FP = 99: outside the allowed range [1, 5] bar",
        ),
        (&["run", "broken.toml", "--csv", "x.csv"], "broken.toml"),
        (&["run", "missing.toml"], "missing.toml"),
    ];
    for (args, want) in cases {
        let o = host_sim(args, &d);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err(&o).contains(want), "{args:?}: {}", err(&o));
    }
    assert!(
        !d.join("x.svg").exists() && !d.join("x.csv").exists(),
        "partial output written"
    );
}

#[test]
fn ahp_prints_every_method_and_refuses_a_non_reciprocal_matrix() {
    let d = scratch("ahp");
    fs::write(d.join("t4.toml"), "matrix = [[1, 1, 3, 5], [1, 1, 3, 5], [0.3333333, 0.3333333, 1, 1], [0.2, 0.2, 1, 1]]\nlabels = [\"B6\", \"B7\", \"B8\", \"B9\"]\n").unwrap();
    let o = host_sim(&["ahp", "--matrix", "t4.toml", "--json"], &d);
    assert!(o.status.success(), "{}", err(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let methods: Vec<&str> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["method"].as_str().unwrap())
        .collect();
    assert_eq!(methods, ["eigen", "geometric", "arithmetic", "row_sum"]);
    let rs = &v[3];
    assert!((rs["weights"][0].as_f64().unwrap() - 0.3989).abs() < 1e-4);
    assert!((rs["cr"].as_f64().unwrap() - 0.0165).abs() < 1e-4);
    fs::write(d.join("bad.toml"), "matrix = [[1, 2], [2, 1]]\n").unwrap();
    let o = host_sim(&["ahp", "--matrix", "bad.toml"], &d);
    assert!(!o.status.success());
    assert!(err(&o).contains("not reciprocal"), "{}", err(&o));
}

#[test]
fn sweep_json_gives_points_goals_scores_and_the_refined_interval() {
    let d = scratch("sweep");
    let o = host_sim(
        &[
            "sweep",
            "--shift",
            "D2D3",
            "--throttle",
            "30",
            "--param",
            "KP",
            "--json",
            "--quiet",
            "--plot",
            "kp.svg",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", err(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let pts = v["points"].as_array().unwrap();
    assert!(pts.len() >= 7);
    for p in pts {
        assert!(
            p["value"].is_f64()
                && p["turbine_og_rpm"].is_f64()
                && p["goals"]["turbine_og_rpm"].is_boolean()
                && p["score"].is_f64(),
            "{p}"
        );
    }
    // On the defaults KP meets its phase's goals over a band of Table 6's [0.5, 1.6] bar:
    // the refined interval is that band, inside the swept one.
    let r = v["refined"].as_array().expect("a refined interval");
    let (lo, hi) = (r[0].as_f64().unwrap(), r[1].as_f64().unwrap());
    assert!(0.5 <= lo && lo <= hi && hi <= 1.6, "refined [{lo}, {hi}]");
    assert!(d.join("kp.svg").exists());
    let runs = fs::read_to_string(d.join("runs").join("sweep-D2D3-30-KP.jsonl")).unwrap();
    assert_eq!(runs.lines().count(), pts.len());
    let first: serde_json::Value = serde_json::from_str(runs.lines().next().unwrap()).unwrap();
    assert!(
        first["params"]["scmwf_bar_D2D3FillOC1KP"].is_f64()
            && first["indicators"]["t_sp_ms"].is_f64()
    );
}

#[test]
fn optimize_writes_a_values_file_and_its_runs() {
    let d = scratch("optimize");
    let o = host_sim(
        &[
            "optimize",
            "--shift",
            "D2D3",
            "--throttle",
            "30",
            "--budget",
            "40",
            "--seed",
            "3",
            "--out",
            "best.toml",
            "--quiet",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", err(&o));
    let text = fs::read_to_string(d.join("best.toml")).unwrap();
    assert!(
        calibration_map::values::parse("best.toml", &text).is_ok(),
        "{text}"
    );
    assert!(text.contains("scmwf_") && text.starts_with("# Written by `host-sim optimize`"));
    // The defaults' run plus at most the budget.
    let n = fs::read_to_string(d.join("runs").join("optimize-D2D3.jsonl"))
        .unwrap()
        .lines()
        .count();
    assert!((21..=41).contains(&n), "{n} runs recorded");
}

#[test]
fn search_commands_refuse_bad_input_and_write_nothing() {
    let d = scratch("search-bad");
    fs::write(d.join("box.toml"), "DP8 = [-0.5, 0.0]\n").unwrap();
    fs::write(d.join("flat.toml"), "FP = 2.4\n").unwrap();
    let cases: [(&[&str], &str); 22] = [
        (
            &["sweep", "--shift", "D2D3", "--param", "XY"],
            "unknown parameter \"XY\"",
        ),
        (
            &[
                "sweep", "--shift", "D2D3", "--param", "FP", "--from", "2.5", "--to", "2.0",
            ],
            "empty or inverted",
        ),
        (
            &[
                "sweep", "--shift", "D2D3", "--param", "FP", "--from", "2.0", "--to", "2.0",
            ],
            "empty or inverted",
        ),
        (
            &["sweep", "--shift", "D2D3", "--param", "FP", "--step", "0"],
            "--step 0: must be greater than 0",
        ),
        (
            &[
                "sweep", "--shift", "D2D3", "--param", "FP", "--from", "0.2", "--to", "2.0",
            ],
            "--from 0.2: scmwf_bar_D2D3FillOC1FP allows only [1, 5] bar",
        ),
        (
            &["optimize", "--shift", "D2D3", "--budget", "0"],
            "--budget 0",
        ),
        (&["optimize", "--shift", "D9D9"], "unknown shift"),
        (
            &["optimize", "--shift", "D2D3", "--box", "box.toml"],
            "box: scmwf_bardt_D2D3SPOC1Ramp = [-0.5, 0]: outside the allowed range",
        ),
        (
            &["optimize", "--shift", "D2D3", "--box", "flat.toml"],
            "flat.toml: FP: expected [lo, hi]",
        ),
        (
            &["robust", "--shift", "D2D3", "--samples", "0"],
            "--samples 0",
        ),
        (
            &["ceiling", "--shift", "D2D3", "--budget", "0"],
            "--budget 0",
        ),
        (
            &["ceiling", "--shift", "D2D3", "--samples", "0"],
            "--samples 0",
        ),
        (
            &["ceiling", "--shift", "D2D3", "--box", "flat.toml"],
            "flat.toml: FP: expected [lo, hi]",
        ),
        (
            &["adapt", "--shift", "D2D3", "--also-at", "150"],
            "--also-at 150: must be a number within 0..=100 %",
        ),
        (
            &["adapt", "--shift", "D2D3", "--judged-at", "-5"],
            "--judged-at -5: must be a number within 0..=100 %",
        ),
        (&["adapt-drive", "--cycles", "0"], "--cycles 0"),
        (
            &["adapt-table", "--shifts", "5", "--at", "6"],
            "--at 6: must be within 1..=5 (--shifts)",
        ),
        (
            &["adapt-table", "--throttles", "15,120"],
            "--throttles 120: must be a number within 0..=100 %",
        ),
        (
            &["adapt-table", "--throttles", "-5"],
            "--throttles -5: must be a number within 0..=100 %",
        ),
        (
            &["adapt-table", "--throttles", "30,30"],
            "--throttles: 30 given twice",
        ),
        (
            &["adapt-table", "--samples", "1000", "--shifts", "10"],
            "× --throttles 165000: at most 100000 shift runs",
        ),
        (
            &["adapt-drive", "--throttle", "NaN"],
            "--throttle NaN: must be a number",
        ),
    ];
    for (args, want) in cases {
        let mut a = args.to_vec();
        a.extend(["--runs", "r.jsonl", "--quiet"]);
        let o = host_sim(&a, &d);
        assert!(!o.status.success(), "{args:?}");
        assert!(err(&o).contains(want), "{args:?}: {}", err(&o));
    }
    assert!(
        !d.join("r.jsonl").exists(),
        "a refused command wrote its runs file"
    );
}

#[test]
fn ceiling_reports_each_sample_as_given_and_with_its_own_calibration() {
    // 2 units of D2D3 at 30 %, 30 points each: the counts never read below the calibration as
    // given, and every run lands in the runs file.
    let d = scratch("ceiling");
    let o = host_sim(
        &[
            "ceiling",
            "--shift",
            "D2D3",
            "--samples",
            "2",
            "--budget",
            "30",
            "--json",
            "--runs",
            "c.jsonl",
            "--quiet",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", err(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let knobs: Vec<&str> = v["knobs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k.as_str().unwrap())
        .collect();
    assert!(knobs.contains(&"scmwf_nmpbar_C3TrqGain"), "{knobs:?}");
    assert!(knobs.contains(&"scmwf_bar_C3KissP"), "{knobs:?}");
    let samples = v["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 2);
    let n = |k: &str| v[k].as_u64().unwrap();
    assert!(n("table5_reachable") >= n("table5_given"));
    assert!(n("all_goals_reachable") >= n("all_goals_given"));
    let reachable = samples.iter().filter(|s| s["table5"] == true).count() as u64;
    assert_eq!(reachable, n("table5_reachable"));
    for s in samples {
        assert!(s["given"]["t_sp_ms"].is_number() && s["own"]["t_sp_ms"].is_number());
        assert_eq!(s["own_values"].as_object().unwrap().len(), knobs.len());
    }
    let lines = fs::read_to_string(d.join("c.jsonl"))
        .unwrap()
        .lines()
        .count();
    // Each sample's run as given and at least one point of its own search.
    assert!((2 * 2..=2 * 31).contains(&lines), "{lines} runs");
}

#[test]
fn adapt_and_adapt_drive_save_every_shift_they_ran() {
    // 2 units × 3 cycles of one upshift, and each unit's last cycle once more unlearned (the
    // reference "worse than unadapted" is judged against); 2 units × 1 whole drive of five
    // upshifts, and its unlearned reference drive.
    let d = scratch("adapt-runs");
    let o = host_sim(
        &[
            "adapt",
            "--shift",
            "D3D4",
            "--throttle",
            "50",
            "--samples",
            "2",
            "--shifts",
            "3",
            "--runs",
            "a.jsonl",
            "--quiet",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", err(&o));
    let lines: Vec<serde_json::Value> = fs::read_to_string(d.join("a.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 8);
    assert_eq!(lines[6]["run"], 1);
    assert_eq!(lines[6]["cycle"], 3);
    assert_eq!(lines[6]["throttle_pct"], 50.0);
    assert_eq!(lines[6]["learned"]["load"], 2, "50 % is the high-load cell");
    assert_eq!(lines[7]["run"], 1);
    assert_eq!(lines[7]["cycle"], 3);
    assert_eq!(lines[7]["unadapted_reference"], true);
    assert!(lines[6].get("unadapted_reference").is_none());
    let o = host_sim(
        &[
            "adapt-drive",
            "--samples",
            "2",
            "--cycles",
            "1",
            "--runs",
            "d.jsonl",
            "--quiet",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", err(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    for u in ["D1D2", "D2D3", "D3D4", "D4D5", "D5D6"] {
        assert!(out.contains(&format!("  {u} (learns:")), "{out}");
    }
    let text = fs::read_to_string(d.join("d.jsonl")).unwrap();
    assert_eq!(text.lines().count(), 20, "{text}");
    assert_eq!(text.matches("\"unadapted_reference\":true").count(), 10);
    assert!(text.contains("\"whole_drive\":true"));
}

#[test]
fn shift_of_one_unit_after_learning_is_adapt_s_own_run_with_its_trace() {
    // Unit #2 of a 4-unit draw, D3D4 at 50 %, 3 shifts with wear 5 %: `shift --unit 2
    // --adapted K --shifts 3 --wear 5` is `adapt`'s cycle K + 1 of that unit, the same run.
    let d = scratch("unit-shift");
    let common = ["--throttle", "50", "--samples", "4", "--seed", "2"];
    let mut a = vec!["adapt", "--shift", "D3D4", "--shifts", "3", "--wear", "5"];
    a.extend(common);
    a.extend(["--runs", "a.jsonl", "--quiet"]);
    let o = host_sim(&a, &d);
    assert!(o.status.success(), "{}", err(&o));
    let runs: Vec<serde_json::Value> = fs::read_to_string(d.join("a.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .filter(|v: &serde_json::Value| v["run"] == 2)
        .collect();
    for k in [0usize, 1, 2] {
        let k_s = k.to_string();
        let mut s = vec!["shift", "D3D4", "--unit", "2", "--adapted", &k_s];
        s.extend(common);
        s.extend(["--shifts", "3", "--wear", "5", "--json", "--csv", "t.csv"]);
        let o = host_sim(&s, &d);
        assert!(o.status.success(), "{}", err(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let cycle = &runs[k];
        assert_eq!(cycle["cycle"], k + 1);
        for key in [
            "t_sp_ms",
            "turbine_og_rpm",
            "output_pp_rpm",
            "turbine_sp_rpm",
        ] {
            assert_eq!(v[key], cycle[key], "{key} at shift {}", k + 1);
        }
        assert_eq!(v["learned"]["gain_pct"], cycle["learned"]["gain_pct"]);
        // The unit `adapt` drew (its runs file keeps the unworn sample; `shift` the cycle's).
        for key in [
            "spring_offset_bar",
            "oil_temp_degc",
            "torque_estimate_error",
        ] {
            assert_eq!(v["plant"][key], cycle["plant"][key], "{key}");
        }
        assert_eq!(v["adapted_shifts"], k);
        // Shift 1 runs on nothing learned, and its unadapted twin is itself.
        if k == 0 {
            assert_eq!(v["ran_on"]["gain_pct"], 0.0);
            assert_eq!(v["unadapted"]["turbine_og_rpm"], v["turbine_og_rpm"]);
        }
        // The last shift's unadapted twin is the reference `adapt` saved.
        if k == 2 {
            let reference = &runs[3];
            assert_eq!(reference["unadapted_reference"], true);
            assert_eq!(
                v["unadapted"]["turbine_og_rpm"],
                reference["turbine_og_rpm"]
            );
        }
        // The shift's trace, from the settled drive before it to its end (1 ms lines).
        let csv = fs::read_to_string(d.join("t.csv")).unwrap();
        assert!(csv.starts_with("t_s,") && csv.lines().count() > 1500);
    }
    // The text names the unit, what it ran on and what it taught.
    let o = host_sim(
        &[
            "shift",
            "D3D4",
            "--throttle",
            "50",
            "--unit",
            "2",
            "--samples",
            "4",
            "--adapted",
            "2",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", err(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    for want in [
        "unit #2 of 4 (seed 1)",
        "ran on, after 2 learning shifts",
        "taught",
        "unadapted",
    ] {
        assert!(out.contains(want), "{want}:\n{out}");
    }
    // Without --wear, 5 % as `adapt`'s: shift 3 of its default-wear run is --adapted 2
    // --shifts 3 with no --wear.
    let mut s = vec![
        "shift",
        "D3D4",
        "--unit",
        "2",
        "--adapted",
        "2",
        "--shifts",
        "3",
    ];
    s.extend(common);
    s.push("--json");
    let o = host_sim(&s, &d);
    assert!(o.status.success(), "{}", err(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["wear_pct"], 5.0);
    assert_eq!(v["turbine_og_rpm"], runs[2]["turbine_og_rpm"]);
    // Refused, naming the value and what is allowed, nothing written.
    for (args, want) in [
        (
            vec!["--unit", "4", "--samples", "4"],
            "--unit 4: the draw has units 0..=3",
        ),
        (
            vec!["--adapted", "3", "--shifts", "3"],
            "--shifts 3: the sequence must reach",
        ),
        (vec!["--adapted", "1", "--wear", "60"], "--wear 60"),
        (vec!["--adapted", "1", "--wear", "-1"], "--wear -1"),
        (
            vec!["--unit", "0", "--period-ms", "10"],
            "--period-ms 10: must be 1",
        ),
        (
            vec!["--samples", "0"],
            "--samples picks the draw of --unit N",
        ),
        (vec!["--seed", "3"], "--seed picks the draw of --unit N"),
        (
            vec!["--wear", "5"],
            "--wear is spread over the learning shifts",
        ),
    ] {
        let mut s = vec!["shift", "D3D4", "--csv", "x.csv"];
        s.extend(args);
        let o = host_sim(&s, &d);
        assert!(!o.status.success());
        assert!(err(&o).contains(want), "{want}: {}", err(&o));
        assert!(!d.join("x.csv").exists());
    }
}

/// Seed 3's D2D3 unit `unit` at 50 % after 19 learning shifts (wear `wear` %), run in `d` with
/// `extra` arguments: the JSON report and B1's torque on the first tick of the speed phase
/// (the on-coming's step), from the plant's trace.
fn seed_3_d2d3_at_50_after_19(
    d: &Path,
    unit: &str,
    wear: &str,
    extra: &[&str],
) -> (serde_json::Value, f64) {
    let mut a = vec![
        "shift",
        "D2D3",
        "--throttle",
        "50",
        "--unit",
        unit,
        "--samples",
        "64",
        "--seed",
        "3",
        "--adapted",
        "19",
        "--wear",
        wear,
        "--json",
        "--csv",
        "t.csv",
    ];
    a.extend(extra);
    let o = host_sim(&a, d);
    assert!(o.status.success(), "{}", err(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let csv = fs::read_to_string(d.join("t.csv")).unwrap();
    let mut rows = csv.lines();
    let head: Vec<&str> = rows.next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let (phase, b1) = (col("phase"), col("B1_torque_nm"));
    let held_nm = rows
        .map(|l| l.split(',').collect::<Vec<_>>())
        .find(|r| r[phase] == "SP")
        .map(|r| r[b1].parse::<f64>().unwrap().abs())
        .unwrap();
    (v, held_nm)
}

/// Seed 3's D2D3 #22 at 50 %: springs 0.18 bar weak, oil at 35 °C. Ramped to the kiss point
/// it believes, its off-going B1 (chamber lagging its command by 0.3 bar in the cold oil) still
/// holds 27 N·m as the speed phase begins and the turbine is pulled 30.8 rpm below the car's
/// old-gear speed, past Table 5's 30 (unadapted: −21.95). The hand-over's end pulled on cold
/// shifts, so the release learned: B1's ramp ends lower, it holds less as the phase begins,
/// and Δω_Turb-OG meets its goal again. With AdptRelLim 0 (no release learned) the same unit
/// misses it: the release is what mends it. Both without D2D3's high-load let-go wait
/// (SPOGLetGoTm), which mends the same tie-up by itself: with it the unit reads −22.25 rpm
/// with the release and without.
#[test]
fn a_cold_unit_whose_off_going_still_holds_as_the_speed_phase_begins_learns_to_release_it_sooner() {
    let d = scratch("cold-release");
    let at_once = "scmwf_ms_D2D3SPOGLetGoTm = [0, 0]\n";
    fs::write(d.join("rel.toml"), at_once).unwrap();
    fs::write(
        d.join("norel.toml"),
        format!("{at_once}scmwf_bar_AdptRelLim = 0\n"),
    )
    .unwrap();
    let run = |extra: &[&str]| seed_3_d2d3_at_50_after_19(&d, "22", "0", extra);
    let (v, held_nm) = run(&["--values", "rel.toml"]);
    let (none, held_without_nm) = run(&["--values", "norel.toml"]);
    assert!(v["plant"]["oil_temp_degc"].as_f64().unwrap() < 45.0);
    let release = v["ran_on"]["release_bar"].as_f64().unwrap();
    assert!((-0.1 - 1e-6..=-0.02).contains(&release), "{release}");
    assert_eq!(none["ran_on"]["release_bar"], 0.0);
    let og = |v: &serde_json::Value| v["turbine_og_rpm"].as_f64().unwrap();
    // The unadapted twin is the same shift on an erased region either way.
    assert_eq!(
        v["unadapted"]["turbine_og_rpm"],
        none["unadapted"]["turbine_og_rpm"]
    );
    assert!(og(&v["unadapted"]).abs() < 30.0);
    assert!(og(&v).abs() < 30.0, "with the release: {}", og(&v));
    assert!(og(&none) < -30.0, "without it: {}", og(&none));
    // B1 let go sooner: it holds less as the speed phase begins (22 against 27 N·m).
    assert!(
        held_nm < held_without_nm - 2.0,
        "{held_nm} against {held_without_nm}"
    );
}

#[test]
fn adapt_table_runs_every_upshift_at_each_throttle_and_reads_the_targets_off() {
    // 1 unit × 3 cycles of each of the five upshifts at 30 and 50 %, judged at shift 2: ten
    // cells, each with its unadapted reference, all in one runs file; a row per cell and the
    // targets' three lines, read off the same figures the JSON gives.
    let d = scratch("adapt-table");
    let args = [
        "adapt-table",
        "--throttles",
        "30,50",
        "--samples",
        "1",
        "--shifts",
        "3",
        "--at",
        "2",
        "--wear",
        "0",
        "--runs",
        "t.jsonl",
        "--quiet",
    ];
    let o = host_sim(&args, &d);
    assert!(o.status.success(), "{}", err(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    let text = fs::read_to_string(d.join("t.jsonl")).unwrap();
    assert_eq!(text.lines().count(), 10 * 4, "{text}");
    assert_eq!(text.matches("\"unadapted_reference\":true").count(), 10);
    let mut json_args = args.to_vec();
    json_args.push("--json");
    let o = host_sim(&json_args, &d);
    assert!(o.status.success(), "{}", err(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 10);
    for (k, c) in cells.iter().enumerate() {
        let (u, t) = (
            c["shift"].as_str().unwrap(),
            c["throttle_pct"].as_f64().unwrap(),
        );
        assert_eq!(u, ["D1D2", "D2D3", "D3D4", "D4D5", "D5D6"][k / 2]);
        assert_eq!(t, [30.0, 50.0][k % 2]);
        let s = &c["summary"];
        let t5: Vec<f64> = s["table5"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(t5.len(), 3);
        // The row gives shift 1, --at's shift and the last, as the summary has them.
        let pct = |x: f64| format!("{:.0}", x * 100.0);
        let row = format!(
            "| {u} | {t} % | {} | {} → {} → {} % |",
            if c["learns"] == true { "on" } else { "off" },
            pct(t5[0]),
            pct(t5[1]),
            pct(t5[2])
        );
        assert!(out.contains(&row), "{row} in {out}");
        let worse = c["worse_on_table5_than_unadapted"].as_array().unwrap();
        let held = t5[1] >= 0.95 && worse.is_empty() && s["settled"] == 1;
        assert_eq!(c["meets_target"], held, "{c}");
    }
    // D1D2 does not learn at 50 % and no unit of its meets Table 5 there (`ceiling`: none of
    // 64 has a calibration of its own that does): the one cell certain to miss the target.
    assert_eq!(cells[1]["learns"], false);
    assert_eq!(cells[1]["meets_target"], false);
    assert!(out.contains("D1D2 50 % 0 of 1"), "{out}");
    assert!(out.contains("than the same shift unadapted: "), "{out}");
    assert!(
        out.contains("offsets settled over the last five shifts: "),
        "{out}"
    );
    // Run again, the runs file is written whole again (not appended to).
    assert_eq!(
        fs::read_to_string(d.join("t.jsonl"))
            .unwrap()
            .lines()
            .count(),
        40
    );
}

#[test]
fn every_shipped_scenario_runs_and_reports_its_shifts() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let mut n = 0;
    for e in fs::read_dir(&dir).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_some_and(|x| x == "toml") {
            let o = host_sim(&["run", path.to_str().unwrap(), "--json"], &dir);
            assert!(o.status.success(), "{}: {}", path.display(), err(&o));
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            assert!(
                !v["shifts"].as_array().unwrap().is_empty(),
                "{}",
                path.display()
            );
            n += 1;
        }
    }
    assert!(n >= 3);
}

/// An output the command cannot write — the last one it would write, after all the work —
/// leaves every earlier output as it was (the issue's cases: a plot replaced before a CSV into
/// a missing directory failed; a runs file replaced before a plot or values file failed).
#[test]
fn a_failing_last_output_leaves_every_other_output_untouched() {
    let d = scratch("last-output");
    fs::write(d.join("keep.svg"), "old plot").unwrap();
    fs::write(d.join("keep.jsonl"), "old runs\n").unwrap();
    fs::create_dir(d.join("a-directory")).unwrap();
    // A name every check before the work accepts and the file system refuses only when the
    // output is written, after the work: the last output fails at commit.
    let too_long = format!("{}.csv", "x".repeat(250));
    let too_long_toml = format!("{}.toml", "x".repeat(250));
    let cases: [&[&str]; 8] = [
        &[
            "shift",
            "D2D3",
            "--plot",
            "keep.svg",
            "--csv",
            "missing-dir/t.csv",
        ],
        &["shift", "D2D3", "--plot", "keep.svg", "--csv", &too_long],
        &[
            "optimize",
            "--shift",
            "D2D3",
            "--budget",
            "3",
            "--quiet",
            "--runs",
            "keep.jsonl",
            "--out",
            &too_long_toml,
        ],
        // No --runs: the default runs directory must not appear either.
        &[
            "optimize",
            "--shift",
            "D2D3",
            "--budget",
            "3",
            "--quiet",
            "--out",
            &too_long_toml,
        ],
        // An output that is a directory: refused before the work.
        &[
            "shift",
            "D2D3",
            "--plot",
            "keep.svg",
            "--csv",
            "a-directory",
        ],
        &[
            "sweep",
            "--shift",
            "D2D3",
            "--param",
            "FP",
            "--from",
            "2.2",
            "--to",
            "2.4",
            "--step",
            "0.1",
            "--quiet",
            "--runs",
            "keep.jsonl",
            "--plot",
            "missing-dir/x.svg",
        ],
        &[
            "optimize",
            "--shift",
            "D2D3",
            "--budget",
            "3",
            "--quiet",
            "--runs",
            "keep.jsonl",
            "--out",
            "missing-dir/b.toml",
        ],
        &[
            "run",
            "../../../scenarios/d2d3-30pct.toml",
            "--plot",
            "keep.svg",
            "--csv",
            "missing-dir/t.csv",
        ],
    ];
    for args in cases {
        let o = host_sim(args, &d);
        assert!(!o.status.success(), "{args:?} succeeded");
        let e = err(&o);
        assert!(e.contains("nothing was written"), "{args:?}: {e}");
        assert_eq!(
            fs::read_to_string(d.join("keep.svg")).unwrap(),
            "old plot",
            "{args:?}"
        );
        assert_eq!(
            fs::read_to_string(d.join("keep.jsonl")).unwrap(),
            "old runs\n",
            "{args:?}"
        );
        assert!(
            !d.join("runs").exists(),
            "{args:?}: a default runs directory appeared"
        );
    }
    let left: Vec<String> = fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left.len(), 3, "temporary files left behind: {left:?}");
}

#[test]
fn an_output_that_is_an_input_is_refused() {
    let d = scratch("out-is-in");
    fs::write(d.join("v.toml"), "scmwf_bar_D2D3FillOC1FP = 2.3\n").unwrap();
    let o = host_sim(
        &["shift", "D2D3", "--values", "v.toml", "--csv", "./v.toml"],
        &d,
    );
    assert!(!o.status.success());
    assert!(
        err(&o).contains("refusing to write over the input"),
        "{}",
        err(&o)
    );
    assert_eq!(
        fs::read_to_string(d.join("v.toml")).unwrap(),
        "scmwf_bar_D2D3FillOC1FP = 2.3\n"
    );
    let o = host_sim(
        &[
            "optimize", "--shift", "D2D3", "--budget", "2", "--quiet", "--values", "v.toml",
            "--out", "v.toml",
        ],
        &d,
    );
    assert!(
        err(&o).contains("refusing to write over the input"),
        "{}",
        err(&o)
    );
    let o = host_sim(&["shift", "D2D3", "--plot", "x.svg", "--csv", "x.svg"], &d);
    assert!(err(&o).contains("same file"), "{}", err(&o));
}

/// Sizes a typo can blow up are refused with the limit named, never a panic or an abort.
#[test]
fn huge_counts_and_files_are_refused_with_the_limit_named() {
    let d = scratch("limits");
    for (args, limit) in [
        (
            vec![
                "optimize",
                "--shift",
                "D2D3",
                "--budget",
                "18446744073709551615",
            ],
            "at most 100000",
        ),
        (
            vec!["optimize", "--shift", "D2D3", "--budget", "100000000"],
            "at most 100000",
        ),
        (
            vec![
                "robust",
                "--shift",
                "D2D3",
                "--samples",
                "18446744073709551615",
            ],
            "at most 10000",
        ),
        (
            vec![
                "optimize",
                "--shift",
                "D2D3",
                "--robust",
                "--samples",
                "20000",
            ],
            "at most 10000",
        ),
        (
            vec![
                "sweep", "--shift", "D2D3", "--param", "FP", "--from", "1", "--to", "3", "--step",
                "1e-9",
            ],
            "more than 10000 points",
        ),
        (
            vec!["robust", "--shift", "D2D3", "--threads", "1000000"],
            "at most 256",
        ),
        (vec!["faults", "--threads", "1000000"], "at most 256"),
    ] {
        let o = host_sim(&args, &d);
        assert!(!o.status.success(), "{args:?}");
        let e = err(&o);
        assert!(
            e.contains(limit) && !e.contains("panicked"),
            "{args:?}: {e}"
        );
    }
    // One half-megabyte key (a whole megabyte is beyond the file limit below): refused fast,
    // and the message does not echo it.
    let key = "k".repeat(500_000);
    fs::write(d.join("key.toml"), format!("{key} = 1\n")).unwrap();
    let t = std::time::Instant::now();
    let o = host_sim(&["shift", "D2D3", "--values", "key.toml"], &d);
    let e = err(&o);
    assert!(
        !o.status.success() && e.contains("MAX_NAME_CHARS") && e.len() < 1000,
        "{}",
        &e[..e.len().min(300)]
    );
    assert!(t.elapsed().as_secs() < 20, "took {:?}", t.elapsed());
    // A file beyond the input limit is not even read.
    let many: String = (0..200_000).map(|i| format!("unknown_{i} = 1\n")).collect();
    fs::write(d.join("big.toml"), many).unwrap();
    let o = host_sim(&["shift", "D2D3", "--values", "big.toml"], &d);
    assert!(err(&o).contains("MAX_INPUT_BYTES"), "{}", err(&o));
    // Many unknown names under the limit: reading stops after MAX_ERRORS.
    let some: String = (0..5000).map(|i| format!("unknown_{i} = 1\n")).collect();
    fs::write(d.join("some.toml"), some).unwrap();
    let o = host_sim(&["shift", "D2D3", "--values", "some.toml"], &d);
    let e = err(&o);
    assert!(e.contains("stopped after 20 errors"), "{e}");
    // Twenty errors and the line that says reading stopped.
    assert_eq!(e.lines().count(), 21, "{e}");
}

#[test]
fn the_fault_matrix_prints_every_cell_and_its_safety_summary() {
    let d = scratch("faults");
    let o = host_sim(&["faults", "--json"], &d);
    assert!(o.status.success(), "{}", err(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let cells = v.as_array().unwrap();
    // 4 manoeuvres × 2 throttles × (1 reference + 25 signal faults + 5 hydraulic faults).
    assert_eq!(cells.len(), 4 * 2 * 31);
    for c in cells {
        for k in [
            "manoeuvre",
            "fault",
            "detected",
            "tie_up_ms",
            "max_engine_rpm",
            "neutral_ms",
            "safe",
        ] {
            assert!(c.get(k).is_some(), "{k} missing in {c}");
        }
    }
}

/// Hostile arguments and files: each refused with a message, none with a panic.
#[test]
fn hostile_input_never_panics() {
    let d = scratch("hostile");
    fs::write(d.join("bin.toml"), [0xFFu8, 0xFE, 0x00, 0x01, b'=', b'\n']).unwrap();
    fs::write(
        d.join("deep.toml"),
        format!("x = {}1{}\n", "[".repeat(5000), "]".repeat(5000)),
    )
    .unwrap();
    fs::write(
        d.join("long.toml"),
        "name = \"t\"\nduration_s = 1e308\n[start]\ngear = \"D2\"\n[[events]]\nt_s = 0\n",
    )
    .unwrap();
    fs::write(
        d.join("fault.toml"),
        "name = \"t\"\nduration_s = 2\n[start]\ngear = \"D2\"\nspeed_kph = 20\n[[events]]\nt_s = 0\n[[faults]]\ntarget = \"C3\"\nkind = \"stuck_at\"\nt_s = 0.5\nvalue = -1\n",
    )
    .unwrap();
    let cases: [&[&str]; 12] = [
        &["shift", "D2D3", "--throttle", "nan"],
        &["shift", "D2D3", "--period-ms", "0"],
        &["shift", "D9D9"],
        &["shift", "D2D3", "--values", "bin.toml"],
        &["shift", "D2D3", "--values", "deep.toml"],
        &["shift", "D2D3", "--values", "/"],
        &["run", "long.toml"],
        &["run", "fault.toml"],
        &["run", "bin.toml"],
        &["sweep", "--shift", "D2D3", "--param", "FP", "--step", "-1"],
        &[
            "sweep", "--shift", "D2D3", "--param", "FP", "--from", "1e308", "--to", "inf",
        ],
        &["ahp", "--matrix", "deep.toml"],
    ];
    for args in cases {
        let o = host_sim(args, &d);
        let e = err(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
        assert!(
            e.starts_with("error: ") && !e.contains("panicked"),
            "{args:?}: {e}"
        );
    }
}

#[test]
fn a_campaign_report_is_one_page_whose_figures_are_the_commands_own() {
    let d = scratch("report");
    let sweep = ok_line("sweep --shift D2D3 --param FP --quiet --runs fp.jsonl", &d);
    let opt = ok_line(
        "optimize --shift D2D3 --budget 120 --quiet --runs opt.jsonl --out best.toml",
        &d,
    );
    ok_line(
        "robust --shift D2D3 --samples 16 --quiet --runs rob.jsonl",
        &d,
    );
    let said = ok_line("report fp.jsonl opt.jsonl rob.jsonl --out report.html", &d);
    assert!(said.contains("wrote report.html"), "{said}");
    let page = fs::read_to_string(d.join("report.html")).unwrap();
    for id in ["sweeps", "optimum", "sensitivity", "robustness"] {
        assert!(page.contains(&format!("<section id=\"{id}\">")), "{id}");
    }
    // The sweep's refined interval, as `sweep` printed it.
    let refined = sweep
        .lines()
        .find_map(|l| l.strip_prefix("refined interval: "))
        .unwrap();
    let interval = refined.split(" bar").next().unwrap();
    assert!(
        page.contains(&format!("<td>{interval} bar</td>")),
        "{interval}"
    );
    assert!(page.contains("[2.3, 2.6] bar"), "the paper's beside it");
    // The sensitivity fitted again on the same design: the points and R² `optimize` printed.
    let sens = opt
        .lines()
        .find(|l| l.contains("sensitivity (quadratic surface on"))
        .unwrap();
    let n = sens.split("on ").nth(1).unwrap().split(' ').next().unwrap();
    let r2 = sens.split("R² ").nth(1).unwrap().trim_end_matches("):");
    assert!(
        page.contains(&format!("on the {n} design points, R&sup2; {r2}")),
        "{sens}"
    );
    // Self-contained: no script, nothing to fetch.
    for bad in ["<script", "src=", "href=\"http", "url("] {
        assert!(!page.contains(bad), "{bad}");
    }
    // A broken runs file is refused with its line, and nothing is written.
    fs::write(d.join("bad.jsonl"), "{\"run\":0}\nnot json\n").unwrap();
    let o = host_sim(&["report", "bad.jsonl", "--out", "r2.html"], &d);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        err(&o).contains("bad.jsonl:2: not a JSON record"),
        "{}",
        err(&o)
    );
    assert!(!d.join("r2.html").exists());
}

/// SPOGLetGoTm: seed 3's D2D3 #26 at 50 % with wear (33 °C, friction −19 % by shift 20, torque
/// estimate +8.5 %), the unit the cold release alone does not mend. Its off-going B1 begins
/// to slip before the hand-over's ramp ends, and the speed phase's step, taken at once, pulls
/// the turbine down while B1's slow exhaust still clamps: Δω_Turb-OG −31 rpm at shift 20.
/// With D2D3 waiting 10 ms in cold oil at high load (the default) B1 carries less than half as
/// much as the step begins and the goal is met (−21.8 rpm).
#[test]
fn in_cold_oil_an_on_coming_that_waits_for_the_off_going_to_let_go_pulls_no_tie_up() {
    let d = scratch("let-go");
    fs::write(
        d.join("at-once.toml"),
        "scmwf_ms_D2D3SPOGLetGoTm = [0.0, 0.0]\n",
    )
    .unwrap();
    let run = |extra: &[&str]| seed_3_d2d3_at_50_after_19(&d, "26", "5", extra);
    let (waited, held_nm) = run(&[]);
    let (at_once, held_at_once_nm) = run(&["--values", "at-once.toml"]);
    assert!(at_once["plant"]["oil_temp_degc"].as_f64().unwrap() < 45.0);
    let og = |v: &serde_json::Value| v["turbine_og_rpm"].as_f64().unwrap();
    assert!(og(&at_once) < -30.0, "the step at once: {}", og(&at_once));
    assert!(og(&waited).abs() < 30.0, "after the wait: {}", og(&waited));
    assert!(
        held_nm < 0.5 * held_at_once_nm,
        "{held_nm} against {held_at_once_nm}"
    );
    // t_sp runs from B1's physical release, so the wait's part after it counts: still within
    // its Table 5 goal.
    assert!(waited["t_sp_ms"].as_f64().unwrap() <= 250.0);
}
