//! USDOT ODE / Wyoming binary logs (`bsmTx`, `bsmLogDuringEvent`, `rxMsg`,
//! `dnMsg`): packed little-endian records back to back, usually
//! gzip-compressed. The record layouts are in [`Header`].
//!
//! [`LogReader`] streams a log record by record from any `BufRead`,
//! inflating gzip (found by its magic `1f 8b`, not the file name). Which
//! layout the log uses is found from its content: each candidate reads the
//! first 64 KiB and the first that reads them consistently (plausible times
//! and positions, every record where the last one ended) is used. A damaged
//! record gives an [`OdeError::BadRecord`] and reading goes on at the next
//! record that is plausible and followed by another.
//!
//! Each record keeps what the log says beside the payload ([`LogMeta`]):
//! its UTC time, the logger's position, the source and the IEEE 1609.2
//! security result code. The payload is IEEE 1609.2 data (or WSMP around
//! it); [`frames_of`](crate::frames_of) finds the frames in it.

use crate::error::ReadError;
use crate::ode_window::Window;
use crate::record::{unspecified, Direction, Record, Transport};
use std::io::{BufRead, Read};

pub use crate::ode_error::OdeError;
pub use crate::ode_layout::{encode, Fields, Header, Layout, RawLocation, MAX_PAYLOAD};
pub use crate::ode_security::security_result_name;

use crate::ode_layout::{parse, Check, Parsed, Problem, MAX_RECORD};

/// Bytes each candidate layout reads to be chosen.
const PROBE_BYTES: usize = 64 * 1024;
/// The gzip magic.
const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// Which log: named by the file-name prefix, or found from the layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogKind {
    /// `bsmTx` / `bsmLogDuringEvent`: BSMs this vehicle sent (and, in
    /// event logs, received).
    Bsm,
    /// `rxMsg`: messages received (BSM, TIM, MAP, SPaT, ...).
    RxMsg,
    /// `dnMsg`: distress notifications.
    DnMsg,
}

impl LogKind {
    /// The kind a file name's prefix says (the ODE's own convention).
    pub fn from_file_name(name: &str) -> Option<LogKind> {
        let base = name.rsplit(['/', '\\']).next().unwrap_or(name);
        if base.starts_with("bsmTx") || base.starts_with("bsmLogDuringEvent") {
            Some(LogKind::Bsm)
        } else if base.starts_with("rxMsg") {
            Some(LogKind::RxMsg)
        } else if base.starts_with("dnMsg") {
            Some(LogKind::DnMsg)
        } else {
            None
        }
    }

    /// `bsm`, `rxMsg`, `dnMsg`.
    pub fn as_str(self) -> &'static str {
        match self {
            LogKind::Bsm => "bsm",
            LogKind::RxMsg => "rxMsg",
            LogKind::DnMsg => "dnMsg",
        }
    }

    /// Layouts to try, most likely first.
    fn candidates(kind: Option<LogKind>) -> Vec<Layout> {
        let headers: &[Header] = match kind {
            Some(LogKind::Bsm) => &[Header::Source2018, Header::Bsm2017],
            Some(LogKind::RxMsg) => &[Header::Source2018, Header::RxMsg2017],
            Some(LogKind::DnMsg) => &[Header::DnMsg],
            None => &[
                Header::Source2018,
                Header::Bsm2017,
                Header::RxMsg2017,
                Header::DnMsg,
            ],
        };
        headers
            .iter()
            .flat_map(|&header| [false, true].map(|newline| Layout { header, newline }))
            .collect()
    }
}

/// Where a record came from, as the log's source field says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// Sent by this vehicle (bsm logs: direction 0).
    Ev,
    /// From a remote vehicle (bsm logs: direction 1; rxMsg: rxSource 2).
    Rv,
    /// From a roadside unit (rxMsg: 0).
    Rsu,
    /// From the satellite link (rxMsg: 1).
    Sat,
    /// Set through SNMP by the back office (rxMsg: 3).
    Snmp,
    /// The raw value, in a log whose kind is unknown.
    Raw(u32),
}

