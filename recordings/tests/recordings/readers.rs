//! The readers on our own files, hand-built captures of other link types,
//! and damaged files: every good record before the damage, then a typed error.

use crate::common::{sample_frames, sample_path, sample_records, SAMPLE_START_US};
use recordings::{
    bsm_tx_record, detect, frames_of, read, rx_msg_record, Direction, FlushPolicy, Format,
    JsonLinesWriter, PcapngWriter, ReadError, Record,
};

fn pcapng_bytes(records: &[Record]) -> Vec<u8> {
    let mut writer = PcapngWriter::new(Vec::new(), FlushPolicy::EveryWrite).unwrap();
    for r in records {
        writer.write(r, 0).unwrap();
    }
    writer.finish().unwrap()
}

fn json_bytes(records: &[Record]) -> Vec<u8> {
    let mut writer = JsonLinesWriter::new(Vec::new(), FlushPolicy::EveryWrite);
    for r in records {
        writer.write(r, 0).unwrap();
    }
    writer.finish().unwrap()
}

fn ode_bsm_tx_bytes() -> Vec<u8> {
    let mut out = Vec::new();
    for (i, frame) in sample_frames().iter().enumerate() {
        let t = SAMPLE_START_US + i as i64 * 100_000;
        let payload = j2735::wrap_ieee1609_unsecured(frame);
        let direction = (i % 2) as u8;
        out.extend(bsm_tx_record(
            direction,
            (t / 1_000_000) as u32,
            (t / 1000 % 1000) as u16,
            &payload,
        ));
    }
    out
}

fn ode_rx_msg_bytes() -> Vec<u8> {
    let mut out = Vec::new();
    for (i, frame) in sample_frames().iter().enumerate() {
        let t = SAMPLE_START_US + i as i64 * 100_000;
        let payload = j2735::wrap_ieee1609_unsecured(frame);
        out.extend(rx_msg_record(
            (t / 1_000_000) as u32,
            (t / 1000 % 1000) as u16,
            &payload,
        ));
    }
    out
}

/// The bundled samples are what the writers make today. Regenerate with
/// `UPDATE_SAMPLES=1 cargo test -p recordings --test readers samples_are_current`.
#[test]
fn samples_are_current() {
    let records = sample_records();
    let samples = [
        ("bench-sample.pcapng", pcapng_bytes(&records)),
        ("bench-sample.jsonl", json_bytes(&records)),
        ("bsmTx-sample.bin", ode_bsm_tx_bytes()),
        ("rxMsg-sample.bin", ode_rx_msg_bytes()),
    ];
    for (name, bytes) in samples {
        let path = sample_path(name);
        if std::env::var_os("UPDATE_SAMPLES").is_some() {
            std::fs::write(&path, &bytes).unwrap();
        }
        let on_disk = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            on_disk == bytes,
            "{name} is stale: rerun with UPDATE_SAMPLES=1"
        );
    }
}

fn read_all(name: Option<&str>, bytes: &[u8]) -> (Format, Vec<Result<Record, ReadError>>) {
    let format = detect(name, bytes).expect("format detected");
    (format, read(format, bytes).collect())
}

#[test]
fn pcapng_round_trip() {
    let records = sample_records();
    let bytes = pcapng_bytes(&records);
    let (format, back) = read_all(Some("anything.bin"), &bytes);
    assert_eq!(format, Format::Pcapng);
    let back: Vec<Record> = back.into_iter().map(Result::unwrap).collect();
    assert_eq!(back, records);
}

#[test]
fn json_lines_round_trip() {
    let records = sample_records();
    let (format, back) = read_all(None, &json_bytes(&records));
    assert_eq!(format, Format::JsonLines);
    let back: Vec<Record> = back.into_iter().map(Result::unwrap).collect();
    assert_eq!(back, records);
}

