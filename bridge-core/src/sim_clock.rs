//! Simulation time ↔ UTC through the run's epoch: simulation time 0 is the
//! epoch (field mode: the start of the run; virtual clock: a fixed instant
//! from the config), so a BSM's secMark comes from its step's time and the
//! car rebuilds absolute merge times from secMark alone.

/// The UTC instant of simulation time 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SimClock {
    epoch_unix_ms: i64,
}

impl SimClock {
    /// Simulation time 0 at `epoch_unix_ms` (milliseconds since the Unix epoch, UTC).
    pub fn new(epoch_unix_ms: i64) -> SimClock {
        SimClock { epoch_unix_ms }
    }

    /// The epoch, ms since the Unix epoch.
    pub fn epoch_unix_ms(&self) -> i64 {
        self.epoch_unix_ms
    }

    /// UTC of a simulation time, ms since the Unix epoch (to the nearest ms).
    pub fn unix_ms_of(&self, sim_time_s: f64) -> i64 {
        self.epoch_unix_ms + (sim_time_s * 1000.0).round() as i64
    }

    /// Simulation time of a UTC instant.
    pub fn sim_time_of(&self, unix_ms: i64) -> f64 {
        (unix_ms - self.epoch_unix_ms) as f64 / 1000.0
    }

    /// The secMark of a simulation time.
    pub fn sec_mark_of(&self, sim_time_s: f64) -> u16 {
        j2735::sec_mark_of(self.unix_ms_of(sim_time_s))
    }

    /// The simulation time a received secMark names, taken in the minute
    /// nearest to `now_sim_s`; `None` when the secMark is unavailable.
    pub fn resolve(&self, sec_mark_ms: u16, now_sim_s: f64) -> Option<f64> {
        j2735::resolve_sec_mark(sec_mark_ms, self.unix_ms_of(now_sim_s))
            .map(|unix_ms| self.sim_time_of(unix_ms))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sec_mark_round_trips_across_a_minute_boundary() {
        // Epoch 59.95 s into a minute: time 0.1 s is 0.05 s into the next.
        let clock = SimClock::new(1_700_000_000_000 - 1_700_000_000_000 % 60_000 + 59_950);
        assert_eq!(clock.sec_mark_of(0.0), 59_950);
        assert_eq!(clock.sec_mark_of(0.1), 50);
        let back = clock.resolve(50, 0.3).unwrap();
        assert!((back - 0.1).abs() < 1e-9);
        assert_eq!(clock.resolve(65_535, 0.0), None);
    }
}
