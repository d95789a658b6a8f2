//! `vrbridge bench` with bad input: a bad config value, an unknown key and
//! an unreachable broker are clear errors naming what is wrong, with a
//! non-zero exit, never a panic or a hang.

use crate::support::out_dir;
use std::process::{Command, Output};

fn bench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vrbridge"))
        .arg("bench")
        .args(args)
        .output()
        .expect("vrbridge runs")
}

fn assert_clear_error(output: &Output, needle: &str) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "exit status: {stderr}");
    assert!(
        stderr.contains(needle),
        "stderr names {needle:?}:\n{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn bad_config_values_and_keys_are_named() {
    let dir = out_dir("bad-config");
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        ("warmup_s = -3\n", "warmup_s"),
        ("hop_timeout_ms = \"soon\"\n", "hop_timeout_ms"),
        ("nonsense = 1\n", "nonsense"),
        ("[car]\nstart_speed_mps = -4.0\n", "start_speed_mps"),
        ("[safety]\ndecel_max_mps2 = 0.0\n", "safety limits"),
        (
            "[control]\ntemporary_id = [0xCA, 0xFE, 0, 1]\n[control.lane]\nhalf_width_m = -1.0\n",
            "control.lane",
        ),
    ];
    for (k, (text, needle)) in cases.iter().enumerate() {
        let path = dir.join(format!("bad-{k}.toml"));
        std::fs::write(&path, text).unwrap();
        let out = dir.join(format!("out-{k}"));
        let output = bench(&[
            "--config",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_clear_error(&output, needle);
        assert!(
            !out.join("summary.json").exists(),
            "no report from a bad config"
        );
    }
}

#[test]
fn an_unreachable_broker_is_a_clear_error() {
    // A port nobody listens on: bind one, note it, close it.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let out = out_dir("no-broker");
    let url = format!("mqtt://127.0.0.1:{port}");
    let output = bench(&[
        "--broker",
        &url,
        "--duration",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_clear_error(&output, &format!("127.0.0.1:{port}"));
}
