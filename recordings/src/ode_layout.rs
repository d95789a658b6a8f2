//! The record layouts of USDOT ODE / Wyoming binary logs: packed
//! little-endian C structs (`wydotLogRecords.h`), the payload after them.
//!
//! Layouts by logger generation:
//!
//! | layout | fields before the payload | bytes |
//! |---|---|---|
//! | [`Header::Source2018`] | u8 direction (bsm logs) or rxSource (rxMsg), location, u32 utcTimeInSec, u16 mSec, u8 securityResultCode, u16 length | 26 |
//! | [`Header::Bsm2017`] | u8 direction, u32 utcTimeInSec, u16 mSec, i8 verificationStatus only when direction is 1 (a received vehicle), u16 length | 9 or 10 |
//! | [`Header::RxMsg2017`] | location, u32 utcTimeInSec, u16 mSec, rxSource as a 4-byte C enum, i8 verificationStatus, u16 length | 29 |
//! | [`Header::DnMsg`] | location, u32 utcTimeInSec, u16 mSec, i8 verificationStatus, u16 length | 25 |
//!
//! The location block is {i32 latitude, i32 longitude, i32 elevation,
//! u16 speed, u16 heading} in J2735 units. Commsignia loggers write a `\n`
//! after each record ([`Layout::newline`]).

use std::fmt;

/// The log structs' payload buffer: `MAX_PAYLOAD_SIZE` (IEEE 1609.3).
pub const MAX_PAYLOAD: usize = 2302;
/// The longest header of any layout.
const MAX_HEADER: usize = 29;
/// The longest record of any layout, newline included.
pub(crate) const MAX_RECORD: usize = MAX_HEADER + MAX_PAYLOAD + 1;
/// Size of the location block.
const LOCATION_LEN: usize = 16;

/// Plausible log times: 2010-01-01 to 2100-01-01 UTC. Used only to tell
/// layouts apart (and to resynchronise), never to reject a record of a
/// known layout.
const PLAUSIBLE_UTC_S: std::ops::Range<u32> = 1_262_304_000..4_102_444_800;

/// The fields before the payload, by logger generation (see the module
/// documentation for the byte layout of each).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Header {
    /// Since 2018: source byte, location, time, security result code, length.
    Source2018,
    /// 2017 `bsmTx` / `bsmLogDuringEvent`: direction, time, a verification
    /// byte on received-vehicle records, length.
    Bsm2017,
    /// 2017 `rxMsg`: location, time, 4-byte rxSource, verification, length.
    RxMsg2017,
    /// `dnMsg`: location, time, verification, length.
    DnMsg,
}

/// A record layout: the header and whether a newline follows each record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Layout {
    /// The fields before the payload.
    pub header: Header,
    /// A `\n` after each record (Commsignia).
    pub newline: bool,
}

impl Layout {
    /// A short name: `2018`, `2017-bsm`, `2017-rxMsg`, `dnMsg`, with
    /// `+newline` when records end in `\n`.
    pub fn name(self) -> String {
        let base = match self.header {
            Header::Source2018 => "2018",
            Header::Bsm2017 => "2017-bsm",
            Header::RxMsg2017 => "2017-rxMsg",
            Header::DnMsg => "dnMsg",
        };
        if self.newline {
            format!("{base}+newline")
        } else {
            base.to_string()
        }
    }
}

impl fmt::Display for Layout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

/// The location block as the logger wrote it, J2735 units (1e-7 degree,
/// 0.1 m, 0.02 m/s, 0.0125 degree).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RawLocation {
    /// J2735 Latitude.
    pub latitude: i32,
    /// J2735 Longitude.
    pub longitude: i32,
    /// J2735 Elevation.
    pub elevation: i32,
    /// J2735 Speed.
    pub speed: u16,
    /// J2735 Heading.
    pub heading: u16,
}

impl RawLocation {
    fn read(b: &[u8]) -> RawLocation {
        RawLocation {
            latitude: i32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            longitude: i32::from_le_bytes([b[4], b[5], b[6], b[7]]),
            elevation: i32::from_le_bytes([b[8], b[9], b[10], b[11]]),
            speed: u16::from_le_bytes([b[12], b[13]]),
            heading: u16::from_le_bytes([b[14], b[15]]),
        }
    }

