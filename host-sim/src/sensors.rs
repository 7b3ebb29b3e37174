//! The sensors as the TCU sees them, between plant and controller.
//!
//! - **Turbine and output speed** come from tone wheels (Hall sensor over a toothed ring). The
//!   TCU's capture timer stamps every tooth edge to its resolution; the speed is the nominal
//!   pitch angle of the edges of the last [`SensorParams::min_span_s`] (at least one pitch)
//!   over their time span — a mean over that span, so about half of it old — and it is held
//!   between edges. A shaft that has not shown an edge for longer than its last period is
//!   slower than that period says, so the reading falls as 1/(time since the edge); after
//!   [`SensorParams::stall_s`] without an edge it reads zero. The teeth are not perfectly
//!   spaced ([`SensorParams::pitch_error`]), which the TCU does not know. Hall sensors see no
//!   direction: speeds are magnitudes.
//! - **Engine speed and torque** come from the engine controller over CAN: sampled in its
//!   frame every [`SensorParams::can_period_s`], quantised, and received
//!   [`SensorParams::can_latency_s`] later. The torque is the engine controller's estimate,
//!   off the truth by its gain error and offset. The TCU's torque-reduction request goes the
//!   other way through the same kind of frame.
//!
//! Edge times inside a plant step are interpolated on the step's mean speed, so the readings
//! do not depend on the plant's step size beyond a fraction of the step.

use std::collections::VecDeque;

use firmware::{Inputs, Selector};

use crate::plant::engine::RPM_PER_RAD_S;
use crate::plant::params::SensorParams;
use crate::plant::Plant;

/// Edges kept per wheel: enough for the span at any speed (6000 rpm × 36 teeth for 4 ms is 15).
const EDGES_KEPT: usize = 64;

/// A toothed wheel on a shaft and the TCU's capture of its edges.
#[derive(Clone, Debug)]
struct ToneWheel {
    teeth: u32,
    /// Where each tooth's edge really is, in pitches from its nominal place.
    error: Vec<f64>,
    /// Angle turned, in pitches from tooth 0 (magnitude: the sensor sees no direction).
    turned: f64,
    /// Where the wheel stood at the start, in pitches from tooth 0.
    start: f64,
    /// Edges captured (time, index of the tooth since the start).
    edges: VecDeque<(f64, u64)>,
}

impl ToneWheel {
    fn new(teeth: u32, pitch_error: f64, seed: u64, start_turns: f64) -> ToneWheel {
        // A fixed pattern: a two-lobed runout plus a small tooth-to-tooth scatter.
        let n = teeth.max(1);
        let error = (0..n)
            .map(|k| {
                let phase = std::f64::consts::TAU * f64::from(k) / f64::from(n);
                let scatter = (((u64::from(k) + seed).wrapping_mul(2_654_435_761) >> 8) % 1000)
                    as f64
                    / 1000.0
                    - 0.5;
                pitch_error * (0.7 * (2.0 * phase + seed as f64).sin() + 0.6 * scatter)
            })
            .collect();
        let start = start_turns.rem_euclid(1.0) * f64::from(n);
        ToneWheel {
            teeth: n,
            error,
            turned: start,
            start,
            edges: VecDeque::with_capacity(EDGES_KEPT),
        }
    }

    fn pitch_rad(&self) -> f64 {
        std::f64::consts::TAU / f64::from(self.teeth)
    }

    /// The position of tooth `i`'s edge, in pitches.
    fn edge_at(&self, i: u64) -> f64 {
        let k = (i % u64::from(self.teeth)) as usize;
        i as f64 + self.error.get(k).copied().unwrap_or(0.0)
    }

    /// A shaft that has turned steadily at `rad_s` up to `t_s`: edges as the capture would have
    /// them, so that the first reading is already the steady one.
    fn steady(&mut self, t_s: f64, rad_s: f64, resolution_s: f64) {
        let pitches_per_s = rad_s.abs() / self.pitch_rad();
        self.edges.clear();
        self.turned = self.start;
        if pitches_per_s <= 0.0 {
            return;
        }
        // Between two edges: halfway at angle 0, elsewhere the start's place within its pitch
        // (clear of the edges' displacements).
        let span = EDGES_KEPT as u64;
        let first = self.start.floor() as u64;
        let within = (0.5 + self.start.fract()).fract().clamp(0.01, 0.99);
        self.turned = (first + span) as f64 + within;
        for i in first + 1..=first + span {
            let t = t_s - (self.turned - self.edge_at(i)) / pitches_per_s;
            self.edges.push_back((quantise(t, resolution_s), i));
        }
    }

