//! Bad input never stops the bridge: garbage, truncated frames, oversize
//! datagrams, strangers and our own echoes are counted by reason and
//! dropped, while the car's BSMs (bare, 1609.2-unsecured, WSMP) are taken.
//! Ctrl-C stops it cleanly with its counters written.

use crate::support::*;
use std::net::UdpSocket;
use std::time::Duration;

fn car_bsm(sec_mark_ms: u16) -> Vec<u8> {
    let origin = bridge::LocalOrigin::new(
        bridge::Wgs84 {
            latitude_deg: 42.2995,
            longitude_deg: -83.6985,
        },
        250.0,
    );
    let p = origin.to_wgs84(20.0, 20.0);
    j2735::Bsm {
        temporary_id: [0xCA, 0xFE, 0, 9],
        sec_mark_ms: Some(sec_mark_ms),
        latitude_deg: Some(p.latitude_deg),
        longitude_deg: Some(p.longitude_deg),
        speed_mps: Some(5.0),
        ..Default::default()
    }
    .encode()
    .unwrap()
}

fn sec_mark_now() -> u16 {
    let ms = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_millis();
    (ms % 60_000) as u16
}

#[test]
fn bad_input_is_counted_by_reason_and_the_bridge_keeps_going() {
    let scratch = Scratch::new("bad_input_is_counted_by_reason_and_the_bridge_keeps_going");
    let (obu_rx, obu_addr) = receiver();
    let listen_port = free_udp_port();
    let stats_path = scratch.join("bad-stats.json");
    let config = scratch.write(
        "bad.toml",
        format!(
            "[simulator]\nwarmup_s = 60.0\n\n[clock]\nduration_s = 4.0\n\n\
             [[obu]]\nto = \"{obu_addr}\"\n\n\
             [listen]\naddr = \"127.0.0.1:{listen_port}\"\nallow = [\"127.0.0.1\"]\nmax_datagram_bytes = 400\n"
        ),
    );
    let child = spawn_bridge(
        &scratch,
        &[
            "--config",
            config.to_str().unwrap(),
            "--stats-json",
            stats_path.to_str().unwrap(),
        ],
        "bad.log",
    );
    // Wait until the bridge is live (its first BSM arrives).
    obu_rx
        .set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    let mut buf = [0u8; 2048];
    let (n, _) = obu_rx.recv_from(&mut buf).expect("the bridge is sending");
    let own = buf[..n].to_vec();

    let to = ("127.0.0.1", listen_port);
    let friend = UdpSocket::bind("127.0.0.1:0").unwrap();
    let stranger = UdpSocket::bind("127.0.0.2:0").expect("127.0.0.2 is loopback on Linux");
    let good = car_bsm(sec_mark_now());
    let pause = || std::thread::sleep(Duration::from_millis(15));
    for _ in 0..5 {
        friend.send_to(b"definitely not a BSM", to).unwrap();
        pause();
        friend.send_to(&good[..good.len() / 2], to).unwrap();
        pause();
        friend.send_to(&[0x00; 1000], to).unwrap();
        pause();
        stranger.send_to(&good, to).unwrap();
        pause();
        friend.send_to(&own, to).unwrap();
        pause();
    }
    let good = car_bsm(sec_mark_now());
    friend.send_to(&good, to).unwrap();
    pause();
    friend
        .send_to(&j2735::wrap_ieee1609_unsecured(&good), to)
        .unwrap();
    pause();
    friend
        .send_to(
            &j2735::wrap_wsmp(j2735::PSID_BSM, &j2735::wrap_ieee1609_unsecured(&good)),
            to,
        )
        .unwrap();

    // Still running and still sending after all that.
    drop(collect(
        &obu_rx,
        Duration::from_millis(1500),
        Duration::from_secs(20),
    ));
    let status = wait(&scratch, child, Duration::from_secs(30), "bad.log");
    assert!(status.success(), "{}", log_of(&scratch, "bad.log"));
    let s = stats(&stats_path);
    let dropped = &s["dropped"];
    assert_eq!(dropped["stranger"], 5, "{s:#}");
    assert_eq!(dropped["oversize"], 5, "{s:#}");
    assert_eq!(dropped["undecodable"], 10, "{s:#}");
    assert_eq!(dropped["own_echo"], 5, "{s:#}");
    assert_eq!(s["received"]["udp_datagrams"], 28, "{s:#}");
    assert_eq!(s["received"]["car_bsms_applied"], 3, "{s:#}");
    assert_eq!(s["core"]["cars_joined"], 1, "{s:#}");
    assert_eq!(s["stopped_by"], "duration");
    // The log says so, at a limited rate.
    let log = log_of(&scratch, "bad.log");
    assert!(log.contains("dropped UDP datagram"), "{log}");
    assert!(log.contains("allow-list"), "{log}");
}

