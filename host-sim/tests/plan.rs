//! Campaigns beyond one machine: a plan run in shards and merged is the single-process run, byte
//! for byte; every way a set of parts can be wrong is refused with the case ids named.
mod common;

use std::fs;
use std::path::Path;

use common::{ok, ok_line, refused_line, scratch};

/// Runs `plan` in `n` shards and merges them; returns the merged bytes.
fn sharded(plan: &str, n: usize, d: &Path) -> Vec<u8> {
    let mut parts = Vec::new();
    for k in 1..=n {
        let part = format!("{plan}-{k}-of-{n}.jsonl");
        ok(
            &[
                "exec",
                plan,
                "--shard",
                &format!("{k}/{n}"),
                "--out",
                &part,
                "--quiet",
            ],
            d,
        );
        parts.push(part);
    }
    let out = format!("{plan}-merged-{n}.jsonl");
    let mut args = vec!["merge"];
    args.extend(parts.iter().map(String::as_str));
    args.extend(["--out", &out]);
    ok(&args, d);
    fs::read(d.join(&out)).unwrap()
}

/// Runs `plan` whole and in each of `shards`, asserting every merge is the single-process run;
/// returns its bytes.
fn sharded_alike(plan: &str, shards: &[usize], d: &Path) -> Vec<u8> {
    let one = sharded(plan, 1, d);
    for n in shards {
        assert_eq!(one, sharded(plan, *n, d), "{plan}: {n} shards");
    }
    one
}

#[test]
fn merging_1_2_and_7_shards_gives_the_single_process_runs_byte_for_byte() {
    let d = scratch("plan-merge");
    ok_line("plan sweep --shift D2D3 --param FP --out fp.plan", &d);
    ok_line("plan robust --shift D2D3 --samples 16 --out rob.plan", &d);
    for plan in ["fp.plan", "rob.plan"] {
        let one = sharded_alike(plan, &[2, 7], &d);
        assert!(!one.is_empty());
    }
    // Re-running a shard writes the same bytes.
    let a = fs::read(d.join("fp.plan-3-of-7.jsonl")).unwrap();
    ok_line("exec fp.plan --shard 3/7 --out again.jsonl --quiet", &d);
    assert_eq!(a, fs::read(d.join("again.jsonl")).unwrap());
    // The plan's robustness cases are `robust`'s: the same records, with the plan and case.
    ok_line(
        "robust --shift D2D3 --samples 16 --quiet --runs rob.jsonl",
        &d,
    );
    let merged = fs::read_to_string(d.join("rob.plan-merged-7.jsonl")).unwrap();
    let single = fs::read_to_string(d.join("rob.jsonl")).unwrap();
    assert_eq!(
        records_without(&merged, &["plan", "case"]),
        records_without(&single, &[])
    );
    // And the analyses read the merged runs as they read a command's.
    ok_line("report fp.plan-merged-7.jsonl --out r.html", &d);
    assert!(fs::read_to_string(d.join("r.html"))
        .unwrap()
        .contains("<section id=\"sweeps\">"));
}

#[test]
fn a_missing_duplicated_truncated_or_foreign_part_is_refused_naming_the_cases() {
    let d = scratch("plan-refuse");
    ok_line("plan robust --shift D2D3 --samples 9 --out a.plan", &d);
    ok_line(
        "plan robust --shift D2D3 --samples 9 --seed 2 --out b.plan",
        &d,
    );
    for k in 1..=3 {
        let s = format!("{k}/3");
        ok(
            &[
                "exec",
                "a.plan",
                "--shard",
                &s,
                "--out",
                &format!("a{k}.jsonl"),
                "--quiet",
            ],
            &d,
        );
    }
    ok_line("exec b.plan --shard 2/3 --out b2.jsonl --quiet", &d);
    // Missing shard 2: cases 1, 4, 7.
    let e = refused_line("merge a1.jsonl a3.jsonl --out m.jsonl", &d);
    assert!(e.contains("shard 2/3 is missing: cases 1, 4, 7"), "{e}");
    // Shard 1 twice.
    let e = refused_line(
        "merge a1.jsonl a1.jsonl a2.jsonl a3.jsonl --out m.jsonl",
        &d,
    );
    assert!(e.contains("shard 1/3 again"), "{e}");
    // Another plan's shard.
    let e = refused_line("merge a1.jsonl b2.jsonl a3.jsonl --out m.jsonl", &d);
    assert!(e.contains("mixed plans"), "{e}");
    // A part cut short: its last line gone (no trailer), or a record cut in the middle.
    let a2 = fs::read_to_string(d.join("a2.jsonl")).unwrap();
    let lines: Vec<&str> = a2.lines().collect();
    fs::write(
        d.join("cut.jsonl"),
        lines[..lines.len() - 1].join("\n") + "\n",
    )
    .unwrap();
    let e = refused_line("merge a1.jsonl cut.jsonl a3.jsonl --out m.jsonl", &d);
    assert!(
        e.contains("cut.jsonl:") && e.contains("no shard trailer"),
        "{e}"
    );
    let mut broken = a2.clone();
    let mid = broken.find('\n').unwrap() / 2;
    broken.replace_range(mid..broken.find('\n').unwrap(), "");
    fs::write(d.join("broken.jsonl"), broken).unwrap();
    let e = refused_line("merge a1.jsonl broken.jsonl a3.jsonl --out m.jsonl", &d);
    assert!(e.contains("broken.jsonl:1: corrupted line"), "{e}");
    assert!(e.contains("lacks cases 1"), "{e}");
    assert!(!d.join("m.jsonl").exists(), "nothing written");
    // A shard out of range, and an edited plan.
    let e = refused_line("exec a.plan --shard 4/3", &d);
    assert!(e.contains("--shard 4/3"), "{e}");
    let e = exec_edited(
        "a.plan",
        "\"throttle_pct\":30.0",
        "\"throttle_pct\":31.0",
        &d,
    );
    assert!(e.contains("do not hash to the plan id"), "{e}");
}

