//! Gap acceptance of a yielding human driver at a merge or a roundabout.
//!
//! The driver enters the conflict section when every priority-stream vehicle
//! reaches the conflict point at least the critical gap `t_c` after the
//! driver would (about 3 s at a merge, 4-5 s at a roundabout) and the last
//! vehicle into the section has left room; otherwise the driver stops at the
//! yield line and looks again every step.

/// Below this speed a vehicle is assumed to accelerate when estimating when
/// it reaches the line (a stopped queue moving off); above it, to hold its speed.
const MOVING_OFF_SPEED_MPS: f64 = 5.0;

/// The yielding vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Yielding {
    /// Distance of its front to the yield line, metres.
    pub distance_m: f64,
    /// Its speed, m/s.
    pub speed_mps: f64,
}

/// A vehicle of the priority stream approaching the conflict point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PriorityVehicle {
    /// Distance of its front to the conflict point, metres.
    pub distance_m: f64,
    /// Its speed, m/s.
    pub speed_mps: f64,
}

/// The last vehicle that entered the conflict section ahead of the yield line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Downstream {
    /// Distance of its rear beyond the line, metres (negative: still over it).
    pub rear_beyond_m: f64,
    /// Its speed, m/s.
    pub speed_mps: f64,
}

/// The driver's rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GapRule {
    /// Critical gap t_c, seconds.
    pub critical_gap_s: f64,
    /// Acceleration assumed for vehicles moving off, m/s².
    pub estimate_accel_mps2: f64,
    /// Room wanted behind the downstream vehicle when arriving, metres.
    pub clearance_m: f64,
}

/// Time to cover `distance_m` from `speed_mps`, accelerating at `accel_mps2`.
pub fn arrival_time_s(distance_m: f64, speed_mps: f64, accel_mps2: f64) -> f64 {
    if distance_m <= 0.0 {
        return 0.0;
    }
    let v = speed_mps.max(0.0);
    if accel_mps2 <= 0.0 {
        return if v > 0.0 {
            distance_m / v
        } else {
            f64::INFINITY
        };
    }
    // Rationalised root of v t + a t^2 / 2 = d: no cancellation for small d.
    2.0 * distance_m / (v + (v * v + 2.0 * accel_mps2 * distance_m).sqrt())
}

impl GapRule {
    fn eta_s(&self, distance_m: f64, speed_mps: f64) -> f64 {
        let a = if speed_mps < MOVING_OFF_SPEED_MPS {
            self.estimate_accel_mps2
        } else {
            0.0
        };
        arrival_time_s(distance_m, speed_mps, a)
    }

    /// Does the driver accept the current gap?
    pub fn accepts(
        &self,
        me: Yielding,
        priority: impl IntoIterator<Item = PriorityVehicle>,
        downstream: Option<Downstream>,
    ) -> bool {
        let t_me = self.eta_s(me.distance_m, me.speed_mps);
        let lag_ok = priority
            .into_iter()
            .filter(|p| p.distance_m > 0.0)
            .all(|p| self.eta_s(p.distance_m, p.speed_mps) - t_me >= self.critical_gap_s);
        let room_ok = downstream
            .is_none_or(|d| d.rear_beyond_m + d.speed_mps.max(0.0) * t_me >= self.clearance_m);
        lag_ok && room_ok
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MERGE: GapRule = GapRule {
        critical_gap_s: 3.0,
        estimate_accel_mps2: 1.5,
        clearance_m: 3.0,
    };

    const STOPPED: Yielding = Yielding {
        distance_m: 0.5,
        speed_mps: 0.0,
    };

    #[test]
    fn accepts_a_long_lag_and_rejects_a_short_one() {
        // 17.9 m/s priority vehicle 80 m away: 4.5 s; own arrival ~0.8 s.
        let far = PriorityVehicle {
            distance_m: 80.0,
            speed_mps: 17.9,
        };
        assert!(MERGE.accepts(STOPPED, [far], None));
        let near = PriorityVehicle {
            distance_m: 50.0,
            ..far
        };
        assert!(!MERGE.accepts(STOPPED, [near], None));
        // One short gap among long ones is enough to wait.
        assert!(!MERGE.accepts(STOPPED, [far, near], None));
        // An empty priority stream: go.
        assert!(MERGE.accepts(STOPPED, [], None));
    }

    #[test]
    fn roundabout_needs_a_longer_gap_than_a_merge() {
        let roundabout = GapRule {
            critical_gap_s: 4.5,
            ..MERGE
        };
        // 11.2 m/s circulating vehicle 45 m away: 4.0 s.
        let p = PriorityVehicle {
            distance_m: 45.0,
            speed_mps: 11.2,
        };
        assert!(MERGE.accepts(STOPPED, [p], None));
        assert!(!roundabout.accepts(STOPPED, [p], None));
    }

    #[test]
    fn a_moving_driver_counts_its_own_arrival() {
        let p = PriorityVehicle {
            distance_m: 100.0,
            speed_mps: 17.9,
        }; // 5.6 s away
        let close = Yielding {
            distance_m: 10.0,
            speed_mps: 10.0,
        }; // 1 s away: lag 4.6 s
        let far = Yielding {
            distance_m: 40.0,
            speed_mps: 10.0,
        }; // 4 s away: lag 1.6 s
        assert!(MERGE.accepts(close, [p], None));
        assert!(!MERGE.accepts(far, [p], None));
    }

    #[test]
    fn waits_for_room_behind_the_last_entrant() {
        let blocked = Downstream {
            rear_beyond_m: 1.0,
            speed_mps: 0.0,
        };
        assert!(!MERGE.accepts(STOPPED, [], Some(blocked)));
        let moving_away = Downstream {
            rear_beyond_m: 1.0,
            speed_mps: 10.0,
        };
        assert!(MERGE.accepts(STOPPED, [], Some(moving_away)));
    }

    #[test]
    fn arrival_time_handles_standstill_and_cruise() {
        assert_eq!(arrival_time_s(0.0, 0.0, 1.5), 0.0);
        assert!((arrival_time_s(3.0, 0.0, 1.5) - 2.0).abs() < 1e-12);
        assert!((arrival_time_s(30.0, 15.0, 0.0) - 2.0).abs() < 1e-12);
        assert_eq!(arrival_time_s(1.0, 0.0, 0.0), f64::INFINITY);
    }
}
