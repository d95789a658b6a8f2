//! USDOT ODE / Wyoming binary logs (`bsmTx`, `bsmLogDuringEvent`, `rxMsg`,
//! `dnMsg`): packed little-endian records back to back, usually
//! gzip-compressed. The record layouts are in [`Header`].
//!
//! [`LogReader`] streams a log record by record from any `BufRead`,
//! inflating gzip (found by its magic `1f 8b`, not the file name). Which
//! layout the log uses is found from its content: each candidate reads the
//! first 64 KiB and the first that reads them consistently (plausible times
//! and positions, every record where the last one ended) is used; failing
//! that, the one that reads them by its structure alone (a logger without a
//! time fix); failing that, the one that reads on from a later byte (damage
//! at the start); else the error says why each layout failed. A damaged
//! record gives an [`OdeError::BadRecord`] and reading goes on at the next
//! record that is plausible and followed by another.
//!
//! Each record keeps what the log says beside the payload ([`LogMeta`]):
//! its UTC time, the logger's position, the source and the IEEE 1609.2
//! security result code. The payload is IEEE 1609.2 data (or WSMP around
//! it); [`frames_of`](crate::frames_of) finds the frames in it.

use crate::error::ReadError;
use crate::ode_detect::{
    choose, choose_after_damage, read_at, starts_here, GZIP_MAGIC, PROBE_BYTES,
};
use crate::ode_layout::{Check, Parsed, Problem, MAX_RECORD};
use crate::ode_window::Window;
use crate::record::{unspecified, Direction, Record, Transport};
use std::io::{BufRead, Read};

pub use crate::ode_detect::sniff;
pub use crate::ode_error::OdeError;
pub use crate::ode_layout::{encode, Fields, Header, Layout, RawLocation, MAX_PAYLOAD};
pub use crate::ode_meta::{LogKind, LogLocation, LogMeta, OdeRecord, Source};
pub use crate::ode_security::security_result_name;

/// Streams the records of an ODE log; see the [module](self) documentation.
/// After a damaged record it goes on where the layout allows; after a
/// cut-off record, a read error or no fitting layout it ends.
pub struct LogReader<'a> {
    window: Window<'a>,
    hint: Option<LogKind>,
    chosen: Option<(Layout, Option<LogKind>)>,
    record: usize,
    done: bool,
}

impl<'a> LogReader<'a> {
    /// Reads `reader`, inflating it when it starts with the gzip magic.
    /// `hint` is the kind the file name says ([`LogKind::from_file_name`]).
    pub fn new<R: BufRead + 'a>(mut reader: R, hint: Option<LogKind>) -> LogReader<'a> {
        let gzip = reader.fill_buf().is_ok_and(|b| b.starts_with(&GZIP_MAGIC));
        let source: Box<dyn Read + 'a> = if gzip {
            Box::new(flate2::bufread::MultiGzDecoder::new(reader))
        } else {
            Box::new(reader)
        };
        LogReader {
            window: Window::new(source),
            hint,
            chosen: None,
            record: 0,
            done: false,
        }
    }

    /// The layout in use, once the first record was read.
    pub fn layout(&self) -> Option<Layout> {
        self.chosen.map(|(layout, _)| layout)
    }

    fn io_error(&mut self) -> Option<OdeError> {
        self.window.take_error().map(|e| OdeError::Io {
            offset: self.window.offset(),
            message: e.to_string(),
        })
    }

    /// Picks the layout from the first bytes. When none reads the first
    /// record but one reads on from a later byte, the log is damaged at its
    /// start: that is reported as a bad first record and reading goes on.
    fn detect(&mut self) -> Result<Option<(Layout, Option<LogKind>)>, OdeError> {
        if self.window.fill(PROBE_BYTES) == 0 {
            return match self.io_error() {
                Some(e) => Err(e),
                None => Ok(None),
            };
        }
        let ended = self.window.ended();
        let bytes = self.window.peek(PROBE_BYTES);
        match choose(bytes, ended, self.hint) {
            Ok((layout, kind, _)) => Ok(Some((layout, kind))),
            Err(OdeError::NoLayout { tried }) => match choose_after_damage(bytes, ended, self.hint)
            {
                Some((layout, kind, skip)) => {
                    self.chosen = Some((layout, kind));
                    self.record = 1;
                    self.window.advance(skip);
                    Err(OdeError::BadRecord {
                        record: 1,
                        offset: 0,
                        reason: format!(
                            "no layout reads it; the log is {layout} from byte {skip} on"
                        ),
                        resumed_at: Some(skip as u64),
                    })
                }
                None => Err(self.io_error().unwrap_or(OdeError::NoLayout { tried })),
            },
            Err(e) => Err(self.io_error().unwrap_or(e)),
        }
    }

    /// Skips to the next offset where a plausible record starts and is
    /// followed by another plausible record (or the end of the log).
    fn resync(&mut self, layout: Layout, bsm_log: bool) -> Option<u64> {
        loop {
            self.window.advance(1);
            if self.window.fill(2 * MAX_RECORD) == 0 {
                return None;
            }
            let ended = self.window.ended();
            if starts_here(layout, self.window.peek(2 * MAX_RECORD), ended, bsm_log) {
                return Some(self.window.offset());
            }
        }
    }

    fn read_one(&mut self) -> Option<Result<OdeRecord, OdeError>> {
        let (layout, kind) = match self.chosen {
            Some(chosen) => chosen,
            None => match self.detect() {
                Ok(Some(chosen)) => {
                    self.chosen = Some(chosen);
                    chosen
                }
                Ok(None) => return None,
                Err(e) => return Some(Err(e)),
            },
        };
        let bsm_log = kind == Some(LogKind::Bsm);
        let offset = self.window.offset();
        if self.window.fill(MAX_RECORD) == 0 {
            return self.io_error().map(Err);
        }
        let ended = self.window.ended();
        let bytes = self.window.peek(MAX_RECORD);
        self.record += 1;
        match read_at(layout, bytes, ended, Check::Layout, bsm_log) {
            Ok(parsed) => {
                let payload =
                    bytes[parsed.header_len..parsed.header_len + parsed.payload_len].to_vec();
                let record = self.record_of(layout, kind, offset, &parsed, payload);
                self.window.advance(parsed.record_len);
                Some(Ok(record))
            }
            Err(Problem::Short(needed)) => {
                let available = bytes.len();
                Some(Err(self.io_error().unwrap_or(OdeError::Truncated {
                    record: self.record,
                    offset,
                    needed,
                    available,
                })))
            }
            Err(Problem::Invalid(reason)) => {
                let resumed_at = self.resync(layout, bsm_log);
                if resumed_at.is_none() {
                    self.done = true;
                }
                Some(Err(OdeError::BadRecord {
                    record: self.record,
                    offset,
                    reason,
                    resumed_at,
                }))
            }
        }
    }

    fn record_of(
        &self,
        layout: Layout,
        kind: Option<LogKind>,
        offset: u64,
        parsed: &Parsed,
        payload: Vec<u8>,
    ) -> OdeRecord {
        let fields = &parsed.fields;
        let source = fields.source.map(|value| Source::of(kind, value));
        let direction = match (kind, source) {
            (_, Some(Source::Ev)) => Some(Direction::Tx),
            (Some(LogKind::Bsm | LogKind::RxMsg), _) => Some(Direction::Rx),
            _ => None,
        };
        let utc_unix_us = i64::from(fields.utc_sec) * 1_000_000 + i64::from(fields.msec) * 1000;
        OdeRecord {
            record: Record {
                time_unix_us: Some(utc_unix_us),
                direction,
                transport: Transport::Udp,
                src: unspecified(),
                dst: unspecified(),
                payload,
                topic: None,
            },
            log: LogMeta {
                record: self.record,
                offset,
                layout,
                kind,
                source,
                utc_unix_us,
                location: fields.location.as_ref().map(LogLocation::from_raw),
                security_result_code: fields.security,
            },
        }
    }
}

