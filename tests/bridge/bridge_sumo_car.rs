//! The real car in SUMO through `vrbridge bridge --sim sumo`: a car sending
//! its BSMs over UDP, its GPS a few metres off its lane, is put into the
//! bundled corridor (SUMO 1.15 used to crash with SIGSEGV on its first BSM),
//! stays where it is, and SUMO's drivers coming up behind it stop. Read back
//! from SUMO's own fcd-output.

use crate::support::*;
use std::collections::BTreeMap;
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The bridge goes live after this much simulated warm-up…
const WARMUP_S: f64 = 10.0;
/// …and runs this long on the wall clock.
const LIVE_S: f64 = 17.0;
/// The car stands this far along the ramp (its straight first 150 m run
/// at 45° from the corridor's origin)…
const CAR_AT_M: f64 = 130.0;
/// …its GPS this far left of its lane's centre: past the lane's side (the
/// lane is 3.2 m wide), on the shoulder.
const GPS_LEFT_M: f64 = 4.0;
/// SUMO's lane lies right of the ramp's edge line by half its width.
const LANE_RIGHT_OF_EDGE_M: f64 = 1.6;
/// The car's TemporaryID and its SUMO vehicle.
const CAR_ID: [u8; 4] = [0x12, 0x34, 0x56, 0x78];

/// The bundled corridor's geo-reference: SUMO's (0, 0).
fn origin() -> bridge::LocalOrigin {
    bridge::LocalOrigin::new(
        bridge::Wgs84 {
            latitude_deg: 42.2995,
            longitude_deg: -83.6985,
        },
        250.0,
    )
}

/// Where a point of the ramp's straight lies: along the edge line, right of it.
fn along_right(x: f64, y: f64) -> (f64, f64) {
    let s = std::f64::consts::FRAC_1_SQRT_2;
    ((x + y) * s, (x - y) * s)
}

/// The car's GPS fix, east-north metres.
fn car_fix() -> (f64, f64) {
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let right = LANE_RIGHT_OF_EDGE_M - GPS_LEFT_M;
    (CAR_AT_M * s + right * s, CAR_AT_M * s - right * s)
}

/// The shipped corridor (built as the bridge builds it) with SUMO's
/// fcd-output added: the `.sumocfg` to launch and the fcd file.
fn corridor_with_fcd(scratch: &Scratch) -> (PathBuf, PathBuf) {
    let dir = scratch.join("sumo");
    let cfg = sumo::bundled_scenario(&dir).expect("bundled corridor builds");
    let fcd = scratch.join("car-fcd.xml");
    let text = std::fs::read_to_string(&cfg).unwrap();
    let output = format!(
        "    <output>\n        <fcd-output value=\"{}\"/>\n    </output>\n</configuration>",
        fcd.display()
    );
    assert!(text.contains("</configuration>"));
    let with_fcd = cfg.with_file_name("corridor-fcd.sumocfg");
    std::fs::write(&with_fcd, text.replace("</configuration>", &output)).unwrap();
    (with_fcd, fcd)
}

/// Sends the car's BSM at 10 Hz to `bridge` until `until`: standing still.
fn drive_car(bridge: SocketAddr, until: Instant) -> u32 {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let (x, y) = car_fix();
    let p = origin().to_wgs84(x, y);
    let mut sent = 0u32;
    while Instant::now() < until {
        let unix_ms = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_millis();
        let bsm = j2735::Bsm {
            msg_count: (sent % 128) as u8,
            temporary_id: CAR_ID,
            sec_mark_ms: Some((unix_ms % 60_000) as u16),
            latitude_deg: Some(p.latitude_deg),
            longitude_deg: Some(p.longitude_deg),
            speed_mps: Some(0.0),
            accel_long_mps2: Some(0.0),
            heading_deg: Some(45.0),
            ..Default::default()
        };
        let _ = socket.send_to(&bsm.encode().unwrap(), bridge);
        sent += 1;
        std::thread::sleep(Duration::from_millis(100));
    }
    sent
}

/// One vehicle in one fcd timestep.
#[derive(Debug, Clone, Copy)]
struct Fcd {
    x: f64,
    y: f64,
    speed: f64,
}

/// The fcd file by time (ms) and vehicle id; and whether SUMO closed it
/// (it writes the closing tag on a clean end).
fn read_fcd(path: &Path) -> (BTreeMap<i64, BTreeMap<String, Fcd>>, bool) {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("SUMO's fcd-output {}: {e}", path.display()));
    let attr = |line: &str, key: &str| -> Option<String> {
        let start = line.find(&format!(" {key}=\""))? + key.len() + 3;
        let len = line[start..].find('"')?;
        Some(line[start..start + len].to_string())
    };
    let mut out: BTreeMap<i64, BTreeMap<String, Fcd>> = BTreeMap::new();
    let mut now = None;
    for line in text.lines() {
        let line = line.trim();
        if line.starts_with("<timestep") {
            let t: f64 = attr(line, "time").unwrap().parse().unwrap();
            let ms = (t * 1000.0).round() as i64;
            out.entry(ms).or_default();
            now = Some(ms);
        } else if line.starts_with("<vehicle") {
            let num = |k| attr(line, k).unwrap().parse::<f64>().unwrap();
            let v = Fcd {
                x: num("x"),
                y: num("y"),
                speed: num("speed"),
            };
            out.get_mut(&now.unwrap())
                .unwrap()
                .insert(attr(line, "id").unwrap(), v);
        }
    }
    (out, text.trim_end().ends_with("</fcd-export>"))
}