impl Source {
    fn of(kind: Option<LogKind>, value: u32) -> Source {
        match (kind, value) {
            (Some(LogKind::Bsm), 0) => Source::Ev,
            (Some(LogKind::Bsm), 1) => Source::Rv,
            (Some(LogKind::RxMsg), 0) => Source::Rsu,
            (Some(LogKind::RxMsg), 1) => Source::Sat,
            (Some(LogKind::RxMsg), 2) => Source::Rv,
            (Some(LogKind::RxMsg), 3) => Source::Snmp,
            (_, value) => Source::Raw(value),
        }
    }

    /// `EV`, `RV`, `RSU`, `SAT`, `SNMP`, or the raw number.
    pub fn name(self) -> String {
        match self {
            Source::Ev => "EV".into(),
            Source::Rv => "RV".into(),
            Source::Rsu => "RSU".into(),
            Source::Sat => "SAT".into(),
            Source::Snmp => "SNMP".into(),
            Source::Raw(value) => value.to_string(),
        }
    }
}

/// The logger's position when it wrote the record; "unavailable" as `None`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogLocation {
    /// Latitude, degrees.
    pub latitude_deg: Option<f64>,
    /// Longitude, degrees.
    pub longitude_deg: Option<f64>,
    /// Elevation, metres.
    pub elevation_m: Option<f64>,
    /// Speed, m/s.
    pub speed_mps: Option<f64>,
    /// Heading, degrees clockwise from north.
    pub heading_deg: Option<f64>,
}

impl LogLocation {
    /// The J2735 units of the log's location block (it holds the BSM's
    /// Latitude, Longitude, Elevation, Speed and Heading types).
    fn from_raw(raw: &RawLocation) -> LogLocation {
        let scaled = |value: i64, unavailable: i64, per_unit: f64| {
            (value != unavailable).then(|| value as f64 / per_unit)
        };
        LogLocation {
            latitude_deg: scaled(raw.latitude.into(), 900_000_001, 1e7),
            longitude_deg: scaled(raw.longitude.into(), 1_800_000_001, 1e7),
            elevation_m: scaled(raw.elevation.into(), -4096, 10.0),
            speed_mps: scaled(raw.speed.into(), 8191, 50.0),
            heading_deg: scaled(raw.heading.into(), 28_800, 80.0),
        }
    }
}

/// What an ODE log says about a record beside its payload.
#[derive(Debug, Clone, PartialEq)]
pub struct LogMeta {
    /// Number of the record, from 1.
    pub record: usize,
    /// Where it starts in the (uncompressed) log.
    pub offset: u64,
    /// The log's layout.
    pub layout: Layout,
    /// The log's kind, when the file name or the layout tells.
    pub kind: Option<LogKind>,
    /// The source field (`None` in dnMsg logs).
    pub source: Option<Source>,
    /// UTC time of the record, microseconds since the Unix epoch (the log
    /// keeps milliseconds).
    pub utc_unix_us: i64,
    /// The logger's position (not in 2017 bsm logs).
    pub location: Option<LogLocation>,
    /// The IEEE 1609.2 security result code (verificationStatus in 2017
    /// logs; absent on 2017 records of this vehicle's own BSMs). Names:
    /// [`security_result_name`].
    pub security_result_code: Option<u8>,
}

/// One record of an ODE log: the datagram and what the log says about it.
#[derive(Debug, Clone, PartialEq)]
pub struct OdeRecord {
    /// The payload with the log's time and direction.
    pub record: Record,
    /// The log's own fields.
    pub log: LogMeta,
}

impl From<OdeRecord> for Record {
    fn from(r: OdeRecord) -> Record {
        r.record
    }
}

/// Reads the record at the front of `bytes`, accepting a final record
/// without its newline when nothing follows.
fn read_at(
    layout: Layout,
    bytes: &[u8],
    ended: bool,
    check: Check,
    bsm_log: bool,
) -> Result<Parsed, Problem> {
    match parse(layout, bytes, check, bsm_log) {
        Err(Problem::Short(need)) if ended && layout.newline && bytes.len() + 1 == need => {
            let bare = Layout {
                newline: false,
                ..layout
            };
            parse(bare, bytes, check, bsm_log)
        }
        other => other,
    }
}