impl Iterator for LogReader<'_> {
    type Item = Result<OdeRecord, OdeError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let item = self.read_one();
        // Only a bad record with a good one after it lets reading go on.
        if !matches!(
            item,
            Some(Ok(_))
                | Some(Err(OdeError::BadRecord {
                    resumed_at: Some(_),
                    ..
                }))
        ) {
            self.done = true;
        }
        item
    }
}

/// An ODE log's records as plain [`Record`]s, like every other reader.
pub struct LogRecords<'a>(LogReader<'a>);

impl Iterator for LogRecords<'_> {
    type Item = Result<Record, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.0
            .next()
            .map(|item| item.map(Record::from).map_err(ReadError::from))
    }
}

/// The records of the ODE log in `reader` (gzip or not), for callers that
/// need only the datagrams and their times.
pub fn records<'a, R: BufRead + 'a>(reader: R, hint: Option<LogKind>) -> LogRecords<'a> {
    LogRecords(LogReader::new(reader, hint))
}

/// The logger's position written by [`bsm_tx_record`] and
/// [`rx_msg_record`]: every field "unavailable".
const UNAVAILABLE: RawLocation = RawLocation {
    latitude: 900_000_001,
    longitude: 1_800_000_001,
    elevation: -4096,
    speed: 8191,
    heading: 28_800,
};

/// Code 1, "unknown": what a logger writes when it did not verify.
const SECURITY_UNKNOWN: u8 = 1;

/// Builds one `bsmTx` record in the 2018 layout (direction 0 sent, 1
/// received), the logger's position unavailable: for tests and samples.
pub fn bsm_tx_record(direction: u8, utc_sec: u32, msec: u16, payload: &[u8]) -> Vec<u8> {
    record_2018(u32::from(direction), utc_sec, msec, payload)
}

/// Builds one `rxMsg` record in the 2018 layout, received from a remote
/// vehicle, the logger's position unavailable: for tests and samples.
pub fn rx_msg_record(utc_sec: u32, msec: u16, payload: &[u8]) -> Vec<u8> {
    record_2018(2, utc_sec, msec, payload)
}

/// One 2018-layout record from `source`, position unavailable, unverified.
fn record_2018(source: u32, utc_sec: u32, msec: u16, payload: &[u8]) -> Vec<u8> {
    let fields = Fields {
        source: Some(source),
        location: Some(UNAVAILABLE),
        utc_sec,
        msec,
        security: Some(SECURITY_UNKNOWN),
    };
    let layout = Layout {
        header: Header::Source2018,
        newline: false,
    };
    encode(layout, &fields, payload)
}
