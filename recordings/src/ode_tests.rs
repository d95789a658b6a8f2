//! The ODE reader on logs of every layout, gzip or not, damaged or not.

use crate::ode::*;
use crate::record::Direction;
use std::io::Write;

const T0: u32 = 1_525_187_425;

fn fields(source: u32, i: u32) -> Fields {
    Fields {
        source: Some(source),
        location: Some(RawLocation {
            latitude: 405_659_938 + i as i32,
            longitude: -1_050_317_754,
            elevation: 14_409,
            speed: 14,
            heading: 25_060,
        }),
        utc_sec: T0 + i,
        msec: (i * 7 % 1000) as u16,
        security: Some(0),
    }
}

fn payload(i: usize) -> Vec<u8> {
    let mut p = vec![3, 0x80, 4, 0, 0x14, 1, i as u8];
    p.resize(7 + i % 5, 0xAA);
    p[2] = (p.len() - 3) as u8;
    p
}

/// A log of `n` records in `layout`, sources cycling below `sources`.
fn log(layout: Layout, n: usize, sources: u32) -> Vec<u8> {
    (0..n)
        .flat_map(|i| encode(layout, &fields(i as u32 % sources, i as u32), &payload(i)))
        .collect()
}

fn read_all(bytes: &[u8], hint: Option<LogKind>) -> Vec<Result<OdeRecord, OdeError>> {
    LogReader::new(bytes, hint).collect()
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut z = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(bytes).unwrap();
    z.finish().unwrap()
}

fn layouts() -> Vec<(Layout, Option<LogKind>, u32)> {
    let mut out = Vec::new();
    for newline in [false, true] {
        let l = |header| Layout { header, newline };
        out.push((l(Header::Source2018), Some(LogKind::Bsm), 2));
        out.push((l(Header::Source2018), Some(LogKind::RxMsg), 4));
        out.push((l(Header::Bsm2017), Some(LogKind::Bsm), 2));
        out.push((l(Header::RxMsg2017), Some(LogKind::RxMsg), 4));
        out.push((l(Header::DnMsg), Some(LogKind::DnMsg), 1));
    }
    out
}

#[test]
fn every_layout_is_found_from_the_content_with_or_without_a_name() {
    for (layout, kind, sources) in layouts() {
        let bytes = log(layout, 40, sources);
        for hint in [kind, None] {
            let items = read_all(&bytes, hint);
            assert_eq!(items.len(), 40, "{layout} {hint:?}");
            for (i, item) in items.iter().enumerate() {
                let r = item.as_ref().unwrap_or_else(|e| panic!("{layout}: {e}"));
                assert_eq!(r.log.layout, layout);
                assert_eq!(r.log.record, i + 1);
                assert_eq!(r.record.payload, payload(i), "{layout} record {}", i + 1);
                let f = fields(0, i as u32);
                assert_eq!(
                    r.record.time_unix_us,
                    Some(i64::from(f.utc_sec) * 1_000_000 + i64::from(f.msec) * 1000)
                );
                if layout.header != Header::Bsm2017 {
                    let at = r.log.location.unwrap();
                    assert_eq!(at.latitude_deg, Some((405_659_938 + i) as f64 / 1e7));
                    assert_eq!(at.elevation_m, Some(1440.9));
                    assert_eq!(at.speed_mps, Some(0.28));
                    assert_eq!(at.heading_deg, Some(313.25));
                }
            }
        }
        let gz = read_all(&gzip(&bytes), kind);
        assert_eq!(gz.len(), 40);
        assert!(gz.iter().all(Result::is_ok), "{layout} gzip");
        assert!(sniff(&bytes), "{layout}");
        assert!(
            sniff(&gzip(&bytes)[..200.min(bytes.len())]),
            "{layout} gzip prefix"
        );
    }
}

#[test]
fn directions_sources_and_security_codes() {
    let bsm = Layout {
        header: Header::Bsm2017,
        newline: false,
    };
    let items = read_all(&log(bsm, 4, 2), Some(LogKind::Bsm));
    let first = items[0].as_ref().unwrap();
    assert_eq!(first.record.direction, Some(Direction::Tx));
    assert_eq!(first.log.source, Some(Source::Ev));
    // 2017: only received-vehicle records carry the verification byte.
    assert_eq!(first.log.security_result_code, None);
    let second = items[1].as_ref().unwrap();
    assert_eq!(second.record.direction, Some(Direction::Rx));
    assert_eq!(second.log.security_result_code, Some(0));

    let rx = Layout {
        header: Header::RxMsg2017,
        newline: false,
    };
    let sources: Vec<Source> = read_all(&log(rx, 4, 4), None)
        .into_iter()
        .map(|r| r.unwrap().log.source.unwrap())
        .collect();
    assert_eq!(
        sources,
        [Source::Rsu, Source::Sat, Source::Rv, Source::Snmp]
    );
}

