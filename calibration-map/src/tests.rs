//! The table and the image, specified.
#![cfg(test)]
extern crate std;
use std::collections::BTreeSet;
use std::string::{String, ToString};
use std::vec::Vec;

use crate::desc::{set_word, word};
use crate::image::{layout_id_of, region_from_payload, HEADER_LEN, IMAGE_LEN};
use crate::validate::Rule;
use crate::*;

fn default_payload() -> [u8; PAYLOAD_LEN] {
    let mut p = [0xA5u8; PAYLOAD_LEN];
    Calibration::DEFAULT.encode(&mut p);
    p
}

/// Patches one value by name into the default payload and wraps it into a region.
fn region_with(name: &str, index: usize, v: f32) -> Region {
    region_with_all(&[(name, index, v)])
}

fn region_with_all(changes: &[(&str, usize, f32)]) -> Region {
    let mut p = default_payload();
    for &(name, index, v) in changes {
        set_word(&mut p, find(name).unwrap(), index, v);
    }
    region_from_payload(&p)
}

use crate::image::Region;

#[test]
fn the_default_image_validates_to_the_defaults() {
    let region = encode_region(&Calibration::DEFAULT);
    assert_eq!(validate_region(&region), Ok(Calibration::DEFAULT));
}

#[test]
fn names_are_unique_and_in_the_papers_style() {
    let names: Vec<String> = params().map(|p| p.to_string()).collect();
    let set: BTreeSet<&String> = names.iter().collect();
    assert_eq!(set.len(), names.len(), "duplicate names");
    for n in &names {
        assert!(n.starts_with("scmwf_"), "{n}");
        let unit = n.trim_start_matches("scmwf_").split('_').next().unwrap();
        assert!(
            Unit::ALL.iter().any(|u| u.tag() == unit),
            "{n}: unknown unit tag {unit}"
        );
        assert_eq!(find(n).map(|p| p.to_string()).as_deref(), Some(n.as_str()));
    }
    assert!(find("scmwf_bar_D2D3FillOC1").is_none());
    assert!(
        find("scmwf_ms_D2D3FillOC1FP").is_none(),
        "unit tag is part of the name"
    );
}

#[test]
fn every_upshift_has_the_eight_table2_parameters() {
    for u in Upshift::ALL {
        let s = u.name();
        for n in [
            std::format!("scmwf_bar_{s}FillOC1FP"),
            std::format!("scmwf_ms_{s}FillOC1FT"),
            std::format!("scmwf_bar_{s}FillOC1KP"),
            std::format!("scmwf_ms_{s}FillOC1KT"),
            std::format!("scmwf_bardt_{s}TPOG1P2Ramp"),
            std::format!("scmwf_bardt_{s}TPOG1P1Ramp"),
            std::format!("scmwf_bardt_{s}SPOC1Ramp"),
            std::format!("scmwf_ms_{s}SPOC1HoldTm"),
        ] {
            assert!(find(&n).is_some(), "{n} missing");
        }
    }
}

#[test]
fn layout_is_contiguous_in_declaration_order() {
    let mut next = 0;
    for p in params() {
        assert_eq!(p.offset(), next, "{p}: gap or overlap");
        next += p.size();
    }
    assert_eq!(next, PAYLOAD_LEN);
}

#[test]
fn defaults_are_inside_their_ranges() {
    let payload = default_payload();
    for p in params() {
        assert!(p.item.min < p.item.max, "{p}: empty range");
        for k in 0..p.item.len {
            let v = word(&payload, p, k);
            assert!(
                p.accepts(v),
                "{p}[{k}] = {v} outside [{}, {}]",
                p.item.min,
                p.item.max
            );
        }
        assert!(!p.item.description.trim().is_empty(), "{p}: no description");
    }
}

