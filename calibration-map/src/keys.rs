//! Typed keys for per-shift, per-element and per-gear calibration arrays.
//!
//! Arrays in the image are indexed by these enums, never by bare integers: `pick` hands out
//! the entry by destructuring, so no access can go out of bounds.

/// A shift element of the Lepelletier gearbox (paper Table 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Element {
    /// Clutch: front carrier → small sun.
    C1,
    /// Clutch: turbine → Ravigneaux carrier.
    C2,
    /// Clutch: front carrier → large sun.
    C3,
    /// Brake: holds the large sun.
    B1,
    /// Brake: holds the Ravigneaux carrier.
    B2,
}

impl Element {
    /// Every element, in image order.
    pub const ALL: [Element; 5] = [
        Element::C1,
        Element::C2,
        Element::C3,
        Element::B1,
        Element::B2,
    ];
    /// The domain name, as in the paper.
    pub const fn name(self) -> &'static str {
        match self {
            Element::C1 => "C1",
            Element::C2 => "C2",
            Element::C3 => "C3",
            Element::B1 => "B1",
            Element::B2 => "B2",
        }
    }
    /// Position in [`Element::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }
    /// The entry of a per-element array.
    pub const fn pick<T>(self, all: &[T; 5]) -> &T {
        let [c1, c2, c3, b1, b2] = all;
        match self {
            Element::C1 => c1,
            Element::C2 => c2,
            Element::C3 => c3,
            Element::B1 => b1,
            Element::B2 => b2,
        }
    }
    /// The mutable entry of a per-element array.
    pub fn pick_mut<T>(self, all: &mut [T; 5]) -> &mut T {
        let [c1, c2, c3, b1, b2] = all;
        match self {
            Element::C1 => c1,
            Element::C2 => c2,
            Element::C3 => c3,
            Element::B1 => b1,
            Element::B2 => b2,
        }
    }
}

/// A gear of the six-speed automatic (paper Table 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Gear {
    R,
    N,
    D1,
    D2,
    D3,
    D4,
    D5,
    D6,
}

impl Gear {
    /// Every gear, reverse first.
    pub const ALL: [Gear; 8] = [
        Gear::R,
        Gear::N,
        Gear::D1,
        Gear::D2,
        Gear::D3,
        Gear::D4,
        Gear::D5,
        Gear::D6,
    ];
    /// The forward gears in order.
    pub const FORWARD: [Gear; 6] = [Gear::D1, Gear::D2, Gear::D3, Gear::D4, Gear::D5, Gear::D6];
    /// Gears that carry a ratio calibration (all but N), in image order.
    pub const RATIO_GEARS: [Gear; 7] = [
        Gear::R,
        Gear::D1,
        Gear::D2,
        Gear::D3,
        Gear::D4,
        Gear::D5,
        Gear::D6,
    ];

    pub const fn name(self) -> &'static str {
        match self {
            Gear::R => "R",
            Gear::N => "N",
            Gear::D1 => "D1",
            Gear::D2 => "D2",
            Gear::D3 => "D3",
            Gear::D4 => "D4",
            Gear::D5 => "D5",
            Gear::D6 => "D6",
        }
    }

    /// Shift elements engaged in this gear (Table 1). D1 uses C1 alone: the one-way clutch holds
    /// the Ravigneaux carrier.
    pub const fn elements(self) -> &'static [Element] {
        match self {
            Gear::R => &[Element::C3, Element::B2],
            Gear::N => &[],
            Gear::D1 => &[Element::C1],
            Gear::D2 => &[Element::C1, Element::B1],
            Gear::D3 => &[Element::C1, Element::C3],
            Gear::D4 => &[Element::C1, Element::C2],
            Gear::D5 => &[Element::C2, Element::C3],
            Gear::D6 => &[Element::C2, Element::B1],
        }
    }

    /// Whether `e` is engaged in this gear.
    pub fn engages(self, e: Element) -> bool {
        self.elements().contains(&e)
    }

    /// 1 for D1 … 6 for D6, 0 for N, -1 for R.
    pub const fn number(self) -> i8 {
        match self {
            Gear::R => -1,
            Gear::N => 0,
            Gear::D1 => 1,
            Gear::D2 => 2,
            Gear::D3 => 3,
            Gear::D4 => 4,
            Gear::D5 => 5,
            Gear::D6 => 6,
        }
    }

    /// The forward gear with number `n` (1..=6).
    pub const fn forward(n: i8) -> Option<Gear> {
        match n {
            1 => Some(Gear::D1),
            2 => Some(Gear::D2),
            3 => Some(Gear::D3),
            4 => Some(Gear::D4),
            5 => Some(Gear::D5),
            6 => Some(Gear::D6),
            _ => None,
        }
    }

    /// The next gear up (forward gears only).
    pub const fn up(self) -> Option<Gear> {
        match self {
            Gear::D1 => Some(Gear::D2),
            Gear::D2 => Some(Gear::D3),
            Gear::D3 => Some(Gear::D4),
            Gear::D4 => Some(Gear::D5),
            Gear::D5 => Some(Gear::D6),
            _ => None,
        }
    }

    /// The next gear down (forward gears only).
    pub const fn down(self) -> Option<Gear> {
        match self {
            Gear::D2 => Some(Gear::D1),
            Gear::D3 => Some(Gear::D2),
            Gear::D4 => Some(Gear::D3),
            Gear::D5 => Some(Gear::D4),
            Gear::D6 => Some(Gear::D5),
            _ => None,
        }
    }

    /// Parses a domain name ("D3", "R", "N"; "NP" is accepted for N).
    pub fn parse(s: &str) -> Option<Gear> {
        match s {
            "NP" | "P" => Some(Gear::N),
            _ => Gear::ALL.iter().copied().find(|g| g.name() == s),
        }
    }

    /// The entry of a per-ratio-gear array (N has none).
    pub const fn pick_ratio<T>(self, all: &[T; 7]) -> Option<&T> {
        let [r, d1, d2, d3, d4, d5, d6] = all;
        match self {
            Gear::R => Some(r),
            Gear::N => None,
            Gear::D1 => Some(d1),
            Gear::D2 => Some(d2),
            Gear::D3 => Some(d3),
            Gear::D4 => Some(d4),
            Gear::D5 => Some(d5),
            Gear::D6 => Some(d6),
        }
    }
}

