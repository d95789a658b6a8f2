//! Every arc structure against a brute-force discretised optimum.

use crate::discrete_qp::{solve, DiscreteProblem};
use controller::{plan, ArcCase, BoundSide, Bounds, EntryState, Profile, Terminal};

const STEPS: usize = 500;

struct Scenario {
    v0_mps: f64,
    duration_s: f64,
    distance_m: f64,
    bounds: Bounds,
}

/// Plans with a large entry clock so shifted-time handling is exercised too.
fn planned(sc: &Scenario) -> Profile {
    let entry = EntryState {
        t0_s: 250.0,
        p0_m: 1000.0,
        v0_mps: sc.v0_mps,
    };
    plan(
        &entry,
        entry.t0_s + sc.duration_s,
        entry.p0_m + sc.distance_m,
        &sc.bounds,
        Terminal::FreeSpeed,
    )
    .expect("scenario is feasible")
}

/// Asserts the closed form is the continuous optimum the discretisation
/// approaches: never costlier than the discrete optimum (which is admissible
/// for the continuous problem), within 0.1 % of it, and with the same speed
/// and control shape. With `N = 500` the two agree to ~1e-5, so a wrong
/// junction time or arc shape cannot hide inside these tolerances.
fn assert_matches_brute_force(sc: &Scenario, profile: &Profile) {
    let sol = solve(&DiscreteProblem {
        v0_mps: sc.v0_mps,
        duration_s: sc.duration_s,
        distance_m: sc.distance_m,
        bounds: sc.bounds,
        steps: STEPS,
    });
    assert!(sol.converged, "ADMM residual {}", sol.primal_residual);
    assert!((sol.end_position_m - sc.distance_m).abs() < 1e-5);

    let analytic = profile.energy_cost();
    assert!(
        analytic <= sol.cost * (1.0 + 1e-5) + 1e-7,
        "closed form {analytic} costs more than the discrete optimum {}",
        sol.cost
    );
    assert!(
        sol.cost <= analytic * 1.001 + 1e-6,
        "discrete optimum {} is far above the closed form {analytic}",
        sol.cost
    );

    let t0 = profile.entry().t0_s;
    let h = sol.step_s;
    let mut worst_v: f64 = 0.0;
    let mut worst_u: f64 = 0.0;
    for (k, v_d) in sol.speeds_mps.iter().enumerate() {
        let v_a = profile.state_at(t0 + k as f64 * h).v_mps;
        worst_v = worst_v.max((v_a - v_d).abs());
    }
    for (k, u_d) in sol.controls_mps2.iter().enumerate() {
        let u_a = profile.state_at(t0 + (k as f64 + 0.5) * h).u_mps2;
        worst_u = worst_u.max((u_a - u_d).abs());
    }
    assert!(worst_v < 1e-3, "speed differs by up to {worst_v} m/s");
    assert!(worst_u < 1e-3, "control differs by up to {worst_u} m/s^2");

    // The scenario must really be constrained: the bound-ignoring closed
    // form is cheaper than what the bounds allow.
    let free_cost =
        3.0 * (sc.distance_m - sc.v0_mps * sc.duration_s).powi(2) / (2.0 * sc.duration_s.powi(3));
    if profile.arc_case() == ArcCase::Unconstrained {
        assert!((free_cost - analytic).abs() <= 1e-12 * analytic.max(1.0));
    } else {
        assert!(free_cost < analytic * (1.0 - 1e-4), "bounds are not active");
    }
}

fn fraction_of_time(profile: &Profile, duration_s: f64, pred: impl Fn(f64, f64) -> bool) -> f64 {
    let t0 = profile.entry().t0_s;
    let n = 2000;
    let hits = (0..n)
        .filter(|k| {
            let st = profile.state_at(t0 + (*k as f64 + 0.5) / n as f64 * duration_s);
            pred(st.v_mps, st.u_mps2)
        })
        .count();
    hits as f64 / n as f64
}

#[test]
fn unconstrained_profile_matches_brute_force() {
    let sc = Scenario {
        v0_mps: 10.0,
        duration_s: 9.0,
        distance_m: 100.0,
        bounds: Bounds::paper(17.88),
    };
    let profile = planned(&sc);
    assert_eq!(profile.arc_case(), ArcCase::Unconstrained);
    assert_eq!(profile.bound_side(), None);
    let expected_cost = 3.0 * (100.0f64 - 90.0).powi(2) / (2.0 * 9.0f64.powi(3));
    assert!((profile.energy_cost() - expected_cost).abs() < 1e-12);
    assert_matches_brute_force(&sc, &profile);
}

#[test]
fn c1_speed_bound_at_v_max_matches_brute_force() {
    let sc = Scenario {
        v0_mps: 10.0,
        duration_s: 20.0,
        distance_m: 270.0,
        bounds: Bounds::paper(15.0),
    };
    let profile = planned(&sc);
    assert_eq!(profile.arc_case(), ArcCase::SpeedBound);
    assert_eq!(profile.bound_side(), Some(BoundSide::Upper));
    // Junction at S = 3 (v_max T - D) / (v_max - v0) = 18 s.
    let junctions = profile.junction_times_s();
    assert_eq!(junctions.len(), 1);
    assert!((junctions[0] - 268.0).abs() < 1e-9);
    assert!((profile.speed_at_merge_mps() - 15.0).abs() < 1e-9);
    let coasting = fraction_of_time(&profile, sc.duration_s, |v, u| {
        (v - 15.0).abs() < 1e-9 && u == 0.0
    });
    assert!((coasting - 0.1).abs() < 0.002, "coasting share {coasting}");
    assert_matches_brute_force(&sc, &profile);
}