#[test]
fn every_curve_names_an_axis_of_its_length() {
    for p in params() {
        if let Kind::Curve { axis } = p.item.kind {
            let a = find(axis).unwrap_or_else(|| panic!("{p}: axis {axis} not declared"));
            assert_eq!(a.item.kind, Kind::Axis, "{p}: {axis} is not an axis");
            assert_eq!(a.item.len, p.item.len, "{p}: axis length");
        }
    }
}

#[test]
fn the_layout_id_follows_the_table() {
    assert_eq!(LAYOUT_ID, layout_id_of(GROUPS, PAYLOAD_LEN));
    // Change one range bound in a copy of the table: the id must change.
    let mut items: Vec<crate::desc::ItemDesc> = GROUPS[0].items.to_vec();
    items[0].max += 0.5;
    let items: &'static [crate::desc::ItemDesc] = std::boxed::Box::leak(items.into_boxed_slice());
    let mut groups: Vec<crate::desc::GroupDesc> = GROUPS.to_vec();
    groups[0].items = items;
    assert_ne!(LAYOUT_ID, layout_id_of(&groups, PAYLOAD_LEN));
    // Rename one instance.
    let mut groups: Vec<crate::desc::GroupDesc> = GROUPS.to_vec();
    groups[1].instances = &["X1", "C2", "C3", "B1", "B2"];
    assert_ne!(LAYOUT_ID, layout_id_of(&groups, PAYLOAD_LEN));
}

#[test]
fn a_changed_byte_anywhere_in_the_region_is_refused() {
    let good = encode_region(&Calibration::DEFAULT);
    for i in 0..good.len() {
        for flip in [0x01u8, 0x80] {
            let mut bad = good;
            bad[i] ^= flip;
            assert!(
                validate_region(&bad).is_err(),
                "byte {i} ^ {flip:#x} accepted"
            );
        }
    }
}

#[test]
fn header_errors_say_what_is_wrong() {
    let good = encode_region(&Calibration::DEFAULT);
    let erased = [0xFFu8; CAL_REGION_SIZE];
    assert!(matches!(
        validate_region(&erased),
        Err(ImageError::BadMagic { found: 0xFFFF_FFFF })
    ));
    assert!(matches!(
        validate_region(&good[..100]),
        Err(ImageError::RegionLength { found: 100 })
    ));
    let mut other_layout = good;
    other_layout[4] ^= 1;
    assert!(matches!(
        validate_region(&other_layout),
        Err(ImageError::LayoutMismatch { .. })
    ));
    let mut crc = good;
    crc[HEADER_LEN + 3] ^= 0x40;
    let e = validate_region(&crc).unwrap_err();
    assert!(matches!(e, ImageError::CrcMismatch { .. }), "{e}");
    let mut tail = good;
    tail[IMAGE_LEN + 7] = 0;
    let e = validate_region(&tail).unwrap_err();
    assert_eq!(
        e,
        ImageError::NotErased {
            offset: IMAGE_LEN + 7,
            found: 0
        }
    );
    assert!(e.to_string().contains("erased"), "{e}");
}

#[test]
fn value_errors_name_parameter_value_and_range() {
    let e = validate_region(&region_with("scmwf_bar_D2D3FillOC1FP", 0, 9.5)).unwrap_err();
    assert_eq!(
        e.to_string(),
        "scmwf_bar_D2D3FillOC1FP[0]: value 9.5 is outside the allowed range [1, 5] bar"
    );
    let e = validate_region(&region_with("scmwf_ms_D4D5FillOC1FT", 0, f32::NAN)).unwrap_err();
    assert_eq!(
        e.to_string(),
        "scmwf_ms_D4D5FillOC1FT[0]: value NaN is not finite"
    );
    let e = validate_region(&region_with("scmwf_pct_SchedThrAxis", 3, 10.0)).unwrap_err();
    assert_eq!(
        e.to_string(),
        "scmwf_pct_SchedThrAxis[3]: axis breakpoints must increase strictly"
    );
    let e = validate_region(&region_with("scmwf_rpm_D3D2DnLine", 2, 660.0)).unwrap_err();
    assert!(matches!(
        e,
        ImageError::Inconsistent {
            rule: Rule::DownshiftBelowUpshift,
            index: 2,
            ..
        }
    ));
    assert_eq!(
        e.to_string(),
        "scmwf_rpm_D3D2DnLine[2] must lie at least scmwf_rpm_SchedHystMin below scmwf_rpm_D2D3UpLine[2]"
    );
    let e = validate_region(&region_with_all(&[
        ("scmwf_bar_B2KissP", 0, 2.5),
        ("scmwf_bar_B2MaxP", 0, 2.0),
    ]))
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "scmwf_bar_B2KissP must be below scmwf_bar_B2MaxP"
    );
}

