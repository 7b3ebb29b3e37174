//! `cargo xtask calib …`: the commands a calibration engineer runs.

use std::fs;
use std::path::Path;

use calibration_map::image::Region;
use calibration_map::values::{self, Render};
use calibration_map::{encode_region, validate_region, Calibration, LAYOUT_ID};

use host_sim::outfile::Outputs;

use crate::{a2l, hexfile};
use calibration_map::image::{ADAPT_BASE_ADDRESS, ADAPT_REGION_SIZE};

/// A command failure: the message is printed, the exit status is 1.
pub type Result<T> = std::result::Result<T, String>;

fn read_text(path: &Path) -> Result<String> {
    host_sim::limits::read_input(path)
}

/// Writes one output, refusing to replace `input` (or a missing directory) before any work.
fn write(path: &Path, text: &str, input: Option<&Path>) -> Result<()> {
    let mut out = Outputs::new();
    out.input(input).output(Some(path));
    out.check()?;
    out.stage(path, text);
    out.commit()
}

/// Values file → validated calibration.
pub fn load_values(path: &Path) -> Result<Calibration> {
    let text = read_text(path)?;
    values::parse_file(&path.display().to_string(), &text).map_err(|e| e.to_string())
}

/// HEX file → region bytes → the firmware's validation.
pub fn load_hex(path: &Path) -> Result<(Region, Calibration)> {
    let text = read_text(path)?;
    let region = hexfile::decode(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let cal = validate_region(&region).map_err(|e| {
        format!(
            "{}: image refused by the firmware's validation: {e}",
            path.display()
        )
    })?;
    Ok((region, cal))
}

/// `calib hex`: the whole region for a values file.
pub fn hex(values_file: &Path, out: &Path) -> Result<String> {
    let mut check = Outputs::new();
    check.input(Some(values_file)).output(Some(out));
    check.check()?;
    let cal = load_values(values_file)?;
    let region = encode_region(&cal);
    // The firmware must accept exactly what we write.
    validate_region(&region).map_err(|e| format!("internal: generated image refused: {e}"))?;
    write(out, &hexfile::encode(&region), Some(values_file))?;
    Ok(format!(
        "wrote {} ({} bytes at 0x{:08X}, layout 0x{LAYOUT_ID:08X}, {} values changed from defaults)",
        out.display(),
        region.len(),
        calibration_map::CAL_BASE_ADDRESS,
        values::diff(&Calibration::DEFAULT, &cal).len()
    ))
}

/// `calib dcm`: every parameter of a values file's calibration as DCM.
pub fn dcm(values_file: &Path, out: &Path) -> Result<String> {
    let mut check = Outputs::new();
    check.input(Some(values_file)).output(Some(out));
    check.check()?;
    let cal = load_values(values_file)?;
    let header = format!(
        "Written by `cargo xtask calib dcm` from {} (layout 0x{LAYOUT_ID:08X}, {} values changed from defaults)",
        values_file.display(),
        values::diff(&Calibration::DEFAULT, &cal).len()
    );
    write(
        out,
        &calibration_map::dcm::render(&cal, &header),
        Some(values_file),
    )?;
    Ok(format!(
        "wrote {} ({} parameters as DCM 2.0)",
        out.display(),
        calibration_map::params().count()
    ))
}

/// `calib cdfx`: every parameter of a values file's calibration as CDF 2.0.
pub fn cdfx(values_file: &Path, out: &Path) -> Result<String> {
    let mut check = Outputs::new();
    check.input(Some(values_file)).output(Some(out));
    check.check()?;
    let cal = load_values(values_file)?;
    let comment = format!(
        "Written by cargo xtask calib cdfx from {} (layout 0x{LAYOUT_ID:08X}, {} values changed from defaults)",
        values_file.display(),
        values::diff(&Calibration::DEFAULT, &cal).len()
    );
    let text = calibration_map::cdfx::render(&cal, firmware::xcp_pages::A2L_NAME, &comment);
    write(out, &text, Some(values_file))?;
    Ok(format!(
        "wrote {} ({} parameters as CDF 2.0)",
        out.display(),
        calibration_map::params().count()
    ))
}

/// `calib a2l`.
pub fn a2l(out: &Path, xcp: Option<std::net::SocketAddr>) -> Result<String> {
    let address = xcp.unwrap_or_else(a2l::xcp::default_address);
    write(out, &a2l::generate_for(address), None)?;
    Ok(format!(
        "wrote {} ({} parameters; XCP on UDP {address})",
        out.display(),
        calibration_map::params().count()
    ))
}

/// `calib read`: every value as a values file (or only the changed ones); an adaptation image
/// (data at the adaptation region's address) as its learned values, read as the controller
/// reads them.
pub fn read(hex_file: &Path, changed_only: bool) -> Result<String> {
    let text = read_text(hex_file)?;
    if let Ok(region) = hexfile::decode_at(&text, ADAPT_BASE_ADDRESS, ADAPT_REGION_SIZE) {
        return Ok(read_adaptation(hex_file, &region, changed_only));
    }
    let (_, cal) = load_hex(hex_file)?;
    let which = if changed_only {
        Render::Changed
    } else {
        Render::All
    };
    Ok(values::render(
        &cal,
        which,
        &format!(
            "Read by `cargo xtask calib read` from {} (layout 0x{LAYOUT_ID:08X})",
            hex_file.display()
        ),
    ))
}

/// The learned values of an adaptation region, as the controller would take them (limits of
/// the built-in calibration): a region it would refuse reads as zeros, with the reason.
fn read_adaptation(hex_file: &Path, region: &[u8], changed_only: bool) -> String {
    use firmware::adaptation::{decode_region, AdaptSource};
    let (l, src) = decode_region(region, Calibration::DEFAULT.adapt());
    let mut out = format!(
        "# Read by `cargo xtask calib read` from {}: the adaptation region at 0x{ADAPT_BASE_ADDRESS:08X} (layout 0x{:08X})\n",
        hex_file.display(),
        firmware::adaptation::LAYOUT_ID
    );
    let writes = match src {
        AdaptSource::Flash { writes } => {
            out.push_str(&format!("# taken: written {writes} times\n"));
            writes
        }
        AdaptSource::Zero(r) => {
            out.push_str(&format!(
                "# not taken ({}): the controller starts from zero offsets\n",
                r.name()
            ));
            0
        }
    };
    let bytes = firmware::adaptation::encode_region(&l, writes);
    for e in a2l::adaptation_entries() {
        let o = (e.address - ADAPT_BASE_ADDRESS) as usize;
        let w = [bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]];
        let line = if e.unit.is_some() {
            let v = f32::from_le_bytes(w);
            if changed_only && v == 0.0 {
                continue;
            }
            format!("{} = {v:?}\n", e.name)
        } else {
            let v = u32::from_le_bytes(w);
            if changed_only && v == 0 {
                continue;
            }
            format!("{} = {v}\n", e.name)
        };
        out.push_str(&line);
    }
    out
}