#[test]
fn a_multi_start_search_in_shards_takes_the_best_start_as_optimize_finds_it() {
    let d = scratch("plan-optimize");
    ok_line(
        "plan optimize --shift D2D3 --budget 30 --starts 3 --seed 5 --out o.plan",
        &d,
    );
    sharded_alike("o.plan", &[3], &d);
    ok_line(
        "merge o.plan-1-of-3.jsonl o.plan-2-of-3.jsonl o.plan-3-of-3.jsonl --out m.jsonl --plan o.plan --best best.toml",
        &d,
    );
    // Each start is `optimize --seed S` with the same budget: the best start's values file is
    // the one `optimize` writes for its seed.
    let merged = fs::read_to_string(d.join("m.jsonl")).unwrap();
    let (seed, _) = merged
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            (
                v["start"]["seed"].as_u64().unwrap(),
                v["objective"].as_f64().unwrap(),
            )
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    ok_line(
        &format!(
            "optimize --shift D2D3 --budget 30 --seed {seed} --quiet --runs s.jsonl --out s.toml"
        ),
        &d,
    );
    let values = |f: &str| -> Vec<String> {
        fs::read_to_string(d.join(f))
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
            .map(String::from)
            .collect()
    };
    assert!(!values("s.toml").is_empty());
    assert_eq!(values("best.toml"), values("s.toml"), "seed {seed}");
}

/// A runs file's records as JSON, without the fields that say where a record was run.
/// `exec` of `plan` with its first `from` edited to `to` (a hand-edited plan): its refusal.
fn exec_edited(plan: &str, from: &str, to: &str, d: &Path) -> String {
    let text = fs::read_to_string(d.join(plan)).unwrap();
    fs::write(d.join("edited.plan"), text.replacen(from, to, 1)).unwrap();
    refused_line("exec edited.plan --shard 1/1", d)
}

fn records_without(text: &str, fields: &[&str]) -> Vec<serde_json::Value> {
    text.lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            let m = v.as_object_mut().unwrap();
            for f in fields {
                m.remove(*f);
            }
            v
        })
        .collect()
}

#[test]
fn a_sharded_design_is_the_optimisers_own_design_and_gives_its_sensitivity() {
    let d = scratch("plan-design");
    ok_line(
        "plan design --shift D2D3 --points 60 --seed 3 --out d.plan",
        &d,
    );
    let one = sharded_alike("d.plan", &[3], &d);
    // `optimize --budget 120` starts from a design of 60 points: the same points, the same
    // records (stage and box included), but for where each was run.
    let opt = ok_line(
        "optimize --shift D2D3 --budget 120 --seed 3 --quiet --runs opt.jsonl --out best.toml",
        &d,
    );
    let single: Vec<_> =
        records_without(&fs::read_to_string(d.join("opt.jsonl")).unwrap(), &["run"])
            .into_iter()
            .filter(|v| v["stage"] == "design")
            .collect();
    let merged = records_without(&String::from_utf8(one).unwrap(), &["run", "plan", "case"]);
    assert_eq!(merged.len(), 60);
    assert_eq!(merged, single);
    // A tag labels a record; one that would stand in for a measured field is refused.
    let e = exec_edited("d.plan", "\"stage\":\"design\"", "\"objective\":0", &d);
    assert!(e.contains("tag: objective is not a tag"), "{e}");
    // The best of merged runs is taken only against their own plan.
    ok_line(
        "plan design --shift D2D3 --points 60 --seed 4 --out other.plan",
        &d,
    );
    let e = refused_line(
        "merge d.plan-1-of-3.jsonl d.plan-2-of-3.jsonl d.plan-3-of-3.jsonl --out m2.jsonl --plan other.plan --best b.toml",
        &d,
    );
    assert!(e.contains("not of the plan given"), "{e}");
    assert!(!d.join("b.toml").exists() && !d.join("m2.jsonl").exists());
    // The report fits the sensitivity on the merged design: the points and R² optimize printed.
    ok_line("report d.plan-merged-3.jsonl --out r.html", &d);
    let page = fs::read_to_string(d.join("r.html")).unwrap();
    let sens = opt
        .lines()
        .find(|l| l.contains("sensitivity (quadratic surface on"))
        .unwrap();
    let r2 = sens.split("R² ").nth(1).unwrap().trim_end_matches("):");
    assert!(
        page.contains(&format!("on the 60 design points, R&sup2; {r2}")),
        "{sens}"
    );
}

