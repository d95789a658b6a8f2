//! The air link itself: datagrams in with their arrival time, due
//! datagrams out.

use crate::burst_loss::BurstLoss;
use crate::counters::AirCounters;
use crate::profile::{AirProfile, ProfileError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::time::Duration;

/// The most frames held at once (a 10 s delay at 6,500 frames/s); more
/// are dropped and counted rather than growing without bound.
pub const MAX_IN_FLIGHT: usize = 65_536;

/// One frame on its way.
#[derive(Debug, PartialEq, Eq, PartialOrd, Ord)]
struct InFlight {
    due: Duration,
    /// Arrival order, so frames due at the same instant leave in order.
    seq: u64,
    bytes: Vec<u8>,
}

/// One direction of a radio channel. Times are offsets from an instant
/// of the caller's choosing (the shell's start), so the link reads no
/// clock and one seed replays one run exactly.
#[derive(Debug)]
pub struct AirLink {
    profile: AirProfile,
    rng: ChaCha8Rng,
    loss: BurstLoss,
    in_flight: BinaryHeap<Reverse<InFlight>>,
    next_seq: u64,
    /// The latest due time of a frame that kept its order: the next such
    /// frame is never due before it.
    ordered_until: Duration,
    counters: AirCounters,
}

impl AirLink {
    /// A link behaving as `profile`, its randomness from `seed`.
    pub fn new(profile: AirProfile, seed: u64) -> Result<AirLink, ProfileError> {
        profile.validate()?;
        Ok(AirLink {
            profile,
            rng: ChaCha8Rng::seed_from_u64(seed),
            loss: BurstLoss::new(profile.loss, profile.burst_frames),
            in_flight: BinaryHeap::new(),
            next_seq: 0,
            ordered_until: Duration::ZERO,
            counters: AirCounters::default(),
        })
    }

    /// The channel it behaves as.
    pub fn profile(&self) -> &AirProfile {
        &self.profile
    }

    /// A datagram that arrived at `now`: lost, or scheduled (maybe twice).
    pub fn on_datagram(&mut self, now: Duration, bytes: Vec<u8>) {
        self.counters.received += 1;
        if self.loss.lose(&mut self.rng) {
            self.counters.lost += 1;
            return;
        }
        let skips_delay = self.profile.reorder > 0.0 && self.rng.gen_bool(self.profile.reorder);
        let due = if skips_delay {
            if !self.in_flight.is_empty() {
                self.counters.reordered += 1;
            }
            now
        } else {
            let due = (now + self.profile.delay + self.jitter()).max(self.ordered_until);
            self.ordered_until = due;
            due
        };
        let copy = self.profile.duplicate > 0.0 && self.rng.gen_bool(self.profile.duplicate);
        if copy {
            self.schedule(due, bytes.clone(), true);
        }
        self.schedule(due, bytes, false);
    }

    fn jitter(&mut self) -> Duration {
        let max = self.profile.jitter.as_nanos() as u64;
        if max == 0 {
            Duration::ZERO
        } else {
            Duration::from_nanos(self.rng.gen_range(0..=max))
        }
    }

    fn schedule(&mut self, due: Duration, bytes: Vec<u8>, copy: bool) {
        if self.in_flight.len() >= MAX_IN_FLIGHT {
            self.counters.overflow += 1;
            return;
        }
        if copy {
            self.counters.duplicated += 1;
        }
        let seq = self.next_seq;
        self.next_seq += 1;
        self.in_flight.push(Reverse(InFlight { due, seq, bytes }));
    }

    /// The next datagram due at or before `now`, if any.
    pub fn poll(&mut self, now: Duration) -> Option<Vec<u8>> {
        if self.in_flight.peek()?.0.due > now {
            return None;
        }
        let Reverse(frame) = self.in_flight.pop()?;
        self.counters.delivered += 1;
        Some(frame.bytes)
    }

    /// When the next datagram is due (for the shell's timer).
    pub fn next_due(&self) -> Option<Duration> {
        self.in_flight.peek().map(|f| f.0.due)
    }

    /// Frames held now.
    pub fn in_flight(&self) -> usize {
        self.in_flight.len()
    }

    /// What it did so far.
    pub fn counters(&self) -> AirCounters {
        self.counters
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::ProfileName;
    use proptest::prelude::*;

    const MS: Duration = Duration::from_millis(1);

    /// Feeds `n` numbered frames one every `gap`, drains the link as time
    /// passes; returns (number, arrival, delivery) per delivered frame.
    fn drive(link: &mut AirLink, n: u32, gap: Duration) -> Vec<(u32, Duration, Duration)> {
        let mut out = Vec::new();
        let mut arrivals = std::collections::HashMap::new();
        let mut now = Duration::ZERO;
        for k in 0..n {
            arrivals.insert(k, now);
            link.on_datagram(now, k.to_be_bytes().to_vec());
            now += gap;
            while let Some(due) = link.next_due().filter(|due| *due <= now) {
                let bytes = link.poll(now).unwrap();
                let k = u32::from_be_bytes(bytes.try_into().unwrap());
                out.push((k, arrivals[&k], due));
            }
        }
        let end = now + Duration::from_secs(20);
        while let Some(due) = link.next_due() {
            let bytes = link.poll(end).unwrap();
            let k = u32::from_be_bytes(bytes.try_into().unwrap());
            out.push((k, arrivals[&k], due));
        }
        out
    }

    #[test]
    fn a_perfect_link_delivers_everything_at_once_in_order() {
        let mut link = AirLink::new(AirProfile::PERFECT, 1).unwrap();
        let out = drive(&mut link, 1000, MS);
        assert_eq!(out.len(), 1000);
        assert!(out
            .iter()
            .enumerate()
            .all(|(i, f)| f.0 == i as u32 && f.1 == f.2));
    }

    #[test]
    fn delay_and_jitter_stay_in_bounds_and_keep_order() {
        let profile = AirProfile {
            delay: 20 * MS,
            jitter: 10 * MS,
            ..AirProfile::PERFECT
        };
        let mut link = AirLink::new(profile, 2).unwrap();
        let out = drive(&mut link, 5000, MS);
        assert_eq!(out.len(), 5000);
        let mut late_max = Duration::ZERO;
        for (i, (k, arrived, delivered)) in out.iter().enumerate() {
            assert_eq!(*k, i as u32, "order kept");
            let late = *delivered - *arrived;
            assert!(late >= 20 * MS, "never earlier than the delay");
            late_max = late_max.max(late);
        }
        // Order kept costs at most one jitter on top: 1 ms apart, ≤ 30 ms.
        assert!(late_max <= 30 * MS, "{late_max:?}");
        assert!(late_max > 25 * MS, "the jitter is used: {late_max:?}");
    }

    #[test]
    fn the_lossy_profile_loses_about_what_it_says() {
        let mut link = AirLink::new(ProfileName::Lossy.profile(), 3).unwrap();
        drive(&mut link, 100_000, MS);
        let c = link.counters();
        let rate = c.lost as f64 / c.received as f64;
        assert!((rate - 0.05).abs() < 0.01, "{c:?}");
        let dup = c.duplicated as f64 / c.received as f64;
        assert!((dup - 0.0095).abs() < 0.003, "{c:?}");
        assert!(c.reordered > 500, "{c:?}");
    }

    #[test]
    fn one_seed_one_run() {
        let run = |seed| {
            let mut link = AirLink::new(ProfileName::Harsh.profile(), seed).unwrap();
            drive(&mut link, 2000, MS)
        };
        assert_eq!(run(9), run(9));
        assert_ne!(run(9), run(10));
    }

    #[test]
    fn a_flood_is_bounded() {
        let profile = AirProfile {
            delay: Duration::from_secs(10),
            ..AirProfile::PERFECT
        };
        let mut link = AirLink::new(profile, 4).unwrap();
        for _ in 0..MAX_IN_FLIGHT + 10 {
            link.on_datagram(Duration::ZERO, vec![0]);
        }
        assert_eq!(link.in_flight(), MAX_IN_FLIGHT);
        assert_eq!(link.counters().overflow, 10);
    }

    proptest! {
        /// Nothing is invented or forgotten: every frame received (plus
        /// every copy) is lost, dropped, delivered or still in flight; and
        /// without reordering the frames leave in the order they came.
        #[test]
        fn conservation_and_order(
            seed in any::<u64>(),
            n in 1u32..400,
            gap_us in 0u64..5_000,
            delay_ms in 0u64..50,
            jitter_ms in 0u64..50,
            loss in 0.0f64..0.9,
            burst in 1.0f64..8.0,
            duplicate in 0.0f64..0.5,
        ) {
            let profile = AirProfile {
                delay: Duration::from_millis(delay_ms),
                jitter: Duration::from_millis(jitter_ms),
                loss,
                burst_frames: burst,
                duplicate,
                reorder: 0.0,
            };
            let mut link = AirLink::new(profile, seed).unwrap();
            let out = drive(&mut link, n, Duration::from_micros(gap_us));
            let c = link.counters();
            prop_assert_eq!(c.received, n as u64);
            prop_assert_eq!(c.received + c.duplicated, c.lost + c.overflow + c.delivered);
            prop_assert_eq!(out.len() as u64, c.delivered);
            prop_assert!(out.windows(2).all(|w| w[0].0 <= w[1].0), "order kept");
            prop_assert!(out.iter().all(|f| f.2 >= f.1 + profile.delay));
        }
    }
}
