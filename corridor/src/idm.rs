//! Intelligent Driver Model (Treiber, Hennecke, Helbing 2000).
//!
//! `dv/dt = a [1 - (v/v0)^delta - (s*/s)^2]`,
//! `s* = s0 + max(0, v T + v dv / (2 sqrt(a b)))`, `dv = v - v_leader`.

use crate::scenario::IdmSpec;

/// A vehicle ahead as the car-following models see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leader {
    /// Bumper-to-bumper gap, metres (negative when overlapping).
    pub gap_m: f64,
    /// Its speed, m/s.
    pub speed_mps: f64,
    /// Its acceleration, m/s².
    pub accel_mps2: f64,
}

/// Gaps below this are treated as this, so an overlap gives a very large but
/// finite deceleration (the caller clamps it).
const MIN_GAP_M: f64 = 0.01;

/// IDM free-road term: acceleration towards the desired speed `v0_mps`.
pub fn free_accel(p: &IdmSpec, v_mps: f64, v0_mps: f64) -> f64 {
    if v0_mps <= 0.0 {
        // No desired speed: brake comfortably to a stop.
        return if v_mps > 0.0 {
            -p.comfortable_decel_mps2
        } else {
            0.0
        };
    }
    p.accel_mps2 * (1.0 - (v_mps / v0_mps).powf(p.exponent))
}

/// IDM desired dynamic gap s*.
pub fn desired_gap_m(p: &IdmSpec, v_mps: f64, leader_speed_mps: f64) -> f64 {
    let dv = v_mps - leader_speed_mps;
    let dynamic = v_mps * p.time_headway_s
        + v_mps * dv / (2.0 * (p.accel_mps2 * p.comfortable_decel_mps2).sqrt());
    p.min_gap_m + dynamic.max(0.0)
}

/// Full IDM acceleration behind an optional leader.
pub fn accel(p: &IdmSpec, v_mps: f64, v0_mps: f64, leader: Option<&Leader>) -> f64 {
    let free = free_accel(p, v_mps, v0_mps);
    match leader {
        None => free,
        Some(l) => {
            let s_star = desired_gap_m(p, v_mps, l.speed_mps);
            let s = l.gap_m.max(MIN_GAP_M);
            free - p.accel_mps2 * (s_star / s).powi(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> IdmSpec {
        IdmSpec {
            accel_mps2: 1.5,
            comfortable_decel_mps2: 2.0,
            time_headway_s: 1.2,
            min_gap_m: 2.0,
            exponent: 4.0,
        }
    }

    #[test]
    fn free_road_accelerates_from_rest_and_holds_the_desired_speed() {
        assert_eq!(accel(&p(), 0.0, 15.0, None), 1.5);
        assert!(accel(&p(), 15.0, 15.0, None).abs() < 1e-12);
        assert!(accel(&p(), 18.0, 15.0, None) < 0.0);
    }

    #[test]
    fn equilibrium_gap_gives_zero_acceleration_in_a_platoon() {
        // With v0 large, the steady state is s = s0 + v T behind an equal-speed leader.
        let v = 10.0;
        let gap = 2.0 + 10.0 * 1.2;
        let l = Leader {
            gap_m: gap,
            speed_mps: v,
            accel_mps2: 0.0,
        };
        let a = accel(&p(), v, 1e9, Some(&l));
        assert!(a.abs() < 1e-9, "{a}");
        // Closer than equilibrium: brake; further: accelerate.
        let closer = Leader { gap_m: 8.0, ..l };
        assert!(accel(&p(), v, 1e9, Some(&closer)) < 0.0);
        let further = Leader { gap_m: 30.0, ..l };
        assert!(accel(&p(), v, 1e9, Some(&further)) > 0.0);
    }

    #[test]
    fn approaching_a_stopped_vehicle_brakes_harder_when_closer() {
        let far = Leader {
            gap_m: 80.0,
            speed_mps: 0.0,
            accel_mps2: 0.0,
        };
        let near = Leader { gap_m: 30.0, ..far };
        let a_far = accel(&p(), 15.0, 15.0, Some(&far));
        let a_near = accel(&p(), 15.0, 15.0, Some(&near));
        assert!(a_far < 0.0 && a_near < a_far, "{a_far} {a_near}");
        // Simulated approach stops short of the obstacle without touching it.
        let (mut x, mut v) = (0.0_f64, 15.0_f64);
        for _ in 0..600 {
            let l = Leader {
                gap_m: 100.0 - x,
                speed_mps: 0.0,
                accel_mps2: 0.0,
            };
            let a = accel(&p(), v, 15.0, Some(&l)).max(-9.0);
            let v_next = (v + a * 0.1).max(0.0);
            x += 0.5 * (v + v_next) * 0.1;
            v = v_next;
        }
        assert!(v < 0.05, "{v}");
        assert!(
            100.0 - x > 1.0 && 100.0 - x < 2.5,
            "stopped {} m short",
            100.0 - x
        );
    }
}