/// `calib verify`.
pub fn verify(hex_file: &Path) -> Result<String> {
    let (region, cal) = load_hex(hex_file)?;
    let header = calibration_map::image::Header::read(&region).ok_or("no header")?;
    Ok(format!(
        "{}: OK: layout 0x{:08X}, payload {} bytes, CRC-32 0x{:08X}, {} parameters in range, {} differ from defaults",
        hex_file.display(),
        header.layout_id,
        header.payload_len,
        header.payload_crc,
        calibration_map::params().count(),
        values::diff(&Calibration::DEFAULT, &cal).len()
    ))
}

/// `calib diff`.
pub fn diff(a: &Path, b: &Path) -> Result<String> {
    let (_, ca) = load_hex(a)?;
    let (_, cb) = load_hex(b)?;
    let d = values::diff(&ca, &cb);
    if d.is_empty() {
        return Ok(format!(
            "{} and {} hold the same calibration",
            a.display(),
            b.display()
        ));
    }
    let mut out = format!(
        "{} parameter(s) differ ({} → {}):\n",
        d.len(),
        a.display(),
        b.display()
    );
    for (p, old, new) in d {
        out.push_str(&format!(
            "  {p}: {} → {} {}\n",
            values::show(&old),
            values::show(&new),
            p.item.unit.display()
        ));
    }
    Ok(out.trim_end().to_string())
}

/// `calib docs [--check]`.
pub fn docs(root: &Path, check: bool) -> Result<String> {
    let path = root.join(crate::docs::PATH);
    let text = crate::docs::generate();
    if check {
        let old = fs::read_to_string(&path).unwrap_or_default();
        if old != text {
            return Err(format!(
                "{} is stale: run `cargo xtask calib docs`",
                path.display()
            ));
        }
        return Ok(format!("{} is up to date", path.display()));
    }
    if let Some(dir) = path.parent() {
        fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    write(&path, &text, None)?;
    Ok(format!("wrote {}", path.display()))
}