#[test]
fn c1_speed_bound_at_positive_v_min_matches_brute_force() {
    let sc = Scenario {
        v0_mps: 12.0,
        duration_s: 10.0,
        distance_m: 70.0,
        bounds: Bounds {
            v_min_mps: 5.0,
            ..Bounds::paper(20.0)
        },
    };
    let profile = planned(&sc);
    assert_eq!(profile.arc_case(), ArcCase::SpeedBound);
    assert_eq!(profile.bound_side(), Some(BoundSide::Lower));
    let junction_s = profile.junction_times_s()[0] - profile.entry().t0_s;
    assert!((junction_s - 60.0 / 7.0).abs() < 1e-9);
    assert!((profile.speed_at_merge_mps() - 5.0).abs() < 1e-9);
    assert_matches_brute_force(&sc, &profile);
}

#[test]
fn c1_speed_bound_at_standstill_stops_at_the_merging_zone() {
    let sc = Scenario {
        v0_mps: 10.0,
        duration_s: 12.0,
        distance_m: 30.0,
        bounds: Bounds::paper(20.0),
    };
    let profile = planned(&sc);
    assert_eq!(profile.arc_case(), ArcCase::SpeedBound);
    assert_eq!(profile.bound_side(), Some(BoundSide::Lower));
    // Stops exactly at p_z after S = 3 D / v0 = 9 s, then waits.
    let t0 = profile.entry().t0_s;
    let stopped = profile.state_at(t0 + 9.0);
    assert!(stopped.v_mps.abs() < 1e-9);
    assert!((stopped.p_m - 1030.0).abs() < 1e-9);
    assert!(profile.speed_at_merge_mps().abs() < 1e-9);
    assert_matches_brute_force(&sc, &profile);
}

#[test]
fn c2_control_bound_at_u_max_matches_brute_force() {
    let sc = Scenario {
        v0_mps: 5.0,
        duration_s: 10.0,
        distance_m: 110.0,
        bounds: Bounds::paper(20.0),
    };
    let profile = planned(&sc);
    assert_eq!(profile.arc_case(), ArcCase::ControlBound);
    assert_eq!(profile.bound_side(), Some(BoundSide::Upper));
    let junction_s = profile.junction_times_s()[0] - profile.entry().t0_s;
    assert!((junction_s - (10.0 - 60f64.sqrt())).abs() < 1e-9);
    let saturated = fraction_of_time(&profile, sc.duration_s, |_, u| (u - 1.5).abs() < 1e-12);
    assert!((saturated - junction_s / 10.0).abs() < 0.002);
    assert_matches_brute_force(&sc, &profile);
}

#[test]
fn c2_control_bound_at_u_min_matches_brute_force() {
    let sc = Scenario {
        v0_mps: 20.0,
        duration_s: 10.0,
        distance_m: 95.0,
        bounds: Bounds::paper(20.0),
    };
    let profile = planned(&sc);
    assert_eq!(profile.arc_case(), ArcCase::ControlBound);
    assert_eq!(profile.bound_side(), Some(BoundSide::Lower));
    assert_eq!(profile.state_at(profile.entry().t0_s).u_mps2, -3.0);
    let junction_s = profile.junction_times_s()[0] - profile.entry().t0_s;
    assert!((junction_s - (10.0 - 90f64.sqrt())).abs() < 1e-9);
    assert_matches_brute_force(&sc, &profile);
}

#[test]
fn c3_bang_affine_coast_at_u_max_v_max_matches_brute_force() {
    // Unconstrained breaks both bounds; C1 alone breaks u_max, C2 alone v_max.
    let sc = Scenario {
        v0_mps: 5.0,
        duration_s: 12.0,
        distance_m: 145.0,
        bounds: Bounds::paper(15.0),
    };
    let profile = planned(&sc);
    assert_eq!(profile.arc_case(), ArcCase::ControlAndSpeed);
    assert_eq!(profile.bound_side(), Some(BoundSide::Upper));
    let t0 = profile.entry().t0_s;
    let ramp_s = 2.0 / 1.5 * 15f64.sqrt();
    let s1 = 10.0 / 1.5 - ramp_s / 2.0;
    let j = profile.junction_times_s();
    assert_eq!(j.len(), 2);
    assert!((j[0] - t0 - s1).abs() < 1e-9);
    assert!((j[1] - t0 - s1 - ramp_s).abs() < 1e-9);
    assert!((profile.speed_at_merge_mps() - 15.0).abs() < 1e-9);
    assert_matches_brute_force(&sc, &profile);
}

#[test]
fn c3_bang_affine_coast_at_u_min_v_min_matches_brute_force() {
    // C1 towards v_min would need -3.43 m/s^2 < u_min.
    let sc = Scenario {
        v0_mps: 20.0,
        duration_s: 10.0,
        distance_m: 108.0,
        bounds: Bounds {
            v_min_mps: 8.0,
            ..Bounds::paper(20.0)
        },
    };
    let profile = planned(&sc);
    assert_eq!(profile.arc_case(), ArcCase::ControlAndSpeed);
    assert_eq!(profile.bound_side(), Some(BoundSide::Lower));
    assert_eq!(profile.state_at(profile.entry().t0_s).u_mps2, -3.0);
    assert!((profile.speed_at_merge_mps() - 8.0).abs() < 1e-9);
    assert_matches_brute_force(&sc, &profile);
}
