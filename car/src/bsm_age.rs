//! How old a BSM is when the car would act on it, and the gate that keeps
//! old ones (and ones from the future) away from the traffic view and the
//! controller.
//!
//! A BSM's own time is its secMark (milliseconds within the UTC minute),
//! taken in the minute nearest to the car's UTC now
//! ([`j2735::resolve_sec_mark`]); its age is the car's now minus that
//! instant. So a BSM stamped at second 59.9 and received at 0.1 s of the
//! next minute is 200 ms old, not −59.8 s. Ages are only unambiguous within
//! ±30 s: a BSM 40 s old looks 20 s from the future, which is dropped too.
//!
//! The age seen is the sum of the link's latency and the offset between the
//! car's clock and the sender's (`car − sender`). Latency is never
//! negative, so the smallest age seen is an upper bound on that offset, and
//! on a LAN with a few ms latency it is close to the offset itself: a
//! minimum age of −150 ms means the car's clock is at least 150 ms behind
//! the sender's. Pure: the car's UTC now is always an argument.

use hdrhistogram::Histogram;
use j2735::resolve_sec_mark;
use serde::Serialize;

/// Length of the window whose minimum age is reported as the latest clock
/// offset bound (the minimum over the whole run lags a clock that moves).
pub const OFFSET_WINDOW_MS: i64 = 10_000;

/// The age of a BSM stamped `sec_mark_ms` at the car's UTC `car_utc_ms`:
/// positive for the past, negative for a stamp ahead of the car's clock.
/// `None` for an unavailable or reserved secMark.
pub fn bsm_age_ms(sec_mark_ms: u16, car_utc_ms: i64) -> Option<i64> {
    resolve_sec_mark(sec_mark_ms, car_utc_ms).map(|sent_ms| car_utc_ms - sent_ms)
}

/// The bounds a BSM's age must lie in to be acted on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AgeLimits {
    /// Older than this: stale, dropped.
    pub max_age_ms: i64,
    /// Further ahead of the car's clock than this: a clock problem, dropped.
    pub max_future_ms: i64,
}

impl Default for AgeLimits {
    fn default() -> Self {
        AgeLimits {
            max_age_ms: 300,
            max_future_ms: 200,
        }
    }
}

/// What the gate decided about one BSM.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AgeVerdict {
    /// Within the bounds: act on it.
    Fresh {
        /// Its age (negative: slightly ahead of the car's clock).
        age_ms: i64,
    },
    /// Older than `max_age_ms`: dropped.
    Stale {
        /// Its age.
        age_ms: i64,
    },
    /// More than `max_future_ms` ahead of the car's clock: dropped.
    Future {
        /// Its age (negative).
        age_ms: i64,
    },
    /// No usable secMark (unavailable or reserved): its age cannot be
    /// known, dropped.
    Untimed,
}

impl AgeVerdict {
    /// True when the BSM may be acted on.
    pub fn is_fresh(&self) -> bool {
        matches!(self, AgeVerdict::Fresh { .. })
    }
}

/// What the gate counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct AgeCounters {
    /// BSMs let through.
    pub bsm_fresh: u64,
    /// BSMs older than the bound, dropped.
    pub bsm_stale: u64,
    /// BSMs from further in the future than the tolerance, dropped.
    pub bsm_future: u64,
    /// BSMs without a usable secMark, dropped.
    pub bsm_untimed: u64,
}

/// Ages of the BSMs acted on, and the clock offset bound, milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct AgeStats {
    /// BSMs acted on (the percentiles' samples).
    pub count: u64,
    /// Median age of the BSMs acted on.
    pub p50_ms: i64,
    /// 99th percentile.
    pub p99_ms: i64,
    /// Oldest acted on.
    pub max_ms: i64,
    /// Smallest age of any BSM with a usable secMark, dropped ones
    /// included: latency + (car clock − sender clock), so an upper bound on
    /// that offset (none before the first BSM).
    pub min_ms: Option<i64>,
    /// The same over the last complete 10 s window (or the current one
    /// before the first ends): the latest offset bound.
    pub window_min_ms: Option<i64>,
}

