//! The feasible merge-time window and the earliest feasible merge time.

use controller::{
    earliest_feasible_merge_time, earliest_feasible_merge_time_for, feasible_merge_window, plan,
    ArcCase, Bounds, EntryState, Terminal,
};

fn entry(t0: f64, v0: f64) -> EntryState {
    EntryState {
        t0_s: t0,
        p0_m: 200.0,
        v0_mps: v0,
    }
}

fn feasible(e: &EntryState, t_m: f64, p_z: f64, b: &Bounds) -> bool {
    plan(e, t_m, p_z, b, Terminal::FreeSpeed).is_ok()
}

#[test]
fn earliest_merge_is_full_throttle_then_cruise_and_no_earlier_works() {
    let b = Bounds::paper(20.0);
    let e = entry(100.0, 10.0);
    let p_z = 400.0;
    // not_before earlier than entry: the horizon counts from entry.
    let t = earliest_feasible_merge_time(&e, p_z, &b, 0.0, 60.0).expect("reachable");
    // 10 -> 20 m/s takes 6.67 s over 100 m; the other 100 m at 20 m/s take 5 s.
    let expected = 100.0 + 10.0 / 1.5 + 5.0;
    assert!((t - expected).abs() < 1e-9, "{t} vs {expected}");
    let profile = plan(&e, t, p_z, &b, Terminal::FreeSpeed).expect("earliest is feasible");
    assert_eq!(profile.arc_case(), ArcCase::ControlAndSpeed);
    assert!(!feasible(&e, t - 1e-3, p_z, &b));
}

#[test]
fn earliest_merge_on_a_short_zone_is_pure_full_throttle() {
    let b = Bounds::paper(30.0);
    let e = entry(0.0, 5.0);
    let t = earliest_feasible_merge_time(&e, 250.0, &b, 0.0, 60.0).expect("reachable");
    // 5 T + 0.75 T^2 = 50.
    assert!((5.0 * t + 0.75 * t * t - 50.0).abs() < 1e-9);
    let profile = plan(&e, t, 250.0, &b, Terminal::FreeSpeed).expect("feasible");
    assert_eq!(profile.arc_case(), ArcCase::ControlBound);
    assert!(!feasible(&e, t - 1e-3, 250.0, &b));
}

#[test]
fn not_before_inside_the_window_is_returned_as_is() {
    let b = Bounds::paper(20.0);
    let e = entry(100.0, 10.0);
    let t = earliest_feasible_merge_time(&e, 400.0, &b, 125.0, 10.0).expect("inside");
    assert_eq!(t, 125.0);
}

#[test]
fn nothing_is_returned_beyond_the_horizon_or_the_window() {
    let b = Bounds::paper(20.0);
    let e = entry(100.0, 10.0);
    // The window opens at 111.67 s: a 5 s horizon from 100 s misses it.
    assert_eq!(
        earliest_feasible_merge_time(&e, 400.0, &b, 100.0, 5.0),
        None
    );
    // A fast vehicle close to the merging zone cannot wait 30 s.
    let fast = entry(0.0, 20.0);
    let w = feasible_merge_window(&fast, 220.0, &b).expect("valid");
    assert!(w.latest_s.is_finite());
    assert_eq!(
        earliest_feasible_merge_time(&fast, 220.0, &b, 30.0, 60.0),
        None
    );
    assert_eq!(
        earliest_feasible_merge_time(&e, 400.0, &b, f64::NAN, 5.0),
        None
    );
    assert_eq!(
        earliest_feasible_merge_time(&entry(0.0, 25.0), 400.0, &b, 0.0, 5.0),
        None,
        "entry speed above v_max is invalid input"
    );
}

#[test]
fn window_ends_are_feasible_and_just_outside_is_not() {
    let floor = Bounds {
        v_min_mps: 5.0,
        ..Bounds::paper(20.0)
    };
    let e = entry(50.0, 12.0);
    let p_z = 300.0;
    let w = feasible_merge_window(&e, p_z, &floor).expect("valid");
    assert!(w.earliest_s < w.latest_s);
    assert!(feasible(&e, w.earliest_s + 1e-9, p_z, &floor));
    assert!(feasible(&e, w.latest_s - 1e-9, p_z, &floor));
    assert!(!feasible(&e, w.earliest_s - 1e-3, p_z, &floor));
    assert!(!feasible(&e, w.latest_s + 1e-3, p_z, &floor));
    let late = plan(&e, w.latest_s - 1e-6, p_z, &floor, Terminal::FreeSpeed).expect("feasible");
    assert_eq!(late.arc_case(), ArcCase::ControlAndSpeed);
}

#[test]
fn with_v_min_zero_a_vehicle_that_can_stop_may_merge_arbitrarily_late() {
    let b = Bounds::paper(20.0);
    let e = entry(0.0, 10.0);
    let w = feasible_merge_window(&e, 300.0, &b).expect("valid");
    assert_eq!(w.latest_s, f64::INFINITY);
    let profile = plan(&e, 500.0, 300.0, &b, Terminal::FreeSpeed).expect("wait at the zone");
    assert_eq!(profile.arc_case(), ArcCase::SpeedBound);
    assert!(profile.speed_at_merge_mps().abs() < 1e-9);
}

#[test]
fn a_stopped_vehicle_at_the_merging_zone_gets_a_merge_just_after_entry() {
    let b = Bounds::paper(20.0);
    let e = entry(7.0, 0.0);
    let t = earliest_feasible_merge_time(&e, 200.0, &b, 0.0, 10.0).expect("feasible");
    assert!(t > 7.0 && t < 7.0 + 1e-3);
    assert!(feasible(&e, t, 200.0, &b));
}

#[test]
fn fixed_speed_earliest_merge_is_found_by_scan_and_bisection() {
    // Into a speed-reduction zone: 17.9 m/s down to 8.3 m/s over 100 m.
    let b = Bounds::paper(17.9);
    let e = entry(0.0, 17.9);
    let terminal = Terminal::FixedSpeed { v_f_mps: 8.3 };
    // Cruising time at v0 (Eq. 7's own-arrival term) is too early here.
    assert!(plan(&e, 100.0 / 17.9, 300.0, &b, terminal).is_err());
    let t = earliest_feasible_merge_time_for(&e, 300.0, &b, terminal, 0.0, 30.0)
        .expect("slowing down later works");
    let profile = plan(&e, t, 300.0, &b, terminal).expect("returned time is feasible");
    assert!((profile.speed_at_merge_mps() - 8.3).abs() < 1e-9);
    assert!(plan(&e, t - 1e-6, 300.0, &b, terminal).is_err());
    // What binds at the earliest time is v_max at entry: any earlier and the
    // cubic starts with u(0) > 0, i.e. above 17.9 m/s; here
    // T = 6 D / (4 v0 + 2 v_f).
    assert!(profile.state_at(0.0).u_mps2.abs() < 1e-3);
    assert!((t - 600.0 / (4.0 * 17.9 + 2.0 * 8.3)).abs() < 1e-3);
    // Free speed delegates to the closed-form search.
    assert_eq!(
        earliest_feasible_merge_time_for(&e, 300.0, &b, Terminal::FreeSpeed, 0.0, 30.0),
        earliest_feasible_merge_time(&e, 300.0, &b, 0.0, 30.0)
    );
}