#[test]
fn ctrl_c_stops_cleanly_with_a_summary_and_counters() {
    let scratch = Scratch::new("ctrl_c_stops_cleanly_with_a_summary_and_counters");
    let stats_path = scratch.join("ctrlc-stats.json");
    let child = spawn_bridge(
        &scratch,
        &["--stats-json", stats_path.to_str().unwrap()],
        "ctrlc.log",
    );
    std::thread::sleep(Duration::from_millis(1500));
    let pid = child.id().to_string();
    assert!(std::process::Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .unwrap()
        .success());
    let status = wait(&scratch, child, Duration::from_secs(10), "ctrlc.log");
    assert!(status.success(), "{}", log_of(&scratch, "ctrlc.log"));
    let s = stats(&stats_path);
    assert_eq!(s["stopped_by"], "ctrl-c");
    assert!(s["steps"].as_u64().unwrap() >= 5);
    assert!(log_of(&scratch, "ctrlc.log").contains("bridge stopped (ctrl-c)"));
}

/// `vrbridge bridge ARGS` that must fail at start: its stderr.
fn refused(args: &[&str]) -> String {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vrbridge"))
        .arg("bridge")
        .args(args)
        .args(["--virtual-clock", "--duration", "0"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "{args:?} was accepted: {err}");
    err
}

/// Config values outside their documented ranges are errors naming the
/// field and the file (they were sent as they were).
#[test]
fn out_of_range_config_values_are_refused_naming_field_and_file() {
    let scratch = Scratch::new("out_of_range_config_values_are_refused_naming_field_and_file");
    for (name, toml, field, hint) in [
        ("priority", "[ifm]\npriority = 9\n", "ifm.priority", "0..=7"),
        (
            "tx-mode",
            "[ifm]\ntx_mode = \"BOGUS\"\n",
            "ifm.tx_mode",
            "CONT or ALT",
        ),
        ("psid", "[ifm]\npsid = \"not-a-psid\"\n", "ifm.psid", "hex"),
        (
            "channel",
            "[ifm]\ntx_channel = 9999\n",
            "ifm.tx_channel",
            "172..=184",
        ),
        (
            "datagram",
            "[listen]\naddr = \"127.0.0.1:0\"\nmax_datagram_bytes = 0\n",
            "listen.max_datagram_bytes",
            "1..=65507",
        ),
        (
            "per-step",
            "[listen]\naddr = \"127.0.0.1:0\"\nmax_datagrams_per_step = 0\n",
            "listen.max_datagrams_per_step",
            "1..=",
        ),
        ("max-cars", "[bsm]\nmax_cars = 0\n", "bsm.max_cars", "1..="),
        (
            "margin",
            "[bsm]\ncar_area_margin_m = -1.0\n",
            "bsm.car_area_margin_m",
            ">= 0",
        ),
        (
            "obu-port",
            "[[obu]]\nto = \"127.0.0.1:0\"\n",
            "obu.to",
            "port 0",
        ),
        ("record", "record = \"x.txt\"\n", "record", ".pcapng"),
    ] {
        let config = scratch.write(&format!("range-{name}.toml"), toml);
        let err = refused(&["--config", config.to_str().unwrap()]);
        assert!(err.contains(field), "{name}: {err}");
        assert!(err.contains(hint), "{name}: {err}");
        assert!(err.contains(config.to_str().unwrap()), "{name}: {err}");
    }
}

/// The same checks hold for values given on the command line.
#[test]
fn out_of_range_flags_are_refused_naming_the_flag() {
    let scratch = Scratch::new("out_of_range_flags_are_refused_naming_the_flag");
    let err = refused(&["--obu", "udp://127.0.0.1:0"]);
    assert!(err.contains("--obu") && err.contains("port 0"), "{err}");
    let err = refused(&["--obu", "udp://0.0.0.0:1516"]);
    assert!(
        err.contains("--obu") && err.contains("no destination"),
        "{err}"
    );
    let record = scratch.join("x.txt");
    let err = refused(&["--record", record.to_str().unwrap()]);
    assert!(err.contains("--record") && err.contains(".pcapng"), "{err}");
    assert!(
        !record.exists(),
        "nothing was written to {}",
        record.display()
    );
    let err = refused(&["--allow", "127.0.0.1"]);
    assert!(err.contains("--allow") && err.contains("--listen"), "{err}");
}

/// A car's TemporaryID of five bytes is refused, not cut to four.
#[test]
fn a_five_byte_temporary_id_is_refused() {
    let scratch = Scratch::new("a_five_byte_temporary_id_is_refused");
    let text = include_str!("../../vehicle/examples/mcity.toml").replace(
        "temporary_id = [67, 65, 82, 1]",
        "temporary_id = [67, 65, 82, 1, 9]",
    );
    let config = scratch.write("five-byte-id.toml", &text);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vrbridge"))
        .args(["vehicle", "--config", config.to_str().unwrap()])
        .args(["--duration", "0"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("control.temporary_id") && err.contains("4 bytes"),
        "{err}"
    );
    assert!(err.contains(config.to_str().unwrap()), "{err}");
}
