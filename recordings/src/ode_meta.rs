//! What an ODE log says about each record beside its payload: the kind
//! of log, the source, the logger's position, the time and the security
//! result code.

use crate::ode_layout::{Header, Layout, RawLocation};
use crate::record::Record;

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
    pub(crate) fn candidates(kind: Option<LogKind>) -> Vec<Layout> {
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
    pub(crate) fn of(kind: Option<LogKind>, value: u32) -> Source {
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
    pub(crate) fn from_raw(raw: &RawLocation) -> LogLocation {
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
