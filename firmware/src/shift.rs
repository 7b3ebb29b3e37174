//! The shift phase machine: one implementation for every kind of shift.
//!
//! A shift moves from `from` to `to`; the off-going element (in `from` only) and the on-coming
//! element (in `to` only) are driven by the phase logic, elements in both gears stay at full
//! pressure, every other element is exhausted. The [`ShiftKind`] picks the order of the torque
//! and speed phase and which element closes the loop on turbine speed:
//!
//! | kind            | phases                              | speed phase by |
//! |-----------------|-------------------------------------|----------------|
//! | power-on up     | FILL → TP (two OG ramps) → SP → SE → ER | on-coming  |
//! | power-off up    | FILL → TP (OG release) → SP → SE → ER   | on-coming  |
//! | coast down      | FILL → TP (OG release) → SP → SE → ER   | on-coming  |
//! | power-on down   | FILL → SP → TP (hand-over) → ER         | off-going  |
//! | garage          | FILL → TP (apply ramp) → ER             | —          |
//!
//! Every phase has a hard time limit with a defined way out, and the whole shift is bounded by
//! `ShiftMaxTm`: it is then closed onto the target gear.

use calibration_map::{Calibration, Element, Gear, Upshift, UpshiftCal};

use crate::adaptation::{Trims, RELEASE_MAX_BAR};
use crate::io::{Phase, ShiftInfo, ShiftKind, Timeout};
use crate::math::{abs, approach, clamp, interp, smoothstep, smoothstep_slope};

/// rpm/ms → rad/s².
const RPM_PER_MS_TO_RAD_PER_S2: f32 = 2.0 * core::f32::consts::PI / 60.0 * 1000.0;
/// rpm → rad/s.
const RPM_TO_RAD_PER_S: f32 = 2.0 * core::f32::consts::PI / 60.0;
/// Highest speed ratio at which the converter's capacity factor is read: toward coupling K
/// grows without bound and the pump torque from speeds means nothing.
const SR_MAX_FOR_K: f32 = 0.98;
/// Bisection steps for the engine's equilibrium speed: 2⁻¹⁶ of the interval, < 0.1 rpm.
const EQUILIBRIUM_ITERATIONS: usize = 16;
/// Kiss stage of fills without a Table 2 set: pressure above the element's kiss pressure (bar)
/// and its duration (ms).
const GENERIC_KISS_OFFSET_BAR: f32 = 0.1;
const GENERIC_KISS_MS: u32 = 100;
/// Time over which an engine torque reduction is withdrawn after synchronism (ms): a step back
/// to full torque would jolt the driveline.
const TORQUE_REDUCTION_RAMP_OUT_MS: f32 = 100.0;

/// Share of TPMaxTm a torque phase stretched by TPTrqRate may last: the rest is the limit's.
const TP_STRETCH_OF_LIMIT: f32 = 0.75;

/// What the shift logic needs from the present tick.
#[derive(Clone, Copy, Debug)]
pub struct Tick<'a> {
    pub cal: &'a Calibration,
    pub dt_ms: u32,
    pub engine_rpm: f32,
    pub turbine_rpm: f32,
    pub output_rpm: f32,
    /// Driver-demanded turbine torque: engine estimate × torque ratio (N·m, signed).
    pub input_torque_nm: f32,
    /// Turbine torque including the converter's dynamics (N·m, signed).
    pub turbine_torque_nm: f32,
    /// Engine torque estimate (N·m), as the engine controller reports it.
    pub engine_torque_nm: f32,
    /// The Table 2 sets' high-load share (UpLoadAxis), read before the shift and held through
    /// it: each set is a curve over the axis's two load points.
    pub load: f32,
    /// Per upshift, its on-coming's learned torque gain over the element's in `cal` and its
    /// off-going's release offset ([`crate::adaptation::Learned::trims`]).
    pub trims: Trims,
    /// The oil temperature in use (°C): the sensor's, or the substitute while it is faulty.
    pub oil_temp_degc: f32,
}

impl Tick<'_> {
    /// The Table 2 sets' share a shift of `kind` reads: a power-on upshift's, which the sets
    /// follow the load for; every other kind that borrows a set (a power-off upshift's fill,
    /// a downshift's hand-over from its mirrored upshift) the high-load point's, the paper's
    /// one set, so that a part-load set made for the power-on upshift (D1D2's 600 ms torque
    /// phase) does not become a coasting shift's.
    fn set_share(&self, kind: ShiftKind) -> f32 {
        match kind {
            ShiftKind::PowerOnUpshift => self.load,
            _ => 1.0,
        }
    }
    fn ratio(&self, g: Gear) -> f32 {
        self.cal.gear(g).map_or(0.0, |c| c.ratio)
    }
    fn factor(&self, g: Gear, e: Element) -> f32 {
        self.cal.gear(g).map_or(0.0, |c| c.torque_factor(e))
    }
    /// Turbine speed the gear would give at the present output speed. Speeds are magnitudes
    /// (the sensors do not see direction), so reverse uses the ratio's magnitude.
    fn speed_in(&self, g: Gear) -> f32 {
        self.output_rpm * abs(self.ratio(g))
    }
    fn kiss(&self, e: Element) -> f32 {
        self.cal.element(e).kiss_pressure_bar
    }
    fn max(&self, e: Element) -> f32 {
        self.cal.element(e).max_pressure_bar
    }
    fn gain(&self, e: Element) -> f32 {
        self.cal.element(e).torque_gain_nm_per_bar
    }
    /// Pressure that makes `e` carry `torque_nm` (torque-to-pressure with the kiss offset).
    fn t2p(&self, e: Element, torque_nm: f32) -> f32 {
        self.kiss(e) + torque_nm / self.gain(e)
    }
    fn dt(&self) -> f32 {
        self.dt_ms as f32
    }
}

/// The fill plan of the on-coming element.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Fill {
    fast_bar: f32,
    fast_ms: u32,
    kiss_bar: f32,
    kiss_ms: u32,
}

/// The rest of a Table 2 set a shift runs on: its curves read once, at the load the shift
/// started at, so that no tick of the shift interpolates them again.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Set {
    og_ramp1_bar_per_ms: f32,
    og_ramp2_bar_per_ms: f32,
    sp_ramp_bar_per_ms: f32,
    sp_hold_ms: u32,
    sp_target_ms: f32,
    tp_time_ms: f32,
    tp_rate_nm_per_ms: f32,
    let_go_ms: f32,
}

impl Set {
    /// `u`'s set at high-load share `share`.
    fn at(u: &UpshiftCal, share: f32) -> Set {
        let at = |c: &[f32; 2]| calibration_map::on_load(c, share);
        // 0 is a mode here (DP6: compensate; TPTrqRate: TPTm alone), not a value to blend.
        let mode = |c: &[f32; 2]| {
            let [part, high] = *c;
            if part == 0.0 || high == 0.0 {
                if share < 0.5 {
                    part
                } else {
                    high
                }
            } else {
                at(c)
            }
        };
        Set {
            og_ramp1_bar_per_ms: mode(&u.tp_og_ramp1_bar_per_ms),
            og_ramp2_bar_per_ms: at(&u.tp_og_ramp2_bar_per_ms),
            sp_ramp_bar_per_ms: at(&u.sp_oc_ramp_bar_per_ms),
            sp_hold_ms: ms(at(&u.sp_hold_time_ms)),
            sp_target_ms: at(&u.sp_target_time_ms),
            tp_time_ms: at(&u.tp_time_ms),
            tp_rate_nm_per_ms: mode(&u.tp_rate_nm_per_ms),
            let_go_ms: at(&u.sp_let_go_ms),
        }
    }
}

