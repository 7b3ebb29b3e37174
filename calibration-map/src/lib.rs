//! The one definition of every calibration parameter of the shift controller, and of the flash
//! image that carries them.
//!
//! # Layers
//! - [`table`]: **the** declaration. One entry per parameter: name, unit, range, default,
//!   description, and (by its position) its place in the image. Generates the `#[repr(C)]`
//!   [`Calibration`] struct that the firmware reads.
//! - [`desc`]: descriptors and the flat view: [`params`] iterates every named parameter,
//!   [`find`] looks one up by its full name.
//! - [`image`]: the region layout (header with magic, layout id, length, CRC-32), its base
//!   address and size, and encoding. **API Boundary:** tools and firmware meet here.
//! - [`validate`]: the checks every image passes before use, with errors that name the
//!   parameter, the value and the allowed range.
//!
//! # Contract
//! A [`Calibration`] obtained from [`validate::validate_region`] has every word finite and in
//! range; accessors here never panic.
//!
//! `no_std`, no allocation; `serde` derives behind the `serde` feature.
#![no_std]
#![deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[cfg(feature = "std")]
pub mod cdfx;
pub mod crc32;
#[cfg(feature = "std")]
pub mod dcm;
pub mod desc;
pub mod image;
pub mod keys;
pub mod table;
pub mod validate;
#[cfg(feature = "std")]
pub mod values;

pub use desc::{find, params, Kind, Param, Unit};
pub use image::{encode_region, CAL_BASE_ADDRESS, CAL_REGION_SIZE, LAYOUT_ID};
pub use keys::{Element, Gear, Upshift};
pub use table::{
    AdaptCal, AdaptShiftCal, Calibration, ConverterCal, ElementCal, GearCal, OtherShiftCal,
    PlausibilityCal, ScheduleCal, ShiftCtlCal, UpshiftCal, GROUPS, PAYLOAD_LEN,
};
pub use validate::{validate_region, ImageError};

/// A curve over a two-point load axis (UpLoadAxis, AdptLoadAxis) read at high-load share
/// `share` (0 at or below the part-load point, 1 at or above the high-load point; a share that
/// is not a number reads as part load):
/// the points interpolated, each point exactly at its end and a flat curve its value anywhere.
pub fn on_load(curve: &[f32; 2], share: f32) -> f32 {
    let [part, high] = *curve;
    if share >= 1.0 {
        high
    } else if share > 0.0 {
        part + share * (high - part)
    } else {
        part
    }
}

impl Calibration {
    /// The Table 2 set of an upshift.
    pub const fn upshift(&self, u: Upshift) -> &UpshiftCal {
        u.pick(&self.upshift)
    }
    /// An element's characteristics.
    pub const fn element(&self, e: Element) -> &ElementCal {
        e.pick(&self.element)
    }
    /// A gear's ratio and torque factors (`None` for N).
    pub const fn gear(&self, g: Gear) -> Option<&GearCal> {
        g.pick_ratio(&self.gear)
    }
    /// Shared shift-control settings.
    pub const fn shift_ctl(&self) -> &ShiftCtlCal {
        let [s] = &self.shift_ctl;
        s
    }
    /// The shift schedule.
    pub const fn schedule(&self) -> &ScheduleCal {
        let [s] = &self.schedule;
        s
    }
    /// Converter torque-ratio estimate.
    pub const fn converter(&self) -> &ConverterCal {
        let [s] = &self.converter;
        s
    }
    /// Garage shifts and the shifts without a Table 2 set.
    pub const fn other(&self) -> &OtherShiftCal {
        let [s] = &self.other;
        s
    }
    /// Adaptation settings.
    pub const fn adapt(&self) -> &AdaptCal {
        let [s] = &self.adapt;
        s
    }
    /// An upshift's adaptation thresholds.
    pub const fn adapt_shift(&self, u: Upshift) -> &AdaptShiftCal {
        u.pick(&self.adapt_shift)
    }
    /// Sensor plausibility.
    pub const fn plausibility(&self) -> &PlausibilityCal {
        let [s] = &self.plausibility;
        s
    }
}

impl GearCal {
    /// Torque carried by `e` per N·m of turbine torque in this gear.
    pub const fn torque_factor(&self, e: Element) -> f32 {
        match e {
            Element::C1 => self.trq_fac_c1,
            Element::C2 => self.trq_fac_c2,
            Element::C3 => self.trq_fac_c3,
            Element::B1 => self.trq_fac_b1,
            Element::B2 => self.trq_fac_b2,
        }
    }
}

impl ScheduleCal {
    /// Upshift line leaving `u.from_gear()`.
    pub const fn up_line(&self, u: Upshift) -> &[f32; 6] {
        match u {
            Upshift::D1D2 => &self.up_d1d2_rpm,
            Upshift::D2D3 => &self.up_d2d3_rpm,
            Upshift::D3D4 => &self.up_d3d4_rpm,
            Upshift::D4D5 => &self.up_d4d5_rpm,
            Upshift::D5D6 => &self.up_d5d6_rpm,
        }
    }
    /// Downshift line back across `u` (from `u.to_gear()` to `u.from_gear()`).
    pub const fn down_line(&self, u: Upshift) -> &[f32; 6] {
        match u {
            Upshift::D1D2 => &self.dn_d2d1_rpm,
            Upshift::D2D3 => &self.dn_d3d2_rpm,
            Upshift::D3D4 => &self.dn_d4d3_rpm,
            Upshift::D4D5 => &self.dn_d5d4_rpm,
            Upshift::D5D6 => &self.dn_d6d5_rpm,
        }
    }
}

#[cfg(test)]
mod tests;
