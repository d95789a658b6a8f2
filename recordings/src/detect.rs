//! Which format a recording is in, told by its content, and one reader
//! over all of them.

use crate::error::ReadError;
use crate::hex_lines;
use crate::json_lines;
use crate::line_reader::LineReader;
use crate::ode::{self, LogKind};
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
    /// USDOT ODE binary log of BSMs (`bsmTx*`, `bsmLogDuringEvent*`), any
    /// layout since 2017.
    OdeBsmTx,
    /// USDOT ODE binary log of received messages (`rxMsg*`), any layout.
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
    // Binary that fits no layout but is named like an ODE log is one with
    // damage near its start: its reader resyncs, or says why each layout
    // failed, which helps more than a raw-frame scan.
    match file_name.and_then(LogKind::from_file_name) {
        Some(LogKind::RxMsg) => Some(Format::OdeRxMsg),
        Some(_) => Some(Format::OdeBsmTx),
        None => Some(Format::RawBinary),
    }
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

/// An ODE binary log ([`ode::sniff`] reads its layout from the content);
/// the file name only tells an `rxMsg` log from a BSM log, which share the
/// 2018 layout.
fn ode_sniff(file_name: Option<&str>, prefix: &[u8]) -> Option<Format> {
    if !ode::sniff(prefix) {
        return None;
    }
    Some(match file_name.and_then(LogKind::from_file_name) {
        Some(LogKind::RxMsg) => Format::OdeRxMsg,
        _ => Format::OdeBsmTx,
    })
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
    Ode(ode::LogRecords<'a>),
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
    let inner = match format {
        Format::OdeBsmTx => Inner::Ode(ode::records(input, Some(LogKind::Bsm))),
        Format::OdeRxMsg => Inner::Ode(ode::records(input, Some(LogKind::RxMsg))),
        _ => {
            let stream = Stream::new(input);
            match format {
                Format::Pcap => Inner::Pcap(PacketRecords::new(PcapPackets::new(stream))),
                Format::Pcapng => Inner::Pcapng(PacketRecords::new(PcapngPackets::new(stream))),
                Format::JsonLines => Inner::Lines(json_lines::reader(stream)),
                Format::HexLines => Inner::Lines(hex_lines::reader(stream)),
                Format::OdeJson => Inner::OdeJson(ode_json::OdeJsonReader::new(stream)),
                Format::RawBinary | Format::OdeBsmTx | Format::OdeRxMsg => {
                    Inner::Raw(RawFrames::new(stream))
                }
            }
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
            Inner::Ode(r) => r.next(),
        }
    }
}