    /// The shaft turned from `t0` to `t0 + h` at speeds `w0` → `w1` (rad/s).
    fn advance(&mut self, t0: f64, h: f64, w0: f64, w1: f64, resolution_s: f64) {
        let rate = 0.5 * (w0.abs() + w1.abs()) / self.pitch_rad();
        let before = self.turned;
        self.turned += rate * h;
        if rate <= 0.0 {
            return;
        }
        let mut i = self.edges.back().map_or(before.floor() as u64, |e| e.1) + 1;
        while self.edge_at(i) <= self.turned {
            let at = self.edge_at(i);
            if at > before {
                let t = t0 + (at - before) / rate;
                if self.edges.len() == EDGES_KEPT {
                    self.edges.pop_front();
                }
                self.edges.push_back((quantise(t, resolution_s), i));
            }
            i += 1;
        }
    }

    /// The speed the TCU computes at `now` (rpm).
    fn rpm(&self, now: f64, p: &SensorParams) -> f64 {
        let Some(&(t_last, i_last)) = self.edges.back() else {
            return 0.0;
        };
        if now - t_last > p.stall_s {
            return 0.0;
        }
        let older = self
            .edges
            .iter()
            .rev()
            .skip(1)
            .find(|(t, _)| t_last - t >= p.min_span_s)
            .or_else(|| self.edges.front().filter(|e| e.1 < i_last));
        let Some(&(t_first, i_first)) = older else {
            return 0.0;
        };
        let span = t_last - t_first;
        if span <= 0.0 {
            return 0.0;
        }
        let pitches = (i_last - i_first) as f64;
        let mut rad_s = pitches * self.pitch_rad() / span;
        // No edge for longer than a period: the shaft is slower than the last edges say.
        let since = now - t_last;
        if since * rad_s > self.pitch_rad() {
            rad_s = self.pitch_rad() / since;
        }
        rad_s * RPM_PER_RAD_S
    }
}

fn quantise(t: f64, resolution: f64) -> f64 {
    if resolution > 0.0 {
        (t / resolution).floor() * resolution
    } else {
        t
    }
}

fn round_to(x: f64, resolution: f64) -> f64 {
    if resolution > 0.0 {
        (x / resolution).round() * resolution
    } else {
        x
    }
}

/// A periodic CAN frame: sampled at whole periods, received a latency later (frames in flight
/// queue, so a latency longer than the period delays without losing any), held until the next
/// one arrives. A period of zero or less samples every step.
#[derive(Clone, Debug, PartialEq)]
struct Frame<T: Copy> {
    received: T,
    in_flight: VecDeque<(f64, T)>,
    next_sample_s: f64,
    /// When the last frame arrived (s).
    arrived_s: f64,
    /// Frames sent while this is set are lost on the bus.
    lost: bool,
}

impl<T: Copy> Frame<T> {
    fn new(value: T, t_s: f64, period_s: f64) -> Frame<T> {
        let next_sample_s = if period_s > 0.0 {
            (t_s / period_s).floor() * period_s + period_s
        } else {
            t_s
        };
        Frame {
            received: value,
            in_flight: VecDeque::new(),
            next_sample_s,
            arrived_s: t_s,
            lost: false,
        }
    }

    /// Time has reached `t_s`; `value` is what the sender has now.
    fn advance(&mut self, t_s: f64, value: T, p: &SensorParams) {
        while let Some(&(arrival, v)) = self.in_flight.front() {
            if t_s + 1e-12 < arrival {
                break;
            }
            self.received = v;
            self.arrived_s = arrival;
            self.in_flight.pop_front();
        }
        if t_s + 1e-12 >= self.next_sample_s {
            let latency = p.can_latency_s.max(0.0);
            if self.lost {
                // Sent, never received.
            } else if latency <= 0.0 {
                self.received = value;
                self.arrived_s = t_s;
            } else {
                self.in_flight
                    .push_back((self.next_sample_s + latency, value));
            }
            self.next_sample_s = if p.can_period_s > 0.0 {
                self.next_sample_s + p.can_period_s
            } else {
                t_s
            };
        }
    }
}

