//! Finding J2735 frames in what the field sends: bare frames back to back,
//! IEEE 1609.2 unsecured (`03 80 len`) and signed (`03 81 ...`) data, WSMP
//! (IEEE 1609.3 version 3) headers, and vendor bytes in front, which are
//! skipped by scanning for a message id whose frame decodes.

use crate::error::DecodeError;
use crate::frame::{decode_frame, layout};
use crate::raw;
use std::ops::Range;

use crate::ieee1609::{self, CONTENT_SIGNED, CONTENT_UNSECURED, VERSION as IEEE1609DOT2_VERSION};
/// WSMP version 3 (IEEE 1609.3-2016).
const WSMP_VERSION: u8 = 3;
/// Highest transport protocol id (TPID) of WSMP-T.
const WSMP_MAX_TPID: u8 = 5;
/// PSID of the BSM.
pub const PSID_BSM: u32 = 0x20;

/// What was around a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Envelope {
    /// A bare MessageFrame.
    Bare,
    /// IEEE 1609.2 unsecured data.
    Ieee1609Unsecured,
    /// IEEE 1609.2 signed data; the signature is not checked.
    Ieee1609Signed,
    /// A WSMP header, then (possibly) a 1609.2 envelope.
    Wsmp {
        /// The PSID in the WSMP header.
        psid: u32,
        /// Whether a 1609.2 envelope sat inside the WSM.
        ieee1609: bool,
    },
    /// Unknown bytes in front that were skipped to find the frame.
    Scanned {
        /// How many bytes were skipped.
        skipped: usize,
    },
}

/// A frame found in a buffer.
#[derive(Debug, Clone, PartialEq)]
pub struct Found {
    /// Where the record (envelope included) starts in the buffer.
    pub offset: usize,
    /// Where the bare MessageFrame's bytes lie in the buffer.
    pub frame_range: Range<usize>,
    /// What was around the frame.
    pub envelope: Envelope,
    /// The decoded frame.
    pub frame: raw::MessageFrame,
    /// Unknown MessageFrame extension additions skipped.
    pub skipped_extensions: usize,
}

/// A frame that could not be decoded, and where.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameError {
    /// Byte offset in the buffer.
    pub offset: usize,
    /// Why.
    pub error: DecodeError,
}

impl std::fmt::Display for FrameError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "at byte {}: {}", self.offset, self.error)
    }
}

impl std::error::Error for FrameError {}

/// A frame of another message (MAP 18, SPaT 19, TIM 31, ...), found and
/// stepped over by the length its open type declares; its contents are not
/// decoded. Count them by [`message_id`](Self::message_id).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OtherFrame {
    /// Where the record (envelope included) starts in the buffer.
    pub offset: usize,
    /// Where the bare MessageFrame's bytes lie in the buffer.
    pub frame_range: Range<usize>,
    /// Where the open type's octets (the message's own UPER) lie in the buffer.
    pub value_range: Range<usize>,
    /// What was around the frame.
    pub envelope: Envelope,
    /// The DSRCmsgID, e.g. 18 for MAP.
    pub message_id: u16,
}

/// A frame found by [`messages`]: a decoded BSM, or a frame of another message.
#[derive(Debug, Clone, PartialEq)]
// BSMs are nearly every frame on the air: boxing them would cost an
// allocation each to make the rare other frame smaller.
#[allow(clippy::large_enum_variant)]
pub enum Message {
    /// A BasicSafetyMessage, decoded.
    Bsm(Found),
    /// A frame of any other message id, not decoded.
    Other(OtherFrame),
}

impl Message {
    /// The DSRCmsgID of the frame (20 for a BSM).
    pub fn message_id(&self) -> u16 {
        match self {
            Message::Bsm(_) => raw::BSM_MESSAGE_ID as u16,
            Message::Other(other) => other.message_id,
        }
    }

    /// Where the bare MessageFrame's bytes lie in the buffer.
    pub fn frame_range(&self) -> Range<usize> {
        match self {
            Message::Bsm(found) => found.frame_range.clone(),
            Message::Other(other) => other.frame_range.clone(),
        }
    }
}