/// A power-on upshift, the unit of the paper's Table 2 parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Upshift {
    D1D2,
    D2D3,
    D3D4,
    D4D5,
    D5D6,
}

impl Upshift {
    pub const ALL: [Upshift; 5] = [
        Upshift::D1D2,
        Upshift::D2D3,
        Upshift::D3D4,
        Upshift::D4D5,
        Upshift::D5D6,
    ];

    pub const fn name(self) -> &'static str {
        match self {
            Upshift::D1D2 => "D1D2",
            Upshift::D2D3 => "D2D3",
            Upshift::D3D4 => "D3D4",
            Upshift::D4D5 => "D4D5",
            Upshift::D5D6 => "D5D6",
        }
    }

    pub fn parse(s: &str) -> Option<Upshift> {
        Upshift::ALL
            .iter()
            .copied()
            .find(|u| u.name().eq_ignore_ascii_case(s))
    }

    /// The gear before the shift.
    pub const fn from_gear(self) -> Gear {
        match self {
            Upshift::D1D2 => Gear::D1,
            Upshift::D2D3 => Gear::D2,
            Upshift::D3D4 => Gear::D3,
            Upshift::D4D5 => Gear::D4,
            Upshift::D5D6 => Gear::D5,
        }
    }

    /// The gear after the shift.
    pub const fn to_gear(self) -> Gear {
        match self {
            Upshift::D1D2 => Gear::D2,
            Upshift::D2D3 => Gear::D3,
            Upshift::D3D4 => Gear::D4,
            Upshift::D4D5 => Gear::D5,
            Upshift::D5D6 => Gear::D6,
        }
    }

    /// The upshift that leaves `g`, if any.
    pub const fn from(g: Gear) -> Option<Upshift> {
        match g {
            Gear::D1 => Some(Upshift::D1D2),
            Gear::D2 => Some(Upshift::D2D3),
            Gear::D3 => Some(Upshift::D3D4),
            Gear::D4 => Some(Upshift::D4D5),
            Gear::D5 => Some(Upshift::D5D6),
            _ => None,
        }
    }

    /// The element released. `None` for D1D2, where the one-way clutch overruns on its own.
    pub const fn off_going(self) -> Option<Element> {
        match self {
            Upshift::D1D2 => None,
            Upshift::D2D3 => Some(Element::B1),
            Upshift::D3D4 => Some(Element::C3),
            Upshift::D4D5 => Some(Element::C1),
            Upshift::D5D6 => Some(Element::C3),
        }
    }

    /// The element applied.
    pub const fn on_coming(self) -> Element {
        match self {
            Upshift::D1D2 => Element::B1,
            Upshift::D2D3 => Element::C3,
            Upshift::D3D4 => Element::C2,
            Upshift::D4D5 => Element::C3,
            Upshift::D5D6 => Element::B1,
        }
    }

    pub const fn pick<T>(self, all: &[T; 5]) -> &T {
        let [a, b, c, d, e] = all;
        match self {
            Upshift::D1D2 => a,
            Upshift::D2D3 => b,
            Upshift::D3D4 => c,
            Upshift::D4D5 => d,
            Upshift::D5D6 => e,
        }
    }

    /// The mutable entry of a per-upshift array.
    pub fn pick_mut<T>(self, all: &mut [T; 5]) -> &mut T {
        let [a, b, c, d, e] = all;
        match self {
            Upshift::D1D2 => a,
            Upshift::D2D3 => b,
            Upshift::D3D4 => c,
            Upshift::D4D5 => d,
            Upshift::D5D6 => e,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn upshifts_swap_exactly_one_element() {
        for u in Upshift::ALL {
            let from = u.from_gear().elements();
            let to = u.to_gear().elements();
            assert!(
                to.contains(&u.on_coming()) && !from.contains(&u.on_coming()),
                "{u:?}"
            );
            match u.off_going() {
                Some(og) => assert!(from.contains(&og) && !to.contains(&og), "{u:?}"),
                None => assert_eq!(from, &[Element::C1]),
            }
        }
    }

    #[test]
    fn pick_follows_all_order() {
        let idx = [0, 1, 2, 3, 4];
        for (i, e) in Element::ALL.iter().enumerate() {
            assert_eq!(*e.pick(&idx), i);
            assert_eq!(e.index(), i);
        }
        for (i, u) in Upshift::ALL.iter().enumerate() {
            assert_eq!(*u.pick(&idx), i);
        }
        let r = [0, 1, 2, 3, 4, 5, 6];
        for (i, g) in Gear::RATIO_GEARS.iter().enumerate() {
            assert_eq!(g.pick_ratio(&r), Some(&i));
        }
        assert_eq!(Gear::N.pick_ratio(&r), None);
    }
}
