//! Bad input becomes `InvalidInput`; impossible merge times become `Infeasible`.

use controller::{plan, Bounds, EntryState, PlanError, Terminal};

fn entry(v0: f64) -> EntryState {
    EntryState {
        t0_s: 10.0,
        p0_m: 0.0,
        v0_mps: v0,
    }
}

fn is_invalid(r: Result<controller::Profile, PlanError>) -> bool {
    matches!(r, Err(PlanError::InvalidInput { .. }))
}

#[test]
fn non_finite_and_inconsistent_arguments_are_invalid_input() {
    let b = Bounds::paper(20.0);
    let free = Terminal::FreeSpeed;
    assert!(is_invalid(plan(&entry(f64::NAN), 20.0, 100.0, &b, free)));
    assert!(is_invalid(plan(&entry(10.0), f64::NAN, 100.0, &b, free)));
    assert!(is_invalid(plan(
        &entry(10.0),
        f64::INFINITY,
        100.0,
        &b,
        free
    )));
    assert!(is_invalid(plan(&entry(10.0), 20.0, f64::NAN, &b, free)));
    let mut e = entry(10.0);
    e.t0_s = f64::NEG_INFINITY;
    assert!(is_invalid(plan(&e, 20.0, 100.0, &b, free)));
}

#[test]
fn non_positive_duration_is_invalid_input() {
    let b = Bounds::paper(20.0);
    assert!(is_invalid(plan(
        &entry(10.0),
        10.0,
        100.0,
        &b,
        Terminal::FreeSpeed
    )));
    assert!(is_invalid(plan(
        &entry(10.0),
        5.0,
        100.0,
        &b,
        Terminal::FreeSpeed
    )));
}

#[test]
fn merging_zone_behind_the_vehicle_is_invalid_input() {
    let b = Bounds::paper(20.0);
    assert!(is_invalid(plan(
        &entry(10.0),
        20.0,
        -1.0,
        &b,
        Terminal::FreeSpeed
    )));
}

#[test]
fn entry_or_terminal_speed_outside_the_bounds_is_invalid_input() {
    let b = Bounds::paper(20.0);
    assert!(is_invalid(plan(
        &entry(25.0),
        20.0,
        100.0,
        &b,
        Terminal::FreeSpeed
    )));
    assert!(is_invalid(plan(
        &entry(-1.0),
        20.0,
        100.0,
        &b,
        Terminal::FreeSpeed
    )));
    let fixed = Terminal::FixedSpeed { v_f_mps: 21.0 };
    assert!(is_invalid(plan(&entry(10.0), 20.0, 100.0, &b, fixed)));
    let fixed = Terminal::FixedSpeed { v_f_mps: f64::NAN };
    assert!(is_invalid(plan(&entry(10.0), 20.0, 100.0, &b, fixed)));
}

#[test]
fn unusable_bounds_are_invalid_input() {
    let bad = Bounds {
        u_max_mps2: 0.0,
        ..Bounds::paper(20.0)
    };
    let r = plan(&entry(10.0), 20.0, 100.0, &bad, Terminal::FreeSpeed);
    assert_eq!(
        r,
        Err(PlanError::InvalidInput {
            what: "u_max_mps2 must be > 0"
        })
    );
}

#[test]
fn too_early_a_merge_is_infeasible() {
    // 100 m in 5 s from 5 m/s: full throttle covers only 43.75 m.
    let r = plan(
        &entry(5.0),
        15.0,
        100.0,
        &Bounds::paper(20.0),
        Terminal::FreeSpeed,
    );
    match r {
        Err(PlanError::Infeasible { reason }) => assert!(reason.contains("too early"), "{reason}"),
        other => panic!("expected Infeasible, got {other:?}"),
    }
    // Faster than v_max on average can never work, however gentle.
    let r = plan(
        &entry(15.0),
        40.0,
        700.0,
        &Bounds::paper(20.0),
        Terminal::FreeSpeed,
    );
    assert!(matches!(r, Err(PlanError::Infeasible { .. })));
}

#[test]
fn too_late_a_merge_is_infeasible() {
    // 20 m/s needs 66.7 m to stop; the merging zone is 20 m away.
    let r = plan(
        &entry(20.0),
        30.0,
        20.0,
        &Bounds::paper(20.0),
        Terminal::FreeSpeed,
    );
    match r {
        Err(PlanError::Infeasible { reason }) => assert!(reason.contains("too late"), "{reason}"),
        other => panic!("expected Infeasible, got {other:?}"),
    }
    // With a speed floor, crawling at v_min still arrives before t_m.
    let floor = Bounds {
        v_min_mps: 5.0,
        ..Bounds::paper(20.0)
    };
    let r = plan(&entry(10.0), 40.0, 100.0, &floor, Terminal::FreeSpeed);
    assert!(matches!(r, Err(PlanError::Infeasible { .. })));
}

#[test]
fn a_stopped_vehicle_at_the_merging_zone_waits() {
    let b = Bounds::paper(20.0);
    let mut e = entry(0.0);
    e.p0_m = 100.0;
    let profile = plan(&e, 30.0, 100.0, &b, Terminal::FreeSpeed).expect("feasible");
    assert_eq!(profile.energy_cost(), 0.0);
    assert_eq!(profile.state_at(20.0).p_m, 100.0);
    // A moving vehicle cannot stay at zero distance.
    let mut moving = e;
    moving.v0_mps = 3.0;
    assert!(matches!(
        plan(&moving, 30.0, 100.0, &b, Terminal::FreeSpeed),
        Err(PlanError::Infeasible { .. })
    ));
}