/// How a candidate layout read the start of a log.
struct Probe {
    records: usize,
    consumed: usize,
    highest_source: u32,
    failure: Option<String>,
    /// Bytes needed and left when the log ends inside a record.
    cut: Option<(usize, usize)>,
}

fn probe(layout: Layout, bytes: &[u8], ended: bool, bsm_log: bool) -> Probe {
    let mut p = Probe {
        records: 0,
        consumed: 0,
        highest_source: 0,
        failure: None,
        cut: None,
    };
    while p.consumed < bytes.len() {
        let rest = &bytes[p.consumed..];
        match read_at(layout, rest, ended, Check::Plausible, bsm_log) {
            Ok(parsed) => {
                p.records += 1;
                p.consumed += parsed.record_len;
                p.highest_source = p.highest_source.max(parsed.fields.source.unwrap_or(0));
            }
            Err(Problem::Short(need)) => {
                if ended {
                    p.cut = Some((need, rest.len()));
                    p.failure = Some(format!(
                        "record {} at byte {} is cut off ({need} bytes needed, {} left)",
                        p.records + 1,
                        p.consumed,
                        rest.len()
                    ));
                }
                break;
            }
            Err(Problem::Invalid(reason)) => {
                p.failure = Some(format!(
                    "record {} at byte {}: {reason}",
                    p.records + 1,
                    p.consumed
                ));
                break;
            }
        }
    }
    p
}

/// The layout of a log from its first bytes, and its kind; or why no
/// layout fits. `hint` is the kind the file name says.
fn choose(
    bytes: &[u8],
    ended: bool,
    hint: Option<LogKind>,
) -> Result<(Layout, Option<LogKind>, Probe), OdeError> {
    let bsm_log = hint == Some(LogKind::Bsm);
    let mut tried = Vec::new();
    let mut best: Option<(Layout, Probe)> = None;
    // A log cut inside its first record, as the likeliest layout sees it.
    let mut first_cut = None;
    for layout in LogKind::candidates(hint) {
        let p = probe(layout, bytes, ended, bsm_log);
        if p.failure.is_none() && p.records > 0 {
            best = Some((layout, p));
            break;
        }
        tried.push((
            layout.name(),
            p.failure
                .clone()
                .unwrap_or_else(|| "no whole record in the first bytes".into()),
        ));
        first_cut = first_cut.or(p.cut.filter(|_| p.records == 0));
        if best.as_ref().is_none_or(|(_, b)| p.records > b.records) {
            best = Some((layout, p));
        }
    }
    match best {
        Some((layout, p)) if p.records > 0 => {
            let kind = kind_of(layout, hint, bytes, ended);
            Ok((layout, kind, p))
        }
        _ => Err(match first_cut {
            Some((needed, available)) => OdeError::Truncated {
                record: 1,
                offset: 0,
                needed,
                available,
            },
            None => OdeError::NoLayout { tried },
        }),
    }
}

/// Whether a plausible record starts at the front of `bytes` and is
/// followed by another (or by the end of the log): where to resume after
/// damage.
fn starts_here(layout: Layout, bytes: &[u8], ended: bool, bsm_log: bool) -> bool {
    let Ok(first) = read_at(layout, bytes, ended, Check::Plausible, bsm_log) else {
        return false;
    };
    let rest = &bytes[first.record_len..];
    (rest.is_empty() && ended)
        || matches!(
            read_at(layout, rest, ended, Check::Plausible, bsm_log),
            Ok(_) | Err(Problem::Short(_))
        )
}

