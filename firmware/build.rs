//! Writes the default calibration region (header, payload, erased fill) for the `.calibration`
//! section, from the same table the tools use.
fn main() {
    let out = std::path::PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let region = calibration_map::encode_region(&calibration_map::Calibration::DEFAULT);
    std::fs::write(out.join("default_region.bin"), region).expect("write default region");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=../calibration-map/src");
}
