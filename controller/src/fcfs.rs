//! A zone's coordinator: the first-come-first-served queue of vehicles by
//! control-zone entry (paper: the coordinator makes no decisions, it only
//! keeps the queue and hands each entrant its predecessor's data, from which
//! the entrant takes its merge time by Eqs. 7-8).
//!
//! One queue serves every simulator and the car: the built-in corridor and
//! SUMO's zones keep one per zone; the head unit's queue is the leader it
//! hears, which it can put in with [`FcfsQueue::push`] before assigning.

use crate::bounds::Bounds;
use crate::merge_time::{
    assign_merge_time, MergeTimeAssignment, Predecessor, Relation, ZoneTiming,
};

/// The last vehicle queued, which the next entrant plans behind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QueueEntry {
    /// Order of entry, from 0.
    pub seq: u64,
    /// Approach (lane group) it entered on: the same approach as an entrant
    /// means the same lane (Eq. 7), another one the conflict lane (Eq. 8).
    pub approach: usize,
    /// Its merge time, s.
    pub merge_time_s: f64,
    /// Its speed at the merge, m/s.
    pub speed_at_merge_mps: f64,
}

/// One zone's first-come-first-served queue.
#[derive(Debug, Clone, Default)]
pub struct FcfsQueue {
    next_seq: u64,
    last: Option<QueueEntry>,
}

impl FcfsQueue {
    /// The last vehicle queued.
    pub fn last(&self) -> Option<QueueEntry> {
        self.last
    }

    /// The predecessor record for an entrant on `approach`.
    pub fn predecessor(&self, approach: usize) -> Option<Predecessor> {
        self.last.map(|e| Predecessor {
            merge_time_s: e.merge_time_s,
            speed_at_merge_mps: e.speed_at_merge_mps,
            relation: if e.approach == approach {
                Relation::SameLane
            } else {
                Relation::ConflictLane
            },
        })
    }

    /// Eqs. 7-8 for an entrant at `t0_s` with speed `v0_mps` (held inside
    /// `[0, v_max]`).
    pub fn assign(
        &self,
        approach: usize,
        t0_s: f64,
        v0_mps: f64,
        timing: &ZoneTiming,
        bounds: &Bounds,
    ) -> MergeTimeAssignment {
        let pred = self.predecessor(approach);
        let v0 = v0_mps.clamp(0.0, bounds.v_max_mps);
        assign_merge_time(t0_s, v0, pred.as_ref(), timing, bounds)
    }

    /// Queues an entrant; returns its sequence number.
    pub fn push(&mut self, approach: usize, merge_time_s: f64, speed_at_merge_mps: f64) -> u64 {
        let seq = self.next_seq;
        self.next_seq += 1;
        self.last = Some(QueueEntry {
            seq,
            approach,
            merge_time_s,
            speed_at_merge_mps,
        });
        seq
    }

    /// Replaces the merge data of queued vehicle `seq` if it is still the
    /// last one (a replan, or a human's actual merge).
    pub fn update(&mut self, seq: u64, merge_time_s: f64, speed_at_merge_mps: f64) {
        if let Some(e) = self.last.as_mut().filter(|e| e.seq == seq) {
            e.merge_time_s = merge_time_s;
            e.speed_at_merge_mps = speed_at_merge_mps;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relation_follows_the_approach_and_spacing_grows_with_it() {
        let timing = ZoneTiming {
            control_zone_length_m: 100.0,
            merging_zone_length_m: 30.0,
            standstill_gap_m: 6.3,
            time_headway_s: 1.2,
        };
        let bounds = Bounds {
            v_min_mps: 1.0,
            v_max_mps: 17.88,
            u_min_mps2: -3.0,
            u_max_mps2: 1.5,
        };
        let mut q = FcfsQueue::default();
        let first = q.assign(0, 10.0, 17.88, &timing, &bounds);
        assert!((first.merge_time_s - (10.0 + 100.0 / 17.88)).abs() < 1e-9);
        q.push(0, first.merge_time_s, 17.88);
        assert_eq!(q.predecessor(0).unwrap().relation, Relation::SameLane);
        assert_eq!(q.predecessor(1).unwrap().relation, Relation::ConflictLane);
        // An entrant right behind: same lane waits delta/v, conflict lane S/v.
        let same = q.assign(0, 10.5, 17.88, &timing, &bounds).merge_time_s;
        let conflict = q.assign(1, 10.5, 17.88, &timing, &bounds).merge_time_s;
        let t1 = first.merge_time_s;
        assert!((same - (t1 + (6.3 + 1.2 * 17.88) / 17.88)).abs() < 1e-9);
        assert!((conflict - (t1 + 30.0 / 17.88)).abs() < 1e-9);
        // Updating an older entry does nothing; the last one changes.
        let s2 = q.push(1, conflict, 17.0);
        q.update(0, 999.0, 1.0);
        assert_eq!(q.last.unwrap().merge_time_s, conflict);
        q.update(s2, conflict + 1.0, 16.0);
        assert_eq!(q.last.unwrap().speed_at_merge_mps, 16.0);
    }
}