/// Every frame in `buffer`, in order: BSMs decoded, frames of other message
/// ids as [`Message::Other`] (their id and where their bytes lie), so a
/// caller can count MAP, SPaT, TIM and the rest by message id.
///
/// Each record is stepped over by its declared length (the MessageFrame's
/// open type, the 1609.2 structure, the WSMP length): nothing is looked for
/// inside a frame that parsed. Unknown bytes are scanned past only where no
/// record is recognised (a vendor header in front) or where a record's
/// framing itself is broken. A bad record yields an error and the search
/// goes on after it, so one damaged frame never hides the rest. Line breaks
/// between or after binary records (as some logs write them) are skipped.
pub fn messages(buffer: &[u8]) -> Messages<'_> {
    Messages { buffer, pos: 0 }
}

/// Iterator returned by [`messages`].
pub struct Messages<'a> {
    buffer: &'a [u8],
    pos: usize,
}

/// Every BSM in `buffer`, in order; see [`messages`] for how records are
/// found. A frame of another message id is one
/// [`DecodeError::UnknownMessageId`] error at its offset (use [`messages`]
/// to get those frames instead).
pub fn frames(buffer: &[u8]) -> Frames<'_> {
    Frames {
        inner: messages(buffer),
    }
}

/// Iterator returned by [`frames`].
pub struct Frames<'a> {
    inner: Messages<'a>,
}

impl Iterator for Frames<'_> {
    type Item = Result<Found, FrameError>;

    fn next(&mut self) -> Option<Self::Item> {
        Some(match self.inner.next()? {
            Ok(Message::Bsm(found)) => Ok(found),
            Ok(Message::Other(other)) => Err(FrameError {
                offset: other.offset,
                error: DecodeError::UnknownMessageId(other.message_id),
            }),
            Err(error) => Err(error),
        })
    }
}

/// Line breaks some logs put after each binary record.
fn is_line_break(byte: u8) -> bool {
    matches!(byte, b'\n' | b'\r')
}

impl Iterator for Messages<'_> {
    type Item = Result<Message, FrameError>;

    fn next(&mut self) -> Option<Self::Item> {
        while self
            .buffer
            .get(self.pos)
            .is_some_and(|&byte| is_line_break(byte))
        {
            self.pos += 1;
        }
        let start = self.pos;
        if start >= self.buffer.len() {
            return None;
        }
        let rest = &self.buffer[start..];
        match unwrap_at(rest) {
            Some(Ok((envelope, inner, end))) => {
                let frame = &rest[inner.clone()];
                let layout = match layout(frame) {
                    Ok(layout) => layout,
                    Err(error) => return self.fail(start, error),
                };
                let frame_start = start + inner.start;
                // The frame parsed: the next record starts after it (bare)
                // or after its envelope, never inside it.
                self.pos = match envelope {
                    Envelope::Bare => frame_start + layout.consumed,
                    _ => start + end,
                };
                let frame_range = frame_start..frame_start + layout.consumed;
                if i64::from(layout.message_id) != raw::BSM_MESSAGE_ID {
                    return Some(Ok(Message::Other(OtherFrame {
                        offset: start,
                        frame_range,
                        value_range: frame_start + layout.value.start
                            ..frame_start + layout.value.end,
                        envelope,
                        message_id: layout.message_id,
                    })));
                }
                match decode_frame(frame) {
                    Ok(decoded) => Some(Ok(Message::Bsm(Found {
                        offset: start,
                        frame_range,
                        envelope,
                        frame: decoded.frame,
                        skipped_extensions: decoded.skipped_extensions,
                    }))),
                    // A BSM that does not decode may have a damaged length
                    // too: find the next frame rather than trust it.
                    Err(error) => self.fail(start, error),
                }
            }
            Some(Err(
                error @ (DecodeError::TruncatedEnvelope { .. } | DecodeError::Truncated { .. }),
            )) => {
                // The envelope runs past the end of the buffer: nothing
                // follows it, and what is inside it is not passed on.
                self.pos = self.buffer.len();
                Some(Err(FrameError {
                    offset: start,
                    error,
                }))
            }
            Some(Err(error)) => self.fail(start, error),
            None => match scan(rest) {
                Some(found_at) => {
                    self.pos = start + found_at;
                    let mut found = self.next()?;
                    if let Ok(Message::Bsm(f)) = &mut found {
                        f.offset = start;
                        f.envelope = Envelope::Scanned { skipped: found_at };
                    }
                    Some(found)
                }
                None => {
                    self.pos = self.buffer.len();
                    Some(Err(FrameError {
                        offset: start,
                        error: DecodeError::NoFrame(format!(
                            "{} bytes with no frame, starting {}",
                            rest.len(),
                            preview(rest)
                        )),
                    }))
                }
            },
        }
    }
}

