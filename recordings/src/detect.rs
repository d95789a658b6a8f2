//! Which format a recording is in, told by its content, and one reader
//! over all of them.

use crate::error::ReadError;
use crate::hex_lines;
use crate::json_lines;
use crate::line_reader::LineReader;
use crate::ode::{OdeKind, OdeReader};
use crate::ode_json;
use crate::packets::{PacketRecords, Skipped};
use crate::pcap_read::{self, PcapPackets};
use crate::pcapng_read::{self, PcapngPackets};
use crate::raw_frames::RawFrames;
use crate::record::Record;
use crate::stream::Stream;
use std::io::{BufRead, Read};

/// A recording format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// libpcap (tcpdump -w), any byte order, µs or ns times.
    Pcap,
    /// pcapng, from us or anyone.
    Pcapng,
    /// Our JSON lines.
    JsonLines,
    /// The USDOT ODE's JSON output: decoded BSMs, or the raw envelope with
    /// the frame's hex under `payload.data.bytes`.
    OdeJson,
    /// Hex per line, optionally after a Unix time in seconds.
    HexLines,
    /// USDOT ODE `bsmTx*` binary log.
    OdeBsmTx,
    /// USDOT ODE `rxMsg*` binary log.
    OdeRxMsg,
    /// Binary J2735 frames back to back, bare or in 1609.2 / WSMP
    /// envelopes: what is left when nothing else fits.
    RawBinary,
}

impl Format {
    /// Whether this format is a capture or log file rather than plain hex
    /// text (which `vrbridge decode` already handles its own way).
    pub fn is_recording(self) -> bool {
        self != Format::HexLines
    }
}

/// How many bytes of a file [`detect`] wants to see.
pub const DETECT_PREFIX: usize = 64 * 1024;

fn is_text(bytes: &[u8]) -> bool {
    bytes
        .iter()
        .all(|&b| b.is_ascii_graphic() || b.is_ascii_whitespace())
}

/// The format of a file from its first bytes (up to [`DETECT_PREFIX`]):
/// capture magic, then the JSON forms, then an ODE binary log's record
/// layout, then hex text; binary that fits none of these is
/// [`Format::RawBinary`]. The content decides, never the name: files are
/// renamed, and an ODE JSON export keeps its log's name. `file_name` only
/// picks between the ODE log kinds when the bytes fit both layouts.
/// `None` for an empty input.
pub fn detect(file_name: Option<&str>, prefix: &[u8]) -> Option<Format> {
    if prefix.is_empty() {
        return None;
    }
    if pcapng_read::looks_like(prefix) {
        return Some(Format::Pcapng);
    }
    if pcap_read::looks_like(prefix) {
        return Some(Format::Pcap);
    }
    if ode_json::looks_like(prefix) {
        return Some(Format::OdeJson);
    }
    if json_lines::looks_like(prefix) {
        return Some(Format::JsonLines);
    }
    if let Some(kind) = ode_sniff(file_name, prefix) {
        return Some(kind);
    }
    if is_text(prefix) {
        return Some(Format::HexLines);
    }
    Some(Format::RawBinary)
}

/// gzip's magic.
const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// `input`, decompressed when it is gzip (told by its magic): the ODE ships
/// its logs gzip-compressed, and any recording may be. Streams too.
pub fn gunzipped<'a>(input: impl Read + 'a) -> std::io::Result<Box<dyn BufRead + 'a>> {
    let mut input = std::io::BufReader::with_capacity(64 * 1024, input);
    if input.fill_buf()?.starts_with(&GZIP_MAGIC) {
        let decoder = flate2::bufread::MultiGzDecoder::new(input);
        return Ok(Box::new(std::io::BufReader::with_capacity(
            64 * 1024,
            decoder,
        )));
    }
    Ok(Box::new(input))
}

/// Reads up to [`DETECT_PREFIX`] bytes of `input` (gzip undone, see
/// [`gunzipped`]) and detects its format; returns the format and the whole
/// input again, prefix included, for [`read_from`].
pub fn sniff<'a, R: Read + 'a>(
    file_name: Option<&str>,
    input: R,
) -> std::io::Result<(Option<Format>, impl BufRead + 'a)> {
    let mut input = gunzipped(input)?;
    let mut prefix = Vec::with_capacity(DETECT_PREFIX);
    (&mut input)
        .take(DETECT_PREFIX as u64)
        .read_to_end(&mut prefix)?;
    let format = detect(file_name, &prefix);
    let whole = std::io::Cursor::new(prefix).chain(input);
    Ok((format, std::io::BufReader::with_capacity(64 * 1024, whole)))
}

/// Plausible Unix seconds of an ODE log record: 2010 to 2040.
const ODE_TIME_RANGE: std::ops::Range<u32> = 1_262_304_000..2_208_988_800;