/// A shift under way.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shift {
    pub info: ShiftInfo,
    pub phase: Phase,
    t_phase_ms: u32,
    t_total_ms: u32,
    fill: Fill,
    /// Table 2 set (power-on and power-off upshifts), or the mirrored upshift for downshifts,
    /// and its values at this shift's load.
    table: Upshift,
    set: Set,
    og_bar: f32,
    oc_bar: f32,
    /// Torque-phase plan of the off-going element.
    og_hold_bar: f32,
    og_mid_bar: f32,
    og_rate1: f32,
    /// This torque phase's length (ms): TPTm, or longer at high load ([`Shift::torque_phase_ms`]).
    tp_ms: f32,
    /// The on-coming's torque gain (N·m/bar): an upshift's own learned one on its Table 2
    /// upshift's on-coming, else the element's.
    oc_gain_nm_per_bar: f32,
    /// Where the off-going's torque-phase ramp ends against its kiss point (bar, ≤ 0): a
    /// power-on upshift's learned release offset (its own swap of elements, not a skip
    /// shift's), else 0.
    og_release_bar: f32,
    /// The let-go wait this shift runs on (ms; SPOGLetGoTm in cold oil, else 0).
    let_go_wait_ms: u32,
    /// When the hand-over ended and the off-going was let go (`t_phase_ms`), while the
    /// on-coming waits for it before the speed phase's step.
    let_go_at_ms: Option<u32>,
    /// Speed-phase integrator (bar).
    pi_bar: f32,
    /// Turbine speed minus the new gear's speed when the speed phase began (rpm): the
    /// reference trajectory takes it to zero, and its sign says which way the turbine goes.
    sp_dev0_rpm: f32,
    /// Engine speed above its new-gear equilibrium when the speed phase began (rpm).
    eng_dev0_rpm: f32,
    sync_ms: u32,
    /// Pressures of a garage shift, per element.
    garage_bar: [f32; 5],
    /// Engine torque reduction requested (N·m) and the torque it is a share of, latched at
    /// the speed-phase start (the engine's estimate falls once the reduction acts).
    reduction_nm: f32,
    reduction_base_nm: f32,
    /// The reduction when the speed phase ended: it is withdrawn from there over
    /// `TORQUE_REDUCTION_RAMP_OUT_MS`.
    reduction_at_sync_nm: f32,
    /// The speed phase's closed-loop trim on this tick and the feed-forward's pressure above
    /// the kiss point it trims (bar): what the controller's torque model gets wrong.
    sp_trim_bar: f32,
    sp_ff_bar: f32,
    /// A limit that fired on this tick.
    pub timeout: Option<Timeout>,
    /// Set when the shift has finished: the target gear is engaged.
    pub done: bool,
}

/// Calibration times (validated finite, within [0, 10 000] ms) as whole ms.
pub(crate) fn ms(x: f32) -> u32 {
    if x.is_nan() || x <= 0.0 {
        0
    } else if x >= 4.0e9 {
        u32::MAX
    } else {
        x as u32
    }
}

/// The two elements a single-step shift swaps, if it is one.
pub fn swapped_elements(from: Gear, to: Gear) -> (Option<Element>, Option<Element>) {
    let og = Element::ALL
        .into_iter()
        .find(|e| from.engages(*e) && !to.engages(*e));
    let oc = Element::ALL
        .into_iter()
        .find(|e| to.engages(*e) && !from.engages(*e));
    (og, oc)
}

impl Shift {
    /// Starts a shift. `kind` must suit `from`/`to` (see [`crate::Controller`]).
    pub fn start(kind: ShiftKind, from: Gear, to: Gear, t: &Tick<'_>) -> Shift {
        let (og, oc) = swapped_elements(from, to);
        let table = match kind {
            ShiftKind::PowerOnDownshift | ShiftKind::CoastDownshift => Upshift::from(to),
            _ => Upshift::from(from),
        }
        .unwrap_or(Upshift::D1D2);
        // The upshift's own on-coming (a skip shift borrows the set for another element): it
        // runs on the upshift's learned gain.
        let own_on_coming = matches!(kind, ShiftKind::PowerOnUpshift | ShiftKind::PowerOffUpshift)
            && oc == Some(table.on_coming());
        let fill = match (kind, oc) {
            (ShiftKind::PowerOnUpshift | ShiftKind::PowerOffUpshift, _) => {
                let u = t.cal.upshift(table);
                let at = |c: &[f32; 2]| calibration_map::on_load(c, t.set_share(kind));
                let kp = at(&u.fill_kiss_pressure_bar);
                // A kiss pressure above the spring is a torque the set presses the plates with
                // (D1D2's part-load KP, 0.3 bar above B1's): an on-coming that carries more per
                // bar than drawn (its upshift's learned gain) reaches it nearer its spring. Never
                // more above it: a gain learned below the drawn one is as often the torque
                // estimate's error, which the kiss stage does not carry, and more kiss pressure
                // presses toward a tie-up (raised, D1D2's units of low gain in whole drives tied
                // up past the goal, 0 → 1 and 1 → 2 worse than unadapted).
                let kiss_bar = match oc {
                    Some(e) if own_on_coming => {
                        let spring = t.kiss(e);
                        // Over the flashed gain (the element's own carries the lowest of its
                        // upshifts'); within AdptGainLim; not a number: as drawn.
                        let g = *table.pick(&t.trims.own_gain);
                        let g = if g.is_finite() {
                            clamp(g, 1.0, 2.0)
                        } else {
                            1.0
                        };
                        if kp > spring {
                            spring + (kp - spring) / g
                        } else {
                            kp
                        }
                    }
                    _ => kp,
                };
                Fill {
                    fast_bar: at(&u.fill_fast_pressure_bar),
                    fast_ms: ms(at(&u.fill_fast_time_ms)),
                    kiss_bar,
                    kiss_ms: ms(at(&u.fill_kiss_time_ms)),
                }
            }
            (_, Some(e)) => {
                let c = t.cal.element(e);
                Fill {
                    fast_bar: c.fill_pressure_bar,
                    fast_ms: ms(c.fill_time_ms),
                    kiss_bar: c.kiss_pressure_bar + GENERIC_KISS_OFFSET_BAR,
                    kiss_ms: GENERIC_KISS_MS,
                }
            }
            (_, None) => Fill {
                fast_bar: 0.0,
                fast_ms: 0,
                kiss_bar: 0.0,
                kiss_ms: 0,
            },
        };
        let og_bar = og.map_or(0.0, |e| t.max(e));
        let set = Set::at(t.cal.upshift(table), t.set_share(kind));
        let oc_gain_nm_per_bar = oc.map_or(1.0, |e| {
            if own_on_coming {
                t.gain(e) * *table.pick(&t.trims.gain)
            } else {
                t.gain(e)
            }
        });
        // The release and the let-go wait are the upshift's own swap's only: a skip shift
        // (D2→D4 lets B1 go as D2D3 does) hands over to another on-coming.
        let own_swap = kind == ShiftKind::PowerOnUpshift
            && og == table.off_going()
            && oc == Some(table.on_coming());
        // Not a number: none.
        let release = *table.pick(&t.trims.release_bar);
        let og_release_bar = if own_swap && release.is_finite() {
            clamp(release, -RELEASE_MAX_BAR, 0.0)
        } else {
            0.0
        };
        // Clutch-to-clutch only (a one-way clutch lets go by itself), and only in oil below
        // SPLetGoOilMax (not a number: none).
        let cold = t.oil_temp_degc < t.cal.shift_ctl().let_go_oil_max_degc;
        let let_go_wait_ms = if own_swap && og.is_some() && cold {
            ms(set.let_go_ms)
        } else {
            0
        };
        Shift {
            info: ShiftInfo {
                kind,
                from,
                to,
                off_going: og,
                on_coming: oc,
            },
            phase: Phase::Fill,
            t_phase_ms: 0,
            t_total_ms: 0,
            fill,
            table,
            set,
            og_bar,
            oc_bar: 0.0,
            og_hold_bar: og_bar,
            og_mid_bar: og_bar,
            og_rate1: 0.0,
            tp_ms: set.tp_time_ms,
            oc_gain_nm_per_bar,
            og_release_bar,
            let_go_wait_ms,
            let_go_at_ms: None,
            pi_bar: 0.0,
            sp_dev0_rpm: 0.0,
            eng_dev0_rpm: 0.0,
            sync_ms: 0,
            garage_bar: [0.0; 5],
            reduction_nm: 0.0,
            reduction_base_nm: 0.0,
            reduction_at_sync_nm: 0.0,
            sp_trim_bar: 0.0,
            sp_ff_bar: 0.0,
            timeout: None,
            done: false,
        }
    }

    fn enter(&mut self, phase: Phase) {
        self.phase = phase;
        self.t_phase_ms = 0;
    }

    /// +1 when the turbine must fall, -1 when it must rise: in the speed phase from where the
    /// turbine actually was when it began (a free turbine in a coast downshift may sit above or
    /// below the new gear's speed), before it from the order of the gears.
    fn sp_direction(&self) -> f32 {
        if self.sp_dev0_rpm > 0.0 {
            1.0
        } else if self.sp_dev0_rpm < 0.0 {
            -1.0
        } else {
            self.direction()
        }
    }

    /// Which way more pressure on the on-coming moves the turbine: toward the new gear's speed,
    /// from whichever side it is on now (outside the sync band), else the speed phase's way.
    fn pull_direction(&self, t: &Tick<'_>) -> f32 {
        let dev = t.turbine_rpm - t.speed_in(self.info.to);
        if abs(dev) > t.cal.shift_ctl().sync_rpm {
            if dev > 0.0 {
                1.0
            } else {
                -1.0
            }
        } else {
            self.sp_direction()
        }
    }

    /// +1 for upshifts (the turbine will fall), -1 for downshifts.
    fn direction(&self) -> f32 {
        if self.info.to.number() > self.info.from.number() {
            1.0
        } else {
            -1.0
        }
    }

