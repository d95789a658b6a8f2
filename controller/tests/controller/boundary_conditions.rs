//! Boundary conditions, continuity and the time-extension rules of `state_at`.

use controller::{plan, ArcCase, Bounds, EntryState, Profile, Terminal};

/// One free-terminal scenario per arc structure:
/// (v0, T, D, bounds, expected case).
fn scenarios() -> Vec<(f64, f64, f64, Bounds, ArcCase)> {
    let paper20 = Bounds::paper(20.0);
    vec![
        (10.0, 9.0, 100.0, paper20, ArcCase::Unconstrained),
        (10.0, 20.0, 270.0, Bounds::paper(15.0), ArcCase::SpeedBound),
        (10.0, 12.0, 30.0, paper20, ArcCase::SpeedBound),
        (5.0, 10.0, 110.0, paper20, ArcCase::ControlBound),
        (20.0, 10.0, 95.0, paper20, ArcCase::ControlBound),
        (
            5.0,
            12.0,
            145.0,
            Bounds::paper(15.0),
            ArcCase::ControlAndSpeed,
        ),
        (
            20.0,
            10.0,
            108.0,
            Bounds {
                v_min_mps: 8.0,
                ..paper20
            },
            ArcCase::ControlAndSpeed,
        ),
    ]
}

fn plan_at(t0: f64, p0: f64, v0: f64, t: f64, d: f64, bounds: &Bounds) -> Profile {
    let entry = EntryState {
        t0_s: t0,
        p0_m: p0,
        v0_mps: v0,
    };
    plan(&entry, t0 + t, p0 + d, bounds, Terminal::FreeSpeed).expect("feasible")
}

#[test]
fn every_arc_case_meets_entry_and_merge_conditions_at_any_clock() {
    for t0 in [0.0, 250.0, 86_400.0] {
        for (v0, t, d, bounds, case) in scenarios() {
            let p0 = 731.25;
            let profile = plan_at(t0, p0, v0, t, d, &bounds);
            assert_eq!(profile.arc_case(), case, "v0={v0} T={t} D={d}");
            let start = profile.state_at(t0);
            assert_eq!(start.p_m, p0);
            assert_eq!(start.v_mps, v0);
            let end = profile.state_at(t0 + t);
            assert!((end.p_m - (p0 + d)).abs() <= 1e-9 * (p0 + d));
            // Approaching t_m from the left, the pieces themselves land on p_z.
            let just_before = profile.state_at(t0 + t - 1e-7);
            assert!((just_before.p_m - (p0 + d)).abs() < 1e-5);
            let last = profile.pieces().last().expect("pieces");
            let (x_end, v_end, u_end) = last.at(last.duration_s);
            assert!(
                (x_end - d).abs() <= 1e-9 * d.max(1.0),
                "x_end {x_end} vs {d}"
            );
            assert!((v_end - profile.speed_at_merge_mps()).abs() < 1e-12);
            // Free terminal speed: transversality u(t_m) = 0.
            assert!(u_end.abs() < 1e-9, "u(t_m) = {u_end}");
        }
    }
}

#[test]
fn position_and_speed_are_continuous_across_junctions() {
    for (v0, t, d, bounds, _) in scenarios() {
        let profile = plan_at(100.0, 0.0, v0, t, d, &bounds);
        for pair in profile.pieces().windows(2) {
            let (x, v, _) = pair[0].at(pair[0].duration_s);
            assert!((x - pair[1].x_start_m).abs() < 1e-12 * d.max(1.0));
            assert!((v - pair[1].v_start_mps).abs() < 1e-12 * v0.max(1.0));
            assert!((pair[0].end_s() - pair[1].start_s).abs() < 1e-12 * t);
        }
        // Every constrained arc here also has a continuous control.
        for pair in profile.pieces().windows(2) {
            let (_, _, u) = pair[0].at(pair[0].duration_s);
            assert!((u - pair[1].u_start_mps2).abs() < 1e-9);
        }
    }
}

#[test]
fn energy_cost_equals_the_integral_of_half_u_squared() {
    for (v0, t, d, bounds, _) in scenarios() {
        let profile = plan_at(42.0, 0.0, v0, t, d, &bounds);
        let n = 200_000;
        let h = t / n as f64;
        // Midpoint rule on u^2 (piecewise quadratic): error O(h^2).
        let integral: f64 = (0..n)
            .map(|k| {
                let u = profile.state_at(42.0 + (k as f64 + 0.5) * h).u_mps2;
                0.5 * u * u * h
            })
            .sum();
        assert!(
            (integral - profile.energy_cost()).abs() < 1e-6 * profile.energy_cost().max(1.0),
            "{integral} vs {}",
            profile.energy_cost()
        );
    }
}