#[test]
fn ode_logs_give_the_frames_inside_1609_2() {
    for (name, bytes) in [
        ("bsmTx_1702563600.bin", ode_bsm_tx_bytes()),
        ("dir/rxMsg_1702563600.bin", ode_rx_msg_bytes()),
    ] {
        let (_, back) = read_all(Some(name), &bytes);
        assert_eq!(back.len(), sample_frames().len(), "{name}");
        for (i, (record, frame)) in back.iter().zip(sample_frames()).enumerate() {
            let record = record.as_ref().unwrap();
            assert_eq!(
                record.time_unix_us,
                Some(SAMPLE_START_US + i as i64 * 100_000)
            );
            let found: Vec<_> = frames_of(record).map(Result::unwrap).collect();
            assert_eq!(found.len(), 1);
            assert_eq!(
                &record.payload[found[0].frame_range.clone()],
                &frame[..],
                "{name} #{i}"
            );
        }
        if name.contains("rxMsg") {
            assert!(back
                .iter()
                .all(|r| r.as_ref().unwrap().direction == Some(Direction::Rx)));
        }
    }
}

/// Cut anywhere, a file gives a prefix of its records and, unless the cut
/// falls between records, a truncation error; never a panic.
fn check_every_cut(name: &str, bytes: &[u8], records: &[Record]) {
    let format = detect(Some(name), bytes).unwrap();
    for cut in 0..bytes.len() {
        let items: Vec<_> = read(format, &bytes[..cut]).collect();
        let good = items.iter().take_while(|i| i.is_ok()).count();
        assert!(good <= records.len());
        for (item, record) in items.iter().zip(records).take(good) {
            assert_eq!(item.as_ref().unwrap(), record, "{name} cut at {cut}");
        }
        assert!(
            items.len() <= good + 1,
            "{name} cut at {cut}: nothing after the error"
        );
        if let Some(Err(e)) = items.get(good) {
            assert!(
                matches!(e, ReadError::Truncated { .. } | ReadError::BadLine { .. }),
                "{name} cut at {cut}: {e}"
            );
        }
    }
}

#[test]
fn truncated_files_give_good_records_then_an_error() {
    let records = sample_records();
    let pcapng = pcapng_bytes(&records);
    // Sizes of the headers our writer puts first (SHB + IDB).
    let (_, all) = read_all(None, &pcapng);
    assert_eq!(all.len(), records.len());
    check_every_cut("x.pcapng", &pcapng, &records);
    let items: Vec<_> = read(Format::Pcapng, &pcapng[..pcapng.len() - 7]).collect();
    assert_eq!(items.len(), records.len());
    assert!(matches!(
        items.last(),
        Some(Err(ReadError::Truncated {
            what: "pcapng block",
            ..
        }))
    ));

    let ode = ode_bsm_tx_bytes();
    let ode_records: Vec<Record> = read(Format::OdeBsmTx, &ode).map(Result::unwrap).collect();
    check_every_cut("bsmTx.bin", &ode, &ode_records);
}

#[test]
fn corrupt_block_length_is_a_typed_error_after_the_good_records() {
    let records = sample_records();
    let mut bytes = pcapng_bytes(&records);
    // Find the third packet block and break its trailing length.
    let mut at = 0;
    let mut blocks = Vec::new();
    while at < bytes.len() {
        let len = u32::from_le_bytes(bytes[at + 4..at + 8].try_into().unwrap()) as usize;
        blocks.push((at, len));
        at += len;
    }
    let (third_epb, len) = blocks[2 + 2];
    bytes[third_epb + len - 4] ^= 0xff;
    let items: Vec<_> = read(Format::Pcapng, &bytes).collect();
    assert_eq!(items.len(), 3);
    assert_eq!(items[0].as_ref().unwrap(), &records[0]);
    assert_eq!(items[1].as_ref().unwrap(), &records[1]);
    assert!(matches!(items[2], Err(ReadError::Corrupt { offset, .. }) if offset == third_epb));
}

