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

/// A fresh scratch directory for one test (gone when it passes).
pub(crate) fn scratch(test: &str) -> test_support::Scratch {
    test_support::Scratch::new(&format!("recordings-{test}"))
}

/// A peer checked for at the test's start with `test_support::require_tool`.
pub(crate) fn checked_tool(tool: &str) -> PathBuf {
    test_support::tool(tool).expect("looked up at the test's start")
}
