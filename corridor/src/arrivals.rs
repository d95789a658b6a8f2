//! Vehicle arrivals at each stream's start and their entry into the network.
//!
//! Arrivals are Poisson with a minimum headway (shifted exponential
//! headways). An arrival waits off the network until there is room at the
//! start; the wait is reported as entry delay.

use crate::rng::SplitMix64;
use std::collections::VecDeque;

/// Random-number purposes (see [`SplitMix64::derive`]).
pub(crate) const PURPOSE_ARRIVALS: u64 = 1;
pub(crate) const PURPOSE_VEHICLE: u64 = 2;

/// An arrival waiting to enter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Arrival {
    pub(crate) time_s: f64,
    /// Its number within the stream (seeds its driver).
    pub(crate) index: u64,
}

/// The arrival process of one stream.
#[derive(Debug, Clone)]
pub(crate) struct Source {
    rng: SplitMix64,
    mean_headway_s: f64,
    min_headway_s: f64,
    next_s: f64,
    count: u64,
    pub(crate) waiting: VecDeque<Arrival>,
}

impl Source {
    pub(crate) fn new(seed: u64, stream: usize, flow_veh_per_h: f64, min_headway_s: f64) -> Self {
        let mut rng = SplitMix64::derive(seed, PURPOSE_ARRIVALS, stream as u64);
        let mean_headway_s = if flow_veh_per_h > 0.0 {
            3600.0 / flow_veh_per_h
        } else {
            f64::INFINITY
        };
        let mut s = Source {
            rng: SplitMix64::new(0),
            mean_headway_s,
            min_headway_s: min_headway_s.min(mean_headway_s),
            next_s: 0.0,
            count: 0,
            waiting: VecDeque::new(),
        };
        // The first arrival comes after a random share of a headway, so
        // streams do not all start together at t = 0.
        s.next_s = rng.uniform(0.0, mean_headway_s.min(3600.0));
        s.rng = rng;
        s
    }

    fn headway_s(&mut self) -> f64 {
        self.min_headway_s
            + self
                .rng
                .exponential(self.mean_headway_s - self.min_headway_s)
    }

    /// Queues every arrival up to `time_s`.
    pub(crate) fn arrive_until(&mut self, time_s: f64) {
        while self.next_s <= time_s && self.mean_headway_s.is_finite() {
            self.waiting.push_back(Arrival {
                time_s: self.next_s,
                index: self.count,
            });
            self.count += 1;
            let h = self.headway_s();
            self.next_s += h;
        }
    }
}

/// Entry speed for a new vehicle behind a leader with bumper gap `gap_m` at
/// speed `leader_mps`, or None when there is no room yet.
///
/// It enters at its desired speed if the gap holds `min_gap + time_gap * v`
/// at that speed; otherwise as fast as the gap allows, but never faster than
/// it could stop behind the leader braking at `decel_mps2`.
pub(crate) fn entry_speed(
    desired_mps: f64,
    leader: Option<(f64, f64)>,
    min_gap_m: f64,
    time_gap_s: f64,
    decel_mps2: f64,
) -> Option<f64> {
    let Some((gap_m, leader_mps)) = leader else {
        return Some(desired_mps);
    };
    let room = gap_m - min_gap_m;
    if room < 1.0 {
        return None;
    }
    let by_headway = room / time_gap_s;
    let by_braking = (leader_mps.max(0.0).powi(2) + 2.0 * decel_mps2 * room).sqrt();
    Some(desired_mps.min(by_headway).min(by_braking))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrivals_have_the_flow_and_the_minimum_headway() {
        let mut s = Source::new(3, 0, 800.0, 1.0);
        s.arrive_until(36_000.0);
        let n = s.waiting.len() as f64;
        assert!((n / 10.0 - 800.0).abs() < 30.0, "{n} in 10 h");
        let times: Vec<f64> = s.waiting.iter().map(|a| a.time_s).collect();
        assert!(times.windows(2).all(|w| w[1] - w[0] >= 1.0 - 1e-12));
    }

    #[test]
    fn same_seed_same_arrivals_other_stream_other_arrivals() {
        let run = |seed, stream| {
            let mut s = Source::new(seed, stream, 500.0, 1.0);
            s.arrive_until(600.0);
            s.waiting.iter().map(|a| a.time_s).collect::<Vec<_>>()
        };
        assert_eq!(run(1, 0), run(1, 0));
        assert_ne!(run(1, 0), run(1, 1));
        assert_ne!(run(1, 0), run(2, 0));
    }

    #[test]
    fn entry_speed_respects_the_room_ahead() {
        assert_eq!(entry_speed(17.0, None, 2.0, 1.2, 3.0), Some(17.0));
        assert_eq!(
            entry_speed(17.0, Some((100.0, 17.0)), 2.0, 1.2, 3.0),
            Some(17.0)
        );
        let v = entry_speed(17.0, Some((8.0, 0.0)), 2.0, 1.2, 3.0).unwrap();
        assert!((v - 5.0).abs() < 1e-12, "{v}");
        assert_eq!(entry_speed(17.0, Some((2.5, 10.0)), 2.0, 1.2, 3.0), None);
    }
}