/// Driver commands of this instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Driver {
    pub throttle_pct: f64,
    pub brake: f64,
    pub selector: Selector,
    pub gear_request: Option<firmware::Gear>,
}

/// The TCU's view of the plant: tone wheels, engine frames, and the torque request's frame.
#[derive(Clone, Debug)]
pub struct Sensors {
    p: SensorParams,
    turbine: ToneWheel,
    output: ToneWheel,
    /// Engine speed (rpm) and torque estimate (N·m) as the engine controller sends them.
    engine: Frame<(f64, f64)>,
    /// The TCU's torque-reduction request as the engine controller has received it (N·m).
    request: Frame<f64>,
    /// Speeds at the end of the last step (rad/s): turbine, output.
    last: (f64, f64),
    t_s: f64,
}

impl Sensors {
    /// Sensors on a plant that has been running steadily up to now.
    pub fn new(p: SensorParams, plant: &Plant) -> Sensors {
        let t = plant.time_s();
        let (wt, wo) = speeds(plant);
        let mut turbine = ToneWheel::new(p.turbine_teeth, p.pitch_error, 1, p.start_turns);
        let mut output = ToneWheel::new(p.output_teeth, p.pitch_error, 2, p.start_turns);
        turbine.steady(t, wt, p.timer_resolution_s);
        output.steady(t, wo, p.timer_resolution_s);
        let engine = Frame::new(engine_frame(&p, plant), t, p.can_period_s);
        Sensors {
            turbine,
            output,
            engine,
            request: Frame::new(0.0, t, p.can_period_s),
            last: (wt, wo),
            t_s: t,
            p,
        }
    }

    /// The plant has stepped; `request_nm` is the TCU's torque-reduction request now.
    pub fn observe(&mut self, plant: &Plant, request_nm: f64) {
        let t1 = plant.time_s();
        let h = t1 - self.t_s;
        let (wt, wo) = speeds(plant);
        let res = self.p.timer_resolution_s;
        self.turbine.advance(self.t_s, h, self.last.0, wt, res);
        self.output.advance(self.t_s, h, self.last.1, wo, res);
        self.engine
            .advance(t1, engine_frame(&self.p, plant), &self.p);
        self.request.advance(t1, request_nm, &self.p);
        self.last = (wt, wo);
        self.t_s = t1;
    }

    /// The engine controller's frames are lost on the bus while `lost` (a broken wire, a
    /// controller that stopped sending); what is in flight still arrives.
    pub fn set_engine_frames_lost(&mut self, lost: bool) {
        self.engine.lost = lost;
    }

    /// The torque reduction the engine controller acts on (N·m).
    pub fn requested_reduction_nm(&self) -> f64 {
        self.request.received
    }

    /// The controller's inputs now.
    pub fn read(&self, plant: &Plant, d: &Driver) -> Inputs {
        let (engine_rpm, engine_nm) = self.engine.received;
        Inputs {
            engine_speed_rpm: engine_rpm as f32,
            turbine_speed_rpm: self.turbine.rpm(self.t_s, &self.p) as f32,
            output_speed_rpm: self.output.rpm(self.t_s, &self.p) as f32,
            throttle_pct: d.throttle_pct as f32,
            brake: d.brake > 0.05,
            selector: d.selector,
            engine_torque_nm: engine_nm as f32,
            oil_temp_degc: plant.params().hydraulics.oil_temp_degc as f32,
            // The CAN driver's age counter, in whole ms, saturating.
            engine_frame_age_ms: ((self.t_s - self.engine.arrived_s) * 1e3 + 1e-9)
                .floor()
                .clamp(0.0, 255.0) as u8,
            gear_request: d.gear_request,
        }
    }
}

