//! Gear selection from the calibrated shift schedule.
//!
//! Upshift lines and downshift lines are output-shaft speed over throttle. The image validation
//! guarantees every downshift line lies at least `SchedHystMin` below its upshift line, and the
//! controller waits `SchedMinGearTm` in a gear before the next decision: together they keep the
//! schedule from hunting.

use calibration_map::{Calibration, Gear, Upshift};

use crate::math::interp;

/// The next gear the schedule asks for from `gear` (one step), if any.
pub fn decide(cal: &Calibration, gear: Gear, output_rpm: f32, throttle_pct: f32) -> Option<Gear> {
    let s = cal.schedule();
    let axis = &s.throttle_axis_pct;
    if let Some(u) = Upshift::from(gear) {
        if output_rpm > interp(axis, s.up_line(u), throttle_pct) {
            return Some(u.to_gear());
        }
    }
    let down = gear.down().and_then(Upshift::from)?;
    if output_rpm < interp(axis, s.down_line(down), throttle_pct) {
        return Some(down.from_gear());
    }
    None
}

/// The gear the schedule holds at this speed and throttle (for engaging D while rolling).
pub fn gear_for(cal: &Calibration, output_rpm: f32, throttle_pct: f32) -> Gear {
    let mut g = Gear::D1;
    // Walk up while the upshift line is passed; bounded by the five upshifts.
    for u in Upshift::ALL {
        let line = interp(
            &cal.schedule().throttle_axis_pct,
            cal.schedule().up_line(u),
            throttle_pct,
        );
        if output_rpm > line {
            g = u.to_gear();
        } else {
            break;
        }
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cal() -> Calibration {
        Calibration::DEFAULT
    }

    #[test]
    fn upshift_above_the_line_downshift_below_the_other() {
        let c = cal();
        // D2→D3 line at 25 % is 517 rpm, D3→D2 line at 25 % is 367 rpm.
        assert_eq!(decide(&c, Gear::D2, 530.0, 25.0), Some(Gear::D3));
        assert_eq!(decide(&c, Gear::D2, 500.0, 25.0), None);
        assert_eq!(
            decide(&c, Gear::D3, 450.0, 25.0),
            None,
            "inside the hysteresis band"
        );
        assert_eq!(decide(&c, Gear::D3, 350.0, 25.0), Some(Gear::D2));
        assert_eq!(decide(&c, Gear::D6, 9000.0, 25.0), None);
        assert_eq!(decide(&c, Gear::D1, 0.0, 25.0), None);
    }

    #[test]
    fn every_speed_between_the_lines_holds_the_gear() {
        let c = cal();
        for g in [Gear::D2, Gear::D3, Gear::D4, Gear::D5] {
            for thr in [0.0, 12.0, 30.0, 80.0, 100.0] {
                let after_up = decide(&c, g.down().unwrap(), 1e4, thr);
                assert_eq!(after_up, Some(g));
                // Just after an upshift into g the speed is at the upshift line: no downshift.
                let u = Upshift::from(g.down().unwrap()).unwrap();
                let line = interp(
                    &c.schedule().throttle_axis_pct,
                    c.schedule().up_line(u),
                    thr,
                );
                assert_ne!(decide(&c, g, line, thr), g.down(), "{g:?} at {thr}%");
            }
        }
    }

    #[test]
    fn gear_for_matches_the_lines() {
        let c = cal();
        assert_eq!(gear_for(&c, 0.0, 30.0), Gear::D1);
        assert_eq!(gear_for(&c, 700.0, 25.0), Gear::D3);
        assert_eq!(gear_for(&c, 7000.0, 100.0), Gear::D6);
    }
}
