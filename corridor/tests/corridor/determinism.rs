//! A seed fixes a run: the same seed gives the same report, another seed
//! another one.

use corridor::{run, Mode, RunConfig, Scenario};

fn report_json(mode: Mode, seed: u64) -> String {
    let (r, _) = run(
        &Scenario::mcity_corridor(),
        RunConfig::new(mode, seed),
        900.0,
        |_| {},
    )
    .expect("valid scenario");
    // JSON, because NaN figures would make `==` on the struct fail.
    serde_json::to_string(&r).unwrap()
}

#[test]
fn same_seed_same_report_other_seed_other_report() {
    for mode in [Mode::Baseline, Mode::Optimal] {
        let a = report_json(mode, 7);
        let b = report_json(mode, 7);
        assert_eq!(a, b, "{mode:?} differs run to run");
        let c = report_json(mode, 8);
        assert_ne!(a, c, "{mode:?}: seeds 7 and 8 gave the same report");
    }
}

#[test]
fn both_modes_of_a_seed_see_the_same_arrivals() {
    let (b, _) = run(
        &Scenario::mcity_corridor(),
        RunConfig::new(Mode::Baseline, 3),
        600.0,
        |_| {},
    )
    .unwrap();
    let (o, _) = run(
        &Scenario::mcity_corridor(),
        RunConfig::new(Mode::Optimal, 3),
        600.0,
        |_| {},
    )
    .unwrap();
    // Common random numbers: the demand is the same, only the driving differs.
    let diff = (b.vehicles_entered as i64 - o.vehicles_entered as i64).abs();
    assert!(
        diff <= 3,
        "baseline entered {}, optimal {}",
        b.vehicles_entered,
        o.vehicles_entered
    );
}
