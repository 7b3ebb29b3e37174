//! The calibration region as an ECU offers it to a calibration tool over XCP: one segment at
//! the region's flash address with two pages — page 0 the reference page (the flashed image,
//! read-only), page 1 the working page in RAM (first the reference's copy).
//!
//! A write is checked against the range of every parameter it touches and refused
//! (out of range), nothing applied, if it breaks one; the header is write-protected. The
//! controller takes the page the ECU uses only at a safe point and only if it passes the whole
//! validation ([`CalibrationPages::ecu_calibration`]). The same code serves the host's virtual
//! ECU (`host-sim serve`) and the target's XCP program.

use calibration_map::desc::params;
use calibration_map::image::{
    payload_of, Region, CAL_BASE_ADDRESS, CAL_REGION_SIZE, HEADER_LEN, IMAGE_LEN,
};
use calibration_map::validate::{check_param, validate_payload};
use calibration_map::{encode_region, Calibration, ImageError};
use xcp::codes::*;
use xcp::slave::{MemError, Segment, Target};

/// The A2L's name, as GET_ID (ASAM-MC2 file name without path and extension) gives it.
pub const A2L_NAME: &str = "TcuShiftCalibration";
/// Page properties (GET_PAGE_INFO): the reference page readable by ECU and XCP, the working
/// page readable and writable by both.
pub const REFERENCE_PAGE_PROPERTIES: u8 = 0x0F;
pub const WORKING_PAGE_PROPERTIES: u8 = 0x3F;

/// The calibration segment's two pages and which of them ECU and tool use.
#[derive(Clone, Debug)]
pub struct CalibrationPages {
    reference: Region,
    working: Region,
    ecu_page: u8,
    xcp_page: u8,
    /// The ECU's page changed (a write to the page it uses, a switch, a copy) and has not been
    /// taken yet.
    pub pending: bool,
}

/// The offset of `len` bytes at `address` in the region, if they lie in it.
fn offset_of(address: u32, len: usize) -> Result<usize, MemError> {
    let at = address
        .checked_sub(CAL_BASE_ADDRESS)
        .ok_or(MemError::OutOfRange)? as usize;
    match at.checked_add(len) {
        Some(end) if end <= CAL_REGION_SIZE => Ok(at),
        _ => Err(MemError::OutOfRange),
    }
}

impl CalibrationPages {
    /// Both pages hold `cal`'s image; ECU and tool on the working page.
    pub fn new(cal: &Calibration) -> CalibrationPages {
        let reference = encode_region(cal);
        CalibrationPages {
            reference,
            working: reference,
            ecu_page: 1,
            xcp_page: 1,
            pending: false,
        }
    }

    fn page_bytes(&self, p: u8) -> &Region {
        if p == 0 {
            &self.reference
        } else {
            &self.working
        }
    }

    /// The calibration of the page the ECU uses, if it passes the firmware's validation.
    pub fn ecu_calibration(&self) -> Result<Calibration, ImageError> {
        let payload = payload_of(self.page_bytes(self.ecu_page)).unwrap_or(&[]);
        validate_payload(payload)
    }

    /// Whether the region holds `address` (for a target that serves other memory too).
    pub fn holds(address: u32) -> bool {
        offset_of(address, 1).is_ok()
    }
}

impl Target for CalibrationPages {
    fn read(&mut self, address: u32, _ext: u8, out: &mut [u8]) -> Result<(), MemError> {
        let at = offset_of(address, out.len())?;
        let src = self
            .page_bytes(self.xcp_page)
            .get(at..at.saturating_add(out.len()))
            .ok_or(MemError::OutOfRange)?;
        out.copy_from_slice(src);
        Ok(())
    }

    fn write(&mut self, address: u32, _ext: u8, data: &[u8]) -> Result<(), MemError> {
        let at = offset_of(address, data.len())?;
        let end = at.saturating_add(data.len());
        if self.xcp_page == 0 || at < HEADER_LEN || end > IMAGE_LEN {
            return Err(MemError::WriteProtected);
        }
        // Try the write on a copy: every parameter it touches must stay in range.
        let mut next = self.working;
        next.get_mut(at..end)
            .ok_or(MemError::OutOfRange)?
            .copy_from_slice(data);
        let payload = payload_of(&next).ok_or(MemError::OutOfRange)?;
        let (lo, hi) = (
            at.saturating_sub(HEADER_LEN),
            end.saturating_sub(HEADER_LEN),
        );
        for p in params() {
            let (s, e) = (
                p.offset(),
                p.offset().saturating_add(p.item.len.saturating_mul(4)),
            );
            if s < hi && lo < e && check_param(payload, p).is_err() {
                return Err(MemError::OutOfRange);
            }
        }
        self.working = next;
        if self.ecu_page == 1 {
            self.pending = true;
        }
        Ok(())
    }

