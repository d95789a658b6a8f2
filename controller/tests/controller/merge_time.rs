//! Upper-level merge-time assignment (Eqs. 7-8).

use controller::{
    assign_merge_time, try_assign_merge_time, Bounds, MergeTimeError, Predecessor, Relation,
    ZoneTiming,
};

fn zone() -> ZoneTiming {
    ZoneTiming {
        control_zone_length_m: 100.0,
        merging_zone_length_m: 30.0,
        standstill_gap_m: 2.0,
        time_headway_s: 1.2,
    }
}

fn pred(merge_time_s: f64, speed: f64, relation: Relation) -> Predecessor {
    Predecessor {
        merge_time_s,
        speed_at_merge_mps: speed,
        relation,
    }
}

#[test]
fn safe_gap_is_standstill_gap_plus_headway_times_speed() {
    assert!((zone().safe_gap_m(10.0) - 14.0).abs() < 1e-12);
    assert_eq!(zone().safe_gap_m(0.0), 2.0);
}

#[test]
fn first_vehicle_gets_its_own_arrival_at_entry_speed() {
    let b = Bounds::paper(20.0);
    let a = assign_merge_time(50.0, 10.0, None, &zone(), &b);
    assert!((a.merge_time_s - 60.0).abs() < 1e-12);
    assert!(!a.capped_by_v_min);
    // Entering faster than the limit: the v_max term takes over.
    let a = assign_merge_time(50.0, 25.0, None, &zone(), &b);
    assert!((a.merge_time_s - 55.0).abs() < 1e-12);
}

#[test]
fn stopped_first_vehicle_gets_its_shortest_physical_travel_time() {
    let b = Bounds::paper(20.0);
    let a = assign_merge_time(50.0, 0.0, None, &zone(), &b);
    // 0.75 T^2 = 100 (v_max is not reached within 100 m at 1.5 m/s^2).
    let expected = 50.0 + (100.0f64 / 0.75).sqrt();
    assert!((a.merge_time_s - expected).abs() < 1e-9);
}

#[test]
fn same_lane_predecessor_imposes_the_speed_dependent_gap() {
    let b = Bounds::paper(20.0);
    // Own arrival 60 s; predecessor merges at 59 s at 8 m/s.
    // delta(v_i) uses the follower's entry speed: 2 + 1.2 * 10 = 14 m.
    let p = pred(59.0, 8.0, Relation::SameLane);
    let a = assign_merge_time(50.0, 10.0, Some(&p), &zone(), &b);
    assert!((a.merge_time_s - (59.0 + 14.0 / 8.0)).abs() < 1e-12);
    assert!(!a.capped_by_v_min);
}

#[test]
fn conflict_lane_predecessor_imposes_the_merging_zone_length() {
    let b = Bounds::paper(20.0);
    let p = pred(59.0, 8.0, Relation::ConflictLane);
    let a = assign_merge_time(50.0, 10.0, Some(&p), &zone(), &b);
    assert!((a.merge_time_s - (59.0 + 30.0 / 8.0)).abs() < 1e-12);
}

#[test]
fn a_distant_predecessor_leaves_the_own_arrival() {
    let b = Bounds::paper(20.0);
    for relation in [Relation::SameLane, Relation::ConflictLane] {
        let p = pred(40.0, 15.0, relation);
        let a = assign_merge_time(50.0, 10.0, Some(&p), &zone(), &b);
        assert!((a.merge_time_s - 60.0).abs() < 1e-12);
        assert!(!a.capped_by_v_min);
    }
}

#[test]
fn v_min_cap_overrides_the_spacing_and_is_flagged() {
    let b = Bounds {
        v_min_mps: 5.0,
        ..Bounds::paper(20.0)
    };
    // Spacing term 70 + 30/2 = 85 s; cap 50 + 100/5 = 70 s; own arrival 60 s.
    let p = pred(70.0, 2.0, Relation::ConflictLane);
    let a = assign_merge_time(50.0, 10.0, Some(&p), &zone(), &b);
    assert!((a.merge_time_s - 70.0).abs() < 1e-12);
    assert!(a.capped_by_v_min);
}

#[test]
fn a_cap_undone_by_the_own_arrival_is_not_flagged() {
    let b = Bounds {
        v_min_mps: 9.0,
        ..Bounds::paper(20.0)
    };
    // Cap 50 + 100/9 = 61.1 s < spacing 59 + 30/10 = 62 s, but the entry
    // speed 1.5 m/s already puts the own arrival at 116.7 s.
    let p = pred(59.0, 10.0, Relation::ConflictLane);
    let a = assign_merge_time(50.0, 1.5, Some(&p), &zone(), &b);
    assert!((a.merge_time_s - (50.0 + 100.0 / 1.5)).abs() < 1e-9);
    assert!(!a.capped_by_v_min);
}

#[test]
fn v_min_zero_means_no_cap() {
    let b = Bounds::paper(20.0);
    let p = pred(70.0, 0.5, Relation::ConflictLane);
    let a = assign_merge_time(50.0, 10.0, Some(&p), &zone(), &b);
    assert!((a.merge_time_s - 130.0).abs() < 1e-9);
    assert!(!a.capped_by_v_min);
}

