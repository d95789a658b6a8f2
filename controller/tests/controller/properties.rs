//! Randomised properties over entry states and merge times.

use controller::{
    earliest_feasible_merge_time, earliest_feasible_merge_time_for, feasible_merge_window, plan,
    Bounds, EntryState, Profile, Terminal,
};
use proptest::prelude::*;

const GRID: usize = 2000;
const BOUND_TOL: f64 = 1e-6;

/// How the entry speed sits against the bounds: anywhere, or exactly on one.
#[derive(Debug, Clone, Copy)]
enum Pin {
    Free,
    AtVMax,
    AtVMin,
    Stopped,
}

/// Bounds with a speed limit at or above the entry speed and an optional
/// floor below it; a quarter of the cases put `v0` exactly on a bound.
fn scenario() -> impl Strategy<Value = (EntryState, f64, Bounds)> {
    (
        0.0..25.0f64,
        20.0..300.0f64,
        0.0..1000.0f64,
        -500.0..2000.0f64,
        0.0..10.0f64,
        prop_oneof![Just(0.0), 0.0..1.0f64],
        0.5..3.0f64,
        -6.0..-1.0f64,
        prop_oneof![
            5 => Just(Pin::Free),
            1 => Just(Pin::AtVMax),
            1 => Just(Pin::AtVMin),
            1 => Just(Pin::Stopped),
        ],
    )
        .prop_map(|(v0, d, t0, p0, extra_v, floor_frac, u_max, u_min, pin)| {
            let (v0, v_min, v_max) = match pin {
                Pin::Free => (v0, floor_frac * v0, (v0 + extra_v).max(1.0)),
                Pin::AtVMax => (v0.max(1.0), floor_frac * v0, v0.max(1.0)),
                Pin::AtVMin => (v0, v0, v0 + extra_v.max(1.0)),
                Pin::Stopped => (0.0, 0.0, extra_v.max(1.0)),
            };
            let bounds = Bounds {
                v_min_mps: v_min,
                v_max_mps: v_max,
                u_min_mps2: u_min,
                u_max_mps2: u_max,
            };
            let entry = EntryState {
                t0_s: t0,
                p0_m: p0,
                v0_mps: v0,
            };
            (entry, d, bounds)
        })
}

/// Samples the profile on a fine grid and checks bounds and continuity.
fn assert_within_bounds(profile: &Profile, bounds: &Bounds) -> Result<(), TestCaseError> {
    let t0 = profile.entry().t0_s;
    let t = profile.merge_time_s() - t0;
    let mut previous = profile.state_at(t0);
    for k in 0..=GRID {
        let st = profile.state_at(t0 + t * k as f64 / GRID as f64);
        prop_assert!(
            st.v_mps >= bounds.v_min_mps - BOUND_TOL,
            "v {} < v_min",
            st.v_mps
        );
        prop_assert!(
            st.v_mps <= bounds.v_max_mps + BOUND_TOL,
            "v {} > v_max",
            st.v_mps
        );
        prop_assert!(
            st.u_mps2 >= bounds.u_min_mps2 - BOUND_TOL,
            "u {} < u_min",
            st.u_mps2
        );
        prop_assert!(
            st.u_mps2 <= bounds.u_max_mps2 + BOUND_TOL,
            "u {} > u_max",
            st.u_mps2
        );
        // Position never goes backwards and moves by at most v_max * dt.
        let dp = st.p_m - previous.p_m;
        prop_assert!(dp >= -1e-9);
        prop_assert!(dp <= bounds.v_max_mps * t / GRID as f64 + 1e-6);
        previous = st;
    }
    Ok(())
}

fn assert_boundary_conditions(
    profile: &Profile,
    entry: &EntryState,
    p_z: f64,
) -> Result<(), TestCaseError> {
    let start = profile.state_at(entry.t0_s);
    prop_assert_eq!(start.p_m, entry.p0_m);
    prop_assert_eq!(start.v_mps, entry.v0_mps);
    let last = profile.pieces().last().expect("at least one piece");
    let (x_end, _, _) = last.at(last.duration_s);
    let d = p_z - entry.p0_m;
    prop_assert!(
        (x_end - d).abs() <= 1e-9 * d.max(1.0),
        "x_end {} vs D {}",
        x_end,
        d
    );
    Ok(())
}