impl Messages<'_> {
    /// Reports a record whose framing is broken and moves to the next place
    /// a frame could start.
    fn fail(&mut self, start: usize, error: DecodeError) -> Option<Result<Message, FrameError>> {
        let rest = &self.buffer[start + 1..];
        self.pos = match scan(rest) {
            Some(next) => start + 1 + next,
            None => self.buffer.len(),
        };
        Some(Err(FrameError {
            offset: start,
            error,
        }))
    }
}

fn preview(bytes: &[u8]) -> String {
    let shown = &bytes[..bytes.len().min(8)];
    let mut text = hex::encode_upper(shown);
    if bytes.len() > shown.len() {
        text.push_str("...");
    }
    text
}

/// A recognised record: its envelope, where the bare frame lies in it, and
/// where the record ends.
type Record = (Envelope, Range<usize>, usize);

/// Recognises the record at the front of `bytes`: its envelope, where the bare
/// frame lies, and where the record ends. `None` when nothing is recognised.
fn unwrap_at(bytes: &[u8]) -> Option<Result<Record, DecodeError>> {
    match bytes {
        [0x00 | 0x80, 0x14, ..] => Some(Ok((Envelope::Bare, 0..bytes.len(), bytes.len()))),
        // Another message id in a well-formed frame: decoding names it.
        [0x00 | 0x80, _, ..] if layout(bytes).is_ok_and(|l| l.consumed <= bytes.len()) => {
            Some(Ok((Envelope::Bare, 0..bytes.len(), bytes.len())))
        }
        [IEEE1609DOT2_VERSION, CONTENT_UNSECURED | CONTENT_SIGNED, ..] => {
            Some(ieee1609(bytes).map(|(signed, inner, end)| {
                let envelope = if signed {
                    Envelope::Ieee1609Signed
                } else {
                    Envelope::Ieee1609Unsecured
                };
                (envelope, inner, end)
            }))
        }
        [first, tpid, ..] if first & 0xF7 == WSMP_VERSION && *tpid <= WSMP_MAX_TPID => {
            Some(wsmp(bytes))
        }
        _ => None,
    }
}

/// Finds the first offset > 0 at which a record starts: a bare BSM frame
/// that decodes, or 1609.2 data whose structure parses around a frame (of
/// any message id) that fills it exactly. The scan stops there, so it never
/// looks inside a recognised record for BSM-like bytes.
fn scan(bytes: &[u8]) -> Option<usize> {
    (1..bytes.len().saturating_sub(2)).find(|&i| {
        let candidate = &bytes[i..];
        match candidate {
            [0x00 | 0x80, 0x14, ..] => layout(candidate)
                .ok()
                .filter(|l| l.consumed <= candidate.len())
                .is_some_and(|_| decode_frame(candidate).is_ok()),
            [IEEE1609DOT2_VERSION, CONTENT_UNSECURED | CONTENT_SIGNED, ..] => ieee1609(candidate)
                .is_ok_and(|(_, inner, _)| {
                    let frame = &candidate[inner];
                    layout(frame).is_ok_and(|l| l.consumed == frame.len())
                }),
            _ => false,
        }
    })
}

fn truncated(needed: usize, available: usize) -> DecodeError {
    DecodeError::Truncated { needed, available }
}

/// IEEE 1609.2 Ieee1609Dot2Data (COER): `(signed, frame range, record end)`.
fn ieee1609(bytes: &[u8]) -> Result<(bool, Range<usize>, usize), DecodeError> {
    ieee1609::parse(bytes).map(|p| (p.signed, p.payload, p.end))
}

/// WSMP's variable-length count (IEEE 1609.3 8.1.3): 1 byte below 128, else 2.
fn wsmp_count(bytes: &[u8], at: usize) -> Result<(usize, usize), DecodeError> {
    let first = *bytes
        .get(at)
        .ok_or_else(|| truncated(at + 1, bytes.len()))?;
    if first & 0x80 == 0 {
        return Ok((first as usize, at + 1));
    }
    let second = *bytes
        .get(at + 1)
        .ok_or_else(|| truncated(at + 2, bytes.len()))?;
    Ok(((((first & 0x3F) as usize) << 8) | second as usize, at + 2))
}

