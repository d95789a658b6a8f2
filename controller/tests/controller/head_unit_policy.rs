//! The car's head unit plans its zone passage through the same call as the
//! simulators' CAVs: its policy (the merge time held inside the feasible
//! window, a prescribed merge speed searched up to 30 s later, else the free
//! terminal speed) written with `plan_or_delay` gives the very profiles of
//! the head unit's hand-written planner, which is kept here as the reference.

use controller::{
    earliest_feasible_merge_time_for, feasible_merge_window, plan, plan_or_delay, Bounds,
    EntrySpeed, EntryState, PlanRequest, Profile, Terminal,
};
use proptest::prelude::*;

/// The head unit's search for a feasible time with a prescribed merge speed.
const FIXED_SPEED_SEARCH_S: f64 = 30.0;

/// The head unit's planner as written in `vehicle/src/head_unit.rs`.
fn head_unit_reference(
    entry: &EntryState,
    merge_time_s: f64,
    mz: f64,
    merge_speed_mps: Option<f64>,
    bounds: &Bounds,
) -> Option<(Profile, f64)> {
    if !merge_time_s.is_finite() || mz - entry.p0_m <= 0.01 {
        return None;
    }
    let window = feasible_merge_window(entry, mz, bounds).ok()?;
    let t_m = merge_time_s.clamp(window.earliest_s, window.latest_s);
    let fixed = merge_speed_mps.map(|v| Terminal::FixedSpeed {
        v_f_mps: v.min(bounds.v_max_mps),
    });
    let with_fixed = fixed.and_then(|terminal| {
        let t = earliest_feasible_merge_time_for(
            entry,
            mz,
            bounds,
            terminal,
            t_m,
            FIXED_SPEED_SEARCH_S,
        )?;
        plan(entry, t, mz, bounds, terminal).ok().map(|p| (p, t))
    });
    with_fixed.or_else(|| {
        plan(entry, t_m, mz, bounds, Terminal::FreeSpeed)
            .ok()
            .map(|p| (p, t_m))
    })
}

/// The same policy through the shared planner.
fn head_unit_shared(
    entry: &EntryState,
    merge_time_s: f64,
    mz: f64,
    merge_speed_mps: Option<f64>,
    bounds: &Bounds,
) -> Option<(Profile, f64)> {
    if !merge_time_s.is_finite() || mz - entry.p0_m <= 0.01 {
        return None;
    }
    let window = feasible_merge_window(entry, mz, bounds).ok()?;
    let request = |terminal, horizon_s| PlanRequest {
        entry: *entry,
        merge_time_s: merge_time_s.clamp(window.earliest_s, window.latest_s),
        merge_position_m: mz,
        bounds: *bounds,
        entry_speed: EntrySpeed::Given {
            terminal,
            horizon_s,
        },
    };
    merge_speed_mps
        .and_then(|v| {
            let terminal = Terminal::FixedSpeed {
                v_f_mps: v.min(bounds.v_max_mps),
            };
            plan_or_delay(&request(terminal, FIXED_SPEED_SEARCH_S))
        })
        .or_else(|| plan_or_delay(&request(Terminal::FreeSpeed, 0.0)))
        .map(|p| {
            let t = p.profile.merge_time_s();
            (p.profile, t)
        })
}

proptest! {
    #[test]
    fn the_head_units_policy_is_expressible_with_plan_or_delay(
        v0 in 1.0..17.88f64,
        p0 in 0.0..95.0f64,
        delay_s in -4.0..20.0f64,
        merge_speed in prop::option::of(3.0..17.88f64),
    ) {
        let bounds = Bounds::paper(17.88);
        let entry = EntryState { t0_s: 50.0, p0_m: p0, v0_mps: v0 };
        let cruise = 50.0 + (100.0 - p0) / v0;
        let t_m = cruise + delay_s;
        let reference = head_unit_reference(&entry, t_m, 100.0, merge_speed, &bounds);
        let shared = head_unit_shared(&entry, t_m, 100.0, merge_speed, &bounds);
        match (reference, shared) {
            (None, None) => {}
            (Some((a, ta)), Some((b, tb))) => {
                prop_assert!((ta - tb).abs() < 1e-9, "{ta} vs {tb}");
                prop_assert_eq!(a, b);
            }
            (a, b) => prop_assert!(false, "{:?} vs {:?}", a.map(|x| x.1), b.map(|x| x.1)),
        }
    }
}
