//! Processor in the loop: the flashed image steers the plant from the Cortex-M4F (QEMU), and
//! the traces equal MIL's bit for bit. Needs Debian's target toolchain and QEMU (`.ci/run`
//! installs both); without them each test says it is skipped.
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Instant;

use calibration_map::{encode_region, Calibration, Upshift};
use host_sim::mil;
use host_sim::plant::params::PlantParams;
use host_sim::scenario::Scenario;
use xtask::pil::{self, Sabotage};
use xtask::{calib, hexfile};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The PIL program, built once for all tests (None: no target toolchain here).
fn elf() -> Option<&'static Path> {
    static ELF: OnceLock<Option<PathBuf>> = OnceLock::new();
    ELF.get_or_init(|| {
        if !xtask::firmware::target_tools_present() {
            eprintln!("skipped: no Debian rustc-web or qemu-system-arm (apt-get install rustc-web cargo-web rust-web-src binutils-arm-none-eabi qemu-system-arm)");
            return None;
        }
        Some(pil::elf().expect("build the PIL program"))
    })
    .as_deref()
}

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("pil-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn image(values: &Path, d: &Path) -> PathBuf {
    let hex = d.join("cal.hex");
    calib::hex(values, &hex).unwrap();
    hex
}

fn same_as_mil(hex: &Path, scenario: &Scenario) -> pil::PilRun {
    let elf = elf().unwrap();
    let p = pil::run_on_target(elf, hex, scenario).unwrap();
    let (cal, source) = pil::flashed_calibration(hex).unwrap();
    let m = mil::run(scenario, cal, source, &PlantParams::default());
    assert_eq!(
        pil::first_difference(&p.run.samples, &m.samples),
        None,
        "PIL and MIL differ"
    );
    p
}

#[test]
fn pil_equals_mil_on_d2d3_with_the_optimisers_values() {
    if elf().is_none() {
        return;
    }
    let d = scratch("d2d3");
    let values = root().join("fuzz/seeds/values_file/optimised.toml");
    let hex = image(&values, &d);
    let cal = calib::load_values(&values).unwrap();
    let scenario = Scenario::forced_upshift(Upshift::D2D3, 30.0, &cal);
    let p = same_as_mil(&hex, &scenario);
    // The target ran on the image it was flashed with.
    let (flash, layout, _, why) = p.hello;
    assert!(flash && why == 0 && layout == calibration_map::LAYOUT_ID);
    assert_eq!(p.cycles.len(), 3000, "one answer per 1 ms tick over 3 s");
    assert!(p.per_1000 > 0);
}

#[test]
fn the_papers_vehicle_test_d2_to_d5_as_pil_equals_mil() {
    if elf().is_none() {
        return;
    }
    let d = scratch("d2d5");
    std::fs::write(d.join("empty.toml"), "").unwrap();
    let hex = image(&d.join("empty.toml"), &d);
    let path = root().join("scenarios/d2-d5-sequence.toml");
    let scenario = Scenario::from_toml("d2-d5", &std::fs::read_to_string(path).unwrap()).unwrap();
    let p = same_as_mil(&hex, &scenario);
    let gears: Vec<_> = p.run.samples.iter().map(|s| s.gear).collect();
    assert!(gears.contains(&calibration_map::Gear::D5), "reaches D5");
}

#[test]
fn a_corrupted_or_foreign_image_runs_the_defaults_and_says_why() {
    if elf().is_none() {
        return;
    }
    let elf = elf().unwrap();
    let d = scratch("bad");
    let mut scenario = Scenario::forced_upshift(Upshift::D2D3, 30.0, &Calibration::DEFAULT);
    scenario.duration_s = 1.0;
    let good = encode_region(&Calibration::DEFAULT);
    // One payload byte flipped (the HEX record checksums written afresh), and the layout id
    // of another table.
    let mut flipped = good;
    flipped[100] ^= 0x01;
    let mut foreign = good;
    foreign[4] ^= 0xFF;
    for (name, region, code) in [("flipped", flipped, 5u8), ("foreign", foreign, 3u8)] {
        let hex = d.join(format!("{name}.hex"));
        std::fs::write(&hex, hexfile::encode(&region)).unwrap();
        let p = pil::run_on_target(elf, &hex, &scenario).unwrap();
        let (flash, _, _, why) = p.hello;
        assert!(!flash, "{name}: the target ran a refused image");
        assert_eq!(why, code, "{name}: {}", firmware::link::refusal_name(why));
        assert_eq!(p.cycles.len(), 1000, "{name}: the run completes");
    }
}

#[test]
fn a_link_that_stops_answering_ends_the_run_naming_the_tick() {
    if elf().is_none() {
        return;
    }
    let elf = elf().unwrap();
    let d = scratch("stall");
    std::fs::write(d.join("empty.toml"), "").unwrap();
    let hex = image(&d.join("empty.toml"), &d);
    let scenario = Scenario::forced_upshift(Upshift::D2D3, 30.0, &Calibration::DEFAULT);
    let e = pil::run_sabotaged(elf, &hex, &scenario, Sabotage::Garble(50))
        .err()
        .expect("a garbled frame ends the run");
    assert!(e.contains("tick 50") && e.contains("stopped"), "{e}");
    let t = Instant::now();
    let e = pil::run_sabotaged(elf, &hex, &scenario, Sabotage::Pause(50))
        .err()
        .expect("a frozen target ends the run");
    assert!(e.contains("tick 50") && e.contains("no answer"), "{e}");
    assert!(t.elapsed().as_secs() < 30, "bounded: {:?}", t.elapsed());
}

/// The diagnosis on the target meets a fault injected in the host's plant exactly as MIL's
/// does: C3's valve stuck exhausted, the shift taken back on the same tick.
#[test]
fn a_fault_in_the_plant_meets_the_same_diagnosis_on_the_target() {
    if elf().is_none() {
        return;
    }
    let d = scratch("fault");
    std::fs::write(d.join("empty.toml"), "").unwrap();
    let hex = image(&d.join("empty.toml"), &d);
    let path = root().join("scenarios/d2d3-c3-stuck-exhausted.toml");
    let scenario = Scenario::from_toml("c3", &std::fs::read_to_string(path).unwrap()).unwrap();
    let p = same_as_mil(&hex, &scenario);
    let last = p.run.samples.last().unwrap();
    assert_eq!(last.gear, calibration_map::Gear::D2);
    assert_eq!(
        last.fallback,
        firmware::Fallback::LimpHome(firmware::Fault::ShiftFlare)
    );
}
