//! Shared by the recordings tests: the bundled frames and the sample records.

#![allow(dead_code)]

use recordings::{Record, Transport};
use std::path::PathBuf;

/// `recordings/samples/<name>`.
pub(crate) fn sample_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("samples")
        .join(name)
}

/// The bundled BSM frames (samples/bsm-frames.hex).
pub(crate) fn sample_frames() -> Vec<Vec<u8>> {
    let text = std::fs::read_to_string(sample_path("bsm-frames.hex")).unwrap();
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| hex::decode(l).unwrap())
        .collect()
}

/// Start of the sample recordings: 2023-12-14 14:20:00 UTC.
pub(crate) const SAMPLE_START_US: i64 = 1_702_563_600_000_000;

/// The sample recordings' records: the bundled frames, 100 ms apart, twice
/// over: first sent to an OBU over UDP, then received back over MQTT.
pub(crate) fn sample_records() -> Vec<Record> {
    let local = "192.168.10.1:40001".parse().unwrap();
    let obu = "192.168.10.20:1516".parse().unwrap();
    let broker = "127.0.0.1:1883".parse().unwrap();
    let me = "127.0.0.1:50000".parse().unwrap();
    let frames = sample_frames();
    let mut records = Vec::new();
    for (i, frame) in frames.iter().enumerate() {
        let t = SAMPLE_START_US + i as i64 * 100_000;
        records.push(Record::tx(t, Transport::Udp, local, obu, frame.clone()));
    }
    for (i, frame) in frames.iter().enumerate() {
        let t = SAMPLE_START_US + (frames.len() + i) as i64 * 100_000 + 1234;
        records.push(Record::rx(t, Transport::Mqtt, me, broker, frame.clone()));
    }
    records
}

/// A fresh scratch directory for one test.
pub(crate) fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("recordings-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Path of tshark, or a failure telling how to get it.
pub(crate) fn require_tool(tool: &str) -> PathBuf {
    let found = std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|p| p.join(tool))
            .find(|p| p.is_file())
    });
    match found {
        Some(p) => p,
        None => panic!(
            "{tool} is not installed: this test needs it. Run scripts/test.sh (it installs \
             tshark and tcpdump) or: apt-get update && DEBIAN_FRONTEND=noninteractive \
             apt-get install -y tshark tcpdump"
        ),
    }
}
