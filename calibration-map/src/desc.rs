//! Descriptors: what the table says about each parameter, and the flat view over all of them.
//!
//! The declaration in [`crate::table`] produces one [`GroupDesc`] per group and one
//! [`ItemDesc`] per field; a [`Param`] is one (group, instance, item) triple, i.e. one named
//! calibration parameter such as `scmwf_bar_D2D3FillOC1FP`.

use core::fmt;

/// A close ASCII spelling of a character the table's descriptions use outside ASCII, for the
/// file formats whose strings are ASCII or Latin-1 in practice (A2L, DCM); `None` for any other.
pub fn ascii_spelling(c: char) -> Option<&'static str> {
    Some(match c {
        '·' => "*",
        '²' => "^2",
        '→' => "->",
        '↔' => "<->",
        '—' | '–' | '−' => "-",
        '≈' => "~",
        '≤' => "<=",
        '≥' => ">=",
        '×' => "x",
        '±' => "+/-",
        '°' => "deg",
        'μ' | 'µ' => "mu",
        'ω' => "w",
        'Δ' => "d",
        '§' => "sec. ",
        _ => return None,
    })
}

/// Physical unit of a parameter. The tag is the `<unit>` part of the name, the A2L string is
/// what calibration tools display.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Unit {
    Bar,
    Ms,
    BarPerMs,
    NmPerBar,
    NmPerMs,
    BarPerRpm,
    BarPerRpmS,
    Rpm,
    RpmPerS,
    Pct,
    Factor,
    KgM2,
    KFactor,
    DegC,
}

impl Unit {
    /// Every unit, for generating COMPU_METHODs.
    pub const ALL: [Unit; 14] = [
        Unit::Bar,
        Unit::Ms,
        Unit::BarPerMs,
        Unit::NmPerBar,
        Unit::NmPerMs,
        Unit::BarPerRpm,
        Unit::BarPerRpmS,
        Unit::Rpm,
        Unit::RpmPerS,
        Unit::Pct,
        Unit::Factor,
        Unit::KgM2,
        Unit::KFactor,
        Unit::DegC,
    ];

    /// The `<unit>` part of a parameter name (`scmwf_<unit>_…`).
    pub const fn tag(self) -> &'static str {
        match self {
            Unit::Bar => "bar",
            Unit::Ms => "ms",
            Unit::BarPerMs => "bardt",
            Unit::NmPerBar => "nmpbar",
            Unit::NmPerMs => "nmpms",
            Unit::BarPerRpm => "barprpm",
            Unit::BarPerRpmS => "barprpms",
            Unit::Rpm => "rpm",
            Unit::RpmPerS => "rpmps",
            Unit::Pct => "pct",
            Unit::Factor => "fac",
            Unit::KgM2 => "kgm2",
            Unit::KFactor => "kfac",
            Unit::DegC => "degc",
        }
    }

    /// The unit as shown to a calibration engineer.
    pub const fn display(self) -> &'static str {
        match self {
            Unit::Bar => "bar",
            Unit::Ms => "ms",
            Unit::BarPerMs => "bar/ms",
            Unit::NmPerBar => "Nm/bar",
            Unit::NmPerMs => "Nm/ms",
            Unit::BarPerRpm => "bar/rpm",
            Unit::BarPerRpmS => "bar/(rpm*s)",
            Unit::Rpm => "rpm",
            Unit::RpmPerS => "rpm/s",
            Unit::Pct => "%",
            Unit::Factor => "-",
            Unit::KgM2 => "kg*m^2",
            Unit::KFactor => "rpm/sqrt(Nm)",
            Unit::DegC => "degC",
        }
    }
}

/// What shape a parameter has in the image and in A2L.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// One value (A2L `VALUE`).
    Value,
    /// Axis breakpoints, strictly increasing (A2L `AXIS_PTS`).
    Axis,
    /// Values over the named axis (A2L `CURVE` with a `COM_AXIS`).
    Curve { axis: &'static str },
}

/// One field of a group, as declared.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ItemDesc {
    /// Rust field name in the group struct.
    pub field: &'static str,
    /// Name suffix after the instance (`FillOC1FP`).
    pub suffix: &'static str,
    pub unit: Unit,
    pub kind: Kind,
    /// Smallest allowed value (inclusive), for every word.
    pub min: f32,
    /// Largest allowed value (inclusive), for every word.
    pub max: f32,
    /// Number of f32 words (1 for a value, the breakpoint count for axes and curves).
    pub len: usize,
    /// Byte offset inside the group struct.
    pub offset: usize,
    /// One-line meaning, units and reasons, from the declaration's doc comment.
    pub description: &'static str,
}

/// One group of the table: a struct repeated once per instance.
#[derive(Clone, Copy, Debug)]
pub struct GroupDesc {
    /// Field name in [`crate::Calibration`].
    pub field: &'static str,
    /// Instance names that go into parameter names (`"D2D3"`, `"C1"`, or `""`).
    pub instances: &'static [&'static str],
    /// Byte offset of the group array inside the payload.
    pub offset: usize,
    /// Size of one instance in bytes.
    pub stride: usize,
    pub items: &'static [ItemDesc],
}

/// A named calibration parameter: one item of one group instance.
#[derive(Clone, Copy, Debug)]
pub struct Param {
    pub group: &'static GroupDesc,
    pub instance: usize,
    pub item: &'static ItemDesc,
}

impl PartialEq for Param {
    fn eq(&self, other: &Self) -> bool {
        self.offset() == other.offset()
    }
}
impl Eq for Param {}

