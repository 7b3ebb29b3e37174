//! `cargo xtask firmware build | qemu`: the controller as a Cortex-M4F program.
//!
//! Build: Debian's `rustc-web` (its `rust-web-src` is the library source `-Zbuild-std=core`
//! needs; rustup toolchains cannot use it), `RUSTC=/usr/bin/rustc RUSTC_BOOTSTRAP=1`, linked by
//! `arm-none-eabi-ld` with cortex-m-rt's `link.x` and a memory map generated from
//! calibration-map. The production build uses `panic-never`: it links only if no panic path
//! survives. The `defmt` build is built too, to prove it links.
//!
//! QEMU: the host records a whole drive (NP→D, D1..D6, coasting down to a stop) in the loop
//! with the plant, at a 10 ms task period, with faults that heal injected along the way (the
//! oil sensor open, output-speed dropouts and a loss, the engine frame lost, a noisy turbine
//! reading), so
//! that the diagnosis runs on the target too; the target replays those inputs and folds every
//! output into a CRC-32, and the host does the same with the same controller. The program runs
//! twice under `mps2-an386`: with `-icount shift=0` for the checksums, and with
//! `-icount shift=7` for instruction counts, read off SysTick and calibrated against 1000 nops.

use std::path::{Path, PathBuf};
use std::process::Command;

use calibration_map::{encode_region, Calibration};
use firmware::{replay, Controller};
use host_sim::faults::FaultSpec;
use host_sim::mil::Loop;
use host_sim::plant::params::PlantParams;
use host_sim::scenario::Scenario;

/// Task period of the recorded drive (ms).
pub const PERIOD_MS: u32 = 10;
const TARGET: &str = "thumbv7em-none-eabihf";
const DEBIAN_RUSTC: &str = "/usr/bin/rustc";
const QEMU_TIMEOUT_S: &str = "300";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(PathBuf::from)
        .unwrap_or_default()
}

/// Where the target builds and their artefacts go.
pub fn out_dir() -> PathBuf {
    root().join("target").join("firmware")
}

/// The faults of the recorded drive: each heals, so the drive goes on (s).
fn drive_faults() -> Vec<FaultSpec> {
    let f = |target: &str, kind: &str, t_s: f64, until_s: f64, value: Option<f64>| FaultSpec {
        target: target.into(),
        kind: kind.into(),
        t_s,
        until_s: Some(until_s),
        value,
        burst_s: (kind == "dropout").then_some(0.03),
        every_s: (kind == "dropout").then_some(0.25),
    };
    vec![
        f("oil_temp", "loss", 8.0, 10.0, None),
        f("output_speed", "dropout", 16.0, 17.0, None),
        f("output_speed", "loss", 20.0, 20.6, None),
        f("engine_speed", "loss", 24.0, 24.5, None),
        f("turbine_speed", "noise", 30.0, 32.0, Some(150.0)),
    ]
}

/// Records the controller inputs of a whole drive, one record per controller tick.
pub fn record_drive() -> Vec<u8> {
    let mut scenario = Scenario::d1_to_d6_and_back(PERIOD_MS);
    scenario.faults = drive_faults();
    let mut l = Loop::new(
        &scenario,
        Calibration::DEFAULT,
        firmware::CalSource::Flash,
        &PlantParams::default(),
    );
    let mut bytes = Vec::new();
    let h = PlantParams::default().step_s;
    while l.time_s() + 0.5 * h < scenario.duration_s {
        l.step(&scenario);
        if let Some(i) = l.tick_inputs {
            bytes.extend_from_slice(&replay::encode(&i));
        }
    }
    bytes
}

/// The host's replay: checksum, ticks, and the fault codes its diagnosis recorded.
pub fn host_replay(records: &[u8]) -> (u32, u64, Vec<&'static str>) {
    let mut c = Controller::from_region(&firmware::calibration::DEFAULT_REGION, PERIOD_MS);
    let mut state = replay::CHECKSUM_INIT;
    let mut ticks = 0;
    for r in records.chunks_exact(replay::RECORD_LEN) {
        if let Ok(r) = <&[u8; replay::RECORD_LEN]>::try_from(r) {
            state = replay::fold(state, &c.step(&replay::decode(r)));
            ticks += 1;
        }
    }
    let codes = c
        .fault_memory()
        .records()
        .iter()
        .map(|r| r.fault.code())
        .collect();
    (replay::finish(state), ticks, codes)
}