    /// Holding pressure of the off-going element for the present torque, with margins: a
    /// factor on the torque and an offset for the unit's spring and valve.
    fn og_hold(&self, t: &Tick<'_>, og: Element) -> f32 {
        let c = t.cal.shift_ctl();
        let torque = abs(t.factor(self.info.from, og) * t.input_torque_nm) * c.tp_margin;
        clamp(t.t2p(og, torque) + c.tp_hold_offset_bar, 0.0, t.max(og))
    }

    /// Speed-phase duration planned and its hard limit (ms).
    fn speed_plan(&self, t: &Tick<'_>) -> (f32, u32) {
        match self.info.kind {
            ShiftKind::PowerOnDownshift
            | ShiftKind::CoastDownshift
            | ShiftKind::PowerOffUpshift => {
                let o = t.cal.other();
                (o.down_sp_target_ms, ms(o.down_sp_ms))
            }
            _ => (self.set.sp_target_ms, self.set.sp_hold_ms),
        }
    }

    /// Reference turbine speed and its slope (rpm/ms) at `elapsed` ms of the speed phase.
    /// The deviation from the new gear's speed at the speed-phase start decays smoothly to zero
    /// over the plan; the new gear's speed itself follows the output speed.
    fn reference(&self, t: &Tick<'_>, elapsed: f32, plan: f32) -> (f32, f32) {
        trajectory(t.speed_in(self.info.to), self.sp_dev0_rpm, elapsed, plan)
    }

    /// Reference of the power-on upshift's speed phase (rpm): the slip falls at the planned
    /// constant rate from its value at the start to zero at the planned time, and stays there.
    fn linear_reference(&self, t: &Tick<'_>, elapsed: f32, plan: f32) -> f32 {
        let x = if plan > 0.0 {
            clamp(elapsed / plan, 0.0, 1.0)
        } else {
            1.0
        };
        t.speed_in(self.info.to) + self.sp_dev0_rpm * (1.0 - x)
    }

    /// One PI step on the turbine-speed error; returns the correction (bar, + = pull harder).
    /// `sense` is +1 when more pressure lowers the turbine speed, -1 when it raises it.
    fn pi(&mut self, t: &Tick<'_>, n_ref: f32, sense: f32) -> f32 {
        let c = t.cal.shift_ctl();
        let behind_rpm = (t.turbine_rpm - n_ref) * sense;
        let lim = match self.info.kind {
            ShiftKind::PowerOnUpshift => c.sp_pi_limit_bar,
            _ => t.cal.other().down_sp_pi_limit_bar,
        };
        self.pi_bar = clamp(
            self.pi_bar + c.sp_ki * behind_rpm * (t.dt() / 1000.0),
            -lim,
            lim,
        );
        clamp(c.sp_kp * behind_rpm + self.pi_bar, -lim, lim)
    }

    fn synchronised(&self, t: &Tick<'_>) -> bool {
        abs(t.turbine_rpm - t.speed_in(self.info.to)) < t.cal.shift_ctl().sync_rpm
    }

    /// Advances one task tick.
    pub fn step(&mut self, t: &Tick<'_>) {
        self.timeout = None;
        self.t_phase_ms = self.t_phase_ms.saturating_add(t.dt_ms);
        self.t_total_ms = self.t_total_ms.saturating_add(t.dt_ms);
        let max_ms = match self.info.kind {
            ShiftKind::Garage => t.cal.other().garage_max_ms,
            _ => t.cal.other().shift_max_ms,
        };
        if self.t_total_ms > ms(max_ms) {
            self.timeout = Some(if self.info.kind == ShiftKind::Garage {
                Timeout::Garage
            } else {
                Timeout::Shift
            });
            self.done = true;
            return;
        }
        match self.info.kind {
            ShiftKind::Garage => self.step_garage(t),
            ShiftKind::PowerOnDownshift => self.step_slip_first(t),
            _ => self.step_handover_first(t),
        }
        self.update_reduction(t);
    }

    fn step_fill(&mut self) {
        let f = self.fill;
        self.oc_bar = if self.t_phase_ms > f.fast_ms {
            f.kiss_bar
        } else {
            f.fast_bar
        };
    }

    /// Power-on/off upshifts and coast downshifts.
    fn step_handover_first(&mut self, t: &Tick<'_>) {
        let c = t.cal.shift_ctl();
        let n_old = t.speed_in(self.info.from);
        let dir = self.direction();
        let power_on = self.info.kind == ShiftKind::PowerOnUpshift;
        match self.phase {
            Phase::Fill => {
                self.step_fill();
                if let Some(og) = self.info.off_going {
                    // The off-going holds the present torque with margin from the start of the
                    // fill: an on-coming that takes capacity early (overfill) drags against it,
                    // and the car feels the tie-up.
                    self.og_bar = self.og_hold(t, og);
                }
                let f = self.fill;
                // A timed fill: KT, the kiss stage's threshold limit, ends it.
                if self.t_phase_ms > f.fast_ms.saturating_add(f.kiss_ms) {
                    self.start_torque_phase(t);
                }
            }
            Phase::Torque => {
                let progress = match self.info.off_going {
                    Some(og) => {
                        let kiss = t.kiss(og) + self.og_release_bar;
                        self.og_bar = if power_on {
                            two_ramps(
                                self.og_bar,
                                self.og_mid_bar,
                                self.og_rate1,
                                self.set.og_ramp2_bar_per_ms,
                                t.dt(),
                            )
                            .max(kiss)
                        } else {
                            approach(
                                self.og_bar,
                                0.0,
                                t.cal.other().release_ramp_bar_per_ms * t.dt(),
                            )
                        };
                        let span = self.og_hold_bar - kiss;
                        if span > 1e-3 {
                            clamp(1.0 - (self.og_bar - kiss) / span, 0.0, 1.0)
                        } else {
                            1.0
                        }
                    }
                    // The one-way clutch lets go by itself: the on-coming ramps up over the
                    // torque phase.
                    None => clamp(self.t_phase_ms as f32 / self.tp_ms, 0.0, 1.0),
                };
                // The on-coming takes the torque over the fixed torque-phase time TPTm (paper
                // §4; longer at high load, TPTrqRate), whatever the off-going's ramps do: ramps
                // that let go sooner flare, ramps that hold on longer make the two elements fight.
                let share = clamp(self.t_phase_ms as f32 / self.tp_ms, 0.0, 1.0);
                if let Some(oc) = self.info.on_coming {
                    let torque = if power_on {
                        share * (t.factor(self.info.to, oc) * t.input_torque_nm).max(0.0)
                    } else {
                        0.0
                    };
                    self.oc_bar = self.oc_t2p(t, oc, torque).max(self.fill.kiss_bar);
                }
                // The hand-over is done when the on-coming has taken the torque and the
                // off-going is released, or when the turbine already leaves the old gear.
                let started = (n_old - t.turbine_rpm) * dir > c.sp_detect_rpm;
                let handed_over = progress >= 1.0 && (share >= 1.0 || !power_on);
                let waiting = self.let_go_at_ms.is_some();
                if !(handed_over || started || waiting) && self.t_phase_ms > ms(c.tp_max_ms) {
                    self.timeout = Some(Timeout::TorquePhase);
                }
                if handed_over || started || waiting || self.timeout.is_some() {
                    // In cold oil the off-going is let go first while the on-coming goes on
                    // as in the torque phase, until the off-going's exhaust has caught up: a
                    // step taken at once pulls against an element that still clamps. The
                    // limit's way out too (TPMaxTm + SPOGLetGoTm at most).
                    let at = *self.let_go_at_ms.get_or_insert(self.t_phase_ms);
                    if self.t_phase_ms.saturating_sub(at) >= self.let_go_wait_ms {
                        self.start_speed_phase(t);
                    } else {
                        self.og_bar = 0.0;
                    }
                }
            }
            Phase::Speed | Phase::ShiftEnd => {
                self.og_bar = 0.0;
                let (plan, limit) = self.speed_plan(t);
                // The speed phase and the shift end share the T5 limit.
                let elapsed = self.t_phase_ms as f32;
                // Power-on: the paper's speed phase — a constant planned deceleration, the DP8
                // ramp on top, a trim of limited authority on a straight-line reference. The
                // deceleration's feed-forward is held until synchronism, past the planned time
                // too: a turbine not yet down still has to come down, and the loop's reference
                // sits at the new gear's speed. The other kinds follow a smooth reference with
                // the inertia it needs.
                let (n_ref, slope) = if power_on {
                    let planned = if plan > 0.0 {
                        -self.sp_dev0_rpm / plan
                    } else {
                        0.0
                    };
                    (self.linear_reference(t, elapsed, plan), planned)
                } else {
                    self.reference(t, elapsed, plan)
                };
                let pull = self.pull_direction(t);
                let correction = self.pi(t, n_ref, pull);
                if let Some(oc) = self.info.on_coming {
                    let inertia_nm = c.sp_inertia_kgm2 * abs(slope) * RPM_PER_MS_TO_RAD_PER_S2;
                    // While the engine gives torque up it decelerates, and its torque no longer
                    // tells the pump torque: take the turbine torque from the speeds alone.
                    let turbine_nm = if self.reduction_nm > 0.0 {
                        turbine_torque_from_speeds_nm(t.cal, t.engine_rpm, t.turbine_rpm)
                    } else {
                        t.turbine_torque_nm
                    };
                    let input_nm = (pull * turbine_nm + inertia_nm).max(0.0);
                    let factor = t.factor(self.info.to, oc);
                    let ff = self.oc_t2p(t, oc, factor * input_nm);
                    // A falling DP8 eases the deceleration toward synchronism: it takes back at
                    // most the inertia's part of the feed-forward. Past it the on-coming no
                    // longer holds the input torque and the turbine stops coming down — D1D2's
                    // part-load set's −9e-3 bar/ms over 230 ms is 2.1 bar, more than its
                    // inertia's part at 15 %; D4D5's and D5D6's −1e-3 reach it at part load.
                    let hold_bar = self.oc_t2p(t, oc, factor * (pull * turbine_nm).max(0.0));
                    let ramp = (speed_phase_ramp(&self.set, self.info.kind) * elapsed)
                        .max((hold_bar - ff).min(0.0));
                    self.sp_trim_bar = correction;
                    self.sp_ff_bar = ff - t.kiss(oc);
                    let p = ff + ramp + correction;
                    self.oc_bar = clamp(p, 0.0, t.max(oc));
                }
                if self.synchronised(t) {
                    if self.phase == Phase::Speed {
                        self.phase = Phase::ShiftEnd;
                        self.sync_ms = 0;
                    }
                    self.sync_ms = self.sync_ms.saturating_add(t.dt_ms);
                    if self.sync_ms > ms(c.sync_ms) {
                        self.enter(Phase::RapidRamp);
                    }
                } else {
                    self.sync_ms = 0;
                }
                if matches!(self.phase, Phase::Speed | Phase::ShiftEnd) && self.t_phase_ms > limit {
                    self.timeout = Some(Timeout::SpeedPhase);
                    self.enter(Phase::RapidRamp);
                }
            }
            Phase::RapidRamp | Phase::Idle => self.step_rapid_ramp(t),
        }
    }