/// Whether `prefix` is a chain of ODE log records of one layout: a record
/// header (`header` bytes; the Unix seconds at `sec_at`, mSec after them,
/// the payload length at `len_at`) with a 1609.2, WSMP or bare BSM payload,
/// again and again (Commsignia logs put a `\n` between records).
///
/// A small stand-in for `ode::sniff`: detection needs only "is this an ODE
/// log"; the ODE reader knows the layouts in full.
fn ode_chain(prefix: &[u8], header: usize, sec_at: usize, len_at: usize) -> bool {
    let le16 = |at: usize| {
        prefix
            .get(at..at + 2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]))
    };
    let le32 = |at: usize| {
        prefix
            .get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let mut at = 0;
    let mut whole = 0;
    while whole < 4 {
        let (Some(sec), Some(msec), Some(len)) =
            (le32(at + sec_at), le16(at + sec_at + 4), le16(at + len_at))
        else {
            break;
        };
        let len = usize::from(len);
        if !ODE_TIME_RANGE.contains(&sec) || msec >= 1000 || len == 0 || len > 2302 {
            return false;
        }
        let payload = at + header;
        match prefix.get(payload..payload + 2) {
            Some([0x03, 0x80 | 0x81] | [0x03 | 0x0b, 0x00..=0x05] | [0x00, 0x14]) => {}
            Some(_) => return false,
            None => break,
        }
        if payload + len > prefix.len() {
            break;
        }
        whole += 1;
        at = payload + len;
        if prefix.get(at) == Some(&b'\n') {
            at += 1;
        }
        if at >= prefix.len() {
            break;
        }
    }
    whole > 0
}

/// An ODE binary log: the 2018 layout (26-byte header, Unix seconds at 17)
/// used by both kinds, the older `bsmTx` one (9 bytes, seconds at 1) and
/// the `rxMsg` one (26 bytes, seconds at 16).
fn ode_sniff(file_name: Option<&str>, prefix: &[u8]) -> Option<Format> {
    let base = file_name
        .map(|name| name.rsplit(['/', '\\']).next().unwrap_or(name))
        .unwrap_or("");
    let named_rx = base.starts_with("rxMsg");
    if ode_chain(prefix, 9, 1, 7) {
        return Some(Format::OdeBsmTx);
    }
    if ode_chain(prefix, 26, 16, 24) {
        return Some(Format::OdeRxMsg);
    }
    if ode_chain(prefix, 26, 17, 24) {
        return Some(if named_rx {
            Format::OdeRxMsg
        } else {
            Format::OdeBsmTx
        });
    }
    None
}

/// Records of a recording in any [`Format`], in file order. Damage to the
/// file's structure ends it (everything before the damage, then why); a bad
/// line or packet is reported and the reading goes on.
pub struct Records<'a> {
    inner: Inner<'a>,
}

enum Inner<'a> {
    Pcap(PacketRecords<PcapPackets<'a>>),
    Pcapng(PacketRecords<PcapngPackets<'a>>),
    Lines(LineReader<'a>),
    OdeJson(ode_json::OdeJsonReader<'a>),
    Raw(RawFrames<'a>),
    /// ODE binary logs are small (and the ODE reader takes bytes): read whole.
    Buffered(std::vec::IntoIter<Result<Record, ReadError>>),
}

impl Records<'_> {
    /// Packets of a capture skipped because they hold no UDP datagram or
    /// WSM (zero for the other formats).
    pub fn skipped(&self) -> Skipped {
        match &self.inner {
            Inner::Pcap(r) => r.skipped(),
            Inner::Pcapng(r) => r.skipped(),
            _ => Skipped::default(),
        }
    }
}

/// Reads `bytes` as `format`.
pub fn read(format: Format, bytes: &[u8]) -> Records<'_> {
    read_from(format, bytes)
}

/// Reads `input` as `format`, one block or line at a time: memory stays
/// bounded by the largest record, whatever the file's size.
pub fn read_from<'a>(format: Format, input: impl BufRead + 'a) -> Records<'a> {
    let stream = Stream::new(input);
    let inner = match format {
        Format::Pcap => Inner::Pcap(PacketRecords::new(PcapPackets::new(stream))),
        Format::Pcapng => Inner::Pcapng(PacketRecords::new(PcapngPackets::new(stream))),
        Format::JsonLines => Inner::Lines(json_lines::reader(stream)),
        Format::HexLines => Inner::Lines(hex_lines::reader(stream)),
        Format::OdeJson => Inner::OdeJson(ode_json::OdeJsonReader::new(stream)),
        Format::RawBinary => Inner::Raw(RawFrames::new(stream)),
        Format::OdeBsmTx | Format::OdeRxMsg => {
            let kind = if format == Format::OdeBsmTx {
                OdeKind::BsmTx
            } else {
                OdeKind::RxMsg
            };
            let mut stream = stream;
            let mut bytes = Vec::new();
            let items = match stream.append(&mut bytes, usize::MAX) {
                Ok(_) => OdeReader::new(kind, &bytes).collect(),
                Err(e) => vec![Err(e)],
            };
            Inner::Buffered(items.into_iter())
        }
    };
    Records { inner }
}

impl Iterator for Records<'_> {
    type Item = Result<Record, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        match &mut self.inner {
            Inner::Pcap(r) => r.next(),
            Inner::Pcapng(r) => r.next(),
            Inner::Lines(r) => r.next(),
            Inner::OdeJson(r) => r.next(),
            Inner::Raw(r) => r.next(),
            Inner::Buffered(r) => r.next(),
        }
    }
}
