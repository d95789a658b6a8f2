//! Upper and lower level together: assigned merge times can be flown.

use controller::{
    assign_merge_time, plan, Bounds, EntryState, Predecessor, Relation, Terminal, ZoneTiming,
};
use proptest::prelude::*;

const ZONE: ZoneTiming = ZoneTiming {
    control_zone_length_m: 100.0,
    merging_zone_length_m: 30.0,
    standstill_gap_m: 2.0,
    time_headway_s: 1.2,
};

proptest! {
    /// With the paper's bounds a vehicle below 24 m/s can stop within the
    /// 100 m zone, so with `v_min = 0` every merge time the upper level
    /// assigns (never earlier than cruising at `v0`) admits a profile.
    #[test]
    fn every_assigned_merge_time_in_a_queue_is_plannable(
        entries in prop::collection::vec((0.5..4.0f64, 0.0..24.0f64, any::<bool>()), 1..12),
    ) {
        let bounds = Bounds::paper(24.0);
        let mut t0 = 0.0;
        let mut previous: Option<Predecessor> = None;
        for (headway_s, v0, same_lane) in entries {
            t0 += headway_s;
            let a = assign_merge_time(t0, v0, previous.as_ref(), &ZONE, &bounds);
            let entry = EntryState { t0_s: t0, p0_m: 0.0, v0_mps: v0 };
            let profile = plan(&entry, a.merge_time_s, 100.0, &bounds, Terminal::FreeSpeed);
            prop_assert!(profile.is_ok(), "t0 {} v0 {} t_m {}: {:?}", t0, v0, a.merge_time_s, profile);
            let profile = profile.expect("checked");
            if let Some(p) = previous {
                prop_assert!(a.merge_time_s > p.merge_time_s);
            }
            let relation = if same_lane { Relation::SameLane } else { Relation::ConflictLane };
            previous = Some(Predecessor {
                merge_time_s: profile.merge_time_s(),
                speed_at_merge_mps: profile.speed_at_merge_mps(),
                relation,
            });
            // A vehicle that waits at the merging zone would make the next
            // assignment unbounded (v_min = 0): stop the queue there.
            if profile.speed_at_merge_mps() <= 0.0 {
                break;
            }
        }
    }
}
