//! `vrbridge bench` end to end on the embedded broker: both runs complete,
//! the report files exist and their numbers agree with the recording.

use crate::support::*;

#[test]
fn a_short_bench_run_on_the_embedded_broker_reports_consistently() {
    let out = out_dir("embedded");
    let stdout = run_bench(&out, &["--duration", TEST_DURATION_S]);
    check_run(&out, &stdout);
    assert!(summary(&out)["broker"]
        .as_str()
        .unwrap()
        .starts_with("mqtt://127.0.0.1:"));
}

/// `--realtime` paces the steps at the wall clock: a run of 2 simulated
/// seconds cannot end sooner than 2 wall seconds (on the virtual clock the
/// same run takes a fraction of that).
#[test]
fn realtime_paces_the_loop_at_the_wall_clock() {
    let out = out_dir("realtime");
    run_bench(&out, &["--realtime", "--duration", "2"]);
    let s = summary(&out);
    assert_eq!(s["realtime"].as_bool(), Some(true));
    for run in ["baseline", "optimal"] {
        let simulated = num(&s, &["runs", run, "simulated_s"]);
        let wall = num(&s, &["runs", run, "wall_s"]);
        assert!((simulated - 2.0).abs() < 1e-9, "{run}: {simulated} s");
        assert!(wall >= simulated, "{run}: {wall} s of wall time");
        assert!(num(&s, &["runs", run, "messages", "car_to_bridge", "received"]) >= 19.0);
    }
    assert_eq!(num(&s, &["messages", "dropped"]), 0.0);
}
