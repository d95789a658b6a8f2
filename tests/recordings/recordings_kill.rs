//! `vrbridge record` killed with SIGKILL in the middle of a stream at 200
//! and 2,000 datagrams per second: the file, read by tshark, holds every
//! datagram sent up to 100 ms before the kill. What a kill leaves is what
//! the file holds at that moment, so the file is also watched during the
//! stream: no datagram may take 100 ms or more to reach it, whenever the
//! kill comes.

use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use test_support::Scratch;

/// The loss the README promises at most.
const BOUND: Duration = Duration::from_millis(100);

fn scratch(name: &str) -> Scratch {
    Scratch::new(&format!("kill-{name}"))
}

/// Sequence numbers tshark reads from the capture. A last packet cut by
/// the kill is the one damage allowed.
fn tshark_sequence_numbers(tshark: &Path, file: &Path) -> Vec<u64> {
    let out = Command::new(tshark)
        .args([
            "-r",
            file.to_str().unwrap(),
            "-T",
            "fields",
            "-e",
            "udp.payload",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        assert!(
            stderr.contains("cut short in the middle of a packet"),
            "tshark could not read the file: {stderr}"
        );
    }
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let bytes = hex::decode(l.trim().replace(':', "")).unwrap();
            u64::from_be_bytes(bytes[..8].try_into().unwrap())
        })
        .collect()
}

fn killed_at_rate(rate_hz: u32) {
    let test = format!("record_killed_at_{rate_hz}_hz");
    let Some(tshark) = test_support::require_tool(&test, "tshark", "tshark") else {
        return;
    };
    let dir = scratch(&rate_hz.to_string());
    let out = dir.join("killed.pcapng");
    let port = UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let listen = format!("udp://127.0.0.1:{port}");
    let mut child = Command::new(env!("CARGO_BIN_EXE_vrbridge"))
        .args([
            "record",
            "--listen",
            &listen,
            "--out",
            out.to_str().unwrap(),
        ])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    stderr.read_line(&mut line).unwrap();
    assert!(line.starts_with("recording udp://"), "{line}");
    std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));

    // A sender on an absolute schedule; each datagram holds its number.
    let sent: Arc<Mutex<Vec<Instant>>> = Arc::default();
    let stop = Arc::new(AtomicBool::new(false));
    let sender = {
        let (sent, stop) = (sent.clone(), stop.clone());
        std::thread::spawn(move || {
            let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
            let period = Duration::from_secs(1) / rate_hz;
            let start = Instant::now();
            let mut n = 0u64;
            while !stop.load(Ordering::Relaxed) {
                let due = start + period * n as u32;
                while Instant::now() < due {
                    let left = due - Instant::now();
                    if left > Duration::from_micros(300) {
                        std::thread::sleep(left - Duration::from_micros(200));
                    }
                }
                let mut payload = n.to_be_bytes().to_vec();
                payload.resize(40, 0xa5);
                socket.send_to(&payload, ("127.0.0.1", port)).unwrap();
                sent.lock().unwrap().push(Instant::now());
                n += 1;
            }
        })
    };
    // Watch the file: every datagram's block has the same size, so its
    // length says how many datagrams a kill now would leave.
    let header = recordings::PcapngWriter::new(Vec::new(), recordings::FlushPolicy::EveryWrite)
        .unwrap()
        .finish()
        .unwrap()
        .len() as u64;
    let block = {
        let mut w =
            recordings::PcapngWriter::new(Vec::new(), recordings::FlushPolicy::EveryWrite).unwrap();
        let a = "127.0.0.1:1".parse().unwrap();
        let r = recordings::Record::rx(0, recordings::Transport::Udp, a, a, vec![0; 40]);
        w.write(&r, 0).unwrap();
        w.finish().unwrap().len() as u64 - header
    };
    let mut visible_at: Vec<Instant> = Vec::new();
    let watch_until = Instant::now() + Duration::from_millis(800);
    while Instant::now() < watch_until {
        let len = std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0);
        let now = Instant::now();
        let count = len.saturating_sub(header) / block;
        while (visible_at.len() as u64) < count {
            visible_at.push(now);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let killed_at = Instant::now();
    child.kill().unwrap(); // SIGKILL: no chance to flush
    child.wait().unwrap();
    std::thread::sleep(Duration::from_millis(50));
    stop.store(true, Ordering::Relaxed);
    sender.join().unwrap();

    let sent = sent.lock().unwrap();
    let worst = visible_at
        .iter()
        .zip(sent.iter())
        .map(|(seen, sent)| seen.saturating_duration_since(*sent))
        .max()
        .unwrap();
    eprintln!("at {rate_hz}/s the longest wait for the file was {worst:?}");
    assert!(
        worst < BOUND,
        "at {rate_hz}/s a datagram took {worst:?} to reach the file"
    );
    let must_have: Vec<u64> = (0..sent.len() as u64)
        .filter(|&n| sent[n as usize] + BOUND <= killed_at)
        .collect();
    assert!(
        must_have.len() as u32 > rate_hz / 2,
        "only {} sent before the bound",
        must_have.len()
    );
    let got = tshark_sequence_numbers(&tshark, &out);
    let missing: Vec<u64> = must_have
        .iter()
        .copied()
        .filter(|n| got.binary_search(n).is_err())
        .collect();
    let latest = got
        .last()
        .map(|&n| killed_at.saturating_duration_since(sent[n as usize]));
    assert!(
        missing.is_empty(),
        "at {rate_hz}/s: {} of {} datagrams sent 100 ms or more before the kill are missing \
         (first {:?}); the file's last was sent {latest:?} before the kill",
        missing.len(),
        must_have.len(),
        missing.first()
    );
    // And in order, each once.
    assert!(got.windows(2).all(|w| w[0] < w[1]), "{got:?}");
}

#[test]
fn killed_at_200_per_second_loses_at_most_the_last_100_ms() {
    killed_at_rate(200);
}

#[test]
fn killed_at_2000_per_second_loses_at_most_the_last_100_ms() {
    killed_at_rate(2000);
}