/// Measures every BSM's age and lets through only the fresh ones.
#[derive(Debug, Clone)]
pub struct AgeGate {
    limits: AgeLimits,
    /// Ages of fresh BSMs plus `max_future_ms`, so none is negative.
    ages: Histogram<u64>,
    counters: AgeCounters,
    min_ms: Option<i64>,
    window_start_ms: Option<i64>,
    window_min_ms: Option<i64>,
    last_window_min_ms: Option<i64>,
}

impl AgeGate {
    /// A gate with nothing seen yet. Limits below zero count as zero.
    pub fn new(limits: AgeLimits) -> AgeGate {
        let limits = AgeLimits {
            max_age_ms: limits.max_age_ms.max(0),
            max_future_ms: limits.max_future_ms.max(0),
        };
        let high = (limits.max_age_ms + limits.max_future_ms).max(2) as u64;
        // 1 ms resolution up to the bound: three significant digits.
        let ages = Histogram::new_with_bounds(1, high, 3)
            .or_else(|_| Histogram::new(3))
            .expect("a histogram with 3 significant digits is always valid");
        AgeGate {
            limits,
            ages,
            counters: AgeCounters::default(),
            min_ms: None,
            window_start_ms: None,
            window_min_ms: None,
            last_window_min_ms: None,
        }
    }

    /// The limits in use.
    pub fn limits(&self) -> AgeLimits {
        self.limits
    }

    /// Judges a BSM stamped `sec_mark_ms`, received at the car's UTC
    /// `car_utc_ms`, and counts it.
    pub fn check(&mut self, sec_mark_ms: Option<u16>, car_utc_ms: i64) -> AgeVerdict {
        let Some(age_ms) = sec_mark_ms.and_then(|m| bsm_age_ms(m, car_utc_ms)) else {
            self.counters.bsm_untimed += 1;
            return AgeVerdict::Untimed;
        };
        self.note_min(age_ms, car_utc_ms);
        if age_ms > self.limits.max_age_ms {
            self.counters.bsm_stale += 1;
            AgeVerdict::Stale { age_ms }
        } else if age_ms < -self.limits.max_future_ms {
            self.counters.bsm_future += 1;
            AgeVerdict::Future { age_ms }
        } else {
            self.counters.bsm_fresh += 1;
            // In range by construction; a failed record only loses a sample.
            let _ = self
                .ages
                .record((age_ms + self.limits.max_future_ms) as u64);
            AgeVerdict::Fresh { age_ms }
        }
    }

    fn note_min(&mut self, age_ms: i64, car_utc_ms: i64) {
        self.min_ms = Some(self.min_ms.map_or(age_ms, |m| m.min(age_ms)));
        let start = *self.window_start_ms.get_or_insert(car_utc_ms);
        if car_utc_ms - start >= OFFSET_WINDOW_MS || car_utc_ms < start {
            self.last_window_min_ms = self.window_min_ms;
            self.window_start_ms = Some(car_utc_ms);
            self.window_min_ms = None;
        }
        self.window_min_ms = Some(self.window_min_ms.map_or(age_ms, |m| m.min(age_ms)));
    }

    /// The counters so far.
    pub fn counters(&self) -> AgeCounters {
        self.counters
    }