#[test]
fn the_whole_campaign_in_one_plan_holds_each_upshifts_design_variants_and_sweeps() {
    let d = scratch("plan-all");
    let said = ok_line(
        "plan all --throttles 15,30 --points 4 --samples 3 --sweeps --seed 2 --out all.plan",
        &d,
    );
    let one = sharded_alike("all.plan", &[5], &d);
    let merged = String::from_utf8(one).unwrap();
    let recs = records_without(&merged, &[]);
    assert!(said.contains(&format!("{} cases", recs.len())), "{said}");
    // 5 upshifts × 2 throttles × (4 points + 3 variants + each Table 2 parameter's grid).
    assert_eq!(recs.len(), 718, "{said}");
    let count = |shift: &str, thr: f64, stage: &str| {
        recs.iter()
            .filter(|v| v["shift"] == shift && v["throttle_pct"] == thr && v["stage"] == stage)
            .count()
    };
    for u in ["D1D2", "D2D3", "D3D4", "D4D5", "D5D6"] {
        for t in [15.0, 30.0] {
            assert_eq!(count(u, t, "design"), 4, "{u} {t}");
            assert_eq!(count(u, t, "robust"), 3, "{u} {t}");
            assert!(count(u, t, "sweep") > 40, "{u} {t}");
        }
    }
    // Its D2D3 design at 30 % is `plan design`'s, its variants `plan robust`'s, record for record.
    ok_line(
        "plan design --shift D2D3 --throttle 30 --points 4 --seed 2 --out d.plan",
        &d,
    );
    ok_line(
        "plan robust --shift D2D3 --throttle 30 --samples 3 --seed 2 --out r.plan",
        &d,
    );
    let of = |stage: &str| -> Vec<serde_json::Value> {
        records_without(&merged, &["run", "plan", "case", "stage"])
            .into_iter()
            .zip(&recs)
            .filter(|(_, v)| {
                v["shift"] == "D2D3" && v["throttle_pct"] == 30.0 && v["stage"] == stage
            })
            .map(|(x, _)| x)
            .collect()
    };
    let single = |plan: &str| {
        records_without(
            &String::from_utf8(sharded(plan, 1, &d)).unwrap(),
            &["run", "plan", "case", "stage"],
        )
    };
    assert_eq!(of("design"), single("d.plan"));
    assert_eq!(of("robust"), single("r.plan"));
    // The best per upshift over both throttles, into one values file with every upshift's.
    let said = ok_line(
        "merge all.plan-1-of-5.jsonl all.plan-2-of-5.jsonl all.plan-3-of-5.jsonl all.plan-4-of-5.jsonl all.plan-5-of-5.jsonl --out m.jsonl --plan all.plan --best best.toml",
        &d,
    );
    for u in ["D1D2", "D2D3", "D3D4", "D4D5", "D5D6"] {
        assert!(said.contains(&format!("{u} case")), "{said}");
    }
    assert!(said.contains("mean objective over 2 throttles"), "{said}");
    // One values file with every upshift's chosen point (a design's or a sweep's).
    let best = fs::read_to_string(d.join("best.toml")).unwrap();
    for u in ["D1D2", "D2D3", "D3D4", "D4D5", "D5D6"] {
        assert!(
            best.lines()
                .any(|l| l.starts_with("scmwf_") && l.contains(&format!("_{u}"))),
            "{u}: {best}"
        );
    }
    ok_line("report m.jsonl --out r.html", &d);
    let page = fs::read_to_string(d.join("r.html")).unwrap();
    for id in ["sweeps", "optimum", "sensitivity", "robustness"] {
        assert!(page.contains(&format!("<section id=\"{id}\">")), "{id}");
    }
    assert!(page.contains("<h3>D4D5 at 15 %</h3>"));
}