#[test]
fn before_entry_the_state_is_clamped_and_after_the_merge_it_coasts() {
    let profile = plan_at(10.0, 50.0, 5.0, 10.0, 110.0, &Bounds::paper(20.0));
    let before = profile.state_at(3.0);
    assert_eq!(before.p_m, 50.0);
    assert_eq!(before.v_mps, 5.0);
    assert_eq!(before.u_mps2, 1.5, "the planned entry control");
    let v_m = profile.speed_at_merge_mps();
    let after = profile.state_at(20.0 + 4.0);
    assert_eq!(after.u_mps2, 0.0);
    assert_eq!(after.v_mps, v_m);
    assert!((after.p_m - (160.0 + 4.0 * v_m)).abs() < 1e-9);
    let nan = profile.state_at(f64::NAN);
    assert!(nan.p_m.is_nan() && nan.v_mps.is_nan());
    assert_eq!(profile.merge_time_s(), 20.0);
    assert_eq!(profile.merge_position_m(), 160.0);
    assert_eq!(profile.terminal(), Terminal::FreeSpeed);
}

#[test]
fn free_terminal_closed_form_matches_the_note() {
    // v(t_m) = (3 D / T - v0) / 2 and J = 3 (D - v0 T)^2 / (2 T^3).
    let profile = plan_at(0.0, 0.0, 10.0, 8.0, 100.0, &Bounds::paper(20.0));
    assert_eq!(profile.arc_case(), ArcCase::Unconstrained);
    assert!((profile.speed_at_merge_mps() - (300.0 / 8.0 - 10.0) / 2.0).abs() < 1e-12);
    assert!((profile.energy_cost() - 3.0 * 400.0 / (2.0 * 512.0)).abs() < 1e-12);
    // u(s) = beta (1 - s/T) with beta = 3 (D - v0 T) / T^2.
    let beta = 3.0 * 20.0 / 64.0;
    for s in [0.0, 2.0, 5.5] {
        let u = profile.state_at(s).u_mps2;
        assert!((u - beta * (1.0 - s / 8.0)).abs() < 1e-12);
    }
}

#[test]
fn fixed_terminal_speed_meets_position_and_speed() {
    // Slowing into a speed-reduction zone: 17.9 -> 8.3 m/s over 100 m in 8 s.
    let entry = EntryState {
        t0_s: 300.0,
        p0_m: 400.0,
        v0_mps: 17.9,
    };
    let bounds = Bounds::paper(17.9);
    let profile = plan(
        &entry,
        308.0,
        500.0,
        &bounds,
        Terminal::FixedSpeed { v_f_mps: 8.3 },
    )
    .expect("feasible");
    assert_eq!(profile.arc_case(), ArcCase::Unconstrained);
    assert!((profile.speed_at_merge_mps() - 8.3).abs() < 1e-9);
    assert!((profile.state_at(308.0).p_m - 500.0).abs() < 1e-9 * 500.0);
    let last = profile.pieces().last().expect("one piece");
    let (x_end, v_end, _) = last.at(last.duration_s);
    assert!((x_end - 100.0).abs() < 1e-9 * 100.0);
    assert!((v_end - 8.3).abs() < 1e-9);
    // alpha = 6 (v0 + v_f)/T^2 - 12 D/T^3, beta = 6 D/T^2 - (4 v0 + 2 v_f)/T.
    let alpha = 6.0 * (17.9 + 8.3) / 64.0 - 1200.0 / 512.0;
    let beta = 600.0 / 64.0 - (4.0 * 17.9 + 2.0 * 8.3) / 8.0;
    assert!((profile.state_at(300.0).u_mps2 - beta).abs() < 1e-12);
    assert!((last.jerk_mps3 - alpha).abs() < 1e-12);
}

#[test]
fn fixed_terminal_speed_outside_the_bounds_is_infeasible_not_clipped() {
    let entry = EntryState {
        t0_s: 0.0,
        p0_m: 0.0,
        v0_mps: 17.9,
    };
    // 100 m in 5.6 s while ending at 8.3 m/s needs to exceed 17.9 m/s.
    let result = plan(
        &entry,
        5.6,
        100.0,
        &Bounds::paper(17.9),
        Terminal::FixedSpeed { v_f_mps: 8.3 },
    );
    assert!(matches!(
        result,
        Err(controller::PlanError::Infeasible { .. })
    ));
}
