//! One `--log LEVEL` for every subcommand, before or after the subcommand's
//! name, with the same check of its value.

use std::process::Command;

fn vrbridge(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_vrbridge"))
        .args(args)
        .output()
        .expect("vrbridge runs")
}

#[test]
fn every_subcommand_takes_the_same_log_flag() {
    for args in [
        &["bridge", "--log", "loud", "--duration", "0"][..],
        &["bench", "--log", "loud", "--duration", "0"],
        &["vehicle", "--log", "loud", "--config", "x.toml"],
        &["--log", "loud", "decode", "-"],
        &["simulate", "--log", "loud", "--mode", "baseline"],
    ] {
        let out = vrbridge(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?}");
        assert!(
            err.contains("--log loud: expected error, warn, info, debug or trace"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn the_vehicle_logs_its_warnings_at_the_level_asked() {
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/vehicle/examples/mcity.toml");
    let run = |level: &str| {
        vrbridge(&[
            "vehicle",
            "--log",
            level,
            "--config",
            config,
            "--bsm-in",
            "udp://127.0.0.1:0",
            "--duration",
            "0",
        ])
    };
    let info = run("info");
    assert!(info.status.success());
    let text = String::from_utf8_lossy(&info.stderr);
    assert!(
        text.contains("INFO") && text.contains("accepting UDP"),
        "{text}"
    );
    let quiet = run("error");
    assert!(quiet.status.success());
    assert!(!String::from_utf8_lossy(&quiet.stderr).contains("INFO"));
}