#[test]
fn a_bad_record_is_reported_with_its_number_and_offset_and_reading_goes_on() {
    let layout = Layout {
        header: Header::Source2018,
        newline: false,
    };
    let records: Vec<Vec<u8>> = (0..6)
        .map(|i| encode(layout, &fields(0, i), &payload(i as usize)))
        .collect();
    let mut bytes = Vec::new();
    for (i, r) in records.iter().enumerate() {
        let mut r = r.clone();
        if i == 2 {
            r[21] = 0xFF; // mSec 0x..FF, not below 1000
            r[22] = 0xFF;
        }
        bytes.extend(r);
    }
    let bad_at = (records[0].len() + records[1].len()) as u64;
    let items = read_all(&bytes, Some(LogKind::Bsm));
    assert_eq!(items.len(), 6);
    match &items[2] {
        Err(OdeError::BadRecord {
            record,
            offset,
            reason,
            resumed_at,
        }) => {
            assert_eq!(*record, 3);
            assert_eq!(*offset, bad_at);
            assert!(reason.contains("mSec 65535"), "{reason}");
            assert_eq!(*resumed_at, Some(bad_at + records[2].len() as u64));
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(items[3].as_ref().unwrap().record.payload, payload(3));
    assert_eq!(items[5].as_ref().unwrap().log.record, 6);
}

#[test]
fn a_log_damaged_at_its_start_is_read_from_its_first_good_record() {
    for (layout, kind, sources) in layouts() {
        let good = log(layout, 10, sources);
        let first_len = encode(layout, &fields(0, 0), &payload(0)).len();
        let mut bytes = good.clone();
        bytes[..first_len].fill(0xEE);
        for hint in [kind, None] {
            let items = read_all(&bytes, hint);
            assert_eq!(items.len(), 10, "{layout} {hint:?}");
            match &items[0] {
                Err(OdeError::BadRecord {
                    record: 1,
                    offset: 0,
                    reason,
                    resumed_at,
                }) => {
                    assert_eq!(*resumed_at, Some(first_len as u64), "{layout}: {reason}");
                    assert!(reason.contains(&layout.name()), "{reason}");
                }
                other => panic!("{layout}: {other:?}"),
            }
            assert_eq!(items[1].as_ref().unwrap().record.payload, payload(1));
            assert_eq!(items[1].as_ref().unwrap().log.record, 2);
        }
    }
}

#[test]
fn a_log_without_plausible_times_is_read_by_its_structure() {
    // A logger without a time fix writes utcTimeInSec 0.
    let layout = Layout {
        header: Header::Source2018,
        newline: true,
    };
    let bytes: Vec<u8> = (0..5)
        .flat_map(|i| {
            let f = Fields {
                utc_sec: 0,
                ..fields(0, i)
            };
            encode(layout, &f, &payload(i as usize))
        })
        .collect();
    let items = read_all(&bytes, Some(LogKind::Bsm));
    assert_eq!(items.len(), 5);
    assert!(items.iter().all(Result::is_ok), "{items:?}");
    assert_eq!(items[0].as_ref().unwrap().log.layout, layout);
    // Content detection stays strict.
    assert!(!sniff(&bytes));
}

#[test]
fn a_cut_log_gives_its_records_then_says_where_it_was_cut() {
    let layout = Layout {
        header: Header::Source2018,
        newline: true,
    };
    let bytes = log(layout, 3, 1);
    let items = read_all(&bytes[..bytes.len() - 5], None);
    assert_eq!(items.len(), 3);
    assert!(items[1].is_ok());
    assert!(matches!(
        items[2],
        Err(OdeError::Truncated { record: 3, .. })
    ));
    // A last record without its newline is whole.
    let items = read_all(&bytes[..bytes.len() - 1], None);
    assert!(items.iter().all(Result::is_ok));
    assert_eq!(items.len(), 3);
}

#[test]
fn no_layout_says_why_each_failed() {
    let items = read_all(&[0xEE; 300], Some(LogKind::Bsm));
    assert_eq!(items.len(), 1);
    let Err(e @ OdeError::NoLayout { tried }) = &items[0] else {
        panic!("{items:?}");
    };
    assert_eq!(tried.len(), 4);
    let text = e.to_string();
    assert!(text.contains("2018: record 1 at byte 0"), "{text}");
    assert!(text.contains("2017-bsm+newline"), "{text}");
    assert!(!sniff(&[0xEE; 300]));
    assert!(!sniff(b"{\"time\": 1}\n"));
    assert!(!sniff(b"0014250040\n"));
    assert!(read_all(&[], None).is_empty());
}

#[test]
fn memory_stays_bounded_on_a_long_log() {
    // A reader over a generated stream: 20k records never held at once.
    struct Endless {
        left: usize,
        pending: Vec<u8>,
    }
    impl std::io::Read for Endless {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            if self.pending.is_empty() && self.left > 0 {
                self.left -= 1;
                self.pending = encode(
                    Layout {
                        header: Header::Source2018,
                        newline: false,
                    },
                    &fields(0, 1),
                    &[3, 0x80, 2, 0, 0x14],
                );
            }
            let n = buf.len().min(self.pending.len());
            buf[..n].copy_from_slice(&self.pending[..n]);
            self.pending.drain(..n);
            Ok(n)
        }
    }
    let source = std::io::BufReader::new(Endless {
        left: 20_000,
        pending: Vec::new(),
    });
    let count = LogReader::new(source, None).filter(Result::is_ok).count();
    assert_eq!(count, 20_000);
}

mod damage {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// Any bytes, any changes to a log of any layout, any cut of its
        /// gzip form: the reader ends, never panics, and every record it
        /// gives fits the log.
        #[test]
        fn damaged_logs_never_panic(
            which in 0usize..10,
            edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..6),
            cut in any::<prop::sample::Index>(),
            noise in proptest::collection::vec(any::<u8>(), 0..300),
        ) {
            let (layout, kind, sources) = layouts()[which];
            let mut bytes = log(layout, 12, sources);
            for (at, value) in edits {
                let i = at.index(bytes.len());
                bytes[i] = value;
            }
            for hint in [kind, None] {
                let items = read_all(&bytes, hint);
                prop_assert!(items.len() <= 12 + 1 + bytes.len() / 2);
                for item in items.iter().flatten() {
                    prop_assert!(item.record.payload.len() <= MAX_PAYLOAD);
                }
            }
            let gz = gzip(&bytes);
            let end = cut.index(gz.len() + 1);
            let _ = read_all(&gz[..end], kind);
            let _ = sniff(&gz[..end]);
            let _ = read_all(&noise, None);
            let _ = sniff(&noise);
        }
    }
}
