//! The real car changes the virtual traffic, end to end: a car sending its
//! BSMs over UDP to `vrbridge bridge` brakes to a stop on the test route,
//! and the human-driven virtual vehicles behind it (seen in the bridge's
//! own BSMs) brake too; in the same run without the car they do not.

use crate::support::*;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

const LIVE_S: f64 = 9.0;
/// The car appears this far along the route…
const CAR_START_M: f64 = 30.0;
/// …at this speed, cruises for this long…
const CAR_SPEED_MPS: f64 = 15.0;
const CRUISE_S: f64 = 1.0;
/// …then brakes to a stop at this rate (stopping at 67.5 m).
const DECEL_MPS2: f64 = 5.0;

fn origin() -> bridge::LocalOrigin {
    bridge::LocalOrigin::new(
        bridge::Wgs84 {
            latitude_deg: 42.2995,
            longitude_deg: -83.6985,
        },
        250.0,
    )
}

fn car_at(t: f64) -> (f64, f64, f64) {
    if t < CRUISE_S {
        return (CAR_START_M + CAR_SPEED_MPS * t, CAR_SPEED_MPS, 0.0);
    }
    let tb = (t - CRUISE_S).min(CAR_SPEED_MPS / DECEL_MPS2);
    let v = CAR_SPEED_MPS - DECEL_MPS2 * tb;
    let d =
        CAR_START_M + CAR_SPEED_MPS * CRUISE_S + CAR_SPEED_MPS * tb - 0.5 * DECEL_MPS2 * tb * tb;
    (d, v, if v > 0.0 { -DECEL_MPS2 } else { 0.0 })
}

fn stop_m() -> f64 {
    car_at(100.0).0
}

/// Sends the car's BSMs at 10 Hz to `bridge` from the moment `first` is set.
fn drive_car(bridge: SocketAddr, started: Instant) {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut n = 0u8;
    loop {
        let t = started.elapsed().as_secs_f64();
        if t > LIVE_S + 1.0 {
            return;
        }
        let (d, v, a) = car_at(t);
        let s = d / std::f64::consts::SQRT_2;
        let p = origin().to_wgs84(s, s);
        let unix_ms = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_millis();
        n = (n + 1) % 128;
        let bsm = j2735::Bsm {
            msg_count: n,
            temporary_id: [0xCA, 0xFE, 0, 1],
            sec_mark_ms: Some((unix_ms % 60_000) as u16),
            latitude_deg: Some(p.latitude_deg),
            longitude_deg: Some(p.longitude_deg),
            speed_mps: Some(v),
            accel_long_mps2: Some(a),
            heading_deg: Some(45.0),
            ..Default::default()
        };
        let _ = socket.send_to(&bsm.encode().unwrap(), bridge);
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Starts a bridge sending to a fresh receiver (and listening for the car
/// when `listen` is given); returns what it sent, with arrival times.
fn bridge_run(
    scratch: &Scratch,
    name: &str,
    scenario: &std::path::Path,
    listen: Option<u16>,
) -> (std::process::Child, UdpSocket) {
    let (rx, addr) = receiver();
    let listen = listen
        .map(|p| format!("[listen]\naddr = \"127.0.0.1:{p}\"\n"))
        .unwrap_or_default();
    let config = scratch.write(
        &format!("{name}.toml"),
        format!(
            "[simulator]\nwarmup_s = 120.0\nscenario = \"{}\"\n\n[clock]\nduration_s = {LIVE_S}\n\n\
             [[obu]]\nto = \"{addr}\"\n\n{listen}",
            scenario.display()
        ),
    );
    let stats = scratch.join(format!("{name}-stats.json"));
    let child = spawn_bridge(
        scratch,
        &[
            "--config",
            config.to_str().unwrap(),
            "--stats-json",
            stats.to_str().unwrap(),
        ],
        &format!("{name}.log"),
    );
    (child, rx)
}

/// The lowest speed of a virtual vehicle on the route's first straight
/// behind the car's stop, from `from_s` after the first BSM on; and how
/// many such BSMs there were.
fn slowest_behind(got: &[(Instant, Vec<u8>)], from_s: f64) -> (f64, usize) {
    let t0 = got[0].0;
    let mut lowest = f64::INFINITY;
    let mut n = 0;
    for (at, d) in got {
        if at.duration_since(t0).as_secs_f64() < from_s {
            continue;
        }
        let bsm = j2735::Bsm::decode(d).unwrap();
        let (x, y) = origin().to_local(bridge::Wgs84 {
            latitude_deg: bsm.latitude_deg.unwrap(),
            longitude_deg: bsm.longitude_deg.unwrap(),
        });
        let along = (x + y) / std::f64::consts::SQRT_2;
        if (x - y).abs() < 3.0 && along > 0.0 && along < stop_m() - 1.0 {
            lowest = lowest.min(bsm.speed_mps.unwrap());
            n += 1;
        }
    }
    (lowest, n)
}

#[test]
fn virtual_followers_brake_behind_the_real_car() {
    let scratch = Scratch::new("virtual_followers_brake_behind_the_real_car");
    let scenario = dense_scenario(&scratch, "dense.toml", 900.0);
    let listen = free_udp_port();
    let (with_child, with_rx) = bridge_run(&scratch, "car-with", &scenario, Some(listen));
    let (without_child, without_rx) = bridge_run(&scratch, "car-without", &scenario, None);

    // The car starts when the bridge goes live (its first BSM arrives).
    with_rx
        .set_read_timeout(Some(Duration::from_secs(30)))
        .unwrap();
    let mut buf = [0u8; 2048];
    let (n, _) = with_rx.recv_from(&mut buf).expect("the bridge is live");
    let first = (Instant::now(), buf[..n].to_vec());
    let started = Instant::now();
    let car =
        std::thread::spawn(move || drive_car(SocketAddr::from(([127, 0, 0, 1], listen)), started));

    let without_thread = std::thread::spawn(move || {
        collect(
            &without_rx,
            Duration::from_millis(1500),
            Duration::from_secs(40),
        )
    });
    let mut with = vec![first];
    with.extend(collect(
        &with_rx,
        Duration::from_millis(1500),
        Duration::from_secs(40),
    ));
    let without = without_thread.join().unwrap();
    car.join().unwrap();
    assert!(wait(
        &scratch,
        with_child,
        Duration::from_secs(30),
        "car-with.log"
    )
    .success());
    assert!(wait(
        &scratch,
        without_child,
        Duration::from_secs(30),
        "car-without.log"
    )
    .success());

    let s = stats(&scratch.join("car-with-stats.json"));
    assert!(
        s["received"]["car_bsms_applied"].as_u64().unwrap() >= 50,
        "{s:#}"
    );
    assert_eq!(s["core"]["cars_joined"], 1);

    // From 2 s after the car stopped.
    let from_s = CRUISE_S + CAR_SPEED_MPS / DECEL_MPS2 + 2.0;
    let (with_car, n_with) = slowest_behind(&with, from_s);
    let (no_car, n_without) = slowest_behind(&without, from_s);
    eprintln!(
        "slowest virtual vehicle behind the car's stop: {with_car:.2} m/s with the car ({n_with} BSMs), \
         {no_car:.2} m/s without ({n_without} BSMs)"
    );
    assert!(
        n_with > 0 && n_without > 0,
        "vehicles behind the stop: {n_with} / {n_without}"
    );
    assert!(
        with_car < 1.0,
        "behind the stopped car the slowest follower drives {with_car} m/s"
    );
    assert!(
        no_car > 5.0,
        "without the car the slowest vehicle there drives {no_car} m/s"
    );
}
