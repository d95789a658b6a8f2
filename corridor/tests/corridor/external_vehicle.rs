//! An externally driven vehicle (the real car) takes part like any other:
//! the vehicle behind it reacts, and the control-zone queue takes it in.

use corridor::{Corridor, Mode, RunConfig, Scenario};
use sim_adapter::{Driver, ExternalPosition, ExternalState, SimError, Simulator};

/// The test route alone, no conflict streams, so the scene is simple.
fn quiet_route() -> Scenario {
    let mut s = Scenario::mcity_corridor();
    for st in &mut s.streams {
        st.flow_veh_per_h = 0.0;
    }
    s
}

fn at(distance_m: f64, speed_mps: f64, time_s: f64) -> ExternalState {
    ExternalState {
        position: ExternalPosition::RouteDistance { distance_m },
        speed_mps,
        accel_mps2: 0.0,
        time_s,
        merge_time_s: None,
    }
}

#[test]
fn a_standing_external_car_makes_the_human_behind_brake_and_stop() {
    let mut sim = Corridor::new(quiet_route(), RunConfig::new(Mode::Baseline, 5)).unwrap();
    // Run until a human is well under way on the test route.
    let mut snap = sim.advance_to(0.0).unwrap();
    while !snap
        .vehicles
        .iter()
        .any(|v| v.route_distance_m > 20.0 && v.route_distance_m < 80.0)
    {
        let t = snap.time_s + 0.1;
        snap = sim.advance_to(t).unwrap();
        assert!(t < 600.0, "no vehicle entered");
    }
    let human = snap
        .vehicles
        .iter()
        .find(|v| v.route_distance_m > 20.0 && v.route_distance_m < 80.0)
        .unwrap()
        .clone();
    assert_eq!(human.driver, Driver::Human);
    assert!(human.speed_mps > 10.0, "{human:?}");
    // The real car stands 70 m ahead of it.
    let car_at = human.route_distance_m + 70.0;
    let mut braked = false;
    let mut min_gap = f64::INFINITY;
    for k in 1..=300 {
        let t = snap.time_s + 0.1;
        sim.set_external(99, at(car_at, 0.0, t)).unwrap();
        snap = sim.advance_to(t).unwrap();
        let me = snap
            .vehicles
            .iter()
            .find(|v| v.id == human.id)
            .expect("still there");
        braked |= me.accel_mps2 < -1.0;
        min_gap = min_gap.min(car_at - 4.3 - me.route_distance_m);
        assert_eq!(snap.external.len(), 1);
        if k == 300 {
            assert!(me.speed_mps < 0.1, "still moving at {} m/s", me.speed_mps);
        }
    }
    assert!(braked, "the human never braked for the external car");
    assert!(min_gap > 0.0, "ran into the external car (gap {min_gap})");
    assert_eq!(sim.report().collisions, 0);
    // Taking it out lets traffic go on; a second removal is an error.
    sim.remove_external(99).unwrap();
    assert_eq!(sim.remove_external(99), Err(SimError::UnknownExternal(99)));
}

#[test]
fn the_controller_queues_the_external_car_and_cavs_plan_behind_it() {
    let mut sim = Corridor::new(quiet_route(), RunConfig::new(Mode::Optimal, 5)).unwrap();
    // Wait for a CAV on the first 100 m of the test route.
    let mut snap = sim.advance_to(0.0).unwrap();
    let cav = loop {
        let t = snap.time_s + 0.1;
        snap = sim.advance_to(t).unwrap();
        assert!(t < 600.0, "no CAV entered");
        if let Some(v) = snap.vehicles.iter().find(|v| {
            v.driver == Driver::Cav && v.route_distance_m > 40.0 && v.route_distance_m < 100.0
        }) {
            break v.clone();
        }
    };
    // The real car cuts in 18 m ahead of it (about 1 s at 17 m/s) and drives
    // on at 17 m/s through zone 1's control zone (150-250 m).
    let start_s = snap.time_s;
    let car_from = cav.route_distance_m + 18.0 + 4.3;
    let mut car_zone = None;
    let mut cav_zone = None;
    for k in 1..=150 {
        let t = start_s + k as f64 * 0.1;
        let pos = car_from + 17.0 * (t - start_s);
        sim.set_external(7, at(pos, 17.0, t)).unwrap();
        snap = sim.advance_to(t).unwrap();
        if let Some(z) = snap.external.first().and_then(|e| e.zone) {
            car_zone.get_or_insert(z);
        }
        let me = snap
            .vehicles
            .iter()
            .find(|v| v.id == cav.id)
            .expect("CAV still there");
        assert!(
            pos - 4.3 - me.route_distance_m > 0.0,
            "the CAV ran into the car"
        );
        if let Some(z) = me.zone {
            cav_zone.get_or_insert(z);
        }
    }
    let car = car_zone.expect("the car was never queued in zone 1");
    let cav = cav_zone.expect("the CAV never entered zone 1");
    assert_eq!((car.zone_id, cav.zone_id), (1, 1));
    // The car entered first, so the CAV is planned behind it, at least the
    // same-lane spacing delta/v = (2 + 4.3 + 1.2 * 17.88) / 17 = 1.6 s later.
    assert!(
        cav.merge_time_s >= car.merge_time_s + 1.6,
        "car merges at {:.2} s, CAV at {:.2} s",
        car.merge_time_s,
        cav.merge_time_s
    );
    assert_eq!(sim.report().collisions, 0);
}

#[test]
fn bad_external_input_is_an_error_not_a_panic() {
    let mut sim = Corridor::new(quiet_route(), RunConfig::new(Mode::Baseline, 1)).unwrap();
    let mut s = at(10.0, 5.0, 0.0);
    s.speed_mps = f64::NAN;
    assert!(matches!(
        sim.set_external(1, s),
        Err(SimError::InvalidInput { .. })
    ));
    let s = ExternalState {
        position: ExternalPosition::Xy {
            x_m: f64::INFINITY,
            y_m: 0.0,
        },
        ..at(0.0, 1.0, 0.0)
    };
    assert!(sim.set_external(1, s).is_err());
    sim.advance_to(5.0).unwrap();
    assert!(matches!(
        sim.advance_to(1.0),
        Err(SimError::TimeWentBack { .. })
    ));
}

#[test]
fn an_external_car_given_by_xy_is_placed_on_the_route() {
    let mut sim = Corridor::new(quiet_route(), RunConfig::new(Mode::Baseline, 1)).unwrap();
    // On the highway straight (y = 143.36, heading east) 2 m off the centre line.
    let s = ExternalState {
        position: ExternalPosition::Xy {
            x_m: 500.0,
            y_m: 145.36,
        },
        ..at(0.0, 10.0, 0.0)
    };
    sim.set_external(3, s).unwrap();
    let snap = sim.advance_to(0.1).unwrap();
    let car = &snap.external[0];
    assert!(
        (car.y_m - 143.36).abs() < 0.01 && (car.x_m - 501.0).abs() < 0.1,
        "{car:?}"
    );
    assert!((car.heading_deg - 90.0).abs() < 1e-6);
    assert!(
        car.route_distance_m > 550.0 && car.route_distance_m < 560.0,
        "{car:?}"
    );
}