// 256 cases each by default; set PROPTEST_CASES for a longer soak.
proptest! {
    #[test]
    fn any_planned_profile_respects_bounds_and_boundary_conditions(
        (entry, d, bounds) in scenario(),
        duration in 0.5..60.0f64,
    ) {
        let p_z = entry.p0_m + d;
        if let Ok(profile) = plan(&entry, entry.t0_s + duration, p_z, &bounds, Terminal::FreeSpeed) {
            assert_within_bounds(&profile, &bounds)?;
            assert_boundary_conditions(&profile, &entry, p_z)?;
            let last = profile.pieces().last().expect("pieces");
            prop_assert!(last.at(last.duration_s).2.abs() < 1e-9, "u(t_m) != 0");
        }
    }

    #[test]
    fn every_merge_time_inside_the_window_is_planned(
        (entry, d, bounds) in scenario(),
        frac in 0.0..=1.0f64,
        beyond in 0.0..120.0f64,
    ) {
        let p_z = entry.p0_m + d;
        let w = feasible_merge_window(&entry, p_z, &bounds).expect("valid input");
        let latest = if w.latest_s.is_finite() { w.latest_s } else { w.earliest_s + beyond };
        let t_m = w.earliest_s + frac * (latest - w.earliest_s);
        let result = plan(&entry, t_m, p_z, &bounds, Terminal::FreeSpeed);
        prop_assert!(result.is_ok(), "t_m {} in [{}, {}]: {:?}", t_m, w.earliest_s, w.latest_s, result);
        let profile = result.expect("checked");
        assert_within_bounds(&profile, &bounds)?;
        assert_boundary_conditions(&profile, &entry, p_z)?;
    }

    #[test]
    fn the_window_ends_themselves_are_planned((entry, d, bounds) in scenario()) {
        let p_z = entry.p0_m + d;
        let w = feasible_merge_window(&entry, p_z, &bounds).expect("valid input");
        prop_assert!(w.earliest_s > entry.t0_s && w.earliest_s <= w.latest_s);
        for t_m in [w.earliest_s, w.latest_s] {
            if t_m.is_finite() {
                let result = plan(&entry, t_m, p_z, &bounds, Terminal::FreeSpeed);
                prop_assert!(result.is_ok(), "window end {}: {:?}", t_m, result);
                assert_within_bounds(&result.expect("checked"), &bounds)?;
            }
        }
    }

    #[test]
    fn merge_times_outside_the_window_are_rejected(
        (entry, d, bounds) in scenario(),
        early in 0.01..0.99f64,
        late in 0.001..30.0f64,
    ) {
        let p_z = entry.p0_m + d;
        let w = feasible_merge_window(&entry, p_z, &bounds).expect("valid input");
        let too_early = entry.t0_s + early * (w.earliest_s - entry.t0_s);
        prop_assert!(plan(&entry, too_early, p_z, &bounds, Terminal::FreeSpeed).is_err());
        if w.latest_s.is_finite() {
            let too_late = w.latest_s + late;
            prop_assert!(plan(&entry, too_late, p_z, &bounds, Terminal::FreeSpeed).is_err());
        }
    }

    #[test]
    fn earliest_feasible_merge_time_is_feasible_and_earliest(
        (entry, d, bounds) in scenario(),
        offset in -20.0..40.0f64,
    ) {
        let p_z = entry.p0_m + d;
        let not_before = entry.t0_s + offset;
        if let Some(t) = earliest_feasible_merge_time(&entry, p_z, &bounds, not_before, 120.0) {
            prop_assert!(t >= not_before);
            prop_assert!(t <= not_before.max(entry.t0_s) + 120.0);
            let profile = plan(&entry, t, p_z, &bounds, Terminal::FreeSpeed);
            prop_assert!(profile.is_ok(), "{:?}", profile);
            let earlier = t - 1e-3;
            if earlier >= not_before && earlier > entry.t0_s {
                prop_assert!(plan(&entry, earlier, p_z, &bounds, Terminal::FreeSpeed).is_err());
            }
        } else {
            // None only when the window misses the searched interval.
            let w = feasible_merge_window(&entry, p_z, &bounds).expect("valid input");
            let from = not_before.max(entry.t0_s);
            prop_assert!(w.latest_s < from || w.earliest_s > from + 120.0);
        }
    }

    #[test]
    fn fixed_terminal_profiles_respect_bounds_and_hit_the_terminal_speed(
        (entry, d, bounds) in scenario(),
        duration in 0.5..60.0f64,
        v_frac in 0.0..=1.0f64,
    ) {
        let p_z = entry.p0_m + d;
        let v_f = bounds.v_min_mps + v_frac * (bounds.v_max_mps - bounds.v_min_mps);
        let terminal = Terminal::FixedSpeed { v_f_mps: v_f };
        if let Ok(profile) = plan(&entry, entry.t0_s + duration, p_z, &bounds, terminal) {
            assert_within_bounds(&profile, &bounds)?;
            assert_boundary_conditions(&profile, &entry, p_z)?;
            prop_assert!((profile.speed_at_merge_mps() - v_f).abs() < 1e-9 * v_f.max(1.0));
        }
    }

    #[test]
    fn fixed_speed_earliest_merge_time_is_feasible(
        (entry, d, bounds) in scenario(),
        v_frac in 0.0..=1.0f64,
        offset in -5.0..20.0f64,
    ) {
        let p_z = entry.p0_m + d;
        let v_f = bounds.v_min_mps + v_frac * (bounds.v_max_mps - bounds.v_min_mps);
        let terminal = Terminal::FixedSpeed { v_f_mps: v_f };
        let not_before = entry.t0_s + offset;
        if let Some(t) = earliest_feasible_merge_time_for(&entry, p_z, &bounds, terminal, not_before, 60.0) {
            prop_assert!(t >= not_before);
            let profile = plan(&entry, t, p_z, &bounds, terminal);
            prop_assert!(profile.is_ok(), "{:?}", profile);
            assert_within_bounds(&profile.expect("checked"), &bounds)?;
        }
    }

    #[test]
    fn planning_never_panics_on_arbitrary_numbers(
        t0 in prop::num::f64::ANY,
        p0 in prop::num::f64::ANY,
        v0 in prop::num::f64::ANY,
        t_m in prop::num::f64::ANY,
        p_z in prop::num::f64::ANY,
        v_f in prop::num::f64::ANY,
    ) {
        let entry = EntryState { t0_s: t0, p0_m: p0, v0_mps: v0 };
        let bounds = Bounds::paper(20.0);
        let _ = plan(&entry, t_m, p_z, &bounds, Terminal::FreeSpeed);
        let _ = plan(&entry, t_m, p_z, &bounds, Terminal::FixedSpeed { v_f_mps: v_f });
        let _ = earliest_feasible_merge_time(&entry, p_z, &bounds, t_m, v_f);
        let _ = feasible_merge_window(&entry, p_z, &bounds);
        let fixed = Terminal::FixedSpeed { v_f_mps: v_f };
        let _ = earliest_feasible_merge_time_for(&entry, p_z, &bounds, fixed, t_m, 1.0);
    }
}
