//! The paper's claim on the default scenario: baseline against optimal over
//! several seeds. Corridor, on-ramp and roundabout travel times fall, the
//! speed reduction zone's barely moves, MPGe rises in every zone, and no run
//! has a collision or a CAV bound violation.

use corridor::{run, Mode, RunConfig, Scenario, SimReport};

const SEEDS: [u64; 3] = [1, 2, 3];
/// An hour of traffic after the scenario's 300 s warm-up is measured.
const DURATION_S: f64 = 3600.0;

fn pair(scenario: &Scenario, seed: u64) -> (SimReport, SimReport) {
    let go = |mode| {
        run(scenario, RunConfig::new(mode, seed), DURATION_S, |_| {})
            .expect("the default scenario is valid")
            .0
    };
    (go(Mode::Baseline), go(Mode::Optimal))
}

fn mean(reports: &[SimReport], f: impl Fn(&SimReport) -> f64) -> f64 {
    reports.iter().map(f).sum::<f64>() / reports.len() as f64
}

#[test]
fn optimal_beats_baseline_like_the_paper() {
    let scenario = Scenario::mcity_corridor();
    let (baseline, optimal): (Vec<_>, Vec<_>) = SEEDS.iter().map(|&s| pair(&scenario, s)).unzip();

    for r in baseline.iter().chain(&optimal) {
        assert_eq!(
            r.collisions,
            0,
            "{} seed {}: collisions",
            r.mode.as_str(),
            r.seed
        );
        assert_eq!(
            r.constraint_violations,
            0,
            "{} seed {}: violations {:?}",
            r.mode.as_str(),
            r.seed,
            r.violations
        );
        // Most of an hour's 500 veh/h is measured: nothing gridlocked.
        assert!(
            r.vehicles_completed > 400,
            "{} seed {}: {} completed",
            r.mode.as_str(),
            r.seed,
            r.vehicles_completed
        );
    }
    for r in &optimal {
        assert!(
            r.controller.plans > 1000,
            "CAVs were planned: {:?}",
            r.controller
        );
    }
    for r in &baseline {
        assert_eq!(r.controller.plans, 0, "baseline has no CAVs");
    }

    // Relative change optimal vs baseline of the seed-mean of a figure.
    let change = |figure: fn(&SimReport, &str) -> f64, zone: &str| {
        let b = mean(&baseline, |r| figure(r, zone));
        let o = mean(&optimal, |r| figure(r, zone));
        (o - b) / b
    };
    let travel: fn(&SimReport, &str) -> f64 = |r, z| r.travel_time_s.get(z).unwrap();
    let mpge: fn(&SimReport, &str) -> f64 = |r, z| r.mpge.get(z).unwrap();

    // Paper: on-ramp -35.5 %, roundabout -28.1 %, corridor -25.9 %.
    for zone in ["on_ramp", "roundabout", "corridor"] {
        let c = change(travel, zone);
        assert!(
            c < -0.15,
            "{zone} travel time changed by {:+.1} %",
            100.0 * c
        );
    }
    // Paper: SRZ -0.17 %.
    let c = change(travel, "srz");
    assert!(
        c.abs() < 0.10,
        "srz travel time changed by {:+.1} %",
        100.0 * c
    );
    // Paper: MPGe +15.6 %, +21.2 %, +35.3 %.
    for zone in ["on_ramp", "srz", "roundabout", "corridor"] {
        let c = change(mpge, zone);
        assert!(c > 0.0, "{zone} MPGe changed by {:+.1} %", 100.0 * c);
    }
    // Corridor energy per vehicle falls with it.
    assert!(
        mean(&optimal, |r| r.energy_kwh_per_vehicle)
            < mean(&baseline, |r| r.energy_kwh_per_vehicle)
    );
}