    fn start_torque_phase(&mut self, t: &Tick<'_>) {
        self.enter(Phase::Torque);
        self.tp_ms = self.torque_phase_ms(t);
        if let Some(og) = self.info.off_going {
            let kiss = t.kiss(og) + self.og_release_bar;
            self.og_hold_bar = self.og_hold(t, og).max(kiss);
            self.og_bar = self.og_hold_bar;
            self.og_mid_bar = kiss + 0.5 * (self.og_hold_bar - kiss);
            let ramp1 = self.set.og_ramp1_bar_per_ms;
            self.og_rate1 = if ramp1 > 0.0 {
                ramp1
            } else {
                // Compensate: Ramp 1 keeps the off-going's capacity on the on-coming's planned
                // take-over — half the span in half the torque phase. Ramp 2 (DP5) then decides
                // the release: steeper than that lets go before the on-coming has the torque
                // (flare), shallower holds on after it has (the two elements fight).
                (self.og_hold_bar - self.og_mid_bar) / (0.5 * self.tp_ms).max(t.dt())
            };
        }
    }

    /// The power-on torque phase's length (ms): TPTm, or the output-torque step the hand-over
    /// makes (input torque × ratio step) over TPTrqRate if that is longer — the half-shaft
    /// unwinds at the rate the output torque falls — but at most 3/4 of TPMaxTm, so that the
    /// limit stays a limit.
    fn torque_phase_ms(&self, t: &Tick<'_>) -> f32 {
        let (tptm, rate) = (self.set.tp_time_ms, self.set.tp_rate_nm_per_ms);
        if self.info.kind != ShiftKind::PowerOnUpshift || rate <= 0.0 {
            return tptm;
        }
        let step_nm = abs(t.ratio(self.info.from) - t.ratio(self.info.to)) * t.input_torque_nm;
        let cap_ms = TP_STRETCH_OF_LIMIT * t.cal.shift_ctl().tp_max_ms;
        clamp(step_nm / rate, tptm, cap_ms.max(tptm))
    }

    fn start_speed_phase(&mut self, t: &Tick<'_>) {
        self.enter(Phase::Speed);
        self.pi_bar = 0.0;
        self.sync_ms = 0;
        self.sp_dev0_rpm = t.turbine_rpm - t.speed_in(self.info.to);
        self.reduction_base_nm = t.engine_torque_nm.max(0.0);
        self.eng_dev0_rpm = if t.cal.shift_ctl().sp_engine_lead_pct > 0.0 {
            let n_eq = engine_equilibrium_rpm(
                t.cal,
                t.speed_in(self.info.to),
                self.reduction_base_nm,
                t.engine_rpm,
            );
            (t.engine_rpm - n_eq).max(0.0)
        } else {
            0.0
        };
    }

    /// Engine-led speed phase of a power-on upshift: the torque the engine must give up (N·m)
    /// so that it follows its own trajectory, shaped like the turbine's, from its speed at the
    /// speed-phase start to the speed at which the converter carries the demanded torque in the
    /// new gear. Without it the converter pours the engine's inertia into the on-coming element
    /// during and after the speed phase: an output-torque hump the driveline answers with
    /// shuffle.
    fn engine_lead_nm(&self, t: &Tick<'_>, elapsed: f32, plan: f32) -> f32 {
        let c = t.cal.shift_ctl();
        let demand = self.reduction_base_nm;
        if demand <= 0.0 || c.sp_engine_lead_pct <= 0.0 {
            return 0.0;
        }
        let n_eq = engine_equilibrium_rpm(t.cal, t.speed_in(self.info.to), demand, t.engine_rpm);
        let (n_ref, slope_rpm_per_ms) = trajectory(n_eq, self.eng_dev0_rpm, elapsed, plan);
        let tc_s = c.sp_engine_tc_ms.max(1.0) / 1000.0;
        let accel_rad_s2 = slope_rpm_per_ms * RPM_PER_MS_TO_RAD_PER_S2
            - (t.engine_rpm - n_ref) * RPM_TO_RAD_PER_S / tc_s;
        let wanted_nm = pump_torque_nm(t.cal, t.engine_rpm, t.turbine_rpm)
            + c.sp_engine_inertia_kgm2 * accel_rad_s2;
        clamp(demand - wanted_nm, 0.0, demand) * c.sp_engine_lead_pct / 100.0
    }

    /// The engine torque reduction this tick (N·m), power-on upshifts only: during the speed
    /// phase a flat share of the torque at its start plus the engine-led part, never more than
    /// that torque; withdrawn in a ramp after synchronism.
    pub fn torque_reduction_nm(&self) -> f32 {
        self.reduction_nm
    }

    fn update_reduction(&mut self, t: &Tick<'_>) {
        let base = self.reduction_base_nm.max(0.0);
        let flat = base * t.cal.shift_ctl().sp_torque_reduction_pct / 100.0;
        let (plan, _) = self.speed_plan(t);
        // The engine-led part goes on after synchronism with its trajectory finished: it fades
        // as the engine settles at its new-gear speed.
        let lead = match (self.info.kind, self.phase) {
            (ShiftKind::PowerOnUpshift, Phase::Speed | Phase::ShiftEnd) => {
                self.engine_lead_nm(t, self.t_phase_ms as f32, plan)
            }
            (ShiftKind::PowerOnUpshift, Phase::RapidRamp) => self.engine_lead_nm(t, plan, plan),
            _ => 0.0,
        };
        let full = clamp(flat + lead, 0.0, base);
        self.reduction_nm = match (self.info.kind, self.phase) {
            (ShiftKind::PowerOnUpshift, Phase::Speed) => {
                self.reduction_at_sync_nm = full;
                full
            }
            (ShiftKind::PowerOnUpshift, Phase::ShiftEnd | Phase::RapidRamp) => approach(
                self.reduction_nm,
                0.0,
                self.reduction_at_sync_nm * t.dt() / TORQUE_REDUCTION_RAMP_OUT_MS,
            )
            .min(full),
            _ => 0.0,
        };
    }

    fn step_rapid_ramp(&mut self, t: &Tick<'_>) {
        self.og_bar = 0.0;
        match self.info.on_coming {
            Some(oc) => {
                let rate = t.cal.shift_ctl().end_ramp_bar_per_ms;
                self.oc_bar = approach(self.oc_bar, t.max(oc), rate * t.dt());
                if self.oc_bar >= t.max(oc) {
                    self.done = true;
                }
            }
            None => self.done = true,
        }
    }