    fn write(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.latitude.to_le_bytes());
        out.extend_from_slice(&self.longitude.to_le_bytes());
        out.extend_from_slice(&self.elevation.to_le_bytes());
        out.extend_from_slice(&self.speed.to_le_bytes());
        out.extend_from_slice(&self.heading.to_le_bytes());
    }

    /// Within the J2735 ranges (unavailable codes included).
    fn plausible(&self) -> Result<(), String> {
        let checks = [
            (
                (-900_000_000..=900_000_001).contains(&self.latitude),
                "latitude",
            ),
            (
                (-1_799_999_999..=1_800_000_001).contains(&self.longitude),
                "longitude",
            ),
            ((-4096..=61_439).contains(&self.elevation), "elevation"),
            (self.speed <= 8191, "speed"),
            (self.heading <= 28_800, "heading"),
        ];
        match checks.iter().find(|(ok, _)| !ok) {
            Some((_, what)) => Err(format!("location {what} out of its J2735 range")),
            None => Ok(()),
        }
    }
}

/// The fields of one record header, whatever the layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Fields {
    /// Direction (bsm logs: 0 sent by this vehicle, 1 received) or
    /// rxSource (rxMsg: 0 RSU, 1 SAT, 2 RV, 3 SNMP); `None` in dnMsg.
    pub source: Option<u32>,
    /// The logger's own position; `None` in 2017 bsm logs.
    pub location: Option<RawLocation>,
    /// UTC seconds since the Unix epoch.
    pub utc_sec: u32,
    /// Milliseconds past `utc_sec`.
    pub msec: u16,
    /// securityResultCode (2018) or verificationStatus (2017); `None` on
    /// 2017 records of this vehicle's own BSMs.
    pub security: Option<u8>,
}

/// A header read from the front of a buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Parsed {
    pub fields: Fields,
    pub header_len: usize,
    pub payload_len: usize,
    /// Header, payload and newline.
    pub record_len: usize,
}

/// Why a header could not be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Problem {
    /// The buffer holds only part of the record: this many bytes needed.
    Short(usize),
    /// The bytes are not a record of this layout.
    Invalid(String),
}