/// For a log whose first record no layout reads: the layout that reads
/// the most records from the first place where one fits, and that place.
fn choose_after_damage(
    bytes: &[u8],
    ended: bool,
    hint: Option<LogKind>,
) -> Option<(Layout, Option<LogKind>, usize)> {
    let bsm_log = hint == Some(LogKind::Bsm);
    let mut best: Option<(Layout, usize, usize)> = None;
    for layout in LogKind::candidates(hint) {
        let Some(skip) =
            (1..bytes.len()).find(|&at| starts_here(layout, &bytes[at..], ended, bsm_log))
        else {
            continue;
        };
        let p = probe(layout, &bytes[skip..], ended, bsm_log);
        if p.failure.is_none() && best.is_none_or(|(_, _, records)| p.records > records) {
            best = Some((layout, skip, p.records));
        }
    }
    best.map(|(layout, skip, _)| (layout, kind_of(layout, hint, &bytes[skip..], ended), skip))
}

/// The kind of a log in `layout`: the hint, else what the layout (or, in
/// the 2018 layout, the sources in `bytes`) says.
fn kind_of(layout: Layout, hint: Option<LogKind>, bytes: &[u8], ended: bool) -> Option<LogKind> {
    hint.or(match layout.header {
        Header::Bsm2017 => Some(LogKind::Bsm),
        Header::RxMsg2017 => Some(LogKind::RxMsg),
        Header::DnMsg => Some(LogKind::DnMsg),
        // Only rxMsg numbers sources beyond EV/RV.
        Header::Source2018 if probe(layout, bytes, ended, false).highest_source >= 2 => {
            Some(LogKind::RxMsg)
        }
        Header::Source2018 => None,
    })
}

/// Inflates as much of a gzip prefix as it holds.
fn inflate_prefix(prefix: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    // A cut-off stream ends in an error after everything it could inflate.
    let _ = flate2::read::MultiGzDecoder::new(prefix)
        .take(PROBE_BYTES as u64)
        .read_to_end(&mut out);
    out
}

/// Whether `prefix` (the first bytes of a file, gzip or not) reads as an
/// ODE log in some layout: at least two consistent records, or one that
/// fills the prefix exactly. For content detection.
pub fn sniff(prefix: &[u8]) -> bool {
    let inflated;
    let bytes = if prefix.starts_with(&GZIP_MAGIC) {
        inflated = inflate_prefix(prefix);
        &inflated[..]
    } else {
        prefix
    };
    match choose(bytes, false, None) {
        Ok((_, _, p)) => p.failure.is_none() && (p.records >= 2 || p.consumed == bytes.len()),
        Err(_) => false,
    }
}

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

/// Which ODE log the file name says, for [`read`](crate::read).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum OdeKind {
    BsmTx,
    RxMsg,
}

/// An in-memory ODE log as [`Record`]s.
pub(crate) struct OdeReader<'a>(LogRecords<'a>);

impl<'a> OdeReader<'a> {
    pub(crate) fn new(kind: OdeKind, bytes: &'a [u8]) -> OdeReader<'a> {
        let hint = match kind {
            OdeKind::BsmTx => LogKind::Bsm,
            OdeKind::RxMsg => LogKind::RxMsg,
        };
        OdeReader(records(bytes, Some(hint)))
    }
}

impl Iterator for OdeReader<'_> {
    type Item = Result<Record, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.0.next()
    }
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
    let fields = Fields {
        source: Some(u32::from(direction)),
        location: Some(UNAVAILABLE),
        utc_sec,
        msec,
        security: Some(SECURITY_UNKNOWN),
    };
    encode(
        Layout {
            header: Header::Source2018,
            newline: false,
        },
        &fields,
        payload,
    )
}

/// Builds one `rxMsg` record in the 2018 layout, received from a remote
/// vehicle, the logger's position unavailable: for tests and samples.
pub fn rx_msg_record(utc_sec: u32, msec: u16, payload: &[u8]) -> Vec<u8> {
    let fields = Fields {
        source: Some(2),
        location: Some(UNAVAILABLE),
        utc_sec,
        msec,
        security: Some(SECURITY_UNKNOWN),
    };
    encode(
        Layout {
            header: Header::Source2018,
            newline: false,
        },
        &fields,
        payload,
    )
}