/// The p-encoded PSID (IEEE 1609.12): 1 to 4 bytes, the leading ones say how many.
fn psid(bytes: &[u8], at: usize) -> Result<(u32, usize), DecodeError> {
    let first = *bytes
        .get(at)
        .ok_or_else(|| truncated(at + 1, bytes.len()))?;
    let len = (first.leading_ones() as usize) + 1;
    if len > 4 {
        return Err(DecodeError::Invalid {
            what: "WSMP PSID".into(),
            detail: format!("first byte {first:#04x}"),
        });
    }
    let digits = bytes
        .get(at..at + len)
        .ok_or_else(|| truncated(at + len, bytes.len()))?;
    let value = digits
        .iter()
        .fold(0u32, |acc, &b| (acc << 8) | u32::from(b));
    Ok((value, at + len))
}

/// Skips a WSMP extension-field list: a count, then (id, length, value) each.
fn skip_wsmp_extensions(bytes: &[u8], at: usize) -> Result<usize, DecodeError> {
    let (count, mut at) = wsmp_count(bytes, at)?;
    for _ in 0..count {
        let (len, value_at) = wsmp_count(bytes, at + 1)?;
        at = value_at + len;
        if at > bytes.len() {
            return Err(truncated(at, bytes.len()));
        }
    }
    Ok(at)
}

/// A WSMP version 3 header (network and transport parts) and its WSM data.
fn wsmp(bytes: &[u8]) -> Result<(Envelope, Range<usize>, usize), DecodeError> {
    let has_extensions = bytes[0] & 0x08 != 0;
    let mut at = 1;
    if has_extensions {
        at = skip_wsmp_extensions(bytes, at)?;
    }
    let tpid = *bytes
        .get(at)
        .ok_or_else(|| truncated(at + 1, bytes.len()))?;
    at += 1;
    let psid = match tpid {
        0 | 1 => {
            let (psid, next) = psid(bytes, at)?;
            at = next;
            if tpid == 1 {
                at = skip_wsmp_extensions(bytes, at)?;
            }
            psid
        }
        other => {
            return Err(DecodeError::Invalid {
                what: "WSMP header".into(),
                detail: format!("transport protocol id {other} carries no PSID this reader knows"),
            })
        }
    };
    let (len, start) = wsmp_count(bytes, at)?;
    let end = start + len;
    if end > bytes.len() {
        return Err(truncated(end, bytes.len()));
    }
    let wsm = &bytes[start..end];
    match wsm {
        [IEEE1609DOT2_VERSION, CONTENT_UNSECURED | CONTENT_SIGNED, ..] => {
            let (_, inner, _) = ieee1609(wsm)?;
            Ok((
                Envelope::Wsmp {
                    psid,
                    ieee1609: true,
                },
                inner.start + start..inner.end + start,
                end,
            ))
        }
        _ => Ok((
            Envelope::Wsmp {
                psid,
                ieee1609: false,
            },
            start..end,
            end,
        )),
    }
}

/// Wraps a frame in IEEE 1609.2 unsecured data: `03 80 <COER length> <frame>`.
pub fn wrap_ieee1609_unsecured(frame: &[u8]) -> Vec<u8> {
    ieee1609::wrap_unsecured(frame)
}

/// Puts a WSMP version 3 header (no extensions, TPID 0) in front of `wsm`.
pub fn wrap_wsmp(psid: u32, wsm: &[u8]) -> Vec<u8> {
    let mut out = vec![WSMP_VERSION, 0x00];
    // A p-encoded PSID is its own big-endian bytes, prefix bits included.
    let digits = psid.to_be_bytes();
    let skip = digits.iter().take_while(|&&b| b == 0).count().min(3);
    out.extend_from_slice(&digits[skip..]);
    if wsm.len() < 0x80 {
        out.push(wsm.len() as u8);
    } else {
        out.extend_from_slice(&[0x80 | ((wsm.len() >> 8) as u8 & 0x3F), wsm.len() as u8]);
    }
    out.extend_from_slice(wsm);
    out
}