fn le16(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

fn le32(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

/// How strictly to check a header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Check {
    /// What the layout itself requires (mSec below 1000, a length the
    /// struct holds, a known source, the newline): reading a known layout.
    Layout,
    /// Also a plausible time and location: telling layouts apart, and
    /// finding the next record after damage.
    Plausible,
}

/// Highest value of the source field: 1 for bsm logs (EV/RV), 3 for rxMsg
/// (RSU, SAT, RV, SNMP).
pub(crate) fn max_source(header: Header, bsm_log: bool) -> u32 {
    match header {
        Header::Bsm2017 => 1,
        Header::Source2018 if bsm_log => 1,
        _ => 3,
    }
}

/// Reads the record at the front of `b`. `bsm_log` narrows the source byte
/// of the 2018 layout to a direction.
pub(crate) fn parse(
    layout: Layout,
    b: &[u8],
    check: Check,
    bsm_log: bool,
) -> Result<Parsed, Problem> {
    let need = |n: usize| {
        if b.len() < n {
            Err(Problem::Short(n))
        } else {
            Ok(())
        }
    };
    let (fields, header_len) = match layout.header {
        Header::Source2018 => {
            need(26)?;
            let fields = Fields {
                source: Some(u32::from(b[0])),
                location: Some(RawLocation::read(&b[1..1 + LOCATION_LEN])),
                utc_sec: le32(b, 17),
                msec: le16(b, 21),
                security: Some(b[23]),
            };
            (fields, 26)
        }
        Header::Bsm2017 => {
            need(1)?;
            let received = b[0] == 1;
            let len = if received { 10 } else { 9 };
            need(len)?;
            let fields = Fields {
                source: Some(u32::from(b[0])),
                location: None,
                utc_sec: le32(b, 1),
                msec: le16(b, 5),
                security: received.then_some(b[7]),
            };
            (fields, len)
        }
        Header::RxMsg2017 => {
            need(29)?;
            let fields = Fields {
                source: Some(le32(b, 22)),
                location: Some(RawLocation::read(&b[..LOCATION_LEN])),
                utc_sec: le32(b, 16),
                msec: le16(b, 20),
                security: Some(b[26]),
            };
            (fields, 29)
        }
        Header::DnMsg => {
            need(25)?;
            let fields = Fields {
                source: None,
                location: Some(RawLocation::read(&b[..LOCATION_LEN])),
                utc_sec: le32(b, 16),
                msec: le16(b, 20),
                security: Some(b[22]),
            };
            (fields, 25)
        }
    };
    let payload_len = usize::from(le16(b, header_len - 2));
    let invalid = |reason: String| Err(Problem::Invalid(reason));
    if fields.msec >= 1000 {
        return invalid(format!("mSec {} is not below 1000", fields.msec));
    }
    if payload_len == 0 || payload_len > MAX_PAYLOAD {
        return invalid(format!(
            "payload length {payload_len} is not in 1..={MAX_PAYLOAD}"
        ));
    }
    if let Some(source) = fields.source {
        let max = max_source(layout.header, bsm_log);
        if source > max {
            return invalid(format!("source {source} is above {max}"));
        }
    }
    if check == Check::Plausible {
        if !PLAUSIBLE_UTC_S.contains(&fields.utc_sec) {
            return invalid(format!(
                "utcTimeInSec {} is not between 2010 and 2100",
                fields.utc_sec
            ));
        }
        if let Some(location) = &fields.location {
            location.plausible().map_err(Problem::Invalid)?;
        }
    }
    let payload_end = header_len + payload_len;
    need(payload_end)?;
    let record_len = if layout.newline {
        match b.get(payload_end) {
            Some(b'\n') => payload_end + 1,
            Some(other) => {
                return invalid(format!(
                    "byte {other:#04x} after the payload, not a newline"
                ))
            }
            // The final record may lack its newline; the caller knows
            // whether more bytes follow.
            None => return Err(Problem::Short(payload_end + 1)),
        }
    } else {
        payload_end
    };
    Ok(Parsed {
        fields,
        header_len,
        payload_len,
        record_len,
    })
}

/// Writes one record in `layout`: what an ODE logger writes; for tests and
/// for making sample logs. Fields the layout does not hold are left out;
/// ones it holds but `fields` lacks are written as zero.
pub fn encode(layout: Layout, fields: &Fields, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(MAX_HEADER + payload.len() + 1);
    let source = fields.source.unwrap_or(0);
    let location = fields.location.unwrap_or_default();
    let time = |out: &mut Vec<u8>| {
        out.extend_from_slice(&fields.utc_sec.to_le_bytes());
        out.extend_from_slice(&fields.msec.to_le_bytes());
    };
    let security = fields.security.unwrap_or(0);
    match layout.header {
        Header::Source2018 => {
            out.push(source as u8);
            location.write(&mut out);
            time(&mut out);
            out.push(security);
        }
        Header::Bsm2017 => {
            out.push(source as u8);
            time(&mut out);
            if source == 1 {
                out.push(security);
            }
        }
        Header::RxMsg2017 => {
            location.write(&mut out);
            time(&mut out);
            out.extend_from_slice(&source.to_le_bytes());
            out.push(security);
        }
        Header::DnMsg => {
            location.write(&mut out);
            time(&mut out);
            out.push(security);
        }
    }
    out.extend_from_slice(&(payload.len() as u16).to_le_bytes());
    out.extend_from_slice(payload);
    if layout.newline {
        out.push(b'\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALL: [Header; 4] = [
        Header::Source2018,
        Header::Bsm2017,
        Header::RxMsg2017,
        Header::DnMsg,
    ];

    #[test]
    fn every_layout_reads_what_it_writes() {
        let fields = Fields {
            source: Some(1),
            location: Some(RawLocation {
                latitude: 411_642_143,
                longitude: -1_048_434_120,
                elevation: 18_930,
                speed: 700,
                heading: 14_400,
            }),
            utc_sec: 1_702_563_600,
            msec: 999,
            security: Some(5),
        };
        for header in ALL {
            for newline in [false, true] {
                let layout = Layout { header, newline };
                let bytes = encode(layout, &fields, &[3, 0x80, 1, 0]);
                let parsed = parse(layout, &bytes, Check::Plausible, false).unwrap();
                assert_eq!(parsed.record_len, bytes.len(), "{layout}");
                assert_eq!(parsed.payload_len, 4);
                assert_eq!(parsed.fields.utc_sec, fields.utc_sec);
                assert_eq!(parsed.fields.msec, 999);
                assert_eq!(parsed.fields.security, Some(5), "{layout}");
                let cut = &bytes[..bytes.len() - 1];
                assert!(matches!(
                    parse(layout, cut, Check::Layout, false),
                    Err(Problem::Short(_))
                ));
            }
        }
    }

    #[test]
    fn the_2017_bsm_verification_byte_is_only_on_received_records() {
        let layout = Layout {
            header: Header::Bsm2017,
            newline: false,
        };
        let own = Fields {
            source: Some(0),
            utc_sec: 1_500_000_000,
            ..Fields::default()
        };
        assert_eq!(encode(layout, &own, &[1]).len(), 9 + 1);
        let received = Fields {
            source: Some(1),
            security: Some(0),
            ..own
        };
        assert_eq!(encode(layout, &received, &[1]).len(), 10 + 1);
        let parsed = parse(layout, &encode(layout, &own, &[1]), Check::Layout, true).unwrap();
        assert_eq!(parsed.fields.security, None);
    }
}