/// A classic pcap (big-endian, nanoseconds) of raw IPv4 (link type 228),
/// built by hand as other tools write it.
#[test]
fn pcap_big_endian_nanoseconds_raw_ipv4() {
    let payload = &sample_frames()[0];
    let udp_len = 8 + payload.len();
    let mut ip = vec![
        0x45, 0, 0, 0, 0, 0, 0, 0, 64, 17, 0, 0, 10, 0, 0, 1, 10, 0, 0, 2,
    ];
    ip[2..4].copy_from_slice(&((20 + udp_len) as u16).to_be_bytes());
    ip.extend_from_slice(&5398u16.to_be_bytes());
    ip.extend_from_slice(&46800u16.to_be_bytes());
    ip.extend_from_slice(&(udp_len as u16).to_be_bytes());
    ip.extend_from_slice(&[0, 0]);
    ip.extend_from_slice(payload);
    let mut file = Vec::new();
    file.extend_from_slice(&0xa1b2_3c4du32.to_be_bytes());
    file.extend_from_slice(&2u16.to_be_bytes());
    file.extend_from_slice(&4u16.to_be_bytes());
    file.extend_from_slice(&[0; 8]);
    file.extend_from_slice(&65535u32.to_be_bytes());
    file.extend_from_slice(&228u32.to_be_bytes());
    file.extend_from_slice(&1_702_563_600u32.to_be_bytes());
    file.extend_from_slice(&123_456_789u32.to_be_bytes());
    file.extend_from_slice(&(ip.len() as u32).to_be_bytes());
    file.extend_from_slice(&(ip.len() as u32).to_be_bytes());
    file.extend_from_slice(&ip);
    let (format, items) = read_all(None, &file);
    assert_eq!(format, Format::Pcap);
    let record = items[0].as_ref().unwrap();
    assert_eq!(items.len(), 1);
    assert_eq!(&record.payload, payload);
    assert_eq!(record.time_unix_us, Some(1_702_563_600_123_456));
    assert_eq!(record.src, "10.0.0.1:5398".parse().unwrap());
    assert_eq!(record.dst, "10.0.0.2:46800".parse().unwrap());
    assert_eq!(record.direction, None);

    let items: Vec<_> = read(Format::Pcap, &file[..file.len() - 1]).collect();
    assert!(matches!(
        items[..],
        [Err(ReadError::Truncated { offset: 24, .. })]
    ));
    let mut wrong_link = file.clone();
    wrong_link[20..24].copy_from_slice(&147u32.to_be_bytes());
    let items: Vec<_> = read(Format::Pcap, &wrong_link).collect();
    assert_eq!(items, vec![Err(ReadError::UnsupportedLinkType(147))]);
}

#[test]
fn hex_lines_and_unknown_binary() {
    let text = format!(
        "{}\n1702563600.5 {}\n",
        hex::encode(&sample_frames()[0]),
        hex::encode(&sample_frames()[1])
    );
    let (format, items) = read_all(None, text.as_bytes());
    assert_eq!(format, Format::HexLines);
    assert_eq!(items.len(), 2);
    assert_eq!(
        items[1].as_ref().unwrap().time_unix_us,
        Some(1_702_563_600_500_000)
    );
    assert_eq!(
        detect(Some("blob.bin"), &[0xff, 0x00, 0x14]),
        Some(Format::RawBinary)
    );
    assert_eq!(detect(Some("empty.bin"), &[]), None);
}

/// samples/tcpdump-lo.pcap: `tcpdump -i lo -w` while `vrbridge replay`
/// sent bench-sample.pcapng to 127.0.0.1:45998.
#[test]
fn the_bundled_tcpdump_capture() {
    let bytes = std::fs::read(sample_path("tcpdump-lo.pcap")).unwrap();
    let (format, items) = read_all(Some("tcpdump-lo.pcap"), &bytes);
    assert_eq!(format, Format::Pcap);
    let records: Vec<Record> = items.into_iter().map(Result::unwrap).collect();
    let payloads: Vec<Vec<u8>> = records.iter().map(|r| r.payload.clone()).collect();
    let want: Vec<Vec<u8>> = sample_records().into_iter().map(|r| r.payload).collect();
    assert_eq!(payloads, want);
    assert!(records
        .iter()
        .all(|r| r.dst == "127.0.0.1:45998".parse().unwrap()));
}
