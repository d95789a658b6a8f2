//! Our pcapng as Wireshark's tshark reads it: exactly our frames, our
//! addresses, our comments, valid IPv4 header checksums.

use crate::common::{checked_tool, sample_records, scratch};
use recordings::{FlushPolicy, PcapngWriter};
use std::process::Command;
use test_support::require_tool;

fn tshark(file: &std::path::Path, fields: &[&str]) -> Vec<String> {
    let tshark = checked_tool("tshark");
    let mut args = vec!["-r".to_string(), file.display().to_string()];
    args.extend(
        [
            "-o",
            "ip.check_checksum:TRUE",
            "-T",
            "fields",
            "-E",
            "separator=|",
        ]
        .map(String::from),
    );
    for f in fields {
        args.push("-e".into());
        args.push(f.to_string());
    }
    let out = Command::new(tshark)
        .args(&args)
        .output()
        .expect("tshark runs");
    assert!(
        out.status.success(),
        "tshark failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect()
}

#[test]
fn tshark_reads_exactly_our_frames() {
    if require_tool("tshark_reads_exactly_our_frames", "tshark", "tshark").is_none() {
        return;
    }
    let dir = scratch("tshark");
    let path = dir.join("out.pcapng");
    let records = sample_records();
    let file = std::fs::File::create(&path).unwrap();
    let mut writer = PcapngWriter::new(file, FlushPolicy::EveryWrite).unwrap();
    for r in &records {
        writer.write(r, r.time_unix_us.unwrap()).unwrap();
    }
    writer.finish().unwrap();

    let payloads = tshark(&path, &["udp.payload"]);
    let expected: Vec<String> = records.iter().map(|r| hex::encode(&r.payload)).collect();
    assert_eq!(payloads, expected);

    let rows = tshark(
        &path,
        &[
            "frame.time_epoch",
            "ip.src",
            "udp.srcport",
            "ip.dst",
            "udp.dstport",
            "ip.checksum.status",
            "frame.comment",
        ],
    );
    assert_eq!(rows.len(), records.len());
    for (row, record) in rows.iter().zip(&records) {
        let cols: Vec<&str> = row.split('|').collect();
        let time: f64 = cols[0].parse().unwrap();
        let want = record.time_unix_us.unwrap() as f64 / 1e6;
        assert!((time - want).abs() < 1e-5, "{time} vs {want}");
        assert_eq!(cols[1], record.src.ip().to_string(), "{row}");
        assert_eq!(cols[2], record.src.port().to_string(), "{row}");
        assert_eq!(cols[3], record.dst.ip().to_string(), "{row}");
        assert_eq!(cols[4], record.dst.port().to_string(), "{row}");
        // Wireshark checksum status: 0 = bad, 1 = good, 2 = unverified.
        assert_eq!(cols[5], "1", "IPv4 header checksum not good: {row}");
        let comment = format!(
            "direction={} transport={}",
            record.direction.unwrap().as_str(),
            record.transport.as_str()
        );
        assert_eq!(cols[6], comment, "{row}");
    }
}

#[test]
fn tshark_reads_the_bundled_sample() {
    if require_tool("tshark_reads_the_bundled_sample", "tshark", "tshark").is_none() {
        return;
    }
    let rows = tshark(
        &crate::common::sample_path("bench-sample.pcapng"),
        &["udp.payload"],
    );
    let expected: Vec<String> = sample_records()
        .iter()
        .map(|r| hex::encode(&r.payload))
        .collect();
    assert_eq!(rows, expected);
}