    fn id(&self, kind: u8) -> &[u8] {
        match kind {
            ID_ASAM_MC2_FILENAME => A2L_NAME.as_bytes(),
            _ => b"TCU shift controller",
        }
    }

    fn segment(&self, n: u8) -> Option<Segment> {
        (n == 0).then_some(Segment {
            address: CAL_BASE_ADDRESS,
            length: CAL_REGION_SIZE as u32,
            pages: 2,
        })
    }

    fn segments(&self) -> u8 {
        1
    }

    fn page_properties(&self, segment: u8, page: u8) -> Option<u8> {
        match (segment, page) {
            (0, 0) => Some(REFERENCE_PAGE_PROPERTIES),
            (0, 1) => Some(WORKING_PAGE_PROPERTIES),
            _ => None,
        }
    }

    fn set_page(&mut self, mode: u8, segment: u8, page: u8) -> Result<(), u8> {
        if segment != 0 && mode & CAL_PAGE_ALL == 0 {
            return Err(ERR_SEGMENT_NOT_VALID);
        }
        if page > 1 {
            return Err(ERR_PAGE_NOT_VALID);
        }
        if mode & (CAL_PAGE_ECU | CAL_PAGE_XCP) == 0 {
            return Err(ERR_MODE_NOT_VALID);
        }
        if mode & CAL_PAGE_ECU != 0 && self.ecu_page != page {
            self.ecu_page = page;
            self.pending = true;
        }
        if mode & CAL_PAGE_XCP != 0 {
            self.xcp_page = page;
        }
        Ok(())
    }

    fn page(&self, mode: u8, segment: u8) -> Result<u8, u8> {
        if segment != 0 {
            return Err(ERR_SEGMENT_NOT_VALID);
        }
        match mode {
            CAL_PAGE_ECU => Ok(self.ecu_page),
            CAL_PAGE_XCP => Ok(self.xcp_page),
            _ => Err(ERR_MODE_NOT_VALID),
        }
    }

    fn copy_page(&mut self, from: (u8, u8), to: (u8, u8)) -> Result<(), u8> {
        if from.0 != 0 || to.0 != 0 {
            return Err(ERR_SEGMENT_NOT_VALID);
        }
        if from.1 > 1 || to.1 > 1 {
            return Err(ERR_PAGE_NOT_VALID);
        }
        if to.1 == 0 {
            return Err(ERR_WRITE_PROTECTED);
        }
        self.working = *self.page_bytes(from.1);
        if self.ecu_page == 1 {
            self.pending = true;
        }
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::arithmetic_side_effects)]
mod tests {
    use super::*;

    fn addr(name: &str) -> u32 {
        let p = calibration_map::find(name).unwrap();
        CAL_BASE_ADDRESS + (HEADER_LEN + p.offset()) as u32
    }

    #[test]
    fn a_write_in_range_lands_on_the_working_page_one_out_of_range_changes_nothing() {
        let cal = Calibration::default();
        let mut pages = CalibrationPages::new(&cal);
        let fp = addr("scmwf_bar_D2D3FillOC1FP");
        pages.write(fp, 0, &2.2f32.to_le_bytes()).unwrap();
        assert!(pages.pending);
        assert_eq!(
            pages.ecu_calibration().unwrap().upshift[1].fill_fast_pressure_bar,
            [2.2, 2.4]
        );
        let before = pages.working;
        assert_eq!(
            pages.write(fp, 0, &9.0f32.to_le_bytes()),
            Err(MemError::OutOfRange)
        );
        assert_eq!(
            pages.write(fp, 0, &f32::NAN.to_le_bytes()),
            Err(MemError::OutOfRange)
        );
        assert_eq!(pages.working, before);
        // The header and the reference page are write-protected.
        assert_eq!(
            pages.write(CAL_BASE_ADDRESS, 0, &[0; 4]),
            Err(MemError::WriteProtected)
        );
        pages.set_page(CAL_PAGE_XCP, 0, 0).unwrap();
        assert_eq!(
            pages.write(fp, 0, &2.0f32.to_le_bytes()),
            Err(MemError::WriteProtected)
        );
        // Reading the reference page gives the flashed value.
        let mut b = [0u8; 4];
        pages.read(fp, 0, &mut b).unwrap();
        assert_eq!(f32::from_le_bytes(b), 2.4);
    }

    #[test]
    fn a_working_page_breaking_a_rule_between_parameters_is_not_taken() {
        let cal = Calibration::default();
        let mut pages = CalibrationPages::new(&cal);
        // A downshift line above its upshift line: each value in range, the pair inconsistent.
        let dn = addr("scmwf_rpm_D3D2DnLine");
        pages.write(dn, 0, &600.0f32.to_le_bytes()).unwrap();
        assert!(pages.ecu_calibration().is_err());
    }
}
