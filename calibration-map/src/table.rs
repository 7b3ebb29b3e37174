//! **The** parameter table: every calibration parameter is declared here once.
//!
//! Each group below becomes a `#[repr(C)]` struct of `f32` words, repeated once per instance
//! (per upshift, per element, per gear, or once). From the same declaration come the field
//! descriptors (name, unit, range, description, offset), the defaults, the byte encoding and
//! the layout identifier. Firmware access, the image, the HEX/A2L tools, sweeps and the
//! generated parameter docs all read this table; nothing else lists parameters.
//!
//! Names follow the paper: `scmwf_<unit>_<Instance><Suffix>`, e.g. `scmwf_bar_D2D3FillOC1FP`.

use crate::desc::{Field, GroupDesc, ItemDesc, Kind, Unit};

macro_rules! calibration_table {
    (
        $(
            $(#[doc = $gdoc:literal])+
            $field:ident : $group:ident [$n:literal] for [$($inst:literal),+ $(,)?] {
                $(
                    $(#[doc = $idoc:literal])+
                    $item:ident : $ty:ty => $unit:ident $suffix:literal, $kind:expr,
                        range [$min:expr, $max:expr], default [$($def:expr),+ $(,)?];
                )+
            }
        )+
    ) => {
        $(
            $(#[doc = $gdoc])+
            #[repr(C)]
            #[derive(Clone, Copy, Debug, PartialEq)]
            #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
            pub struct $group {
                $( $(#[doc = $idoc])+ pub $item: $ty, )+
            }

            impl $group {
                /// Descriptors of this group's fields, in layout order.
                pub const ITEMS: &'static [ItemDesc] = &[$(
                    ItemDesc {
                        field: stringify!($item),
                        suffix: $suffix,
                        unit: Unit::$unit,
                        kind: $kind,
                        min: $min,
                        max: $max,
                        len: <$ty as Field>::WORDS,
                        offset: core::mem::offset_of!($group, $item),
                        description: concat!($($idoc),+),
                    },
                )+];

                /// Defaults, one per instance.
                #[allow(clippy::indexing_slicing)] // const evaluation: out of bounds is a compile error
                pub const DEFAULTS: [$group; $n] = {
                    struct PerInstance { $( $item: [$ty; $n], )+ }
                    const D: PerInstance = PerInstance { $( $item: [$($def),+], )+ };
                    let mut out = [$group { $( $item: D.$item[0], )+ }; $n];
                    let mut i = 1;
                    while i < $n {
                        out[i] = $group { $( $item: D.$item[i], )+ };
                        i += 1;
                    }
                    out
                };

                fn decode(bytes: &[u8]) -> Self {
                    Self { $( $item: <$ty as Field>::read(bytes, core::mem::offset_of!($group, $item)), )+ }
                }

                fn encode(&self, out: &mut [u8]) {
                    $( Field::write(&self.$item, out, core::mem::offset_of!($group, $item)); )+
                }
            }

            // No padding: the struct is exactly its f32 words, so the byte image is the repr(C) layout.
            const _: () = assert!(
                core::mem::size_of::<$group>() == 4 * (0 $( + <$ty as Field>::WORDS )+)
            );
        )+

        /// The whole calibration payload: every group, in image order.
        #[repr(C)]
        #[derive(Clone, Copy, Debug, PartialEq)]
        #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
        pub struct Calibration {
            $( $(#[doc = $gdoc])+ pub $field: [$group; $n], )+
        }

        impl Calibration {
            /// The built-in defaults (what the firmware runs when no valid image is flashed).
            pub const DEFAULT: Calibration = Calibration { $( $field: $group::DEFAULTS, )+ };

            /// Decodes a payload without checking it; see [`crate::validate`] for the checked path.
            /// Missing bytes read as NaN.
            pub fn decode_unchecked(payload: &[u8]) -> Calibration {
                Calibration {
                    $( $field: core::array::from_fn(|i| {
                        let start = core::mem::offset_of!(Calibration, $field)
                            .saturating_add(i.saturating_mul(core::mem::size_of::<$group>()));
                        $group::decode(payload.get(start..).unwrap_or(&[]))
                    }), )+
                }
            }

            /// Encodes into a payload of exactly [`crate::PAYLOAD_LEN`] bytes.
            pub fn encode(&self, out: &mut [u8; crate::PAYLOAD_LEN]) {
                $(
                    for (i, g) in self.$field.iter().enumerate() {
                        let start = core::mem::offset_of!(Calibration, $field)
                            .saturating_add(i.saturating_mul(core::mem::size_of::<$group>()));
                        if let Some(dst) = out.get_mut(start..) {
                            g.encode(dst);
                        }
                    }
                )+
            }
        }

        /// Every group of the table, in image order.
        pub const GROUPS: &[GroupDesc] = &[$(
            GroupDesc {
                field: stringify!($field),
                instances: &[$($inst),+],
                offset: core::mem::offset_of!(Calibration, $field),
                stride: core::mem::size_of::<$group>(),
                items: $group::ITEMS,
            },
        )+];
    };
}

const SCHED_AXIS: Kind = Kind::Curve {
    axis: "scmwf_pct_SchedThrAxis",
};
/// Per load cell of the adaptation (one value per point of AdptLoadAxis): interpolated between
/// the points by throttle, as the offsets are, and the points' own beyond them (a switch is on
/// where it reads at least 1/2).
const LOAD_CURVE: Kind = Kind::Curve { axis: LOAD_AXIS };
/// The adaptation's load cells.
pub const LOAD_AXIS: &str = "scmwf_pct_AdptLoadAxis";
/// A Table 2 set's two load points (one value per point of UpLoadAxis): interpolated between
/// them by throttle, and the points' own beyond them.
const SET_CURVE: Kind = Kind::Curve { axis: SET_AXIS };
/// The Table 2 sets' load points.
pub const SET_AXIS: &str = "scmwf_pct_UpLoadAxis";
/// The load axes over throttle: a curve over either may be written as one number, its
/// value at every load.
pub const LOAD_AXES: [&str; 2] = [SET_AXIS, LOAD_AXIS];

calibration_table! {
    /// Power-on upshift parameters of the paper's Table 2, one set per upshift and load point
    /// (UpLoadAxis: each parameter a curve, interpolated by throttle between its part-load and
    /// high-load values — but a 0 that is a mode, DP6's and TPTrqRate's, reads the nearer
    /// point; one number in a values file is its value at every load). Only the power-on
    /// upshift follows the load: a power-off upshift's fill and a downshift's hand-over borrow
    /// the set at its high-load point, the paper's one set. The
    /// on-coming element fills (FP for FT, then KP up to KT), the off-going element hands over
    /// in two ramps during the torque phase, and the on-coming closes the speed phase. D1D2's
    /// set follows the load: at part load a kiss stage 0.3 bar above B1's spring that ends
    /// before the torque phase (FP 1.8 bar for 170 ms, KP 1.5 bar for 95 ms), a 600 ms torque
    /// phase (the one-way clutch lets go at about two thirds of it) and a lock-up eased by DP8
    /// −9e-3 bar/ms over a 208 ms plan, T5 247 ms, which meets every goal on the nominal unit at
    /// 15 and 30 % (Δω_Turb-OG −17.5 / −20.5 rpm; the high-load set there: −53 / −91) and
    /// learns to Table 5 on 100 / 95 % of 64 units by shift 10; at high load the paper's set
    /// with TPTm 150 ms, which at 50 % runs 11 of 64 units into T5 where the part-load set runs
    /// 32 (20 of them locking 1 700–2 200 rpm off). The other upshifts' sets do not follow the
    /// load.
    upshift: UpshiftCal[5] for ["D1D2", "D2D3", "D3D4", "D4D5", "D5D6"] {
        /// Fast-fill pressure FP of the on-coming element (bar). Table 6 sweeps 1.8-3.0 bar;
        /// the range adds room for cold oil and for elements with stiffer return springs.
        fill_fast_pressure_bar: [f32; 2] => Bar "FillOC1FP", SET_CURVE,
            range [1.0, 5.0], default [[1.8, 2.4], [2.4, 2.4], [2.4, 2.4], [2.4, 2.4], [2.4, 2.4]];
        /// Fast-fill time FT (ms). Table 6 sweeps 160-250 ms; up to 1.5 s for fills in cold oil.
        fill_fast_time_ms: [f32; 2] => Ms "FillOC1FT", SET_CURVE,
            range [0.0, 1500.0], default [[170.0, 200.0], [200.0, 200.0], [200.0, 200.0], [200.0, 200.0], [200.0, 200.0]];
        /// Kiss-point pressure KP held after the fast fill (bar): by default the on-coming
        /// element's return-spring pressure. Table 6 sweeps 0.8-2.0 bar. Above the spring
        /// (D1D2's part-load set: 1.5 against B1's 1.2) it presses the plates with a torque:
        /// the part above the spring is divided by the upshift's learned gain over the flashed
        /// one where that is above 1, so that a unit whose on-coming carries more per bar
        /// presses with the torque drawn (D1D2 at 30 %:
        /// Table 5 at shift 10 on 64 units, seeds 1–4, 97 / 94 / 95 / 89 → 97 / 95 / 98 / 92 %,
        /// with wear 5 % 97 / 92 / 95 / 91 → 97 / 97 / 98 / 94 %; units worse than unadapted 2
        /// → 0; seeds 5 and 6, without / with wear, 91 / 91 / 89 / 89 → 94 / 95 / 94 / 94 %).
        fill_kiss_pressure_bar: [f32; 2] => Bar "FillOC1KP", SET_CURVE,
            range [0.5, 3.0], default [[1.5, 1.2], [1.3, 1.3], [1.3, 1.3], [1.3, 1.3], [1.2, 1.2]];
        /// Kiss-point time KT, the threshold limit of the kiss stage (ms): the fill ends here.
        /// The controller has no kiss-point observer (while the off-going holds, nothing it
        /// measures shows the on-coming's first torque), so every fill is timed: FT at FP,
        /// then KT at KP. Table 6: at most 300 ms; up to 1.5 s for cold oil.
        fill_kiss_time_ms: [f32; 2] => Ms "FillOC1KT", SET_CURVE,
            range [0.0, 1500.0], default [[95.0, 300.0], [300.0, 300.0], [300.0, 300.0], [300.0, 300.0], [300.0, 300.0]];
        /// Ramp 2 (DP5) of the off-going element (bar/ms): the slope of the lower half of its
        /// torque-phase ramp, which decides its release: steeper than the on-coming's take-over
        /// lets go before the on-coming has the torque, shallower holds on after it has. Table
        /// 6: 0.005-0.01 bar/ms. Above zero so the torque phase always ends.
        tp_og_ramp2_bar_per_ms: [f32; 2] => BarPerMs "TPOG1P2Ramp", SET_CURVE,
            range [0.0005, 0.05], default [[0.0075, 0.0075], [0.0075, 0.0075], [0.0075, 0.0075], [0.0075, 0.0075], [0.0075, 0.0075]];
        /// Ramp 1 (DP6) of the off-going element (bar/ms): the slope of the upper half of its
        /// torque-phase ramp. 0 means "compensate" (Table 6): the slope that keeps the off-going
        /// on the on-coming's planned take-over, half its span in half of the torque phase (TPTm,
        /// or longer at high load: TPTrqRate). Accepts the
        /// paper's final 7.5e-3. A 0 at one load point only is read at the nearer point (a
        /// mode, not a slope to blend).
        tp_og_ramp1_bar_per_ms: [f32; 2] => BarPerMs "TPOG1P1Ramp", SET_CURVE,
            range [0.0, 0.5], default [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]];
        /// Speed-phase ramp DP8 of the on-coming element (bar/ms): its pressure in the speed
        /// phase is the feed-forward for the input torque and the planned deceleration plus
        /// DP8 × the time since the speed phase began; the closed loop trims that within
        /// SPTrimLim. Negative: the deceleration eases toward synchronism, by at most the
        /// inertia's part of the feed-forward (past it the on-coming would no longer hold the
        /// input torque and the turbine would stop coming down). Table 6: -0.002 to 0.002
        /// bar/ms.
        sp_oc_ramp_bar_per_ms: [f32; 2] => BarPerMs "SPOC1Ramp", SET_CURVE,
            range [-0.01, 0.01], default [[-0.009, -0.001], [-0.001, -0.001], [-0.001, -0.001], [-0.001, -0.001], [-0.001, -0.001]];
        /// Speed-phase time T5 (ms), a threshold limit: a speed phase not synchronised by then
        /// is closed by the rapid ramp. Table 6: at most 250 ms.
        sp_hold_time_ms: [f32; 2] => Ms "SPOC1HoldTm", SET_CURVE,
            range [50.0, 2000.0], default [[247.0, 250.0], [250.0, 250.0], [250.0, 250.0], [250.0, 250.0], [250.0, 250.0]];
        /// Planned speed-phase time (ms): the deceleration the feed-forward asks for and the
        /// closed loop's reference take the turbine to the new gear's speed in this time.
        /// D5D6 plans 170: t_sp runs from the off-going's release to the lock, and D5D6 at part
        /// load spends 10–110 ms of it outside the planned phase (C3 lets go before the torque
        /// phase ends on units of stiffer springs; the lock follows synchronism), so 200 leaves
        /// 33 / 3 % of 64 adapted units past 250 ms at 15 / 30 % at shift 10 (170: none; 45 / 20
        /// % before DP8 eased no more than the inertia's part).
        sp_target_time_ms: [f32; 2] => Ms "SPOC1TrgTm", SET_CURVE,
            range [50.0, 2000.0], default [[208.0, 200.0], [200.0, 200.0], [200.0, 200.0], [200.0, 200.0], [170.0, 170.0]];
        /// Torque-phase time (ms): the on-coming takes the torque over it (paper §4: "the torque
        /// phase time is used as a fixed time"), and Ramp 1 compensates to it; at high load
        /// TPTrqRate may lengthen it. For D1D2, where the one-way clutch lets go by itself, it
        /// is the whole of the torque phase.
        tp_time_ms: [f32; 2] => Ms "TPTm", SET_CURVE,
            range [20.0, 1000.0], default [[600.0, 150.0], [200.0, 200.0], [200.0, 200.0], [200.0, 200.0], [200.0, 200.0]];
        /// Torque-phase rate (N·m/ms of output torque; 0: TPTm alone): the power-on torque
        /// phase lasts at least the output-torque step it makes (the input torque estimate ×
        /// the ratio step) over this rate, up to 3/4 of TPMaxTm. Why: the half-shaft unwinds as
        /// the output torque falls, so the turbine dips against the car's speed by the old
        /// ratio × this rate over the driveline's stiffness, whatever the clutches do. At high
        /// load TPTm's hand-over unwinds past Δω_Turb-OG's goal on the nominal unit (D2D3 at
        /// 50 %: −35 rpm in 213 ms, −28 in 256, −23 in 304). D2D3's 0.85 leaves 15 and 30 % on
        /// TPTm (a step of ≈ 145 N·m by the controller's estimate at 30 %) and stretches 50 %
        /// (≈ 250 N·m) to 292 ms; the other upshifts' steps stay inside their TPTm at 50 %. A 0
        /// at one load point only is read at the nearer point (a mode, not a rate to blend).
        tp_rate_nm_per_ms: [f32; 2] => NmPerMs "TPTrqRate", SET_CURVE,
            range [0.0, 20.0], default [[0.0, 0.0], [0.85, 0.85], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]];
        /// Let-go wait in cold oil (ms; 0: none): below SPLetGoOilMax the off-going's command
        /// drops to zero when the hand-over ends (or TPMaxTm does), and the on-coming goes on
        /// with its torque-phase command this long before the speed phase's step (whole task
        /// ticks, rounded up; between UpLoadAxis's points interpolated). Why: cold oil slows the
        /// off-going's exhaust, and a step taken at once pulls the turbine down while the
        /// off-going still clamps — a tie-up at the speed phase's start (D2D3 at 50 %, 33 °C:
        /// B1 still 22 N·m as the step begins, Δω_Turb-OG −31 rpm). Clutch-to-clutch upshifts
        /// only (D1D2's is not read), on their own swap. D2D3 at high load 10 ms: over 8 × 64
        /// units its Table 5 at shift 10 rises on every population (95 → 98 % on seed 1). At
        /// part load 10 ms too, since the fill's tie-up is read (AdptTieTol; before, the wait
        /// mended the unadapted shift of seed 1's #43 and not its adapted one, whose fill-time
        /// probe tied up unseen): D2D3 at 30 %, Table 5 at shift 10 on 64 units, seeds 1–4, 98 /
        /// 98 / 98 / 98 → 100 / 100 / 100 / 100 % (wear 5 %: 100 / 100 / 97 / 100 → 100 %
        /// on all four; seeds 5 and 6, not looked at while choosing it, 100 / 94 → 100 / 100,
        /// wear 5 % 100 / 98 → 100 / 100); whole drives at 30 % D2D3 94 → 100 % (wear 5 %: 95
        /// → 98). The other upshifts lose at 10 ms (docs/adaptation.md).
        sp_let_go_ms: [f32; 2] => Ms "SPOGLetGoTm", SET_CURVE,
            range [0.0, 50.0], default [[0.0, 0.0], [10.0, 10.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]];
    }

    /// Characteristics of each shift element as the controller believes them: torque-to-pressure
    /// gain above the return spring, kiss (return-spring) pressure, and the pressure ceiling.
    element: ElementCal[5] for ["C1", "C2", "C3", "B1", "B2"] {
        /// Torque-to-pressure gain (N·m per bar above the kiss pressure): mu_k · faces · r_eff · A.
        torque_gain_nm_per_bar: f32 => NmPerBar "TrqGain", Kind::Value,
            range [5.0, 1000.0], default [92.7, 40.32, 92.7, 64.26, 288.0];
        /// Kiss (return-spring) pressure (bar): below it the element carries no torque.
        kiss_pressure_bar: f32 => Bar "KissP", Kind::Value,
            range [0.2, 3.0], default [1.3, 1.3, 1.3, 1.2, 1.4];
        /// Largest pressure ever commanded (bar): line pressure for this element.
        max_pressure_bar: f32 => Bar "MaxP", Kind::Value,
            range [2.0, 25.0], default [16.0, 16.0, 16.0, 16.0, 16.0];
        /// Fill pressure (bar) for shifts that have no Table 2 set of their own (garage shifts,
        /// downshifts, power-off upshifts).
        fill_pressure_bar: f32 => Bar "FillP", Kind::Value,
            range [1.0, 5.0], default [2.4, 2.4, 2.4, 2.4, 2.4];
        /// Fill time (ms) that goes with FillP.
        fill_time_ms: f32 => Ms "FillTm", Kind::Value,
            range [0.0, 1500.0], default [200.0, 200.0, 200.0, 200.0, 200.0];
    }

    /// Gear data: overall ratio (turbine / output speed) and, per element, the torque it carries
    /// per N·m of turbine torque in that gear (zero where the element is open). They come from
    /// the gear set's tooth counts; the controller uses them to turn torque into pressure.
    gear: GearCal[7] for ["R", "D1", "D2", "D3", "D4", "D5", "D6"] {
        /// Overall gearbox ratio, turbine speed / output speed.
        ratio: f32 => Factor "Ratio", Kind::Value,
            range [-10.0, 10.0], default [-3.381592, 5.816338, 2.996295, 1.633803, 1.122296, 0.842157, 0.674242];
        /// C1 torque per turbine torque.
        trq_fac_c1: f32 => Factor "C1TrqFac", Kind::Value,
            range [0.0, 10.0], default [0.0, 1.633803, 1.633803, 0.890871, 0.315252, 0.0, 0.0];
        /// C2 torque per turbine torque.
        trq_fac_c2: f32 => Factor "C2TrqFac", Kind::Value,
            range [0.0, 10.0], default [0.0, 0.0, 0.0, 0.0, 0.807044, 1.249042, 1.0];
        /// C3 torque per turbine torque.
        trq_fac_c3: f32 => Factor "C3TrqFac", Kind::Value,
            range [0.0, 10.0], default [1.633803, 0.0, 0.0, 0.742932, 0.0, 0.406885, 0.0];
        /// B1 torque per turbine torque.
        trq_fac_b1: f32 => Factor "B1TrqFac", Kind::Value,
            range [0.0, 10.0], default [0.0, 0.0, 1.362493, 0.0, 0.0, 0.0, 0.325758];
        /// B2 torque per turbine torque.
        trq_fac_b2: f32 => Factor "B2TrqFac", Kind::Value,
            range [0.0, 10.0], default [5.015395, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    }

    /// Shift-control settings shared by every shift.
    shift_ctl: ShiftCtlCal[1] for [""] {
        /// Speed-phase PI: proportional gain (bar per rpm of turbine-speed error).
        sp_kp: f32 => BarPerRpm "SPKp", Kind::Value, range [0.0, 0.05], default [0.003];
        /// Speed-phase PI: integral gain (bar per rpm·s).
        sp_ki: f32 => BarPerRpmS "SPKi", Kind::Value, range [0.0, 0.5], default [0.04];
        /// Speed-phase PI: authority of the closed-loop trim on the feed-forward and DP8 ramp
        /// (bar, either sign). Small, so that DP8 shapes the speed phase and the loop only
        /// makes up for what the controller's models get wrong.
        sp_pi_limit_bar: f32 => Bar "SPTrimLim", Kind::Value, range [0.0, 5.0], default [0.3];
        /// Input-side inertia seen at the turbine (kg·m²) for the speed-phase feed-forward torque.
        sp_inertia_kgm2: f32 => KgM2 "SPInertia", Kind::Value, range [0.0, 2.0], default [0.15];
        /// Engine torque reduction requested during the speed phase (% of the estimate).
        sp_torque_reduction_pct: f32 => Pct "SPTrqRed", Kind::Value, range [0.0, 100.0], default [0.0];
        /// Share of the engine-led speed-phase reduction (%): the engine is taken along its own
        /// trajectory to the speed at which the converter carries the demanded torque in the new
        /// gear, so the converter does not pour the engine's inertia into the output.
        sp_engine_lead_pct: f32 => Pct "SPEngLead", Kind::Value, range [0.0, 100.0], default [0.0];
        /// Engine inertia the engine-led reduction decelerates (crankshaft, flywheel, impeller; kg·m²).
        sp_engine_inertia_kgm2: f32 => KgM2 "SPEngInertia", Kind::Value, range [0.0, 2.0], default [0.25];
        /// Time constant over which the engine-led reduction removes an engine-speed error (ms).
        sp_engine_tc_ms: f32 => Ms "SPEngTc", Kind::Value, range [5.0, 1000.0], default [50.0];
        /// Off-going holding-pressure margin on the present torque at the torque-phase start:
        /// "slightly greater than the actual torque" (paper §3), so that the hand-over starts
        /// at once.
        tp_margin: f32 => Factor "TPMargin", Kind::Value, range [1.0, 3.0], default [1.1];
        /// Off-going holding pressure above what the torque needs (bar): the return spring and
        /// the valve of the built unit are not the calibration's, and at low torque a factor
        /// on the torque covers neither.
        tp_hold_offset_bar: f32 => Bar "TPHoldOffs", Kind::Value, range [0.0, 2.0], default [0.1];
        /// Torque-phase time limit (ms): past it the speed phase starts regardless.
        tp_max_ms: f32 => Ms "TPMaxTm", Kind::Value, range [50.0, 2000.0], default [600.0];
        /// Load points of the power-on upshifts' Table 2 sets (throttle, %): at or below the
        /// first a shift runs on each curve's part-load value, at or above the second on its
        /// high-load value, between them on the two interpolated by throttle (in 1/16 steps),
        /// read before the shift and held through it. A set the same at both points does not
        /// follow the load (the paper's). Why 30 and 35: D1D2's part-load set (a long torque
        /// phase and a steep DP8) is measured at 30 % and below; halfway to 50 % (the
        /// adaptation's high-load point) its steep DP8 and long torque phase run 16 of 64
        /// units into T5 at 35 and 40 % against 2 and 5 on the high-load set.
        set_load_axis_pct: [f32; 2] => Pct "UpLoadAxis", Kind::Axis,
            range [0.0, 100.0], default [[30.0, 35.0]];
        /// Turbine drop below the old-gear speed that marks the start of the speed phase (rpm).
        sp_detect_rpm: f32 => Rpm "SPDetSlip", Kind::Value, range [5.0, 300.0], default [20.0];
        /// Oil temperature below which a power-on upshift waits SPOGLetGoTm for its off-going
        /// to let go (°C), read as the shift starts and held through it: the cold band's edge.
        let_go_oil_max_degc: f32 => DegC "SPLetGoOilMax", Kind::Value,
            range [-40.0, 150.0], default [45.0];
        /// Turbine within this of the new-gear speed counts as synchronised (rpm).
        sync_rpm: f32 => Rpm "SyncSlip", Kind::Value, range [2.0, 300.0], default [30.0];
        /// Time synchronised before the shift-end ramp (ms).
        sync_ms: f32 => Ms "SyncTm", Kind::Value, range [0.0, 500.0], default [20.0];
        /// Rapid ramp of the on-coming element to full pressure after synchronisation (bar/ms).
        end_ramp_bar_per_ms: f32 => BarPerMs "EndRamp", Kind::Value, range [0.001, 1.0], default [0.05];
    }

    /// Shift schedule: upshift and downshift lines as output-shaft speed over throttle.
    /// A downshift line lies below its upshift line by at least SchedHystMin everywhere.
    schedule: ScheduleCal[1] for [""] {
        /// Throttle breakpoints of every schedule line (%), strictly increasing.
        throttle_axis_pct: [f32; 6] => Pct "SchedThrAxis", Kind::Axis,
            range [0.0, 100.0], default [[0.0, 10.0, 25.0, 50.0, 75.0, 100.0]];
        /// D1→D2 upshift line (output rpm).
        up_d1d2_rpm: [f32; 6] => Rpm "D1D2UpLine", SCHED_AXIS,
            range [0.0, 8000.0], default [[224.0, 241.0, 266.0, 430.0, 653.0, 997.0]];
        /// D2→D3 upshift line (output rpm).
        up_d2d3_rpm: [f32; 6] => Rpm "D2D3UpLine", SCHED_AXIS,
            range [0.0, 8000.0], default [[434.0, 467.0, 517.0, 834.0, 1268.0, 1936.0]];
        /// D3→D4 upshift line (output rpm).
        up_d3d4_rpm: [f32; 6] => Rpm "D3D4UpLine", SCHED_AXIS,
            range [0.0, 8000.0], default [[796.0, 857.0, 949.0, 1530.0, 2326.0, 3550.0]];
        /// D4→D5 upshift line (output rpm).
        up_d4d5_rpm: [f32; 6] => Rpm "D4D5UpLine", SCHED_AXIS,
            range [0.0, 8000.0], default [[1158.0, 1247.0, 1381.0, 2228.0, 3386.0, 5168.0]];
        /// D5→D6 upshift line (output rpm).
        up_d5d6_rpm: [f32; 6] => Rpm "D5D6UpLine", SCHED_AXIS,
            range [0.0, 8000.0], default [[1544.0, 1662.0, 1841.0, 2969.0, 4512.0, 6887.0]];
        /// D2→D1 downshift line (output rpm).
        dn_d2d1_rpm: [f32; 6] => Rpm "D2D1DnLine", SCHED_AXIS,
            range [0.0, 8000.0], default [[172.0, 181.0, 189.0, 249.0, 378.0, 602.0]];
        /// D3→D2 downshift line (output rpm).
        dn_d3d2_rpm: [f32; 6] => Rpm "D3D2DnLine", SCHED_AXIS,
            range [0.0, 8000.0], default [[334.0, 350.0, 367.0, 484.0, 734.0, 1168.0]];
        /// D4→D3 downshift line (output rpm).
        dn_d4d3_rpm: [f32; 6] => Rpm "D4D3DnLine", SCHED_AXIS,
            range [0.0, 8000.0], default [[612.0, 643.0, 673.0, 887.0, 1347.0, 2142.0]];
        /// D5→D4 downshift line (output rpm).
        dn_d5d4_rpm: [f32; 6] => Rpm "D5D4DnLine", SCHED_AXIS,
            range [0.0, 8000.0], default [[891.0, 936.0, 980.0, 1292.0, 1960.0, 3119.0]];
        /// D6→D5 downshift line (output rpm).
        dn_d6d5_rpm: [f32; 6] => Rpm "D6D5DnLine", SCHED_AXIS,
            range [0.0, 8000.0], default [[1187.0, 1247.0, 1306.0, 1722.0, 2612.0, 4156.0]];
        /// Least gap between a downshift line and its upshift line (rpm), checked on every image.
        hyst_min_rpm: f32 => Rpm "SchedHystMin", Kind::Value, range [0.0, 2000.0], default [50.0];
        /// Time in a gear before the schedule may ask for another shift (ms), against hunting.
        min_gear_time_ms: f32 => Ms "SchedMinGearTm", Kind::Value, range [0.0, 10000.0], default [800.0];
    }

    /// Torque-converter torque ratio as the controller estimates turbine torque from engine torque.
    converter: ConverterCal[1] for [""] {
        /// Speed-ratio breakpoints (turbine / engine speed), strictly increasing; dense toward
        /// coupling, where the capacity changes fastest.
        sr_axis: [f32; 8] => Factor "TcSrAxis", Kind::Axis,
            range [0.0, 2.0], default [[0.0, 0.4, 0.7, 0.8, 0.85, 0.9, 0.95, 0.98]];
        /// Torque ratio (turbine / pump torque) over the speed ratio.
        torque_ratio: [f32; 8] => Factor "TcTrqRatio", Kind::Curve { axis: "scmwf_fac_TcSrAxis" },
            range [0.5, 3.0], default [[2.0, 1.62, 1.30, 1.16, 1.07, 1.0, 1.0, 1.0]];
        /// Capacity factor K = n_pump / sqrt(T_pump) over the speed ratio: the converter's
        /// datasheet, from which the controller estimates pump and turbine torque.
        k_factor: [f32; 8] => KFactor "TcKFactor", Kind::Curve { axis: "scmwf_fac_TcSrAxis" },
            range [50.0, 10000.0], default [[150.0, 153.0, 162.0, 172.0, 182.0, 203.0, 255.0, 380.0]];
    }

    /// Garage shifts (N→D, N→R) and the shifts without a Table 2 set of their own.
    other: OtherShiftCal[1] for [""] {
        /// Apply ramp after the fill of a garage shift (bar/ms).
        garage_ramp_bar_per_ms: f32 => BarPerMs "GarApplyRamp", Kind::Value,
            range [0.001, 0.1], default [0.01];
        /// Time limit of a garage shift (ms): past it the elements go to full pressure.
        garage_max_ms: f32 => Ms "GarMaxTm", Kind::Value, range [200.0, 5000.0], default [2500.0];
        /// Throttle above which an upshift counts as power-on (%).
        power_on_throttle_pct: f32 => Pct "PwrOnThr", Kind::Value, range [0.0, 50.0], default [5.0];
        /// Speed-phase time limit of downshifts and power-off upshifts (ms).
        down_sp_ms: f32 => Ms "DnSPTm", Kind::Value, range [50.0, 2000.0], default [350.0];
        /// Planned speed-phase time of downshifts and power-off upshifts (ms).
        down_sp_target_ms: f32 => Ms "DnSPTrgTm", Kind::Value, range [50.0, 2000.0], default [330.0];
        /// Authority of the speed-phase closed loop in downshifts and power-off upshifts (bar,
        /// either sign): they have no DP8 ramp, and their feed-forward knows little (a coasting
        /// engine's drag), so the loop does most of the work.
        down_sp_pi_limit_bar: f32 => Bar "DnSPTrimLim", Kind::Value, range [0.0, 5.0], default [1.5];
        /// Release ramp of the off-going element in power-off upshifts and coast downshifts (bar/ms).
        release_ramp_bar_per_ms: f32 => BarPerMs "OffRelRamp", Kind::Value,
            range [0.001, 1.0], default [0.05];
        /// Hard limit on any shift (ms): past it the shift is closed onto the target gear.
        shift_max_ms: f32 => Ms "ShiftMaxTm", Kind::Value, range [500.0, 5000.0], default [2500.0];
    }

    /// Speed signals: their filter, and the plausibility limits and debounce that decide a
    /// fallback.
    plausibility: PlausibilityCal[1] for [""] {
        /// Time constant of the first-order filter on the measured turbine and output speeds
        /// (ms; 0 = none): it smooths the tone wheels' pitch errors at the price of its delay.
        speed_filter_ms: f32 => Ms "SpdFiltTc", Kind::Value, range [0.0, 100.0], default [5.0];
        /// Largest plausible shaft speed (rpm).
        speed_max_rpm: f32 => Rpm "SpdMaxPlaus", Kind::Value, range [1000.0, 20000.0], default [8000.0];
        /// Largest |turbine - output x ratio| in a held gear before it counts as a ratio fault (rpm).
        ratio_error_rpm: f32 => Rpm "RatioErrTol", Kind::Value, range [50.0, 3000.0], default [300.0];
        /// Time a fault must persist before the fallback (ms).
        debounce_ms: f32 => Ms "PlausDebTm", Kind::Value, range [10.0, 2000.0], default [200.0];
        /// Fastest the output speed can change (rpm/s): the car's inertia bounds it (3000 rpm/s
        /// is ≈ 27 m/s² at the wheel); a reading that runs away from a reference slewing at this
        /// rate is a sensor fault, not the car.
        output_slew_rpm_s: f32 => RpmPerS "OutSlewMax", Kind::Value, range [500.0, 50000.0], default [3000.0];
        /// Output-speed reading this far from its slew-limited reference is implausible (rpm).
        output_dev_rpm: f32 => Rpm "OutDevTol", Kind::Value, range [50.0, 2000.0], default [250.0];
        /// Turbine above the old gear's speed by this much in a power-on upshift: the on-coming
        /// has no capacity and the shift is taken back (rpm).
        flare_rpm: f32 => Rpm "FlareTol", Kind::Value, range [50.0, 3000.0], default [200.0];
        /// Output deceleration with the brake off that only a tie-up gives (rpm/s; 800 rpm/s is
        /// ≈ 7 m/s² at the wheel, beyond engine braking in any gear).
        tie_up_decel_rpm_s: f32 => RpmPerS "TieUpDecel", Kind::Value, range [100.0, 20000.0], default [800.0];
        /// Age of the engine controller's frame past which it counts as lost (ms; five 10 ms
        /// periods).
        can_timeout_ms: f32 => Ms "CanTmo", Kind::Value, range [10.0, 250.0], default [50.0];
        /// Highest turbine speed a limp-home gear is chosen for (rpm).
        limp_max_rpm: f32 => Rpm "LimpMaxSpd", Kind::Value, range [1500.0, 7000.0], default [4000.0];
    }

    /// Adaptation: what the controller may learn of its own unit after each power-on upshift
    /// (fill time per upshift and oil-temperature band, kiss point and torque gain per
    /// element), how far per shift and in total, and when a shift is fit to learn from.
    adapt: AdaptCal[1] for [""] {
        /// Adaptation on (1) or off (0): off, the learned offsets are neither used nor changed.
        enabled: f32 => Factor "AdptOn", Kind::Value, range [0.0, 1.0], default [1.0];
        /// Oil-temperature window in which a shift may teach (°C): outside it the oil's
        /// viscosity is too far from where the offsets are used.
        oil_window_degc: [f32; 2] => DegC "AdptOilWin", Kind::Axis,
            range [-40.0, 150.0], default [[10.0, 120.0]];
        /// Oil-temperature bands of the learned fill time (°C): below the first edge, between,
        /// above the second — fill speed follows viscosity, so each band learns its own.
        oil_band_degc: [f32; 2] => DegC "AdptOilBand", Kind::Axis,
            range [-40.0, 150.0], default [[45.0, 75.0]];
        /// Oil temperature below which a hand-over's end that pulls teaches its oil band's
        /// off-going release (°C; the release is kept per AdptOilBand band and used at every
        /// temperature of its band, so this is best a band edge): cold oil slows the
        /// off-going's exhaust; in warmer oil the pull is the on-coming's gain or the torque
        /// estimate's, and the release crept on it.
        release_oil_max_degc: f32 => DegC "AdptRelOilMax", Kind::Value,
            range [-40.0, 150.0], default [45.0];
        /// Learned release offset at most, below the kiss point (bar; at most AdptKpLim): the
        /// hand-over's end reads the off-going's late release weakly (a cold unit's pull is
        /// 135 ± 20 rpm/s against AdptTpEndTol's 148 whatever its spring), so the offset walks
        /// on the reading's noise; past 0.1 bar the lead cost more than it mended.
        release_limit_bar: f32 => Bar "AdptRelLim", Kind::Value, range [0.0, 1.0], default [0.1];
        /// Largest throttle change during a shift that still teaches (%): a tip-in or tip-out
        /// changes the torque the fill and hand-over were sized for.
        throttle_band_pct: f32 => Pct "AdptThrBand", Kind::Value, range [0.0, 50.0], default [5.0];
        /// Fill-time step per shift at most (ms).
        fill_step_ms: f32 => Ms "AdptFtStep", Kind::Value, range [0.0, 100.0], default [30.0];
        /// Learned fill-time offset at most, either sign (ms).
        fill_limit_ms: f32 => Ms "AdptFtLim", Kind::Value, range [0.0, 500.0], default [150.0];
        /// Kiss-point step per shift at most (bar).
        kiss_step_bar: f32 => Bar "AdptKpStep", Kind::Value, range [0.0, 0.2], default [0.04];
        /// Learned kiss-point offset at most, either sign (bar).
        kiss_limit_bar: f32 => Bar "AdptKpLim", Kind::Value, range [0.0, 1.0], default [0.3];
        /// Torque-gain step per shift at most (% of the calibrated gain).
        gain_step_pct: f32 => Pct "AdptGainStep", Kind::Value, range [0.0, 20.0], default [4.0];
        /// Learned torque-gain correction at most, either sign (%). It must cover the population:
        /// the element's capacity per bar against the torque estimate spans μ ±20 % times the
        /// estimate's ±10 %, 0.72–1.32 of the drawing, so ±32 % at least. With 25 the gain of
        /// units of high friction and a weak spring stopped at +25 % with the speed phase's trim
        /// still −30…−42 % and Δω_Turb-OG −31…−40 rpm (D5D6 at 15 %, seed 4). 35: D5D6 at 15 %,
        /// Table 5 at shift 10 on 64 units, seeds 1–4, 95 / 95 / 95 / 89 → 97 / 98 / 97 / 95 %
        /// (wear 5 %: 95 / 95 / 97 / 94 → 97 / 100 / 97 / 98), D2D3 at 50 % seed 4 94 → 95, every
        /// other upshift and load the same, none worse; whole drives at 30 / 50 % a unit either
        /// way at a drive. D1D2 at 50 % stays out of reach with it (`host-sim ceiling`: 0 of 64).
        gain_limit_pct: f32 => Pct "AdptGainLim", Kind::Value, range [0.0, 50.0], default [35.0];
        /// Throttle window in which a shift may teach (%): the one its upshift's thresholds
        /// (AdptShift group) were calibrated in.
        throttle_window_pct: [f32; 2] => Pct "AdptThrWin", Kind::Axis,
            range [0.0, 100.0], default [[10.0, 60.0]];
        /// Load cells of the learned offsets (throttle, %): light, part and high load. At or
        /// below the first point a shift runs on, and learns in, the light-load cell alone, at
        /// the second the part-load cell, at or above the third the high-load cell; between two
        /// points on their cells' offsets interpolated by throttle (in 1/16 steps of the span),
        /// each cell learning its weight's share of the step. Each cell keeps its own fill
        /// times, kiss points and gains: what a unit learns at 30 % leaves units of low
        /// friction slower at 50 % (D4D5: 12 of 64 worse on t_sp), learnt at 50 % itself none;
        /// and D1D2's gain learned at 15 % is not 30 %'s (median at shift 20 −2 against +4 %,
        /// 64 units, seeds 1–4): one cell for both left a unit driven at both throttles worse
        /// than unadapted on 20 of 512 sequences at 30 %, 4 with the light-load cell. The
        /// points are where the cells' thresholds were measured; the light-load cell's are the
        /// part-load values (15 % was measured against them), so that a shift at any one of
        /// 15, 30 and 50 % learns exactly as with two cells.
        load_axis_pct: [f32; 3] => Pct "AdptLoadAxis", Kind::Axis,
            range [0.0, 100.0], default [[15.0, 30.0, 50.0]];
        /// A trim above the reference by more than this teaches the torque gain down, toward
        /// more pressure per N·m (%); and a speed phase near T5 is slow for the gain unless
        /// its trim was below the reference by more than this.
        sp_tol_pct: f32 => Pct "AdptSpTrimTol", Kind::Value, range [0.0, 100.0], default [4.0];
        /// A trim below the reference by more than this teaches the torque gain up, toward
        /// less pressure per N·m (%; at most AdptSpTrimTol, a larger value reads as it). The
        /// error is counted in these tolerances, so the step up grows faster too. Tighter
        /// than AdptSpTrimTol: a gain left too low makes the on-coming take more than the new
        /// gear needs at the hand-over's end, a tie-up the off-going carries until it slips
        /// and that no speed the controller has shows (D2D3 at 30 %: the turbine −34 rpm
        /// against the car on units whose trim read 5.2–7.9 % against the reference's 10),
        /// while a gain too high shows as a slow speed phase or a flare, which step it back.
        /// 2 against 4: D2D3 Table 5 at shift 10 94 → 95 % at 30 %, 58 → 70 % at 50 %, no
        /// unit worse that was not before (1: 97 and 72 %, but units worse on a phase limit
        /// with wear on D4D5).
        sp_tol_low_pct: f32 => Pct "AdptSpTrimTolLo", Kind::Value, range [0.0, 100.0], default [2.0];
        /// A one-way-clutch upshift whose ratio change began more than this before its speed
        /// phase saw it (ms; the lag read from the slip's growth, at most 100, so 100 is never),
        /// on a phase that kept its plan (SPOC1TrgTm) with no limit, had its on-coming take the
        /// whole reaction before the torque phase's ramp planned it: the kiss pressure presses
        /// the plates — a spring weaker than drawn — where at part load the output hardly shows
        /// it. The kiss point steps down as on a pressing kiss dip. D1D2 at 15 %, 64 units × 20
        /// shifts, seeds 1–4: the lag's median is 22 ms; units of springs 0.15–0.19 bar weak
        /// and μ +4…+20 % read 47–100 ms, their kiss points stepped up on their late fills'
        /// bites, Δω_Turb-OG −31…−36 rpm (seed 4's #29 with wear: t_sp 271–450 ms, worse than
        /// unadapted, as seed 2's #46 with wear). 50: both meet every goal from shift 7, D1D2 at
        /// 15 % meets Table 5 on 100 % of the units at shift 20 on every seed (97–98 % before),
        /// at 30 % (median lag 11 ms) and on every other upshift nothing changes. 40 settles
        /// fewer (seed 3: 61 against 63 of 64); 65 leaves seed 3's share at 98 %. Read past its
        /// plan too, a slowly growing slip's long lag (μ −16…−19 %, fills 140–170 ms late) took
        /// strong springs' kiss points down to −0.11 bar.
        lag_press_ms: f32 => Ms "AdptLagPress", Kind::Value, range [10.0, 100.0], default [50.0];
    }

    /// Adaptation per upshift: whether its shifts teach, and what the monitor's readings mean
    /// for its on-coming element (the output's answer to a torque step differs by gear and
    /// element, so each upshift's thresholds are calibrated on its own population). Off, an
    /// upshift learns nothing and its fill-time and gain offsets stay zero; the kiss point is its
    /// on-coming element's, and follows what the upshifts that share it learn.
    adapt_shift: AdaptShiftCal[5] for ["D1D2", "D2D3", "D3D4", "D4D5", "D5D6"] {
        /// This upshift teaches (1) or not (0), per load cell. Off where learning leaves a unit
        /// worse on a goal it met: D1D2 at high load, whose set there fails the nominal unit.
        /// D1D2 is on at the part-load point and below only ([0.5, 0]: on where the curve reads
        /// at least 1/2) — its part-load set learning at 35 % traded speed phases run into T5
        /// for lock-ups past Δω_Turb-SP's limit (9 of 64 units), and learning at high load walked
        /// B1's gain, D5D6's on-coming too, down in whole drives when the gain was one per
        /// element (D5D6 at 50 %: Table 5 on 9 % of 64 units, 33 worse). D5D6 learns in both
        /// cells since its fast-fill sag is read (AdptSagTol; Table 5 on 64 units at 15 / 30 /
        /// 50 %: 14 → 95, 34 → 100, 59 → 100 % by shift 10, none worse on a Table 5 goal).
        /// On for D2D3 at high load, where off 14 of 64 units flare out of every D2→D3 at 50 %
        /// into limp-home.
        enabled: [f32; 3] => Factor "AdptShiftOn", LOAD_CURVE, range [0.0, 1.0],
            default [[0.5, 0.5, 0.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]];
        /// Fall of the output-shaft slope (20 ms windows) below its pre-shift level during the
        /// fast fill (rpm/s): from the first value the piston touched the plates at the fast
        /// fill's end, beyond the second it pressed them at FP — the fast fill is too long.
        /// D1D2's [90, 95]: its part-load set probes the fill time 10 ms a shift with no reading
        /// asking for it, so only this reading stops a probe gone past the touch. With a fill
        /// dip under 0.06 m/s² in the plant's account it reads below 95 on every fill (3 450 of
        /// 64 units × 20 shifts × 4 seeds at 30 %, 985 of them late; 90 or more on 0.5 % of the
        /// late), while fills dipping 0.15 m/s² or more read 95 or more on 30 %. With 110 the
        /// probe walked #37 (seed 1, spring +0.19 bar) from on time at +32.5 ms to +100, its Δω_Turb-OG from
        /// −20 to −30.4 rpm (−18.4 unadapted): −28.8 with 95, every other figure at 15 / 30 / 50
        /// % on seeds 1–4 and in whole drives the same.
        fast_dip_rpm_s: [f32; 2] => RpmPerS "AdptFastDip", Kind::Axis,
            range [0.0, 5000.0], default [[90.0, 95.0], [95.0, 110.0], [95.0, 110.0], [95.0, 110.0], [95.0, 110.0]];
        /// Fall of the output-shaft slope over the kiss stage's end (whole output revolutions,
        /// nearest 80 ms) below its pre-shift level that says the kiss pressure presses the
        /// plates, above the return spring (rpm/s). D4D5's and D5D6's sit above an alias the
        /// fixed-window reading had (it jumped with the fast-fill time: D4D5 3 ↔ 25 rpm/s, the
        /// tone wheel's pitch errors); over whole revolutions D2D3's 15 teaches them as well
        /// (measured), and they were left; so does D3D4's at high load (measured on the
        /// fixed-window reading: D3D4 15–20 rpm/s at 50 % on every unit). D2D3's at high load is
        /// 35: on the fixed-window reading 15 stepped its kiss point down on 13 units that ended
        /// worse; over whole revolutions, with 60, springs 0.12–0.2 bar weaker than drawn read
        /// 20–55 rpm/s at shift 10 and pressed on unseen. Table 5 at shift 10 on 64 units, seeds
        /// 1 / 2 / 3 (before AdptBiteSure): 60 and 45 91 / 88 / 84 %, 35 and 30 92 / 91 / 91, 25
        /// 91 / 91 / 91 and 20 89 / 88 / 88 with 1–5 units worse on the fill's completeness (kiss
        /// points stepped below what finishes the stroke). D1D2's part-load set: 65, its kiss
        /// stage pressing by design (KP 0.3 bar above B1's spring): on-time fills meeting
        /// Δω_Turb-OG read 7–79 rpm/s (median 45), those missing it 76–87 (30 %, shift 1). With
        /// 15 that set's Table 5 at shift 10 / 20 falls from 95 / 95 to 86 / 80 % (64 units, 30
        /// %), 7 units worse.
        kiss_dip_tol_rpm_s: [f32; 3] => RpmPerS "AdptKissDipTol", LOAD_CURVE, range [1.0, 2000.0],
            default [[65.0, 65.0, 15.0], [15.0, 15.0, 35.0], [15.0, 15.0, 60.0], [60.0, 60.0, 60.0], [100.0, 100.0, 100.0]];
        /// The same fall from which the piston is at the plates when the kiss stage ends
        /// (rpm/s): the fill is complete, and the fill time is not probed further — a fast
        /// fill probed closer to the touch only lets the on-coming drag sooner against the
        /// off-going (a deeper Δω_Turb-OG) with no fill left to gain. D1D2's part-load set: 25,
        /// its pressing kiss stage reading 6–24 on fills that are late (30 %), which 9.5 would
        /// take for complete (that set's Table 5 at shift 10 / 20: 95 / 95 → 81 / 91 %).
        kiss_touch_rpm_s: f32 => RpmPerS "AdptKissTouch", Kind::Value, range [0.0, 2000.0],
            default [25.0, 9.5, 9.5, 9.5, 9.5];
        /// Fill-time probe per shift (ms): while nothing is wrong and the fast fill stops clear
        /// of the plates, the fill time grows by this toward the touch (0: no probing). A probe
        /// that reaches the touch makes the on-coming drag against the off-going (a deeper
        /// Δω_Turb-OG for a shift), so clutch-to-clutch upshifts probe slowly (3.75 ms; 7.5
        /// moved D2D3's figures by a unit either way). D1D2 has no off-going to drag against —
        /// the one-way clutch overruns — and its part-load set's short kiss stage (95 ms) leaves
        /// cold fills 70–180 ms late at 30 %: that set probes 10 ms (with 3.75 its Table 5 at
        /// shift 10 / 20 on 64 units at 30 % is 89 / 95 % against 95 / 95; seeds 2, 3: 84 / 89
        /// against 92 / 91, 88 / 94 against 95 / 94 %).
        fill_probe_ms: f32 => Ms "AdptFtProbe", Kind::Value, range [0.0, 50.0],
            default [10.0, 3.75, 3.75, 3.75, 3.75];
        /// Least fill-time step back on an overfill reading (ms, before the steps' memory
        /// scales it: after a run of steps up the reversal halves it; not after a phase limit,
        /// which steps by its sign only), 0 for the reading's own step. A unit whose overfill
        /// shows less than this (times the share) past its on-time fill would step back late.
        /// D1D2's 20, one probe back: its probes are blind, and its fast-fill dip
        /// reads past AdptFastDip only some 50 ms past the touch, so the reading's own step
        /// (3.75–6 ms) hands back a probe's third. Seed 2's #48 at 30 % with wear (spring
        /// +0.19 bar, μ −18 %) probed from on time at +0 ms to +100 ms, Δω_Turb-OG −19.8 →
        /// −31.0 rpm; with 20 it steps back to within the goal, every other D1D2 figure at 15 /
        /// 30 % on seeds 1–4, with and without wear, the same (30: a unit worse on t_sp at 15 %
        /// with wear, 40: Table 5 at shift 10 86 → 84 % on seed 4 at 30 %).
        fill_back_ms: f32 => Ms "AdptFtBack", Kind::Value, range [0.0, 100.0],
            default [20.0, 0.0, 0.0, 0.0, 0.0];
        /// The same fall from which a torque-phase dip is not read as a bite (rpm/s, per load
        /// cell): a kiss stage that ended at the plates finished the stroke, so the piston was
        /// not stroking when the torque phase began. At part load D2D3's late fills read at most
        /// 3.4 rpm/s (204 of them, 64 units × 20 shifts at 30 %) while half its on-time fills
        /// with a torque-phase dip past AdptTpDipTol read 9.5 or more (230 of 458): those
        /// stepped the kiss point up. At high load late fills reach 12–20 rpm/s (D2D3 20, D4D5
        /// and D5D6 12) against an on-time median of 19 on D2D3, so no value separates them:
        /// there it is the cell's AdptKissDipTol (D2D3 35), from which a kiss dip already reads
        /// as pressing and no torque-phase dip is read anyway — every dip of a fill not pressing
        /// is read, and between the load points the bound rises with the kiss-dip tolerance.
        /// Not AdptKissTouch's curve: that one stops the fill-time probe, which at high load
        /// should stop at the touch (9.5), where this one must not hide late fills.
        bite_touch_rpm_s: [f32; 3] => RpmPerS "AdptBiteTouch", LOAD_CURVE, range [0.0, 2000.0],
            default [[9.5, 9.5, 15.0], [9.5, 9.5, 35.0], [9.5, 9.5, 60.0], [9.5, 9.5, 60.0], [9.5, 9.5, 100.0]];
        /// Largest fall of the output-shaft slope in the torque phase below its slope at the
        /// kiss stage's end (rpm/s): a filled piston takes the torque along the ramp, one still
        /// stroking when the torque phase began bites with the pressure already past its kiss
        /// point — a step the driveline answers deeper. Per load cell: D2D3's high-load 150
        /// (130 at part load). There D2D3's kiss-dip tolerance was 60 (35 now), so little pulled a kiss
        /// point back down, and with 130, 29 % of the on-time fills at shift 10 read as late
        /// (7 % above 150): the kiss point walked up on those readings (#48, from shift 9 on
        /// time: C3's kiss point +0.04 bar at shift 1, +0.13 at shift 20; Δω_Turb-OG −27.5 →
        /// −40.8 rpm; with 150 +0.09 bar and −28.3 rpm). 150: Table 5 at shift 10 / 20 70 / 66 → 73 / 72 %
        /// (seeds 2, 3: 78 / 70 → 81 / 78, 69 / 62 → 73 / 70), units worse 1, 2, 3 → 0, 1, 2.
        tp_dip_tol_rpm_s: [f32; 3] => RpmPerS "AdptTpDipTol", LOAD_CURVE, range [1.0, 5000.0],
            default [[130.0, 130.0, 130.0], [130.0, 130.0, 150.0], [130.0, 130.0, 130.0], [130.0, 130.0, 130.0], [160.0, 160.0, 160.0]];
        /// The torque-phase dip (the same reading) from which a bite is taken for a late fill's
        /// (rpm/s, per load cell): on a fast fill that stopped clear of the plates the fill time
        /// takes the whole step, not a quarter — the volume was larger than believed, and the
        /// fast fill has room to grow. Below it the bite is as likely an on-time fill's, and the
        /// fill time moves a quarter as fast as the kiss point. Measured on D2D3 (64 units × 20
        /// shifts, the fill's lateness in the plant's account): at 30 % bites up to 0.25 of
        /// AdptTpDipTol past it were late on 7 % of 137 shifts, 0.25–0.5 past on 25 % of 40,
        /// beyond 0.5 (195 rpm/s) on all 41: 195. At 50 % up to 0.25 past (150–187 rpm/s) on 49
        /// % of 138, beyond on all 91 — there a bite just past the tolerance is a late fill as
        /// often as not, and fills there stayed late for 5–18 shifts at a quarter of the step
        /// (cold oil, large volumes): 155. Table 5 at shift 10 on 64 units, seeds 1–4, D2D3 at 50
        /// %: 95 / 94 / 95 / 94 % (150: 95 / 94 / 95 / 95, but in whole drives #48 then ends
        /// 0.1 rpm past Δω_Turb-OG's goal, its fill time stepped up on on-time dips of 152 and 163;
        /// 160: 92 / 94 / 92 / 94; 195 at both points: 92 / 91 / 92 / 94). At part load every
        /// bite taking the whole step limit-cycled the fill time about the touch on units whose
        /// on-time fills read bites just past 130 (D2D3 at 30 %: 95 / 92 / 92 / 97 against 97 /
        /// 97 / 95 / 98 %). 5000 (never) where no value is certain: bites beyond 1.5 ×
        /// AdptTpDipTol were late on D3D4 at 15 / 30 % on 1 of 15 and 7 of 22 shifts, on D4D5
        /// at 30 / 50 % on 15 of 18 and 24 of 34; D5D6 and D1D2 read too few.
        bite_sure_rpm_s: [f32; 3] => RpmPerS "AdptBiteSure", LOAD_CURVE, range [1.0, 5000.0],
            default [[5000.0, 5000.0, 5000.0], [195.0, 195.0, 155.0], [5000.0, 5000.0, 5000.0], [5000.0, 5000.0, 5000.0], [5000.0, 5000.0, 5000.0]];
        /// The torque-phase dip (the same reading) from which a fill whose fast fill pressed the
        /// plates (past AdptFastDip's second value) and whose kiss stage ended clear of them
        /// (below AdptBiteTouch) fell back (rpm/s, per load cell): the spring pushed the piston
        /// back off the plates in the kiss stage — the kiss pressure below the unit's spring —
        /// and it stroked again in the torque phase. The kiss point steps up, half a step per
        /// AdptTpDipTol past this, beside the overfill's step of the fill time down.
        /// Measured on D2D3 (64 units × 20 shifts, seed 1; the fill's lateness and the spring
        /// in the plant's account): at 30 % on-time fills of springs weaker than drawn (the
        /// on-coming gripping at FP, at shift 1) read 210–272 rpm/s, late fills of springs
        /// 0.04–0.19 bar stronger 420–2 256: 280. At 50 % one on-time fill read 242, late fills
        /// 262–1 989: 240 takes that one too (a step up at shift 1 that the kiss dip's pressing
        /// takes back), 255 leaves late fills a few shifts longer (Table 5 at shift 10 on 64
        /// units, seeds 1–4, with AdptBiteSure 150: 94 / 94 / 94 / 92 against 95 / 94 / 95 / 95
        /// %). Without it (5000), as the defaults are otherwise: 92 / 92 / 94 / 89 against 95 /
        /// 94 / 95 / 94 %. The other upshifts: 5000 (never), not measured.
        fall_back_dip_rpm_s: [f32; 3] => RpmPerS "AdptFallBack", LOAD_CURVE, range [1.0, 5000.0],
            default [[5000.0, 5000.0, 5000.0], [280.0, 280.0, 240.0], [5000.0, 5000.0, 5000.0], [5000.0, 5000.0, 5000.0], [5000.0, 5000.0, 5000.0]];
        /// Fall of the output-shaft slope at the hand-over's end — its lowest 20 ms slope over
        /// the torque phase's last quarter — below the level before the shift (rpm/s), from
        /// which the on-coming took more than the input torque and pulled the gear set against
        /// the off-going: on a clutch-to-clutch fill that was not late, with no phase limit,
        /// the on-coming's gain steps up (less pressure per torque) unless the speed phase says
        /// the gain is high already (a phase near T5, or a trim past AdptSpTrimRef by more than
        /// AdptSpTrimTol, which steps it down): by the whole step with the trim below its
        /// reference, by half between the reference and its tolerance, where the trim itself
        /// teaches nothing. The torque estimate's error
        /// shows here and not in the speed phase, whose torque is mostly the turbine's inertia.
        /// Per load cell; 5000 where no value separates (D2D3 at 30 %: units above and below
        /// Δω_Turb-OG's goal read alike). D2D3 at 50 %: on-time fills at shift 10 whose
        /// Δω_Turb-OG misses the goal read slopes of 66–120 rpm/s against 74–150 on those
        /// meeting it (level 243); 148 (a slope of 95): Table 5 at shift 10 / 20 73 / 72 →
        /// 83 / 86 % (seeds 2, 3: 81 / 78 → 84 / 88, 73 / 70 → 78 / 77), no unit worse that was
        /// not before (the step then half, and only with the trim below its reference). Held
        /// back anywhere above the reference, the step stopped on units whose gain the torque
        /// estimate had left short (trims 8.6–9.4 %, the reference 8.5). With every other rule
        /// as now, Table 5 at shift 10 on 64 units, seeds 1–4: that rule 89 / 88 / 86 / 91 %,
        /// this one 95 / 94 / 95 / 95 %; the whole step up to the trim's tolerance (measured
        /// before AdptBiteSure) ran 4 units of seed 3 into T5.
        tp_end_tol_rpm_s: [f32; 3] => RpmPerS "AdptTpEndTol", LOAD_CURVE, range [1.0, 5000.0],
            default [[5000.0, 5000.0, 5000.0], [5000.0, 5000.0, 148.0], [5000.0, 5000.0, 5000.0], [5000.0, 5000.0, 5000.0], [5000.0, 5000.0, 5000.0]];
        /// The slip's fall toward synchronism over the speed phase's last 20 ms (rpm/s, read
        /// on a phase that synchronised) from which the lock-up is as hard as the driveline
        /// takes, per load cell: no gain step toward more pressure (unless T5 fired or the
        /// phase with its SyncTm came within 2 ms of it), and on a phase no longer than
        /// SPOC1TrgTm with no limit, a fill not late and the trim not past AdptSpTrimTol above
        /// its reference, half a step toward less. D1D2 at 30 %: Δω_Turb-SP follows it
        /// (r = −0.93 over 1 203 shifts; ≈ 5 500 → −185 rpm, ≈ 8 400 → −247 rpm), and on a fill
        /// brought on time the lock-up's swing is the goal its units miss first. 7000 (7500 the
        /// same on seeds 1–4 with and without wear, 6500 one unit fewer on seed 2): Table 5 at
        /// shift 10 on 64 units, seeds 1 / 2 / 4, 95 / 92 / 86 → 97 / 94 / 89 %, seed 4's #40
        /// no longer worse on Δω_Turb-SP, seed 1's #45 meets every goal at 40 shifts; every
        /// other cell the same. At 15 % D1D2 reads 3 500–5 800. 50000 (never) where the swing
        /// binds no goal (D1D2 at 50 % learns nothing).
        sync_rate_rpm_s: [f32; 3] => RpmPerS "AdptSyncRate", LOAD_CURVE, range [1.0, 50000.0],
            default [[7000.0, 7000.0, 50000.0], [50000.0, 50000.0, 50000.0], [50000.0, 50000.0, 50000.0], [50000.0, 50000.0, 50000.0], [50000.0, 50000.0, 50000.0]];
        /// Turbine above the old gear's speed during the fill and torque phase that says the
        /// off-going let go before the on-coming could take the torque (rpm). D5D6's units that
        /// meet every goal reach 15 rpm.
        flare_tol_rpm: f32 => Rpm "AdptFlareTol", Kind::Value, range [1.0, 500.0],
            default [15.0, 15.0, 15.0, 15.0, 20.0];
        /// Turbine below the old gear's speed in the fast fill, before the kiss stage's last
        /// 80 ms, that says the fast fill gripped at FP and the off-going slipped under it (rpm):
        /// the fill is too long. The tie-up it starts is Δω_Turb-OG's almost one for one (D5D6
        /// at 15 %: 290 rpm ↔ −300 rpm), where the output hardly shows it at light load; units
        /// meeting Δω_Turb-OG's goal read the sensors' 1–2 rpm, those near its limit up to 27
        /// (a step down moves them away from it).
        sag_tol_rpm: f32 => Rpm "AdptSagTol", Kind::Value, range [1.0, 500.0],
            default [15.0, 15.0, 15.0, 15.0, 20.0];
        /// The fill's tie-up (rpm) from which the fill time is not probed further: the turbine's
        /// fall below the car in the old gear during the fill, as the output shaft against the
        /// line its pre-shift level draws shows it (the off-going holds, so the turbine is the
        /// output times the old ratio; the car keeps its acceleration while the on-coming only
        /// fills). A fast fill that reaches the plates as its stroke ends is answered by the
        /// driveline after the fast-fill dip's window has closed, and its overshoot back has
        /// cancelled by the kiss stage's end: neither dip sees it, this reading does. Against
        /// the plant's Δω_Turb-OG on D2D3's fills that read 25 rpm or more (64 units × 20
        /// shifts, seed 1): the plant's −0.8 … +3.4 rpm off it at 15 %, −1.7 … +3.4 at 30 %
        /// (p10–p90), −2.1 … +13 at 50 %, where the torque phase deepens it further (D4D5 at 30
        /// / 50 % +1 … +3). Seed 1's D2D3 #43 at 30 % (spring −0.2 bar, its kiss point learned
        /// to it) probed 3.75 ms a shift from shift 14 on fast-fill dips of 68–72 rpm/s while
        /// this read 13 → 22 → 25 → 30 → 32 → 37 and Δω_Turb-OG −18.3 → −37.5 rpm (−34.1
        /// unadapted). D1D2's reads 11 rpm above the plant at 30 % (median; the line runs ahead
        /// of a first gear whose converter's multiplication falls as the car gathers speed), and
        /// there it tells a complete fill: 33 or more on 71 % of 4 205 on-time fills and 1.5 %
        /// of 915 late ones (64 units × 20 shifts, seeds 1–4; at 15 % none reaches it). With 33
        /// a D1D2 fill read complete is not probed further: at 30 % units worse than unadapted
        /// 4 → 2 over seeds 1–4 × wear 0 / 5 (seed 2's #48, probed from on time to +80 ms,
        /// Δω_Turb-OG −19.8 → −30.0 rpm at shift 20, now stopped at +50 ms and −26.8), settled
        /// 62 → 64 of 64 on seed 1, Table 5 the same at shift 10 and up a unit at shift 20 on
        /// two populations; every goal at shift 20 a unit either way (seeds 5 and 6: Table 5 the
        /// same, every goal 92 / 94 / 91 / 89 → 92 / 94 / 88 / 88 %, fills left late).
        fill_tie_touch_rpm: f32 => Rpm "AdptTieTouch", Kind::Value, range [1.0, 5000.0],
            default [33.0, 22.0, 22.0, 22.0, 22.0];
        /// The fill's tie-up (the same reading, rpm) beyond which the fast fill pressed the
        /// plates: the fill time steps down as on an overfill, unless the kiss dip says the kiss
        /// pressure presses (the kiss point's step answers that) or the shift flared (an
        /// off-going that slips lets the output fall below its line too). 22 / 26, about three
        /// quarters and seven eighths of Δω_Turb-OG's goal: D2D3 at 30 %, Table 5 at shift 10 on 64 units, seeds
        /// 1–4, 97 / 95 / 95 / 98 → 98 / 98 / 98 / 98 % (wear 5 %: 98 / 100 / 97 / 100 → 100 /
        /// 100 / 97 / 100), #43 −27.6 rpm at shift 20; the stop alone (AdptTieTol never) 97 / 98 /
        /// 95 / 98, the step alone (AdptTieTouch never) 98 / 98 / 97 / 98; 20 / 25 and 24 / 28
        /// within a unit of it. D3D4, D4D5 and D5D6 read past 22 on few fills, each of which another reading
        /// answers already: their tables and drives are the same with 22 / 26 as without.
        fill_tie_tol_rpm: f32 => Rpm "AdptTieTol", Kind::Value, range [1.0, 5000.0],
            default [5000.0, 26.0, 26.0, 26.0, 26.0];
        /// The speed phase's mean closed-loop trim as a share of its feed-forward pressure on
        /// the units the calibration was made for (%; near the population's median at 30 and
        /// 50 % throttle, per load cell): the loop's own steady share (the DP8 ramp and the inertia
        /// estimate leave it, and it differs by gear and load), against which a unit's trim
        /// tells its gain. It follows the plan: D5D6's on its 170 ms speed phase (on 200 ms it
        /// was −1.25 / 2.35 %). D1D2's part-load set: 5 %, above its population's median (3 % at
        /// 30 %, shift 1; with 3 that set's Table 5 at shift 10 / 20 is 91 / 88 % against 95 /
        /// 95, with −2 59 / 47 % and 13 units worse).
        sp_trim_ref_pct: [f32; 3] => Pct "AdptSpTrimRef", LOAD_CURVE, range [-50.0, 50.0],
            default [[5.0, 5.0, -2.0], [10.0, 10.0, 8.5], [4.0, 4.0, 3.0], [31.0, 31.0, 21.0], [5.75, 5.75, 8.0]];
    }
}

/// Size of the payload in bytes.
pub const PAYLOAD_LEN: usize = core::mem::size_of::<Calibration>();

impl Default for Calibration {
    fn default() -> Self {
        Calibration::DEFAULT
    }
}