    /// The age percentiles and offset bounds so far.
    pub fn stats(&self) -> AgeStats {
        let shift = self.limits.max_future_ms;
        let at = |q: f64| self.ages.value_at_quantile(q) as i64 - shift;
        let count = self.ages.len();
        AgeStats {
            count,
            p50_ms: if count == 0 { 0 } else { at(0.5) },
            p99_ms: if count == 0 { 0 } else { at(0.99) },
            max_ms: if count == 0 {
                0
            } else {
                self.ages.max() as i64 - shift
            },
            min_ms: self.min_ms,
            window_min_ms: self.last_window_min_ms.or(self.window_min_ms),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use j2735::sec_mark_of;

    /// 2024-01-01 00:00:00 UTC.
    const MINUTE_MS: i64 = 1_704_067_200_000;

    #[test]
    fn a_bsm_just_before_the_minute_is_old_not_from_the_future() {
        // Stamped at second 59.9, received at 0.1 s of the next minute.
        let sent = MINUTE_MS - 100;
        let now = MINUTE_MS + 100;
        assert_eq!(sec_mark_of(sent), 59_900);
        assert_eq!(bsm_age_ms(59_900, now), Some(200));
        // And the other way round: a stamp just after the minute seen just
        // before it is slightly from the future.
        assert_eq!(bsm_age_ms(100, MINUTE_MS - 100), Some(-200));
        assert_eq!(bsm_age_ms(65_535, now), None);
        assert_eq!(bsm_age_ms(61_000, now), None);
    }

    #[test]
    fn fresh_stale_future_and_untimed_are_told_apart_and_counted() {
        let mut gate = AgeGate::new(AgeLimits::default());
        let now = MINUTE_MS + 100;
        let mark = |ms: i64| Some(sec_mark_of(ms));
        assert_eq!(
            gate.check(mark(MINUTE_MS - 100), now),
            AgeVerdict::Fresh { age_ms: 200 }
        );
        assert_eq!(
            gate.check(mark(now - 300), now),
            AgeVerdict::Fresh { age_ms: 300 }
        );
        assert_eq!(
            gate.check(mark(now - 301), now),
            AgeVerdict::Stale { age_ms: 301 }
        );
        assert_eq!(
            gate.check(mark(now + 200), now),
            AgeVerdict::Fresh { age_ms: -200 }
        );
        assert_eq!(
            gate.check(mark(now + 1000), now),
            AgeVerdict::Future { age_ms: -1000 }
        );
        assert_eq!(gate.check(None, now), AgeVerdict::Untimed);
        assert_eq!(
            gate.counters(),
            AgeCounters {
                bsm_fresh: 3,
                bsm_stale: 1,
                bsm_future: 1,
                bsm_untimed: 1,
            }
        );
        let s = gate.stats();
        assert_eq!(s.count, 3);
        assert_eq!(s.max_ms, 300);
        assert_eq!(s.p50_ms, 200);
        // The dropped future BSM counts for the clock offset bound.
        assert_eq!(s.min_ms, Some(-1000));
    }

    #[test]
    fn percentiles_follow_the_ages_and_the_window_minimum_follows_the_clock() {
        let mut gate = AgeGate::new(AgeLimits::default());
        // 25 s of BSMs at 10 Hz, 5 to 24 ms old, the sender's clock 1 s
        // ahead of the car's (a future BSM) in the first second only.
        for k in 0..250 {
            let now = MINUTE_MS + k * 100;
            let age = 5 + k % 20;
            assert!(gate.check(Some(sec_mark_of(now - age)), now).is_fresh());
            if k < 10 {
                gate.check(Some(sec_mark_of(now + 1000)), now);
            }
        }
        let s = gate.stats();
        assert_eq!(s.count, 250);
        assert!((13..=15).contains(&s.p50_ms), "{s:?}");
        assert_eq!(s.p99_ms, 24);
        assert_eq!(s.max_ms, 24);
        assert_eq!(s.min_ms, Some(-1000));
        assert_eq!(
            s.window_min_ms,
            Some(5),
            "the last complete window (10-20 s) saw no future BSM"
        );
    }

    #[test]
    fn nothing_seen_gives_zeros_and_no_bound() {
        let s = AgeGate::new(AgeLimits::default()).stats();
        assert_eq!(s, AgeStats::default());
    }
}
