//! Divan benchmarks: `cargo bench -p host-sim`. The figures the issues ask for are printed by
//! `cargo xtask bench`; these give the distributions.
use calibration_map::{Calibration, Upshift};
use firmware::{CalSource, Controller, Inputs, Selector};
use host_sim::batch::{Prepared, ShiftCase};
use host_sim::bench::mid_shift_plant;

fn main() {
    divan::main();
}

/// One plant step mid-shift (two elements slipping), averaged over 800 steps.
#[divan::bench(sample_count = 50)]
fn plant_800_steps_mid_shift(b: divan::Bencher) {
    let (plant, inp) = mid_shift_plant();
    b.with_inputs(|| plant.clone()).bench_local_refs(|p| {
        for _ in 0..800 {
            p.step(&inp);
        }
    });
}

/// One controller tick rolling in D3.
#[divan::bench]
fn controller_tick(b: divan::Bencher) {
    let mut c = Controller::new(Calibration::DEFAULT, CalSource::Flash, 1);
    c.assume_engaged(calibration_map::Gear::D3);
    let i = Inputs {
        engine_speed_rpm: 2000.0,
        turbine_speed_rpm: 1900.0,
        output_speed_rpm: 1163.0,
        throttle_pct: 30.0,
        engine_torque_nm: 90.0,
        selector: Selector::D,
        ..Inputs::default()
    };
    b.bench_local(|| c.step(divan::black_box(&i)));
}

/// A whole D2D3 shift in the loop from the settled state, with its evaluation.
#[divan::bench(sample_count = 30)]
fn d2d3_shift(b: divan::Bencher) {
    let p = Prepared::new(ShiftCase::new(Upshift::D2D3, 30.0), Calibration::DEFAULT);
    b.bench_local(|| p.run(&Calibration::DEFAULT));
}
