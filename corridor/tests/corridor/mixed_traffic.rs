//! Mixed traffic: CAVs under the VD controller among human drivers at the
//! penetration rates between none and all. The seeds and rates below each
//! had a collision before two fixes: a human's guard let a faster vehicle
//! merging just ahead keep an overlap (seeds 1 and 2 at 0.5, 1 at 0.75),
//! and two CAVs whose queue order and map order disagreed did not see each
//! other until too late (seed 2 at 0.75).

use corridor::{run, Mode, RunConfig, Scenario};

const DURATION_S: f64 = 3600.0;

#[test]
fn mixed_traffic_runs_without_collisions_or_bound_violations() {
    let scenario = Scenario::mcity_corridor();
    for (penetration, seed) in [(0.5, 1), (0.5, 2), (0.75, 1), (0.75, 2)] {
        let mut config = RunConfig::new(Mode::Optimal, seed);
        config.penetration = penetration;
        let report = run(&scenario, config, DURATION_S, |_| {})
            .expect("the default scenario is valid")
            .0;
        assert_eq!(
            report.collisions, 0,
            "penetration {penetration}, seed {seed}: collisions"
        );
        assert_eq!(
            report.constraint_violations, 0,
            "penetration {penetration}, seed {seed}: {:?}",
            report.violations
        );
        assert!(
            report.vehicles_completed > 400,
            "penetration {penetration}, seed {seed}: {} completed",
            report.vehicles_completed
        );
        assert!(report.controller.plans > 100, "CAVs were planned");
    }
}