fn speeds(plant: &Plant) -> (f64, f64) {
    (
        plant.turbine_rpm() / RPM_PER_RAD_S,
        plant.output_rpm() / RPM_PER_RAD_S,
    )
}

/// What the engine controller puts in its frame: speed, and its torque estimate.
fn engine_frame(p: &SensorParams, plant: &Plant) -> (f64, f64) {
    let torque = plant.engine_torque_nm() * (1.0 + p.torque_estimate_gain_error)
        + p.torque_estimate_offset_nm;
    (
        round_to(plant.engine_rpm(), p.can_speed_res_rpm),
        round_to(torque, p.can_torque_res_nm),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::params::PlantParams;

    fn wheel_at(rpm: f64, seconds: f64, h: f64) -> (ToneWheel, SensorParams) {
        let p = PlantParams::default().sensors;
        let mut w = ToneWheel::new(24, p.pitch_error, 2, 0.0);
        let rad = rpm / RPM_PER_RAD_S;
        w.steady(0.0, rad, p.timer_resolution_s);
        let mut t = 0.0;
        while t < seconds - 0.5 * h {
            w.advance(t, h, rad, rad, p.timer_resolution_s);
            t += h;
        }
        (w, p)
    }

    #[test]
    fn a_steady_shaft_reads_its_speed_within_the_pitch_error() {
        for rpm in [150.0, 600.0, 2500.0] {
            let (w, p) = wheel_at(rpm, 0.5, 1e-3);
            let got = w.rpm(0.5, &p);
            // The span holds a few pitches whose errors do not cancel: ±2·0.3 % of one pitch
            // over the span's pitches, plus the timer's microsecond.
            assert!((got - rpm).abs() < 0.006 * rpm, "{rpm}: {got}");
        }
    }

    #[test]
    fn the_reading_does_not_depend_on_the_plant_step() {
        let (a, p) = wheel_at(800.0, 0.3, 1e-3);
        let (b, _) = wheel_at(800.0, 0.3, 1e-4);
        let (ra, rb) = (a.rpm(0.3, &p), b.rpm(0.3, &p));
        assert!((ra - rb).abs() < 0.05, "{ra} vs {rb}");
    }

    #[test]
    fn a_stopping_shaft_reads_falling_then_zero() {
        let (w, p) = wheel_at(300.0, 0.2, 1e-3);
        let steady = w.rpm(0.2, &p);
        // No edges after 0.2 s: a period of 300 rpm × 24 teeth is 8.3 ms.
        let later = w.rpm(0.25, &p);
        assert!(later < 0.25 * steady, "{steady} → {later}");
        assert_eq!(w.rpm(0.2 + p.stall_s + 0.01, &p), 0.0);
    }

    #[test]
    fn a_latency_longer_than_the_period_delays_frames_without_losing_them() {
        let p = SensorParams {
            can_period_s: 0.01,
            can_latency_s: 0.025,
            ..PlantParams::default().sensors
        };
        let mut f = Frame::new(0.0, 0.0, p.can_period_s);
        let mut seen = Vec::new();
        for k in 1..=60 {
            let t = k as f64 * 1e-3;
            f.advance(t, t, &p);
            seen.push(f.received);
        }
        // Sampled at 10, 20, 30 ms; received at 35, 45, 55 ms.
        assert_eq!(seen[33], 0.0);
        assert!((seen[34] - 0.010).abs() < 1e-12, "{seen:?}");
        assert!((seen[44] - 0.020).abs() < 1e-12);
        assert!((seen[54] - 0.030).abs() < 1e-12);
    }

    #[test]
    fn a_can_frame_arrives_a_latency_after_its_period() {
        let p = PlantParams::default().sensors;
        let mut f = Frame::new(0.0, 0.0, p.can_period_s);
        let mut seen = Vec::new();
        for k in 1..=40 {
            let t = k as f64 * 1e-3;
            f.advance(t, t, &p);
            seen.push(f.received);
        }
        // Sampled at 10 ms, received at 12 ms; sampled at 20, received at 22.
        assert_eq!(seen[10], 0.0);
        assert!((seen[11] - 0.010).abs() < 1e-12, "{seen:?}");
        assert!((seen[21] - 0.020).abs() < 1e-12);
    }
}
