//! The car's UTC now: the GPS receiver's time when it gives one, otherwise
//! the system clock. Pure: the shell passes the system clock's reading in
//! and every GPS time with the system time it arrived at.
//!
//! A receiver's sentence arrives after the instant it names (a 4800 baud
//! port takes tens of ms per sentence, and the first sentence of an epoch
//! comes out later than the epoch), so `GPS time − arrival time` is the
//! offset between the GPS and the system clock minus that delay. The
//! largest over the last few seconds is the least delayed and is used.

use serde::Serialize;
use std::collections::VecDeque;

/// GPS times older than this (system clock) are no longer used: the car
/// falls back to its system clock when the receiver falls silent.
pub const GPS_TIME_VALID_MS: i64 = 5_000;

/// At most this many GPS times are kept (a 10 Hz receiver with three
/// timed sentences an epoch gives 150 in 5 s).
const MAX_SAMPLES: usize = 256;

/// Where the car's UTC came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ClockSource {
    /// The GPS receiver's time (NMEA RMC/ZDA date and time, gpsd TPV).
    Gps,
    /// The system clock.
    System,
}

/// The car's UTC clock.
#[derive(Debug, Clone, Default)]
pub struct CarClock {
    /// (system ms at arrival, GPS ms − system ms).
    samples: VecDeque<(i64, i64)>,
}

impl CarClock {
    /// A clock that has heard no GPS time yet (it reads the system clock).
    pub fn new() -> CarClock {
        CarClock::default()
    }

    /// A GPS time `gps_unix_ms` that arrived at the system time `system_ms`.
    pub fn on_gps_time(&mut self, gps_unix_ms: i64, system_ms: i64) {
        self.forget_before(system_ms - GPS_TIME_VALID_MS);
        if self.samples.len() >= MAX_SAMPLES {
            self.samples.pop_front();
        }
        self.samples.push_back((system_ms, gps_unix_ms - system_ms));
    }

    fn forget_before(&mut self, system_ms: i64) {
        while self.samples.front().is_some_and(|&(at, _)| at < system_ms) {
            self.samples.pop_front();
        }
    }

    /// GPS time minus system time now in use, if a GPS time is recent.
    pub fn gps_offset_ms(&self, system_ms: i64) -> Option<i64> {
        self.samples
            .iter()
            .filter(|&&(at, _)| (system_ms - GPS_TIME_VALID_MS..=system_ms).contains(&at))
            .map(|&(_, offset)| offset)
            .max()
    }

    /// Where [`CarClock::utc_ms`] takes its time from at `system_ms`.
    pub fn source(&self, system_ms: i64) -> ClockSource {
        match self.gps_offset_ms(system_ms) {
            Some(_) => ClockSource::Gps,
            None => ClockSource::System,
        }
    }

    /// The car's UTC now, ms since the Unix epoch, when the system clock
    /// reads `system_ms`.
    pub fn utc_ms(&self, system_ms: i64) -> i64 {
        system_ms + self.gps_offset_ms(system_ms).unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_gps_time_the_system_clock_is_the_car_clock() {
        let c = CarClock::new();
        assert_eq!(c.utc_ms(1_000), 1_000);
        assert_eq!(c.source(1_000), ClockSource::System);
    }

    #[test]
    fn gps_time_corrects_a_wrong_system_clock_with_the_least_delayed_sentence() {
        let mut c = CarClock::new();
        // The system clock is 2 s behind GPS; sentences arrive 30-80 ms
        // after the instant they name.
        let gps0 = 1_704_067_200_000;
        for (k, delay) in [80, 30, 55, 60].into_iter().enumerate() {
            let gps = gps0 + k as i64 * 100;
            c.on_gps_time(gps, gps - 2_000 + delay);
        }
        let system_now = gps0 - 2_000 + 500;
        assert_eq!(c.source(system_now), ClockSource::Gps);
        assert_eq!(c.utc_ms(system_now), gps0 + 500 - 30);
        // The receiver falls silent: back to the system clock.
        let later = system_now + GPS_TIME_VALID_MS + 1_000;
        assert_eq!(c.utc_ms(later), later);
        assert_eq!(c.source(later), ClockSource::System);
    }
}
