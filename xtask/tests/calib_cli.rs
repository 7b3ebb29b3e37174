//! `cargo xtask calib …` as a calibration engineer runs it: round trips, refusals, and files
//! that are written whole or not at all.
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn xtask(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run xtask")
}

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const TUNED: &str = "scmwf_bar_D2D3FillOC1FP = 2.3\nscmwf_ms_D2D3FillOC1FT = 190\nscmwf_bardt_D2D3SPOC1Ramp = -1.25e-3\nscmwf_rpm_D2D3UpLine = [440, 470, 520, 840, 1270, 1940]\n";

#[test]
fn values_to_hex_to_values_to_hex_is_byte_identical() {
    let d = scratch("roundtrip");
    fs::write(d.join("tuned.toml"), TUNED).unwrap();
    let o = xtask(
        &["calib", "hex", "--values", "tuned.toml", "--out", "a.hex"],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = xtask(&["calib", "read", "a.hex"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let read = String::from_utf8(o.stdout).unwrap();
    assert!(
        read.contains("scmwf_bar_D2D3FillOC1FP = [2.3, 2.3] "),
        "{read}"
    );
    fs::write(d.join("read.toml"), &read).unwrap();
    let o = xtask(
        &["calib", "hex", "--values", "read.toml", "--out", "b.hex"],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        fs::read(d.join("a.hex")).unwrap(),
        fs::read(d.join("b.hex")).unwrap()
    );
    // Only the changed values, too.
    let o = xtask(&["calib", "read", "--changed", "a.hex"], &d);
    let changed = String::from_utf8(o.stdout).unwrap();
    assert_eq!(
        changed.lines().filter(|l| l.starts_with("scmwf_")).count(),
        4,
        "{changed}"
    );
}

#[test]
fn verify_accepts_good_images_and_says_why_it_refuses_others() {
    let d = scratch("verify");
    fs::write(d.join("empty.toml"), "").unwrap();
    assert!(xtask(
        &["calib", "hex", "--values", "empty.toml", "--out", "d.hex"],
        &d
    )
    .status
    .success());
    let o = xtask(&["calib", "verify", "d.hex"], &d);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("OK: layout 0x"));
    // Corrupt one data byte of the payload, fixing up the record checksum so only the CRC
    // check can catch it.
    let text = fs::read_to_string(d.join("d.hex")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let l = &mut lines[3];
    let mut bytes: Vec<u8> = (1..l.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&l[i..i + 2], 16).unwrap())
        .collect();
    let n = bytes.len();
    bytes[6] ^= 0x01;
    let sum: u8 = bytes[..n - 1].iter().fold(0u8, |a, b| a.wrapping_add(*b));
    bytes[n - 1] = sum.wrapping_neg();
    *l = format!(
        ":{}",
        bytes.iter().map(|b| format!("{b:02X}")).collect::<String>()
    );
    fs::write(d.join("bad.hex"), lines.join("\n") + "\n").unwrap();
    let o = xtask(&["calib", "verify", "bad.hex"], &d);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("CRC-32"), "{}", stderr(&o));
}

#[test]
fn diff_lists_changed_parameters_with_old_and_new_values() {
    let d = scratch("diff");
    fs::write(d.join("empty.toml"), "").unwrap();
    fs::write(d.join("tuned.toml"), TUNED).unwrap();
    assert!(xtask(
        &["calib", "hex", "--values", "empty.toml", "--out", "a.hex"],
        &d
    )
    .status
    .success());
    assert!(xtask(
        &["calib", "hex", "--values", "tuned.toml", "--out", "b.hex"],
        &d
    )
    .status
    .success());
    let o = xtask(&["calib", "diff", "a.hex", "b.hex"], &d);
    assert!(o.status.success());
    let out = String::from_utf8(o.stdout).unwrap();
    assert!(out.starts_with("4 parameter(s) differ"), "{out}");
    assert!(
        out.contains("scmwf_bar_D2D3FillOC1FP: [2.4, 2.4] → [2.3, 2.3] bar"),
        "{out}"
    );
}

#[test]
fn every_class_of_bad_input_is_refused_and_nothing_is_written() {
    let d = scratch("bad");
    fs::write(d.join("keep.hex"), "precious\n").unwrap();
    let cases: [(&str, &str); 6] = [
        ("scmwf_bar_D2D3FillOC1PF = 2.3\n", "bad.toml:1: unknown parameter scmwf_bar_D2D3FillOC1PF (did you mean scmwf_bar_D2D3FillOC1FP?)"),
        ("scmwf_bar_D2D3FillOC1FP = 2.3\nscmwf_bar_D2D3FillOC1FP = 2.4\n", "bad.toml:2: not valid TOML: duplicate key"),
        ("scmwf_ms_D2D3FillOC1FT = \"200\"\n", "bad.toml:1: scmwf_ms_D2D3FillOC1FT: expected a number (every load) or an array of 2 numbers"),
        ("\n\nscmwf_bar_D2D3FillOC1KP = 9\n", "bad.toml:3: scmwf_bar_D2D3FillOC1KP = 9: outside the allowed range [0.5, 3] bar"),
        ("scmwf_bardt_D2D3SPOC1Ramp = nan\n", "bad.toml:1: scmwf_bardt_D2D3SPOC1Ramp = NaN: not a finite number"),
        ("scmwf_rpm_D2D3UpLine = [1, 2, 3]\n", "expected an array of 6 numbers, found 3"),
    ];
    for (text, want) in cases {
        fs::write(d.join("bad.toml"), text).unwrap();
        for out in ["new.hex", "keep.hex"] {
            let o = xtask(&["calib", "hex", "--values", "bad.toml", "--out", out], &d);
            assert_eq!(o.status.code(), Some(1), "{text}");
            assert!(stderr(&o).contains(want), "{text}: {}", stderr(&o));
        }
        assert!(
            !d.join("new.hex").exists(),
            "{text}: partial output written"
        );
        assert_eq!(
            fs::read_to_string(d.join("keep.hex")).unwrap(),
            "precious\n",
            "{text}: existing output touched"
        );
    }
    let leftovers: Vec<_> = fs::read_dir(&d)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left behind");
}

#[test]
fn a2l_is_written_and_names_every_parameter() {
    let d = scratch("a2l");
    let o = xtask(&["calib", "a2l", "--out", "cal.a2l"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = fs::read_to_string(d.join("cal.a2l")).unwrap();
    for p in calibration_map::params() {
        assert!(text.contains(&format!(" {p} ")), "{p} missing");
    }
}

#[test]
fn the_generated_parameter_reference_is_current() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf();
    let o = xtask(&["calib", "docs", "--check"], &root);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// The case: `calib hex --values F --out F` replaced the values file with HEX.
#[test]
fn a_hex_over_its_own_values_file_is_refused_and_the_values_survive() {
    let d = scratch("out-is-in");
    let text = "scmwf_bar_D2D3FillOC1FP = 2.3\n";
    fs::write(d.join("v.toml"), text).unwrap();
    for out in ["v.toml", "./v.toml", "../out-is-in/v.toml"] {
        let o = xtask(&["calib", "hex", "--values", "v.toml", "--out", out], &d);
        assert_eq!(o.status.code(), Some(1), "{out}");
        assert!(
            stderr(&o).contains("refusing to write over the input"),
            "{out}: {}",
            stderr(&o)
        );
        assert_eq!(fs::read_to_string(d.join("v.toml")).unwrap(), text);
    }
    let o = xtask(
        &[
            "calib",
            "hex",
            "--values",
            "v.toml",
            "--out",
            "no-such-dir/x.hex",
        ],
        &d,
    );
    assert!(stderr(&o).contains("does not exist"), "{}", stderr(&o));
}

#[test]
fn dcm_carries_the_calibration_and_reads_back_to_the_same_image() {
    let d = scratch("dcm");
    fs::write(d.join("tuned.toml"), TUNED).unwrap();
    let run = |args: &[&str]| {
        let o = xtask(args, &d);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    };
    run(&[
        "calib",
        "dcm",
        "--values",
        "tuned.toml",
        "--out",
        "tuned.dcm",
    ]);
    run(&[
        "calib",
        "hex",
        "--values",
        "tuned.toml",
        "--out",
        "toml.hex",
    ]);
    run(&["calib", "hex", "--values", "tuned.dcm", "--out", "dcm.hex"]);
    assert_eq!(
        fs::read(d.join("toml.hex")).unwrap(),
        fs::read(d.join("dcm.hex")).unwrap(),
        "DCM -> hex is TOML -> hex"
    );
    // A DCM written from a DCM is the same file (but its header line naming the source).
    run(&[
        "calib",
        "dcm",
        "--values",
        "tuned.dcm",
        "--out",
        "again.dcm",
    ]);
    let body = |f: &str| {
        let t = fs::read_to_string(d.join(f)).unwrap();
        t.lines().skip(1).collect::<Vec<_>>().join("\n")
    };
    assert_eq!(body("tuned.dcm"), body("again.dcm"));
    run(&[
        "calib",
        "cdfx",
        "--values",
        "tuned.dcm",
        "--out",
        "tuned.cdfx",
    ]);
    let x = fs::read_to_string(d.join("tuned.cdfx")).unwrap();
    assert!(x.contains("<SHORT-NAME>scmwf_bar_D2D3FillOC1FP</SHORT-NAME>"));
}

#[test]
fn a_bad_dcm_is_refused_as_a_bad_values_file_is_and_nothing_is_written() {
    let d = scratch("dcm-bad");
    let fp = "scmwf_bar_D2D3FillOC1FP";
    let up = "scmwf_rpm_D2D3UpLine";
    let head = "KONSERVIERUNG_FORMAT 2.0\n";
    // The same mistake as DCM and as TOML, and what both errors must say besides file:line.
    let cases = [
        (
            format!("{head}FESTWERT {fp}\n  WERT 9\nEND\n"),
            format!("{fp} = 9\n"),
            format!("{fp} = 9: outside the allowed range [1, 5] bar"),
        ),
        (
            format!("{head}FESTWERT {fp}X\n  WERT 2\nEND\n"),
            format!("{fp}X = 2\n"),
            format!("unknown parameter {fp}X (did you mean {fp}?)"),
        ),
        (
            format!("{head}GRUPPENKENNLINIE {up} 6\n  WERT 1 2 3\nEND\n"),
            format!("{up} = [1, 2, 3]\n"),
            format!("{up}: expected"),
        ),
    ];
    for (k, (dcm, toml, says)) in cases.iter().enumerate() {
        let (fd, ft) = (format!("bad{k}.dcm"), format!("bad{k}.toml"));
        fs::write(d.join(&fd), dcm).unwrap();
        fs::write(d.join(&ft), toml).unwrap();
        for f in [&fd, &ft] {
            let o = xtask(&["calib", "hex", "--values", f, "--out", "x.hex"], &d);
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(1), "{f}: {e}");
            assert!(
                e.contains(&format!("{f}:")) && e.contains(says.as_str()),
                "{f}: {e}"
            );
            assert!(!d.join("x.hex").exists());
        }
    }
}