/// The name prefix shared by every parameter (paper Table 2).
pub const NAME_PREFIX: &str = "scmwf_";

impl Param {
    /// Instance name (`"D2D3"`), empty for singleton groups.
    pub fn instance_name(&self) -> &'static str {
        self.group
            .instances
            .get(self.instance)
            .copied()
            .unwrap_or("")
    }

    /// Byte offset of the first word inside the payload.
    pub fn offset(&self) -> usize {
        self.group
            .offset
            .saturating_add(self.instance.saturating_mul(self.group.stride))
            .saturating_add(self.item.offset)
    }

    /// Size in bytes.
    pub fn size(&self) -> usize {
        self.item.len.saturating_mul(4)
    }

    /// Compares with a full name without allocating.
    pub fn name_is(&self, name: &str) -> bool {
        let rest = match name.strip_prefix(NAME_PREFIX) {
            Some(r) => r,
            None => return false,
        };
        let rest = match rest.strip_prefix(self.item.unit.tag()) {
            Some(r) => r,
            None => return false,
        };
        let rest = match rest.strip_prefix('_') {
            Some(r) => r,
            None => return false,
        };
        match rest.strip_prefix(self.instance_name()) {
            Some(r) => r == self.item.suffix,
            None => false,
        }
    }

    /// The parameter's full name, e.g. `scmwf_bar_D2D3FillOC1FP`.
    pub fn name(&self) -> ParamName {
        ParamName(*self)
    }

    /// Whether `v` is finite and within the declared range.
    pub fn accepts(&self, v: f32) -> bool {
        v.is_finite() && v >= self.item.min && v <= self.item.max
    }
}

/// Display adapter for a parameter's full name.
#[derive(Clone, Copy)]
pub struct ParamName(Param);

impl fmt::Display for ParamName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}{}_{}{}",
            NAME_PREFIX,
            self.0.item.unit.tag(),
            self.0.instance_name(),
            self.0.item.suffix
        )
    }
}

impl fmt::Debug for ParamName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

impl fmt::Display for Param {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&self.name(), f)
    }
}

/// Iterator over every parameter, in image order.
#[derive(Clone)]
pub struct Params {
    group: usize,
    instance: usize,
    item: usize,
}

impl Iterator for Params {
    type Item = Param;
    fn next(&mut self) -> Option<Param> {
        loop {
            let group = crate::GROUPS.get(self.group)?;
            if self.instance >= group.instances.len() {
                self.group = self.group.saturating_add(1);
                self.instance = 0;
                self.item = 0;
                continue;
            }
            match group.items.get(self.item) {
                Some(item) => {
                    self.item = self.item.saturating_add(1);
                    return Some(Param {
                        group,
                        instance: self.instance,
                        item,
                    });
                }
                None => {
                    self.instance = self.instance.saturating_add(1);
                    self.item = 0;
                }
            }
        }
    }
}

/// Every parameter of the table, in image order (ascending offsets).
pub fn params() -> Params {
    Params {
        group: 0,
        instance: 0,
        item: 0,
    }
}

/// The parameter with this full name.
pub fn find(name: &str) -> Option<Param> {
    params().find(|p| p.name_is(name))
}

/// A field type that can live in the image: `f32` or an array of them.
pub trait Field: Copy {
    /// Number of f32 words.
    const WORDS: usize;
    /// Reads the field at `offset`; words beyond `bytes` read as NaN (and so fail validation).
    fn read(bytes: &[u8], offset: usize) -> Self;
    /// Writes the field at `offset`; words beyond `out` are dropped.
    fn write(&self, out: &mut [u8], offset: usize);
}

/// Reads a little-endian f32; NaN if the bytes are not there.
pub fn read_f32(bytes: &[u8], offset: usize) -> f32 {
    match offset.checked_add(4).and_then(|end| bytes.get(offset..end)) {
        Some(&[a, b, c, d]) => f32::from_le_bytes([a, b, c, d]),
        _ => f32::NAN,
    }
}

/// Writes a little-endian f32; nothing if the bytes are not there.
pub fn write_f32(out: &mut [u8], offset: usize, v: f32) {
    if let Some(dst) = offset
        .checked_add(4)
        .and_then(|end| out.get_mut(offset..end))
    {
        dst.copy_from_slice(&v.to_le_bytes());
    }
}

impl Field for f32 {
    const WORDS: usize = 1;
    fn read(bytes: &[u8], offset: usize) -> Self {
        read_f32(bytes, offset)
    }
    fn write(&self, out: &mut [u8], offset: usize) {
        write_f32(out, offset, *self)
    }
}

impl<const N: usize> Field for [f32; N] {
    const WORDS: usize = N;
    fn read(bytes: &[u8], offset: usize) -> Self {
        core::array::from_fn(|k| read_f32(bytes, offset.saturating_add(k.saturating_mul(4))))
    }
    fn write(&self, out: &mut [u8], offset: usize) {
        for (k, v) in self.iter().enumerate() {
            write_f32(out, offset.saturating_add(k.saturating_mul(4)), *v);
        }
    }
}

/// Word `k` of parameter `p` in a payload.
pub fn word(payload: &[u8], p: Param, k: usize) -> f32 {
    read_f32(payload, p.offset().saturating_add(k.saturating_mul(4)))
}

/// Sets word `k` of parameter `p` in a payload (no range check: see [`crate::validate`]).
pub fn set_word(payload: &mut [u8], p: Param, k: usize, v: f32) {
    if k < p.item.len {
        write_f32(payload, p.offset().saturating_add(k.saturating_mul(4)), v);
    }
}