    /// Power-on downshifts: the off-going slips so the engine raises the turbine to the new
    /// gear's speed, then the on-coming takes the torque over at synchronism.
    fn step_slip_first(&mut self, t: &Tick<'_>) {
        let c = t.cal.shift_ctl();
        match self.phase {
            Phase::Fill => {
                self.step_fill();
                if let Some(og) = self.info.off_going {
                    self.og_bar = self.og_hold(t, og);
                }
                let f = self.fill;
                if self.t_phase_ms > f.fast_ms.saturating_add(f.kiss_ms) {
                    self.start_speed_phase(t);
                }
            }
            Phase::Speed | Phase::ShiftEnd => {
                let (plan, limit) = self.speed_plan(t);
                let (n_ref, slope) = self.reference(t, self.t_phase_ms as f32, plan);
                let correction = self.pi(t, n_ref, self.sp_direction());
                if let Some(og) = self.info.off_going {
                    let inertia_nm = c.sp_inertia_kgm2 * abs(slope) * RPM_PER_MS_TO_RAD_PER_S2;
                    let holding_nm = (t.turbine_torque_nm - inertia_nm).max(0.0);
                    let p = t.t2p(og, t.factor(self.info.from, og) * holding_nm) - correction;
                    self.og_bar = clamp(p, 0.0, t.max(og));
                }
                self.oc_bar = self.fill.kiss_bar;
                if self.synchronised(t) {
                    self.start_handover();
                } else if self.t_phase_ms > limit {
                    self.timeout = Some(Timeout::SpeedPhase);
                    self.start_handover();
                }
            }
            Phase::Torque => {
                let progress = clamp(self.t_phase_ms as f32 / self.set.tp_time_ms, 0.0, 1.0);
                if let Some(og) = self.info.off_going {
                    self.og_bar = self.og_hold_bar * (1.0 - progress);
                    self.og_bar = clamp(self.og_bar, 0.0, t.max(og));
                }
                if let Some(oc) = self.info.on_coming {
                    let margin = c.tp_margin;
                    let full = t.factor(self.info.to, oc) * t.input_torque_nm.max(0.0) * margin;
                    self.oc_bar = clamp(
                        self.oc_t2p(t, oc, progress * full),
                        self.fill.kiss_bar,
                        t.max(oc),
                    );
                }
                if progress >= 1.0 {
                    self.enter(Phase::RapidRamp);
                }
            }
            Phase::RapidRamp | Phase::Idle => self.step_rapid_ramp(t),
        }
    }

    /// Pressure that makes the on-coming `oc` carry `torque_nm`, on this shift's gain for it.
    fn oc_t2p(&self, t: &Tick<'_>, oc: Element, torque_nm: f32) -> f32 {
        t.kiss(oc) + torque_nm / self.oc_gain_nm_per_bar
    }

    fn start_handover(&mut self) {
        self.og_hold_bar = self.og_bar;
        self.enter(Phase::Torque);
    }

    /// Engagement from neutral: fill every element of the target gear, then ramp them up.
    fn step_garage(&mut self, t: &Tick<'_>) {
        let to = self.info.to;
        match self.phase {
            Phase::Fill => {
                let mut all_filled = true;
                for e in to.elements() {
                    let c = t.cal.element(*e);
                    let fast = ms(c.fill_time_ms);
                    let p = if self.t_phase_ms <= fast {
                        all_filled = false;
                        c.fill_pressure_bar
                    } else {
                        c.kiss_pressure_bar + GENERIC_KISS_OFFSET_BAR
                    };
                    *e.pick_mut(&mut self.garage_bar) = p;
                }
                if all_filled && self.t_phase_ms > self.fill.fast_ms.saturating_add(GENERIC_KISS_MS)
                {
                    self.enter(Phase::Torque);
                }
            }
            Phase::Torque => {
                // Controlled apply until the turbine runs with the gear (stalled at standstill),
                // confirmed for SyncTm; then the rapid ramp.
                let rate = t.cal.other().garage_ramp_bar_per_ms * t.dt();
                for e in to.elements() {
                    let p = e.pick_mut(&mut self.garage_bar);
                    *p = approach(*p, t.max(*e), rate);
                }
                if self.synchronised(t) {
                    self.sync_ms = self.sync_ms.saturating_add(t.dt_ms);
                    if self.sync_ms > ms(t.cal.shift_ctl().sync_ms) {
                        self.enter(Phase::RapidRamp);
                    }
                } else {
                    self.sync_ms = 0;
                }
            }
            _ => {
                let rate = t.cal.shift_ctl().end_ramp_bar_per_ms * t.dt();
                let mut all_full = true;
                for e in to.elements() {
                    let p = e.pick_mut(&mut self.garage_bar);
                    *p = approach(*p, t.max(*e), rate);
                    all_full &= *p >= t.max(*e);
                }
                if all_full {
                    self.done = true;
                }
            }
        }
    }

    /// Pressure command of every element for this tick.
    pub fn pressures(&self, t: &Tick<'_>) -> [f32; 5] {
        let mut out = [0.0; 5];
        for e in Element::ALL {
            let p = if self.info.kind == ShiftKind::Garage {
                *e.pick(&self.garage_bar)
            } else if self.info.from.engages(e) && self.info.to.engages(e) {
                t.max(e)
            } else if Some(e) == self.info.off_going {
                self.og_bar
            } else if Some(e) == self.info.on_coming {
                self.oc_bar
            } else {
                0.0
            };
            *e.pick_mut(&mut out) = clamp(p, 0.0, t.max(e));
        }
        out
    }

    /// The speed phase's closed-loop trim on the last tick and the feed-forward pressure above
    /// the kiss point (bar).
    pub fn speed_trim_bar(&self) -> (f32, f32) {
        (self.sp_trim_bar, self.sp_ff_bar)
    }

    /// The hand-over is done and the off-going let go: the on-coming alone holds the torque
    /// while the speed phase's step waits (SPOGLetGoTm).
    pub fn letting_go(&self) -> bool {
        self.let_go_at_ms.is_some()
    }

    /// Time since the shift started (ms).
    pub fn elapsed_ms(&self) -> u32 {
        self.t_total_ms
    }
}

/// Descends `dt` ms from `p`: at `rate1` down to `mid`, at `rate2` below it, switching exactly
/// at `mid` inside the tick so that the ramps do not depend on the task period.
fn two_ramps(p: f32, mid: f32, rate1: f32, rate2: f32, dt: f32) -> f32 {
    if p > mid {
        let to_mid = if rate1 > 0.0 {
            (p - mid) / rate1
        } else {
            f32::INFINITY
        };
        if dt <= to_mid {
            p - rate1 * dt
        } else {
            mid - rate2 * (dt - to_mid)
        }
    } else {
        p - rate2 * dt
    }
}

fn speed_phase_ramp(set: &Set, kind: ShiftKind) -> f32 {
    match kind {
        ShiftKind::PowerOnUpshift => set.sp_ramp_bar_per_ms,
        _ => 0.0,
    }
}

/// A speed that starts `dev0_rpm` above `target_rpm` and reaches it smoothly over `plan` ms:
/// the speed and its slope (rpm/ms) at `elapsed` ms.
fn trajectory(target_rpm: f32, dev0_rpm: f32, elapsed: f32, plan: f32) -> (f32, f32) {
    let x = if plan > 0.0 { elapsed / plan } else { 1.0 };
    let slope = if plan > 0.0 {
        -dev0_rpm * smoothstep_slope(x) / plan
    } else {
        0.0
    };
    (target_rpm + dev0_rpm * (1.0 - smoothstep(x)), slope)
}

/// Pump torque the converter takes at these speeds (N·m): (n_e / K(ν))², ν = n_t / n_e.
pub(crate) fn pump_torque_nm(cal: &Calibration, engine_rpm: f32, turbine_rpm: f32) -> f32 {
    if engine_rpm <= 1.0 {
        return 0.0;
    }
    let conv = cal.converter();
    let sr = clamp(turbine_rpm / engine_rpm, 0.0, SR_MAX_FOR_K);
    let k = interp(&conv.sr_axis, &conv.k_factor, sr).max(1.0);
    let r = engine_rpm / k;
    r * r
}

/// Turbine torque the converter gives at these speeds (N·m): pump torque × torque ratio.
fn turbine_torque_from_speeds_nm(cal: &Calibration, engine_rpm: f32, turbine_rpm: f32) -> f32 {
    let conv = cal.converter();
    let sr = if engine_rpm > 1.0 {
        clamp(turbine_rpm / engine_rpm, 0.0, SR_MAX_FOR_K)
    } else {
        0.0
    };
    pump_torque_nm(cal, engine_rpm, turbine_rpm) * interp(&conv.sr_axis, &conv.torque_ratio, sr)
}

