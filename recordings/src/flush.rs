//! When a writer pushes its buffer to the file, so that a process killed
//! with SIGKILL leaves a readable file missing at most the last 100 ms.
//!
//! What a `write` hands the kernel survives SIGKILL (it is in the page
//! cache); what waits in the writer's buffer does not. So the bound is on
//! the age of the oldest buffered record, not on the time between flushes:
//! flushing "every 100 ms" lets a record that arrived just after a flush
//! wait 100 ms plus the gap to the next write (105 ms at 200 frames/s).

/// How often a writer flushes. Either way each record is written whole to
/// the buffer before any flush, so a killed process leaves whole records
/// plus at most one cut-off record, which the readers report as truncation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlushPolicy {
    /// Flush after every record: nothing is lost, one `write` call per record
    /// (cheap at BSM rates of 10 to a few hundred per second).
    EveryWrite,
    /// Flush when the oldest buffered record is this old, checked at each
    /// write and [`tick`](crate::PcapngWriter::tick). The shell must tick by
    /// the writer's [`flush_due_us`](crate::PcapngWriter::flush_due_us)
    /// when records may pause, else the last records can wait longer.
    Interval {
        /// Longest time a record may wait in the buffer, microseconds.
        max_us: i64,
    },
}

impl FlushPolicy {
    /// The bound the project promises, at most 100 ms lost on SIGKILL: a
    /// record waits at most 50 ms in the buffer, which leaves the other
    /// 50 ms for the shell to be scheduled late on a loaded machine.
    pub const HUNDRED_MS: FlushPolicy = FlushPolicy::Interval { max_us: 50_000 };
}

/// A policy and the time of the oldest record not yet flushed.
#[derive(Debug, Clone)]
pub(crate) struct FlushClock {
    policy: FlushPolicy,
    oldest_unflushed_us: Option<i64>,
}

impl FlushClock {
    pub(crate) fn new(policy: FlushPolicy) -> FlushClock {
        FlushClock {
            policy,
            oldest_unflushed_us: None,
        }
    }

    /// Notes a record put in the buffer at `now_us`.
    pub(crate) fn buffered(&mut self, now_us: i64) {
        self.oldest_unflushed_us.get_or_insert(now_us);
    }

    /// When the buffer must be flushed: `None` while it is empty.
    pub(crate) fn due_at(&self) -> Option<i64> {
        let oldest = self.oldest_unflushed_us?;
        Some(match self.policy {
            FlushPolicy::EveryWrite => oldest,
            FlushPolicy::Interval { max_us } => oldest.saturating_add(max_us),
        })
    }

    /// Whether to flush now; remembers the flush when it says yes.
    pub(crate) fn due(&mut self, now_us: i64) -> bool {
        let due = self.due_at().is_some_and(|at| now_us >= at);
        if due {
            self.oldest_unflushed_us = None;
        }
        due
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interval_bounds_the_age_of_the_oldest_buffered_record() {
        let mut clock = FlushClock::new(FlushPolicy::Interval { max_us: 100_000 });
        assert!(!clock.due(0), "nothing buffered");
        clock.buffered(10_000);
        assert_eq!(clock.due_at(), Some(110_000));
        clock.buffered(60_000);
        assert!(!clock.due(109_999));
        // Due by the first record's age, not by the time since the last flush.
        assert!(clock.due(110_000));
        assert_eq!(clock.due_at(), None);
        clock.buffered(115_000);
        assert!(!clock.due(200_000));
        assert!(clock.due(215_000));
    }

    #[test]
    fn every_write_always_flushes() {
        let mut clock = FlushClock::new(FlushPolicy::EveryWrite);
        clock.buffered(0);
        assert!(clock.due(0));
        clock.buffered(5);
        assert!(clock.due(5));
    }
}
