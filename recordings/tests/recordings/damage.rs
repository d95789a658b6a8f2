//! Damaged input never panics: every reader, on every sample with bytes
//! changed anywhere, ends (with records, an error, or both).

use crate::common::sample_path;
use proptest::prelude::*;
use recordings::{frames_of, read, Format};

fn samples() -> Vec<(Format, Vec<u8>)> {
    [
        (Format::Pcapng, "bench-sample.pcapng"),
        (Format::JsonLines, "bench-sample.jsonl"),
        (Format::OdeBsmTx, "bsmTx-sample.bin"),
        (Format::OdeRxMsg, "rxMsg-sample.bin"),
        (Format::HexLines, "bsm-frames.hex"),
    ]
    .into_iter()
    .map(|(f, name)| (f, std::fs::read(sample_path(name)).unwrap()))
    .collect()
}

/// Reads everything, frames included; the count bounds the work done.
fn read_everything(format: Format, bytes: &[u8]) -> usize {
    let mut n = 0;
    for item in read(format, bytes) {
        n += 1;
        if let Ok(record) = item {
            n += frames_of(&record).count();
        }
    }
    n
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn changed_bytes_never_panic(
        which in 0usize..5,
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
        cut in any::<prop::sample::Index>(),
    ) {
        let (format, mut bytes) = samples().swap_remove(which);
        for (at, value) in edits {
            let i = at.index(bytes.len());
            bytes[i] = value;
        }
        let end = cut.index(bytes.len() + 1);
        read_everything(format, &bytes[..end]);
        // Also as a pcap: other formats' bytes behind a pcap header.
        let mut pcap = 0xa1b2_c3d4u32.to_le_bytes().to_vec();
        pcap.extend_from_slice(&[2, 0, 4, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xff, 0xff, 0, 0, 1, 0, 0, 0]);
        pcap.extend_from_slice(&bytes[..end]);
        read_everything(Format::Pcap, &pcap);
    }

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        for format in [Format::Pcap, Format::Pcapng, Format::JsonLines, Format::OdeJson, Format::HexLines, Format::OdeBsmTx, Format::OdeRxMsg, Format::RawBinary] {
            read_everything(format, &bytes);
        }
        let _ = recordings::detect(Some("x"), &bytes);
    }
}