#[test]
fn car_off_its_lane_stands_in_sumo_and_sumo_traffic_stops_behind_it() {
    let scratch = Scratch::new("car_off_its_lane_stands_in_sumo_and_sumo_traffic_stops_behind_it");
    if test_support::require_tool(
        "car_off_its_lane_stands_in_sumo_and_sumo_traffic_stops_behind_it",
        "sumo",
        "sumo",
    )
    .is_none()
    {
        return;
    }
    let (cfg, fcd_path) = corridor_with_fcd(&scratch);
    let (rx, obu) = receiver();
    let listen = free_udp_port();
    let config = scratch.write(
        "sumo-car.toml",
        format!("[simulator]\nwarmup_s = {WARMUP_S}\n"),
    );
    let stats_path = scratch.join("sumo-car-stats.json");
    let child = spawn_bridge(
        &scratch,
        &[
            "--config",
            config.to_str().unwrap(),
            "--sim",
            "sumo",
            "--sumo-cfg",
            cfg.to_str().unwrap(),
            "--obu",
            &format!("udp://{obu}"),
            "--listen",
            &format!("udp://127.0.0.1:{listen}"),
            "--duration",
            &LIVE_S.to_string(),
            "--stats-json",
            stats_path.to_str().unwrap(),
        ],
        "sumo-car.log",
    );
    // The car starts when the bridge is live (its first BSM out arrives).
    rx.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    let mut buf = [0u8; 2048];
    rx.recv_from(&mut buf).unwrap_or_else(|e| {
        panic!(
            "the bridge is live: {e}\n{}",
            log_of(&scratch, "sumo-car.log")
        )
    });
    let until = Instant::now() + Duration::from_secs_f64(LIVE_S + 1.0);
    let car =
        std::thread::spawn(move || drive_car(SocketAddr::from(([127, 0, 0, 1], listen)), until));
    let _ = collect(
        &rx,
        Duration::from_secs(3),
        Duration::from_secs_f64(LIVE_S + 30.0),
    );
    let status = wait(&scratch, child, Duration::from_secs(30), "sumo-car.log");
    let sent = car.join().unwrap();
    let log = log_of(&scratch, "sumo-car.log");
    assert!(status.success(), "bridge exit {status}: {log}");
    assert!(
        !log.contains("SIGSEGV") && !log.contains(" ERROR "),
        "{log}"
    );
    let s = stats(&stats_path);
    assert_eq!(s["stopped_by"], "duration", "{s:#}");
    assert_eq!(s["core"]["cars_joined"], 1, "{s:#}");
    let applied = s["received"]["car_bsms_applied"].as_u64().unwrap();
    assert!(
        applied >= 100 && applied <= u64::from(sent),
        "{applied} of {sent}: {s:#}"
    );

    let (fcd, closed) = read_fcd(&fcd_path);
    assert!(closed, "SUMO ended cleanly and closed its fcd-output");
    let last_ms = *fcd.keys().next_back().unwrap();
    assert!(
        last_ms as f64 >= (WARMUP_S + LIVE_S - 1.0) * 1000.0,
        "SUMO ran to {last_ms} ms"
    );
    // The car: every step from its first to the end, inside its lane
    // (0.1 m short of its left side, which is the edge line) where the GPS
    // puts it along the ramp, standing.
    let car_id = format!("ext.{}", u32::from_be_bytes(CAR_ID));
    let with_car: Vec<(i64, Fcd)> = fcd
        .iter()
        .filter_map(|(t, vs)| vs.get(&car_id).map(|v| (*t, *v)))
        .collect();
    let first_ms = with_car.first().expect("the car is in SUMO").0;
    let steps_since = fcd.range(first_ms..).count();
    assert_eq!(with_car.len(), steps_since, "the car stays in every step");
    assert!(
        with_car.len() as f64 >= (LIVE_S - 3.0) * 10.0,
        "{} steps with the car",
        with_car.len()
    );
    for (t, v) in &with_car {
        let (along, right) = along_right(v.x, v.y);
        assert!(
            (along - CAR_AT_M).abs() < 0.3 && (right - 0.1).abs() < 0.3,
            "t={t} ms: car at {along:.2} m along, {right:.2} m right of the edge line"
        );
        assert!(v.speed.abs() < 1e-6, "t={t} ms: car at {} m/s", v.speed);
    }

    // SUMO's drivers on the ramp behind it: the first (SUMO's seed 1 sends
    // it at 13.6 s) came up at speed and stopped just behind the car, where
    // nothing else stops anyone on the ramp's straight.
    let mut behind: BTreeMap<&str, (f64, f64, f64)> = BTreeMap::new();
    for vs in fcd.range(first_ms..).map(|(_, vs)| vs) {
        for (id, v) in vs.iter().filter(|(id, _)| id.starts_with("main.")) {
            let (along, right) = along_right(v.x, v.y);
            if along < CAR_AT_M && (right - LANE_RIGHT_OF_EDGE_M).abs() < 0.5 {
                let e = behind.entry(id).or_insert((0.0, f64::INFINITY, 0.0));
                e.0 = e.0.max(v.speed);
                e.1 = e.1.min(v.speed);
                e.2 = e.2.max(along);
            }
        }
    }
    eprintln!("SUMO vehicles behind the car (max, min m/s, furthest m): {behind:?}");
    let stopped: Vec<_> = behind
        .iter()
        .filter(|(_, (max, min, furthest))| {
            *max > 10.0 && *min < 0.5 && *furthest > CAR_AT_M - 15.0
        })
        .collect();
    assert!(
        !stopped.is_empty(),
        "a SUMO vehicle came up behind the car and stopped: {behind:?}"
    );
    for (id, (_, _, furthest)) in &behind {
        assert!(
            *furthest < CAR_AT_M - 4.0,
            "{id} reached {furthest} m: into the car"
        );
    }
}