/// Engine speed (rpm) at which the converter takes `torque_nm` with the turbine at
/// `turbine_rpm`, found by bisection between the turbine's speed and `start_rpm` (the pump
/// torque grows with engine speed at a fixed turbine speed). Never below the turbine (drive)
/// nor above `start_rpm`: an upshift does not raise the engine.
fn engine_equilibrium_rpm(
    cal: &Calibration,
    turbine_rpm: f32,
    torque_nm: f32,
    start_rpm: f32,
) -> f32 {
    let floor = turbine_rpm.max(0.0);
    if torque_nm <= 0.0 || !torque_nm.is_finite() || !start_rpm.is_finite() || !floor.is_finite() {
        return floor;
    }
    let (mut lo, mut hi) = (floor, start_rpm.max(floor));
    if pump_torque_nm(cal, hi, turbine_rpm) <= torque_nm {
        return hi;
    }
    for _ in 0..EQUILIBRIUM_ITERATIONS {
        let mid = 0.5 * (lo + hi);
        if pump_torque_nm(cal, mid, turbine_rpm) < torque_nm {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_engine_equilibrium_makes_the_converter_take_the_demanded_torque() {
        let cal = Calibration::DEFAULT;
        for (turbine_rpm, torque_nm, start_rpm) in [
            (1000.0, 106.0, 2400.0),
            (2900.0, 170.0, 4800.0),
            (600.0, 40.0, 1500.0),
        ] {
            let n = engine_equilibrium_rpm(&cal, turbine_rpm, torque_nm, start_rpm);
            assert!(n >= turbine_rpm && n <= start_rpm, "{n}");
            let taken = pump_torque_nm(&cal, n, turbine_rpm);
            assert!(
                (taken - torque_nm).abs() < 0.01 * torque_nm,
                "{turbine_rpm} rpm, {torque_nm} N·m: {n} rpm takes {taken} N·m"
            );
        }
    }

    #[test]
    fn the_engine_equilibrium_never_leaves_its_bounds() {
        let cal = Calibration::DEFAULT;
        // No torque to carry: the engine may fall to the turbine.
        assert_eq!(engine_equilibrium_rpm(&cal, 1200.0, 0.0, 2000.0), 1200.0);
        assert_eq!(
            engine_equilibrium_rpm(&cal, 1200.0, f32::NAN, 2000.0),
            1200.0
        );
        // More torque than the present speed carries: the upshift never raises the engine.
        assert_eq!(engine_equilibrium_rpm(&cal, 1200.0, 5000.0, 2000.0), 2000.0);
        let n = engine_equilibrium_rpm(&cal, 1200.0, 100.0, f32::INFINITY);
        assert_eq!(n, 1200.0);
    }

    fn tick(cal: &Calibration, input_torque_nm: f32) -> Tick<'_> {
        Tick {
            cal,
            dt_ms: 1,
            engine_rpm: 2500.0,
            turbine_rpm: 2400.0,
            output_rpm: 800.0,
            input_torque_nm,
            turbine_torque_nm: input_torque_nm,
            engine_torque_nm: input_torque_nm,
            load: 0.0,
            trims: Trims::NONE,
            oil_temp_degc: 80.0,
        }
    }

    /// D1D2 at light load, 200 ms into its speed phase: the turbine 600 rpm above 2nd's speed
    /// on a 200 ms plan asks ≈ 47 N·m of inertia torque (≈ 1.0 bar of B1) on top of holding
    /// 40 N·m of input torque. A shallow DP8 takes its own slope × time off the feed-forward; a
    /// steep one (the part-load cell's −9e-3 bar/ms: 1.8 bar by now) only the inertia's part —
    /// B1 keeps holding the input torque. A rising DP8 is never held back. (The engine's torque
    /// requests off, so the controller takes the turbine torque as given.)
    #[test]
    fn a_falling_speed_phase_ramp_eases_the_inertia_s_part_and_no_more() {
        let b1_bar = |dp8_bar_per_ms: f32| {
            let mut cal = Calibration::DEFAULT;
            if let Some(c) = cal.shift_ctl.first_mut() {
                (c.sp_kp, c.sp_ki) = (0.0, 0.0);
                (c.sp_torque_reduction_pct, c.sp_engine_lead_pct) = (0.0, 0.0);
            }
            if let Some(u) = cal.upshift.first_mut() {
                u.sp_oc_ramp_bar_per_ms = [dp8_bar_per_ms; 2];
                u.sp_target_time_ms = [200.0; 2];
            }
            let mut t = tick(&cal, 40.0);
            t.output_rpm = 600.0;
            let mut shift = Shift::start(ShiftKind::PowerOnUpshift, Gear::D1, Gear::D2, &t);
            for _ in 0..2000 {
                if shift.phase == Phase::Speed {
                    break;
                }
                shift.step(&t);
            }
            assert_eq!(shift.phase, Phase::Speed);
            for _ in 0..200 {
                shift.step(&t);
            }
            let (_, ff_above_kiss_bar) = shift.speed_trim_bar();
            (
                *Element::B1.pick(&shift.pressures(&t)),
                ff_above_kiss_bar + t.kiss(Element::B1),
            )
        };
        let cal = Calibration::DEFAULT;
        let t = tick(&cal, 40.0);
        let hold_bar = t.t2p(Element::B1, t.factor(Gear::D2, Element::B1) * 40.0);
        let (steep, ff_bar) = b1_bar(-0.009);
        assert!(
            ff_bar - hold_bar > 0.5,
            "the inertia's part: {ff_bar} - {hold_bar} bar"
        );
        assert!(
            (steep - hold_bar).abs() < 1e-3,
            "{steep} bar, holding {hold_bar}"
        );
        let elapsed_ms = 200.0;
        let (shallow, _) = b1_bar(-0.001);
        assert!(
            (shallow - (ff_bar - 0.001 * elapsed_ms)).abs() < 1e-3,
            "{shallow} bar"
        );
        let (rising, _) = b1_bar(0.002);
        assert!(
            (rising - (ff_bar + 0.002 * elapsed_ms)).abs() < 1e-3,
            "{rising} bar"
        );
    }

    /// A Table 2 set is read at the shift's load: D1D2's part-load fill and torque phase at
    /// share 0, its high-load ones at 1, halfway between them at 1/2.
    #[test]
    fn a_shift_runs_on_its_set_at_the_load_it_started_at() {
        let cal = Calibration::DEFAULT;
        let u = cal.upshift(Upshift::D1D2);
        assert_ne!(u.fill_fast_pressure_bar[0], u.fill_fast_pressure_bar[1]);
        assert_ne!(u.tp_time_ms[0], u.tp_time_ms[1]);
        for share in [0.0, 0.5, 1.0] {
            let mut t = tick(&cal, 40.0);
            t.load = share;
            let shift = Shift::start(ShiftKind::PowerOnUpshift, Gear::D1, Gear::D2, &t);
            let at = |c: [f32; 2]| c[0] + share * (c[1] - c[0]);
            assert_eq!(shift.fill.fast_bar, at(u.fill_fast_pressure_bar), "{share}");
            assert_eq!(shift.fill.kiss_bar, at(u.fill_kiss_pressure_bar), "{share}");
            assert_eq!(shift.fill.kiss_ms, ms(at(u.fill_kiss_time_ms)), "{share}");
            assert_eq!(shift.tp_ms, at(u.tp_time_ms), "{share}");
        }
        // Held through the shift: a load that changes after the start moves nothing.
        let mut t = tick(&cal, 40.0);
        let mut shift = Shift::start(ShiftKind::PowerOnUpshift, Gear::D1, Gear::D2, &t);
        t.load = 1.0;
        for _ in 0..2000 {
            if shift.phase == Phase::Torque {
                break;
            }
            shift.step(&t);
        }
        assert_eq!(shift.phase, Phase::Torque);
        assert_eq!(shift.tp_ms, u.tp_time_ms[0]);
        assert_eq!(shift.fill.fast_bar, u.fill_fast_pressure_bar[0]);
        // A power-off upshift and a downshift borrow the set at its high-load point (the
        // paper's one set), at any load.
        let t = tick(&cal, 0.0);
        let off = Shift::start(ShiftKind::PowerOffUpshift, Gear::D1, Gear::D2, &t);
        assert_eq!(off.fill.fast_bar, u.fill_fast_pressure_bar[1]);
        assert_eq!(off.set.tp_time_ms, u.tp_time_ms[1]);
        let down = Shift::start(ShiftKind::PowerOnDownshift, Gear::D2, Gear::D1, &t);
        assert_eq!(down.set.tp_time_ms, u.tp_time_ms[1]);
    }

    /// 0 is a mode for DP6 (compensate) and TPTrqRate (TPTm alone): a curve with a 0 at one
    /// point reads the nearer point, never a small blend of the two.
    #[test]
    fn a_zero_that_means_a_mode_is_not_blended_with_the_other_load_point() {
        let mut u = *Calibration::DEFAULT.upshift(Upshift::D2D3);
        u.tp_og_ramp1_bar_per_ms = [0.0, 0.0075];
        u.tp_rate_nm_per_ms = [0.85, 0.0];
        u.tp_time_ms = [200.0, 300.0];
        let near_part = Set::at(&u, 1.0 / 16.0);
        assert_eq!(near_part.og_ramp1_bar_per_ms, 0.0);
        assert_eq!(near_part.tp_rate_nm_per_ms, 0.85);
        let near_high = Set::at(&u, 15.0 / 16.0);
        assert_eq!(near_high.og_ramp1_bar_per_ms, 0.0075);
        assert_eq!(near_high.tp_rate_nm_per_ms, 0.0);
        // A value is interpolated.
        assert_eq!(Set::at(&u, 0.25).tp_time_ms, 225.0);
    }

    /// A power-on or power-off upshift's on-coming runs on its upshift's own learned gain (the
    /// element's × the trim); a shift whose on-coming is not its set's upshift's, on the
    /// element's.
    #[test]
    fn an_upshift_s_on_coming_runs_on_its_own_gain_another_on_coming_on_the_element_s() {
        let cal = Calibration::DEFAULT;
        let mut t = tick(&cal, 40.0);
        *Upshift::D1D2.pick_mut(&mut t.trims.gain) = 1.25;
        let b1 = t.gain(Element::B1);
        let up = Shift::start(ShiftKind::PowerOnUpshift, Gear::D1, Gear::D2, &t);
        assert_eq!(up.oc_gain_nm_per_bar, b1 * 1.25);
        let want_bar = t.kiss(Element::B1) + 80.0 / b1;
        assert!((up.oc_t2p(&t, Element::B1, 100.0) - want_bar).abs() < 1e-5);
        // D5D6's on-coming is B1 too, on D5D6's trim (1 here).
        let d5d6 = Shift::start(ShiftKind::PowerOnUpshift, Gear::D5, Gear::D6, &t);
        assert_eq!(d5d6.oc_gain_nm_per_bar, b1);
        // A power-off D1→D2 runs B1 on D1D2's gain too.
        let off = Shift::start(ShiftKind::PowerOffUpshift, Gear::D1, Gear::D2, &t);
        assert_eq!(off.oc_gain_nm_per_bar, b1 * 1.25);
        // A skip-shift D2→D4 borrows D2D3's set, but its on-coming is C2, not D2D3's C3: the
        // element's gain, whatever D2D3 learned.
        *Upshift::D2D3.pick_mut(&mut t.trims.gain) = 1.5;
        let skip = Shift::start(ShiftKind::PowerOnUpshift, Gear::D2, Gear::D4, &t);
        assert_eq!(skip.info.on_coming, Some(Element::C2));
        assert_eq!(skip.oc_gain_nm_per_bar, t.gain(Element::C2));
    }

    /// The kiss stage's pressure above the spring is a torque: an on-coming that carries more
    /// per bar (its upshift's learned gain over the flashed one) gets less above its spring (at
    /// most half, the clamp); one that learned less, a kiss pressure at or below the spring, and
    /// another upshift's on-coming, as drawn.
    #[test]
    fn a_kiss_pressure_above_the_spring_presses_with_the_torque_drawn_at_the_learned_gain() {
        let cal = Calibration::DEFAULT;
        let u = cal.upshift(Upshift::D1D2);
        let mut t = tick(&cal, 40.0);
        let share = t.set_share(ShiftKind::PowerOnUpshift);
        let kp = calibration_map::on_load(&u.fill_kiss_pressure_bar, share);
        let spring = t.kiss(Element::B1);
        assert!(
            kp > spring + 0.1,
            "D1D2's KP {kp} bar against B1's spring {spring}"
        );
        let kiss_at = |t: &Tick<'_>, from: Gear, to: Gear| {
            Shift::start(ShiftKind::PowerOnUpshift, from, to, t)
                .fill
                .kiss_bar
        };
        assert!((kiss_at(&t, Gear::D1, Gear::D2) - kp).abs() < 1e-6);
        let above = kp - spring;
        for (g, want) in [(1.25, above / 1.25), (3.0, above / 2.0), (0.8, above)] {
            *Upshift::D1D2.pick_mut(&mut t.trims.own_gain) = g;
            let got = kiss_at(&t, Gear::D1, Gear::D2) - spring;
            assert!(
                (got - want).abs() < 1e-6,
                "gain ×{g}: {got} bar above the spring"
            );
        }
        // Not a number: as drawn.
        *Upshift::D1D2.pick_mut(&mut t.trims.own_gain) = f32::NAN;
        assert!((kiss_at(&t, Gear::D1, Gear::D2) - kp).abs() < 1e-6);
        // D5D6 (B1 too, its KP at B1's spring) and D2D3 (C3's) keep theirs whatever they learned.
        *Upshift::D5D6.pick_mut(&mut t.trims.own_gain) = 1.25;
        *Upshift::D2D3.pick_mut(&mut t.trims.own_gain) = 1.25;
        for (u, from, to) in [
            (Upshift::D5D6, Gear::D5, Gear::D6),
            (Upshift::D2D3, Gear::D2, Gear::D3),
        ] {
            let drawn = calibration_map::on_load(&cal.upshift(u).fill_kiss_pressure_bar, share);
            assert!(drawn <= t.kiss(u.on_coming()) + 1e-6, "{u:?}");
            assert!((kiss_at(&t, from, to) - drawn).abs() < 1e-6, "{u:?}");
        }
    }

    /// A power-on upshift's off-going ramps to its kiss point plus the upshift's learned
    /// release offset (never above the kiss point); a power-off upshift's to the kiss point.
    #[test]
    fn a_power_on_upshift_s_off_going_ramps_to_its_learned_release() {
        let cal = Calibration::DEFAULT;
        let mut t = tick(&cal, 40.0);
        *Upshift::D2D3.pick_mut(&mut t.trims.release_bar) = -0.1;
        let mut on = Shift::start(ShiftKind::PowerOnUpshift, Gear::D2, Gear::D3, &t);
        assert_eq!(on.og_release_bar, -0.1);
        on.start_torque_phase(&t);
        let kiss = t.kiss(Element::B1);
        let hold = on.og_hold_bar;
        assert!((on.og_mid_bar - (kiss - 0.1 + 0.5 * (hold - (kiss - 0.1)))).abs() < 1e-5);
        let off = Shift::start(ShiftKind::PowerOffUpshift, Gear::D2, Gear::D3, &t);
        assert_eq!(off.og_release_bar, 0.0);
        // Another upshift's offset is not this one's; a positive one reads as none.
        let d3d4 = Shift::start(ShiftKind::PowerOnUpshift, Gear::D3, Gear::D4, &t);
        assert_eq!(d3d4.og_release_bar, 0.0);
        *Upshift::D2D3.pick_mut(&mut t.trims.release_bar) = 0.2;
        let up = Shift::start(ShiftKind::PowerOnUpshift, Gear::D2, Gear::D3, &t);
        assert_eq!(up.og_release_bar, 0.0);
        // Not a number reads as none, not as the deepest release.
        *Upshift::D2D3.pick_mut(&mut t.trims.release_bar) = f32::NAN;
        let nan = Shift::start(ShiftKind::PowerOnUpshift, Gear::D2, Gear::D3, &t);
        assert_eq!(nan.og_release_bar, 0.0);
        // A skip shift D2→D4 lets B1 go as D2D3 does, but hands over to C2: not its release.
        *Upshift::D2D3.pick_mut(&mut t.trims.release_bar) = -0.1;
        let skip = Shift::start(ShiftKind::PowerOnUpshift, Gear::D2, Gear::D4, &t);
        assert_eq!(skip.info.off_going, Some(Element::B1));
        assert_eq!(skip.og_release_bar, 0.0);
    }

    /// Over the torque phase the off-going's command falls to its kiss point plus the release
    /// and no further: the ramp's floor, and the hand-over's progress measured to it.
    #[test]
    fn the_off_going_s_torque_phase_ramp_ends_at_its_kiss_point_plus_the_release() {
        let cal = Calibration::DEFAULT;
        let lowest = |release_bar: f32| {
            let mut t = tick(&cal, 40.0);
            // The turbine at the old gear's speed: the speed phase begins at the hand-over.
            t.output_rpm = t.turbine_rpm / cal.gear(Gear::D2).map_or(1.0, |g| g.ratio);
            *Upshift::D2D3.pick_mut(&mut t.trims.release_bar) = release_bar;
            let mut shift = Shift::start(ShiftKind::PowerOnUpshift, Gear::D2, Gear::D3, &t);
            let mut low = f32::INFINITY;
            let mut seen = false;
            for _ in 0..3000 {
                shift.step(&t);
                match shift.phase {
                    Phase::Torque => {
                        seen = true;
                        low = low.min(shift.og_bar);
                    }
                    Phase::Fill => {}
                    _ => break,
                }
            }
            assert!(seen && shift.phase == Phase::Speed, "{:?}", shift.phase);
            low
        };
        let kiss = tick(&cal, 40.0).kiss(Element::B1);
        assert!(
            (lowest(0.0) - kiss).abs() < 1e-4,
            "{} against {kiss}",
            lowest(0.0)
        );
        assert!(
            (lowest(-0.1) - (kiss - 0.1)).abs() < 1e-4,
            "{}",
            lowest(-0.1)
        );
    }

    #[test]
    fn in_cold_oil_the_on_coming_waits_for_the_off_going_to_let_go_before_its_step() {
        let mut cal = Calibration::DEFAULT;
        cal.upshift[1].sp_let_go_ms = [10.0; 2];
        /// How the shift is run: its load share, the oil, the task period, and how far the
        /// turbine sits below the old gear's speed (past SPDetSlip: the ratio change is seen
        /// at the torque phase's first tick).
        #[derive(Clone, Copy)]
        struct Case {
            load: f32,
            oil_degc: f32,
            dt_ms: u32,
            below_rpm: f32,
        }
        const COLD: Case = Case {
            load: 0.0,
            oil_degc: 30.0,
            dt_ms: 1,
            below_rpm: 0.0,
        };
        // The ticks from the hand-over's end to the speed phase, the on-coming's command over
        // them (lowest, highest) and the off-going's highest.
        let run_at = |cal: &Calibration, c: Case, from: Gear, to: Gear| {
            let mut t = tick(cal, 40.0);
            (t.oil_temp_degc, t.load, t.dt_ms) = (c.oil_degc, c.load, c.dt_ms);
            t.output_rpm = (t.turbine_rpm + c.below_rpm) / cal.gear(from).map_or(1.0, |g| g.ratio);
            let mut shift = Shift::start(ShiftKind::PowerOnUpshift, from, to, &t);
            let (mut waited, mut oc_lo, mut oc_hi, mut og_hi) = (0, f32::INFINITY, 0.0f32, 0.0f32);
            for _ in 0..3000 {
                shift.step(&t);
                if shift.phase != Phase::Torque {
                    if shift.phase != Phase::Fill {
                        break;
                    }
                    continue;
                }
                if shift.letting_go() {
                    waited += 1;
                    oc_lo = oc_lo.min(shift.oc_bar);
                    oc_hi = oc_hi.max(shift.oc_bar);
                    og_hi = og_hi.max(shift.og_bar);
                }
            }
            assert_eq!(shift.phase, Phase::Speed);
            (waited, oc_lo, oc_hi, og_hi)
        };
        let run = |cal: &Calibration, oil_degc: f32, from: Gear, to: Gear| {
            run_at(cal, Case { oil_degc, ..COLD }, from, to).0
        };
        // Cold: ten 1 ms ticks with the off-going's command at zero on every one and the
        // on-coming where the hand-over left it (the tick that ends the hand-over starts the
        // wait; the input torque is constant here).
        let (waited, oc_lo, oc_hi, og_hi) = run_at(&cal, COLD, Gear::D2, Gear::D3);
        assert_eq!(waited, 10);
        assert_eq!(og_hi, 0.0);
        assert!(oc_lo > 0.0 && oc_hi - oc_lo < 1e-6, "{oc_lo} … {oc_hi}");
        // A hand-over cut short by the turbine leaving the old gear waits too, the on-coming
        // going on with its share of the torque meanwhile.
        let (waited, oc_lo, oc_hi, og_hi) = run_at(
            &cal,
            Case {
                below_rpm: 50.0,
                ..COLD
            },
            Gear::D2,
            Gear::D3,
        );
        assert_eq!((waited, og_hi), (10, 0.0));
        assert!(oc_hi > oc_lo, "{oc_lo} … {oc_hi}");
        // At a 10 ms task the wait is one tick.
        let ten_ms = Case { dt_ms: 10, ..COLD };
        assert_eq!(run_at(&cal, ten_ms, Gear::D2, Gear::D3).0, 1);
        // Warm, or the oil temperature not a number: the step at once, as without the wait.
        for oil_degc in [45.0, 80.0, f32::NAN] {
            assert_eq!(run(&cal, oil_degc, Gear::D2, Gear::D3), 0, "{oil_degc}");
        }
        // A skip shift (D2→D4 lets B1 go as D2D3 does) is not D2D3's swap; nor is another
        // upshift's, which has its own curve (0 here).
        assert_eq!(run(&cal, 30.0, Gear::D2, Gear::D4), 0);
        assert_eq!(run(&cal, 30.0, Gear::D3, Gear::D4), 0);
        // Nor D1D2's, whose one-way clutch lets go by itself.
        let mut owc = Calibration::DEFAULT;
        owc.upshift[0].sp_let_go_ms = [10.0; 2];
        assert_eq!(run(&owc, 30.0, Gear::D1, Gear::D2), 0);
        // The default: D2D3 waits 10 ms at high load and at part load.
        let default = Calibration::DEFAULT;
        let high = Case { load: 1.0, ..COLD };
        assert_eq!(run_at(&default, high, Gear::D2, Gear::D3).0, 10);
        assert_eq!(run_at(&default, COLD, Gear::D2, Gear::D3).0, 10);
        let warm_high = Case {
            oil_degc: 80.0,
            ..high
        };
        assert_eq!(run_at(&default, warm_high, Gear::D2, Gear::D3).0, 0);
    }

    #[test]
    fn a_torque_phase_at_its_limit_lets_the_off_going_go_and_waits_too() {
        // TPMaxTm shorter than the hand-over: the limit's way out goes through the same wait,
        // so the phase lasts TPMaxTm + SPOGLetGoTm at most.
        let mut cal = Calibration::DEFAULT;
        cal.upshift[1].sp_let_go_ms = [10.0; 2];
        if let Some(c) = cal.shift_ctl.first_mut() {
            c.tp_max_ms = 50.0;
        }
        let mut t = tick(&cal, 40.0);
        t.oil_temp_degc = 30.0;
        t.output_rpm = t.turbine_rpm / cal.gear(Gear::D2).map_or(1.0, |g| g.ratio);
        let mut shift = Shift::start(ShiftKind::PowerOnUpshift, Gear::D2, Gear::D3, &t);
        let (mut fired, mut torque_ms) = (0, 0);
        for _ in 0..3000 {
            shift.step(&t);
            fired += usize::from(shift.timeout == Some(Timeout::TorquePhase));
            match shift.phase {
                Phase::Fill => {}
                Phase::Torque => torque_ms += 1,
                _ => break,
            }
        }
        assert_eq!(shift.phase, Phase::Speed);
        assert_eq!(fired, 1);
        // The tick that enters the phase, 50 ms to the limit (the 51st fires it and begins
        // the wait), then 10 ms more before the step.
        assert_eq!(torque_ms, 1 + 50 + 10);
    }

    #[test]
    fn the_torque_phase_lasts_tptm_or_the_output_torque_step_over_its_rate() {
        let cal = Calibration::DEFAULT;
        let u = cal.upshift(Upshift::D2D3);
        let (tptm, rate) = (u.tp_time_ms[0], u.tp_rate_nm_per_ms[0]);
        let step_per_nm = cal.gear(Gear::D2).map_or(0.0, |g| g.ratio)
            - cal.gear(Gear::D3).map_or(0.0, |g| g.ratio);
        let length = |kind, torque_nm| {
            let t = tick(&cal, torque_nm);
            Shift::start(kind, Gear::D2, Gear::D3, &t).torque_phase_ms(&t)
        };
        let on = ShiftKind::PowerOnUpshift;
        // Part load: the step (≈ 125 N·m here, ≈ 145 at 30 % on the nominal unit) over the rate
        // is shorter than TPTm.
        assert_eq!(length(on, 90.0), tptm);
        // High load: the output torque may fall no faster than the rate.
        let torque_nm = 1.5 * tptm * rate / step_per_nm;
        let stretched = length(on, torque_nm);
        assert!((stretched - 1.5 * tptm).abs() < 1e-3, "{stretched} ms");
        // Never into the torque phase's own limit.
        let cap_ms = TP_STRETCH_OF_LIMIT * cal.shift_ctl().tp_max_ms;
        assert_eq!(length(on, 1e6), cap_ms);
        // No torque to hand over, a torque that is not a number, a power-off upshift: TPTm.
        for torque_nm in [-50.0, 0.0, f32::NAN] {
            assert_eq!(length(on, torque_nm), tptm, "{torque_nm}");
        }
        assert_eq!(length(ShiftKind::PowerOffUpshift, torque_nm), tptm);
        // The rate off (0) gives the paper's fixed TPTm at any load.
        let mut off = cal;
        if let Some(u) = off.upshift.get_mut(1) {
            u.tp_rate_nm_per_ms = [0.0; 2];
        }
        let t = tick(&off, 1e6);
        let shift = Shift::start(on, Gear::D2, Gear::D3, &t);
        assert_eq!(shift.torque_phase_ms(&t), tptm);
    }
}
