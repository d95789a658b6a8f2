//! The BSM input's sender allow-list (`--bsm-in-allow`, `[io]
//! bsm_in_allow`): two senders on 127.0.0.2 and 127.0.0.3, only the first
//! allowed; the other's datagrams are counted and dropped with a warning
//! at a limited rate.

use crate::support::{background_bsm, read_stats, vehicle, work_dir, StderrLines, MCITY};
use std::net::UdpSocket;
use std::process::Stdio;
use std::time::{Duration, Instant};

/// Runs the head unit for 2 s with `extra` args, both senders sending 20
/// BSMs a second; gives the stats and stderr.
fn run_with(extra: &[&str], stats: &std::path::Path) -> (serde_json::Value, String, u64, u64) {
    let port = UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let bsm_in = format!("udp://127.0.0.1:{port}");
    let mut args = vec!["--bsm-in", &bsm_in, "--duration", "2", "--stats-json"];
    args.splice(0..0, extra.iter().copied());
    let mut child = vehicle(&args)
        .arg(stats)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = StderrLines::of(&mut child);
    let friend = UdpSocket::bind("127.0.0.2:0").unwrap();
    let stranger = UdpSocket::bind("127.0.0.3:0").unwrap();
    let (mut sent_friend, mut sent_stranger) = (0, 0);
    // Sending starts once the socket is bound, so every datagram counts.
    stderr.wait_for("accepting UDP");
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(1500) {
        sent_friend += u64::from(
            friend
                .send_to(&background_bsm([0xF1, 0, 0, 2]), ("127.0.0.1", port))
                .is_ok(),
        );
        sent_stranger += u64::from(
            stranger
                .send_to(&background_bsm([0xF1, 0, 0, 3]), ("127.0.0.1", port))
                .is_ok(),
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let status = child.wait().unwrap();
    let err = stderr.all();
    assert!(status.success(), "{err}");
    (read_stats(stats), err, sent_friend, sent_stranger)
}

#[test]
fn only_allowed_senders_reach_the_head_unit() {
    let dir = work_dir("allow");
    let stats = dir.join("stats.json");
    // The same list as a flag, and in the config file.
    let shipped = std::fs::read_to_string(MCITY).unwrap();
    let config = dir.join("mcity-allow.toml");
    let with_allow = shipped.replace("[io]\n", "[io]\nbsm_in_allow = [\"127.0.0.2/32\"]\n");
    assert_ne!(with_allow, shipped);
    std::fs::write(&config, with_allow).unwrap();
    let config = config.display().to_string();
    for extra in [&["--bsm-in-allow", "127.0.0.2"][..], &["--config", &config]] {
        let (s, err, friend, stranger) = run_with(extra, &stats);
        assert_eq!(
            s["bsm_strangers"].as_u64().unwrap(),
            stranger,
            "{extra:?}: {s}"
        );
        assert_eq!(s["bsm_frames"].as_u64().unwrap(), friend, "{extra:?}: {s}");
        let warnings = err
            .lines()
            .filter(|l| l.contains("not in the allow-list") && l.contains("127.0.0.3"))
            .count() as u64;
        assert!(
            warnings >= 1,
            "{extra:?}: a warning names the stranger: {err}"
        );
        assert!(
            warnings <= 10 && warnings < stranger,
            "{extra:?}: rate-limited: {warnings} lines for {stranger}"
        );
        assert!(err.contains("from strangers"), "{err}");
    }
    // Without a list every sender gets in.
    let (s, _, friend, stranger) = run_with(&[], &stats);
    assert_eq!(s["bsm_strangers"], 0);
    assert_eq!(s["bsm_frames"].as_u64().unwrap(), friend + stranger, "{s}");
}

#[test]
fn a_bad_allow_entry_is_refused_naming_it() {
    let out = vehicle(&["--bsm-in-allow", "127.0.0.2,10.0.0.0/33", "--duration", "0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("10.0.0.0/33") && err.contains("--bsm-in-allow"),
        "{err}"
    );
    // MQTT has no senders' addresses to check: a list there is refused, not ignored.
    let out = vehicle(&[
        "--bsm-in",
        "mqtt://127.0.0.1:1",
        "--bsm-in-allow",
        "127.0.0.2",
        "--duration",
        "0",
    ])
    .output()
    .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("udp:// input only"), "{err}");
}