#[test]
fn predecessor_at_standstill_is_bounded_only_by_the_cap() {
    let p = pred(70.0, 0.0, Relation::SameLane);
    let no_floor = Bounds::paper(20.0);
    assert_eq!(
        try_assign_merge_time(50.0, 10.0, Some(&p), &zone(), &no_floor),
        Err(MergeTimeError::Unbounded)
    );
    let a = assign_merge_time(50.0, 10.0, Some(&p), &zone(), &no_floor);
    assert_eq!(a.merge_time_s, f64::INFINITY);
    // The same holds when L/v0 itself overflows.
    assert_eq!(
        try_assign_merge_time(50.0, 1e-310, None, &zone(), &no_floor),
        Err(MergeTimeError::Unbounded)
    );
    let floor = Bounds {
        v_min_mps: 4.0,
        ..no_floor
    };
    let a = assign_merge_time(50.0, 10.0, Some(&p), &zone(), &floor);
    assert!((a.merge_time_s - 75.0).abs() < 1e-12);
    assert!(a.capped_by_v_min);
}

#[test]
fn invalid_inputs_are_typed_errors_and_nan_through_the_infallible_call() {
    let b = Bounds::paper(20.0);
    let z = zone();
    let bad_zone = ZoneTiming {
        control_zone_length_m: -100.0,
        ..z
    };
    let bad_pred = pred(f64::NAN, 5.0, Relation::SameLane);
    let cases = [
        try_assign_merge_time(f64::NAN, 10.0, None, &z, &b),
        try_assign_merge_time(0.0, -1.0, None, &z, &b),
        try_assign_merge_time(0.0, 10.0, None, &bad_zone, &b),
        try_assign_merge_time(0.0, 10.0, Some(&bad_pred), &z, &b),
        try_assign_merge_time(
            0.0,
            10.0,
            None,
            &z,
            &Bounds {
                u_min_mps2: 1.0,
                ..b
            },
        ),
    ];
    for c in cases {
        assert!(
            matches!(c, Err(MergeTimeError::InvalidInput { .. })),
            "{c:?}"
        );
    }
    assert!(assign_merge_time(f64::NAN, 10.0, None, &z, &b)
        .merge_time_s
        .is_nan());
}

#[test]
fn a_queue_of_vehicles_gets_increasing_merge_times() {
    // Platoon entering 1 s apart at 15 m/s: spacing must push each later.
    let b = Bounds::paper(20.0);
    let z = zone();
    let mut previous: Option<Predecessor> = None;
    let mut last_t = f64::NEG_INFINITY;
    for i in 0..6 {
        let t0 = i as f64;
        let a = assign_merge_time(t0, 15.0, previous.as_ref(), &z, &b);
        assert!(a.merge_time_s > last_t);
        if let Some(p) = previous {
            let gap_s = z.safe_gap_m(15.0) / p.speed_at_merge_mps;
            assert!(a.merge_time_s >= p.merge_time_s + gap_s - 1e-12);
        }
        last_t = a.merge_time_s;
        previous = Some(pred(a.merge_time_s, 15.0, Relation::SameLane));
    }
}

mod invariants {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn assignment_honours_every_term_of_eqs_7_and_8(
            t0 in 0.0..1000.0f64,
            v0 in 0.0..25.0f64,
            v_max in 5.0..30.0f64,
            v_min_frac in prop_oneof![Just(0.0), 0.0..0.8f64],
            lead_s in -20.0..20.0f64,
            pred_speed in 0.1..25.0f64,
            same_lane in any::<bool>(),
        ) {
            let b = Bounds { v_min_mps: v_min_frac * v_max, ..Bounds::paper(v_max) };
            let z = zone();
            let relation = if same_lane { Relation::SameLane } else { Relation::ConflictLane };
            let p = pred(t0 + lead_s, pred_speed, relation);
            let a = try_assign_merge_time(t0, v0, Some(&p), &z, &b).expect("valid and bounded");
            let l = z.control_zone_length_m;
            // Never earlier than the own-arrival terms.
            prop_assert!(a.merge_time_s >= t0 + l / v_max - 1e-9);
            if v0 > 0.0 {
                prop_assert!(a.merge_time_s >= t0 + l / v0 - 1e-9);
            }
            let gap = if same_lane { z.safe_gap_m(v0) } else { z.merging_zone_length_m };
            let spacing = p.merge_time_s + gap / pred_speed;
            if a.capped_by_v_min {
                // Only the v_min cap may cut the spacing; it lands on the cap
                // unless the vehicle's own arrival is later still.
                prop_assert!(b.v_min_mps > 0.0);
                prop_assert!(a.merge_time_s < spacing);
                let cap = t0 + l / b.v_min_mps;
                prop_assert!(a.merge_time_s >= cap - 1e-9);
                if v0 >= b.v_min_mps && v0 > 0.0 {
                    prop_assert!((a.merge_time_s - cap).abs() < 1e-9);
                }
            } else {
                prop_assert!(a.merge_time_s >= spacing - 1e-9);
            }
        }

        #[test]
        fn assignment_never_panics_on_arbitrary_numbers(
            t0 in prop::num::f64::ANY,
            v0 in prop::num::f64::ANY,
            pred_t in prop::num::f64::ANY,
            pred_v in prop::num::f64::ANY,
            length in prop::num::f64::ANY,
        ) {
            let z = ZoneTiming { control_zone_length_m: length, ..zone() };
            let p = pred(pred_t, pred_v, Relation::SameLane);
            let a = assign_merge_time(t0, v0, Some(&p), &z, &Bounds::paper(20.0));
            // Either a usable time or a NaN/inf that plan() will reject.
            prop_assert!(!a.merge_time_s.is_finite() || a.merge_time_s >= t0);
        }
    }
}
