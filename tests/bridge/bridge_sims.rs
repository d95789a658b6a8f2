//! `vrbridge bridge --sim sumo` and `--sim trajectory`: the external
//! simulators behind the same loop, BSMs out over UDP.

use crate::support::{collect, receiver, spawn_bridge, wait, Scratch};
use std::time::Duration;

/// The bundled SUMO corridor's geo-reference: local (0, 0).
const SUMO_ORIGIN: (f64, f64) = (42.2995, -83.6985);

fn decoded(datagrams: &[(std::time::Instant, Vec<u8>)]) -> Vec<j2735::Bsm> {
    datagrams
        .iter()
        .map(|(_, d)| j2735::Bsm::decode(d).expect("every datagram is a BSM"))
        .collect()
}

#[test]
fn sumo_vehicles_come_out_as_bsms_at_sumo_geo_positions() {
    let scratch = Scratch::new("sumo_vehicles_come_out_as_bsms_at_sumo_geo_positions");
    if test_support::require_tool(
        "sumo_vehicles_come_out_as_bsms_at_sumo_geo_positions",
        "sumo",
        "sumo",
    )
    .is_none()
    {
        return;
    }
    let (socket, addr) = receiver();
    let obu = format!("udp://{addr}");
    let child = spawn_bridge(
        &scratch,
        &[
            "--sim",
            "sumo",
            "--obu",
            &obu,
            "--virtual-clock",
            "--duration",
            "20",
        ],
        "sims-sumo.log",
    );
    let got = collect(&socket, Duration::from_secs(5), Duration::from_secs(60));
    let status = wait(&scratch, child, Duration::from_secs(60), "sims-sumo.log");
    assert!(
        status.success(),
        "{}",
        crate::support::log_of(&scratch, "sims-sumo.log")
    );
    let bsms = decoded(&got);
    assert!(bsms.len() > 20, "{} BSMs", bsms.len());
    let ids: std::collections::BTreeSet<_> = bsms.iter().map(|b| b.temporary_id).collect();
    assert!(ids.len() >= 2, "{} vehicles", ids.len());
    for bsm in &bsms {
        let (lat, lon) = (bsm.latitude_deg.unwrap(), bsm.longitude_deg.unwrap());
        // The corridor lies within 2 km of its geo-reference.
        assert!((lat - SUMO_ORIGIN.0).abs() < 0.02, "{lat}");
        assert!((lon - SUMO_ORIGIN.1).abs() < 0.03, "{lon}");
        assert!(bsm.speed_mps.unwrap() < 30.0);
    }
}

#[test]
fn recorded_trajectories_play_back_as_bsms() {
    let scratch = Scratch::new("recorded_trajectories_play_back_as_bsms");
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/sim-adapter/scenarios/trajectories/corridor.csv"
    );
    let (socket, addr) = receiver();
    let obu = format!("udp://{addr}");
    let child = spawn_bridge(
        &scratch,
        &[
            "--sim",
            "trajectory",
            "--trajectory",
            file,
            "--obu",
            &obu,
            "--virtual-clock",
            "--duration",
            "5",
        ],
        "sims-trajectory.log",
    );
    let got = collect(&socket, Duration::from_secs(3), Duration::from_secs(30));
    let status = wait(
        &scratch,
        child,
        Duration::from_secs(30),
        "sims-trajectory.log",
    );
    assert!(
        status.success(),
        "{}",
        crate::support::log_of(&scratch, "sims-trajectory.log")
    );
    let bsms = decoded(&got);
    assert!(bsms.len() > 10, "{} BSMs", bsms.len());
}

#[test]
fn trajectory_without_a_file_is_a_clear_error() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vrbridge"))
        .args([
            "bridge",
            "--sim",
            "trajectory",
            "--virtual-clock",
            "--duration",
            "1",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--trajectory FILE"));
}

/// The bridge's child processes (SUMO), from /proc.
fn children_of(pid: u32) -> Vec<u32> {
    let mut out = Vec::new();
    if let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) {
        for task in tasks.flatten() {
            let text = std::fs::read_to_string(task.path().join("children")).unwrap_or_default();
            out.extend(
                text.split_whitespace()
                    .filter_map(|p| p.parse::<u32>().ok()),
            );
        }
    }
    out
}

/// SUMO killed mid-run: the bridge stops with a clear error naming the dead
/// backend, exits non-zero, and still prints its summary and writes its
/// counters (it once wrote neither and said "invalid external input `sumo`").
#[test]
fn a_killed_sumo_stops_the_bridge_with_a_clear_error_and_its_counters() {
    let scratch =
        Scratch::new("a_killed_sumo_stops_the_bridge_with_a_clear_error_and_its_counters");
    if test_support::require_tool(
        "a_killed_sumo_stops_the_bridge_with_a_clear_error_and_its_counters",
        "sumo",
        "sumo",
    )
    .is_none()
    {
        return;
    }
    let (socket, addr) = receiver();
    let obu = format!("udp://{addr}");
    let stats_path = scratch.join("sims-sumo-killed-stats.json");
    let child = spawn_bridge(
        &scratch,
        &[
            "--sim",
            "sumo",
            "--obu",
            &obu,
            "--duration",
            "60",
            "--stats-json",
            stats_path.to_str().unwrap(),
        ],
        "sims-sumo-killed.log",
    );
    // Running: BSMs arrive.
    socket
        .set_read_timeout(Some(Duration::from_secs(60)))
        .unwrap();
    let mut buf = [0u8; 2048];
    socket
        .recv_from(&mut buf)
        .expect("the bridge sends SUMO's vehicles");
    let sumo = children_of(child.id());
    assert!(!sumo.is_empty(), "no SUMO child of the bridge");
    for pid in &sumo {
        assert!(std::process::Command::new("kill")
            .args(["-KILL", &pid.to_string()])
            .status()
            .unwrap()
            .success());
    }
    let status = wait(
        &scratch,
        child,
        Duration::from_secs(30),
        "sims-sumo-killed.log",
    );
    let log = crate::support::log_of(&scratch, "sims-sumo-killed.log");
    assert!(!status.success(), "{log}");
    assert!(log.contains("simulator backend SUMO died"), "{log}");
    assert!(!log.contains("invalid external input"), "{log}");
    assert!(log.contains("bridge stopped (error)"), "{log}");
    let s = crate::support::stats(&stats_path);
    assert_eq!(s["stopped_by"], "error", "{s:#}");
    assert!(s["error"].as_str().unwrap().contains("SUMO died"), "{s:#}");
    assert!(s["steps"].as_u64().unwrap() > 0, "{s:#}");
    assert!(
        s["sent"]["udp"][addr.to_string()].as_u64().unwrap() > 0,
        "{s:#}"
    );
}