#[test]
fn the_papers_final_calibration_fits_the_ranges() {
    // Section 6 of the paper; either off-going ramp name may carry 7.5e-3.
    for (n, v) in [
        ("scmwf_bar_D2D3FillOC1FP", 2.3),
        ("scmwf_ms_D2D3FillOC1FT", 200.0),
        ("scmwf_bar_D2D3FillOC1KP", 1.3),
        ("scmwf_ms_D2D3FillOC1KT", 300.0),
        ("scmwf_bardt_D2D3TPOG1P1Ramp", 0.0075),
        ("scmwf_bardt_D2D3TPOG1P2Ramp", 0.0075),
        ("scmwf_bardt_D2D3SPOC1Ramp", -0.00125),
        ("scmwf_ms_D2D3SPOC1HoldTm", 250.0),
    ] {
        assert!(
            validate_region(&region_with(n, 0, v)).is_ok(),
            "{n} = {v} refused"
        );
    }
}

mod props {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Any in-range value of any scalar parameter round-trips through the image exactly.
        #[test]
        fn in_range_values_round_trip(idx in 0usize..1000, t in 0.0f32..=1.0) {
            let scalars: Vec<Param> = params().filter(|p| p.item.kind == Kind::Value).collect();
            let p = scalars[idx % scalars.len()];
            let v = p.item.min + (p.item.max - p.item.min) * t;
            let mut payload = default_payload();
            set_word(&mut payload, p, 0, v);
            match validate_region(&region_from_payload(&payload)) {
                Ok(cal) => {
                    let mut back = [0u8; PAYLOAD_LEN];
                    cal.encode(&mut back);
                    prop_assert_eq!(word(&back, p, 0).to_bits(), v.to_bits());
                }
                // Only a rule between parameters may refuse an in-range value.
                Err(e) => prop_assert!(matches!(e, ImageError::Inconsistent { .. }), "{}", e),
            }
        }

        /// Arbitrary bytes never validate by accident and never panic.
        #[test]
        fn random_regions_are_refused(bytes in proptest::collection::vec(any::<u8>(), CAL_REGION_SIZE)) {
            prop_assert!(validate_region(&bytes).is_err());
        }
    }
}

#[test]
fn a_load_curve_reads_its_points_at_their_ends_and_between_them_linearly() {
    let curve = [600.0, 150.0];
    assert_eq!(crate::on_load(&curve, 0.0), 600.0);
    assert_eq!(crate::on_load(&curve, 1.0), 150.0);
    assert_eq!(crate::on_load(&curve, 0.25), 487.5);
    // Outside the axis, each end's point; a share that is not a number reads as part load.
    assert_eq!(crate::on_load(&curve, -3.0), 600.0);
    assert_eq!(crate::on_load(&curve, 7.0), 150.0);
    assert_eq!(crate::on_load(&curve, f32::NAN), 600.0);
    // A flat curve is its value at every share, bit for bit (a set that does not follow the
    // load runs as the paper's scalar did).
    let flat = [-0.001_234_5; 2];
    for k in 0..=16 {
        assert_eq!(crate::on_load(&flat, k as f32 / 16.0), flat[0]);
    }
}