fn run(cmd: &mut Command, what: &str) -> Result<String, String> {
    let out = cmd
        .output()
        .map_err(|e| format!("{what}: cannot start: {e}"))?;
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    if !out.status.success() {
        return Err(format!(
            "{what} failed ({}):\n{}{}",
            out.status,
            text,
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    Ok(text)
}

fn cross(defmt: bool, inputs: &Path) -> Result<PathBuf, String> {
    if !Path::new(DEBIAN_RUSTC).exists() {
        return Err(format!(
            "{DEBIAN_RUSTC} not found: install Debian's toolchain (apt-get install -y rustc-web cargo-web rust-web-src binutils-arm-none-eabi qemu-system-arm)"
        ));
    }
    let manifest = root().join("firmware-app").join("Cargo.toml");
    let target_dir = out_dir().join(if defmt { "defmt" } else { "plain" });
    let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    // From the program's own directory, so that its .cargo/config.toml (linker, link.x) applies.
    cmd.current_dir(root().join("firmware-app"))
        .arg("build")
        .arg("--release")
        .arg("-Zbuild-std=core")
        .arg("--target")
        .arg(TARGET)
        .arg("--manifest-path")
        .arg(&manifest)
        .arg("--target-dir")
        .arg(&target_dir)
        .env("RUSTC", DEBIAN_RUSTC)
        .env("RUSTC_BOOTSTRAP", "1")
        .env("FIRMWARE_APP_INPUTS", inputs)
        .env_remove("RUSTFLAGS")
        .env_remove("CARGO_ENCODED_RUSTFLAGS");
    if defmt {
        cmd.arg("--features").arg("defmt");
        cmd.env(
            "CARGO_TARGET_THUMBV7EM_NONE_EABIHF_RUSTFLAGS",
            "-C link-arg=-Tdefmt.x",
        );
    }
    run(
        &mut cmd,
        if defmt {
            "target build (defmt)"
        } else {
            "target build"
        },
    )?;
    Ok(target_dir.join(TARGET).join("release").join("firmware-app"))
}

/// `firmware build`: records the drive, builds the plain and the defmt program.
pub fn build() -> Result<(PathBuf, Vec<u8>, String), String> {
    let dir = out_dir();
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let records = record_drive();
    let inputs = dir.join("drive.bin");
    host_sim::outfile::write_atomic(&inputs, &records)
        .map_err(|e| format!("{}: {e}", inputs.display()))?;
    let elf = cross(false, &inputs)?;
    cross(true, &inputs)?;
    let sizes = section_sizes(&elf)?;
    let msg = format!(
        "built {} for {TARGET} (panic-never: no panic path) and the defmt variant\nflash_bytes: {}\nstatic_ram_bytes: {}\nrecorded_ticks: {}\n",
        elf.display(),
        sizes.flash,
        sizes.ram,
        records.len() / replay::RECORD_LEN
    );
    Ok((elf, records, msg))
}

/// Section sizes of the program.
pub struct Sizes {
    /// Flash: code, read-only data, data initialisers and the calibration region (not the
    /// recorded drive the QEMU program replays: its own `.replay` section, above them).
    pub flash: u64,
    /// Static RAM: .data and .bss.
    pub ram: u64,
    pub calibration: u64,
}

fn section_sizes(elf: &Path) -> Result<Sizes, String> {
    let text = run(
        Command::new("arm-none-eabi-size").arg("-A").arg(elf),
        "arm-none-eabi-size",
    )?;
    let mut s = Sizes {
        flash: 0,
        ram: 0,
        calibration: 0,
    };
    for line in text.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() < 3 {
            continue;
        }
        let size: u64 = f[1].parse().unwrap_or(0);
        match f[0] {
            ".vector_table" | ".text" | ".rodata" => s.flash += size,
            ".data" => {
                s.flash += size;
                s.ram += size;
            }
            ".bss" | ".uninit" => s.ram += size,
            ".calibration" => {
                s.calibration = size;
                s.flash += size;
            }
            _ => {}
        }
    }
    Ok(s)
}

fn qemu(elf: &Path, shift: u32) -> Result<String, String> {
    run(
        Command::new("timeout")
            .arg(QEMU_TIMEOUT_S)
            .arg("qemu-system-arm")
            .args([
                "-machine",
                "mps2-an386",
                "-cpu",
                "cortex-m4",
                "-nographic",
                "-monitor",
                "none",
                "-serial",
                "none",
                "-semihosting-config",
                "enable=on,target=native",
                "-icount",
                &format!("shift={shift}"),
                "-kernel",
            ])
            .arg(elf),
        &format!("qemu (icount shift={shift})"),
    )
}

fn field(text: &str, key: &str) -> Option<String> {
    text.lines().find_map(|l| {
        l.strip_prefix(key)
            .and_then(|r| r.strip_prefix(": "))
            .map(|v| v.trim().to_string())
    })
}

fn num(text: &str, key: &str) -> Result<u64, String> {
    field(text, key)
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| format!("target did not report {key}:\n{text}"))
}

/// `firmware qemu`: build, replay on the target, compare with the host. Err if they differ.
pub fn qemu_run() -> Result<String, String> {
    let (elf, records, build_msg) = build()?;
    let (host, host_ticks, codes) = host_replay(&records);
    let functional = qemu(&elf, 0)?;
    let counting = qemu(&elf, 7)?;
    let target = field(&functional, "target_checksum")
        .ok_or_else(|| format!("no checksum from the target:\n{functional}"))?;
    let ticks = num(&functional, "ticks")?;
    let per_1000 = num(&counting, "systick_per_1000_nops")?.max(1);
    let max = num(&counting, "systick_max_per_tick")?;
    let sum = num(&counting, "systick_sum")?;
    let to_instr = |counts: f64| counts * 1000.0 / per_1000 as f64;
    let sizes = section_sizes(&elf)?;
    // The firmware's .calibration section must be the tools' default image, byte for byte.
    let section = out_dir().join("calibration.bin");
    run(
        Command::new("arm-none-eabi-objcopy")
            .args(["-O", "binary", "--only-section=.calibration"])
            .arg(&elf)
            .arg(&section),
        "arm-none-eabi-objcopy",
    )?;
    let bytes = std::fs::read(&section).map_err(|e| format!("{}: {e}", section.display()))?;
    let matches = bytes[..] == encode_region(&Calibration::DEFAULT)[..];
    let host_hex = format!("0x{host:08x}");
    let mut out = String::new();
    out.push_str(build_msg.lines().next().unwrap_or(""));
    out.push('\n');
    out.push_str(&format!(
        "target_checksum: {target}\nhost_checksum: {host_hex}\n"
    ));
    out.push_str(&format!("ticks: {ticks}\n"));
    out.push_str(&format!(
        "faults_in_drive: {} (the host's fault memory after the drive; the checksum folds every reaction)\n",
        codes.join(" ")
    ));
    out.push_str(&format!(
        "max_instructions_per_tick: {:.0}\n",
        to_instr(max as f64)
    ));
    out.push_str(&format!(
        "mean_instructions_per_tick: {:.0}\n",
        to_instr(sum as f64 / ticks.max(1) as f64)
    ));
    out.push_str(&format!("flash_bytes: {}\n", sizes.flash));
    out.push_str(&format!("static_ram_bytes: {}\n", sizes.ram));
    out.push_str(&format!(
        "controller_state_bytes: {}\n",
        field(&functional, "controller_state_bytes").unwrap_or_default()
    ));
    out.push_str(&format!("recorded_inputs_bytes: {}\n", records.len()));
    out.push_str(&format!(
        "calibration_source: {}\n",
        field(&functional, "calibration").unwrap_or_default()
    ));
    out.push_str(&format!(
        "calibration_section_matches_default_image: {matches}\n"
    ));
    if target != host_hex || ticks != host_ticks || !matches {
        return Err(format!("{out}target and host disagree"));
    }
    Ok(out)
}

/// Whether this machine has the target toolchain and QEMU (the tests that need them say they
/// are skipped without).
pub fn target_tools_present() -> bool {
    Path::new(DEBIAN_RUSTC).exists()
        && Command::new("qemu-system-arm")
            .arg("--version")
            .output()
            .is_ok()
}

/// QEMU running `elf` on the `mps2-an386` with UART0 on its stdin/stdout, semihosting on and,
/// with `icount_shift`, instruction counting (what SysTick then measures is instructions).
pub fn qemu_on_stdio(elf: &Path, icount_shift: Option<u32>) -> Command {
    let mut c = Command::new("qemu-system-arm");
    c.args([
        "-machine",
        "mps2-an386",
        "-cpu",
        "cortex-m4",
        "-display",
        "none",
        "-monitor",
        "none",
        "-serial",
        "stdio",
        "-semihosting-config",
        "enable=on,target=native",
    ]);
    if let Some(shift) = icount_shift {
        c.arg("-icount").arg(format!("shift={shift}"));
    }
    c.arg("-kernel").arg(elf);
    c
}
