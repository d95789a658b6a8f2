//! The readers on captures made by tcpdump on this machine: Ethernet on
//! loopback, Linux cooked v1 and v2 on `any`, and the same file converted
//! to pcapng by Wireshark's editcap.

use crate::common::{checked_tool, sample_frames, scratch};
use recordings::{detect, frames_of, read, Format, Record};
use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use test_support::{require_tool, skip};

fn is_root() -> bool {
    // Only root (or CAP_NET_RAW) may capture; /proc/self/status says who we are.
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("Uid:"))
                .map(|l| l.split_whitespace().nth(1) == Some("0"))
        })
        .unwrap_or(false)
}

/// The datagrams the tests send: bare frames, one in 1609.2, one behind WSMP.
fn datagrams() -> Vec<Vec<u8>> {
    let frames = sample_frames();
    let mut out = frames.clone();
    out.push(j2735::wrap_ieee1609_unsecured(&frames[0]));
    out.push(j2735::wrap_wsmp(
        j2735::PSID_BSM,
        &j2735::wrap_ieee1609_unsecured(&frames[1]),
    ));
    out
}

/// Captures `datagrams` sent over loopback with tcpdump, returning the file.
fn capture(dir: &Path, name: &str, interface: &str, linktype: Option<&str>) -> (Vec<u8>, u16, u16) {
    let tcpdump = checked_tool("tcpdump");
    let receiver = UdpSocket::bind("127.0.0.1:0").unwrap();
    let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = receiver.local_addr().unwrap().port();
    let sender_port = sender.local_addr().unwrap().port();
    let file = dir.join(name);
    let to_send = datagrams();
    let mut args = vec!["-i".to_string(), interface.to_string(), "-U".into()];
    if let Some(l) = linktype {
        args.extend(["-y".to_string(), l.to_string()]);
    }
    args.extend([
        "-w".to_string(),
        file.display().to_string(),
        "-c".into(),
        to_send.len().to_string(),
        "udp".into(),
        "port".into(),
        port.to_string(),
    ]);
    let mut child = Command::new(tcpdump)
        .args(&args)
        .stderr(Stdio::piped())
        .spawn()
        .expect("tcpdump starts");
    // tcpdump says "listening on ..." once its filter is in place.
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    loop {
        line.clear();
        assert!(
            stderr.read_line(&mut line).unwrap() > 0,
            "tcpdump exited early"
        );
        if line.contains("listening on") {
            break;
        }
    }
    for d in &to_send {
        sender.send_to(d, ("127.0.0.1", port)).unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "tcpdump failed: {status}");
            break;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("tcpdump did not see {} packets in 10 s", to_send.len());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    (std::fs::read(&file).unwrap(), sender_port, port)
}

fn check(bytes: &[u8], format: Format, sender_port: u16, port: u16) {
    assert_eq!(detect(Some("capture.dump"), bytes), Some(format));
    let records: Vec<Record> = read(format, bytes).map(Result::unwrap).collect();
    let payloads: Vec<Vec<u8>> = records.iter().map(|r| r.payload.clone()).collect();
    assert_eq!(payloads, datagrams());
    let frames = sample_frames();
    let mut expected_frames = frames.clone();
    expected_frames.extend([frames[0].clone(), frames[1].clone()]);
    let mut found = Vec::new();
    for r in &records {
        assert_eq!(r.src, format!("127.0.0.1:{sender_port}").parse().unwrap());
        assert_eq!(r.dst, format!("127.0.0.1:{port}").parse().unwrap());
        assert!(r.time_unix_us.unwrap() > 1_700_000_000_000_000);
        for f in frames_of(r) {
            let f = f.unwrap();
            found.push(r.payload[f.frame_range].to_vec());
        }
    }
    assert_eq!(found, expected_frames);
}

#[test]
fn tcpdump_captures_on_loopback() {
    let test = "tcpdump_captures_on_loopback";
    if require_tool(test, "tcpdump", "tcpdump").is_none()
        || require_tool(test, "editcap", "tshark").is_none()
    {
        return;
    }
    if !is_root() {
        skip(test, "capturing needs root");
        return;
    }
    let dir = scratch("tcpdump");
    let (lo, sp, p) = capture(&dir, "lo.pcap", "lo", None);
    check(&lo, Format::Pcap, sp, p);

    // The same capture as pcapng, written by Wireshark's editcap.
    let editcap = checked_tool("editcap");
    let pcapng = dir.join("lo.pcapng");
    let status = Command::new(editcap)
        .args(["-F", "pcapng"])
        .arg(dir.join("lo.pcap"))
        .arg(&pcapng)
        .status()
        .unwrap();
    assert!(status.success());
    check(&std::fs::read(&pcapng).unwrap(), Format::Pcapng, sp, p);

    for (name, linktype) in [("sll.pcap", "LINUX_SLL"), ("sll2.pcap", "LINUX_SLL2")] {
        let (bytes, sp, p) = capture(&dir, name, "any", Some(linktype));
        let expected = if linktype == "LINUX_SLL" { 113u32 } else { 276 };
        assert_eq!(
            u32::from_le_bytes(bytes[20..24].try_into().unwrap()),
            expected
        );
        check(&bytes, Format::Pcap, sp, p);
    }
}
