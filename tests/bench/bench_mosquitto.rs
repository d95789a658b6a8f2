//! `vrbridge bench` end to end through a real mosquitto on a free loopback
//! port (test_support's rule for a missing peer: a failure under scripts/test.sh).

use crate::support::*;
use test_support::{free_tcp_port, Mosquitto};

#[test]
fn a_short_bench_run_through_mosquitto_reports_consistently() {
    let Some(mosquitto) = Mosquitto::start(
        "a_short_bench_run_through_mosquitto_reports_consistently",
        free_tcp_port(),
    ) else {
        return;
    };
    let port = mosquitto.port;
    let out = out_dir("mosquitto");
    let url = format!("mqtt://127.0.0.1:{port}");
    let stdout = run_bench(&out, &["--duration", TEST_DURATION_S, "--broker", &url]);
    check_run(&out, &stdout);
    assert_eq!(summary(&out)["broker"].as_str().unwrap(), url);
}
