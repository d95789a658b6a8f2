//! The pcapng format from any writer: sections in either byte order,
//! several interfaces with their own link types and time resolutions,
//! Enhanced, Simple and obsolete Packet Blocks; other blocks are skipped.
//! One block is in memory at a time.

use crate::error::ReadError;
use crate::link;
use crate::packets::{Endian, Packet, PacketSource};
use crate::pcapng_write::{BLOCK_EPB, BLOCK_IDB, BLOCK_SHB, BYTE_ORDER_MAGIC, OPT_COMMENT};
use crate::stream::Stream;
use std::ops::Range;

const BLOCK_PB: u32 = 0x0000_0002;
const BLOCK_SPB: u32 = 0x0000_0003;
const OPT_IF_TSRESOL: u16 = 9;
const OPT_IF_TSOFFSET: u16 = 14;
/// Larger than any block tools write; a bigger length is damage.
const MAX_BLOCK: usize = 1 << 28;

/// Whether `bytes` start like a pcapng file.
pub(crate) fn looks_like(bytes: &[u8]) -> bool {
    bytes.len() >= 12
        && bytes[..4] == BLOCK_SHB.to_le_bytes()
        && (bytes[8..12] == BYTE_ORDER_MAGIC.to_le_bytes()
            || bytes[8..12] == BYTE_ORDER_MAGIC.to_be_bytes())
}

#[derive(Debug, Clone, Copy)]
struct Interface {
    linktype: u32,
    /// Timestamp units per second.
    units_per_sec: u128,
    offset_sec: i64,
}

/// Where one packet lies in the block buffer.
struct PacketAt {
    time_unix_us: Option<i64>,
    linktype: u32,
    data: Range<usize>,
    original_len: usize,
    comment: Option<Range<usize>>,
}

/// Packets of a pcapng file, one block in memory at a time; ends after
/// the first error.
pub(crate) struct PcapngPackets<'a> {
    stream: Stream<'a>,
    /// The current block, whole.
    buf: Vec<u8>,
    endian: Endian,
    interfaces: Vec<Interface>,
    done: bool,
}

impl<'a> PcapngPackets<'a> {
    pub(crate) fn new(stream: Stream<'a>) -> PcapngPackets<'a> {
        PcapngPackets {
            stream,
            buf: Vec::new(),
            endian: Endian::Little,
            interfaces: Vec::new(),
            done: false,
        }
    }

    /// The next packet, skipping non-packet blocks; `None` at a clean end.
    fn read_one(&mut self) -> Result<Option<PacketAt>, ReadError> {
        loop {
            let at = self.stream.offset();
            let got = self.stream.take(&mut self.buf, 12)?;
            if got == 0 {
                return Ok(None);
            }
            if got < 12 {
                return Err(ReadError::Truncated {
                    offset: at,
                    what: "pcapng block header",
                    needed: 12,
                    available: got,
                });
            }
            let head = &self.buf;
            let first = at == 0;
            let kind_le = u32::from_le_bytes([head[0], head[1], head[2], head[3]]);
            if kind_le == BLOCK_SHB {
                // Each section states its byte order in its own header.
                self.endian = if head[8..12] == BYTE_ORDER_MAGIC.to_le_bytes() {
                    Endian::Little
                } else if head[8..12] == BYTE_ORDER_MAGIC.to_be_bytes() {
                    Endian::Big
                } else {
                    return Err(corrupt(at, "section header with a bad byte-order magic"));
                };
                self.interfaces.clear();
            } else if first {
                return Err(corrupt(at, "not a pcapng file (no section header)"));
            }
            let e = self.endian;
            let kind = e.u32(head, 0).unwrap_or(0);
            let total = e.u32(head, 4).unwrap_or(0) as usize;
            if total < 12 || !total.is_multiple_of(4) || total > MAX_BLOCK {
                return Err(corrupt(at, &format!("block length {total}")));
            }
            let got = 12 + self.stream.append(&mut self.buf, total - 12)?;
            if got < total {
                return Err(ReadError::Truncated {
                    offset: at,
                    what: "pcapng block",
                    needed: total,
                    available: got,
                });
            }
            if e.u32(&self.buf, total - 4) != Some(total as u32) {
                return Err(corrupt(
                    at,
                    "block's trailing length differs from its leading one",
                ));
            }
            let body = 8..total - 4;
            match kind {
                BLOCK_SHB => {}
                BLOCK_IDB => {
                    let interface = self.interface(at, &self.buf[body])?;
                    self.interfaces.push(interface);
                }
                BLOCK_EPB => return self.enhanced(at, body).map(Some),
                BLOCK_SPB => return self.simple(at, body).map(Some),
                BLOCK_PB => return self.obsolete(at, body).map(Some),
                // Name resolution, statistics, journal and custom blocks say
                // nothing about the datagrams.
                _ => {}
            }
        }
    }

    fn interface(&self, at: usize, body: &[u8]) -> Result<Interface, ReadError> {
        let e = self.endian;
        let linktype = u32::from(
            e.u16(body, 0)
                .ok_or_else(|| corrupt(at, "short interface block"))?,
        );
        if !link::supported(linktype) {
            return Err(ReadError::UnsupportedLinkType(linktype));
        }
        let mut interface = Interface {
            linktype,
            units_per_sec: 1_000_000,
            offset_sec: 0,
        };
        for (code, value) in options(e, body.get(8..).unwrap_or(&[])) {
            match (code, value) {
                (OPT_IF_TSRESOL, [v, ..]) => {
                    let exp = u32::from(v & 0x7f);
                    let base: u128 = if v & 0x80 != 0 { 2 } else { 10 };
                    interface.units_per_sec = base
                        .checked_pow(exp)
                        .filter(|&u| u > 0 && u <= 1u128 << 64)
                        .ok_or_else(|| corrupt(at, "time resolution out of range"))?;
                }
                (OPT_IF_TSOFFSET, v) if v.len() == 8 => {
                    interface.offset_sec = e.u64(v, 0).unwrap_or(0) as i64;
                }
                _ => {}
            }
        }
        Ok(interface)
    }

    fn interface_of(&self, at: usize, id: u32) -> Result<Interface, ReadError> {
        self.interfaces
            .get(id as usize)
            .copied()
            .ok_or_else(|| corrupt(at, &format!("packet on undeclared interface {id}")))
    }

    fn time(interface: &Interface, high: u32, low: u32) -> i64 {
        let ts = (u128::from(high) << 32) | u128::from(low);
        let us = ts * 1_000_000 / interface.units_per_sec;
        (us.min(i64::MAX as u128) as i64)
            .saturating_add(interface.offset_sec.saturating_mul(1_000_000))
    }

    fn enhanced(&self, at: usize, range: Range<usize>) -> Result<PacketAt, ReadError> {
        let e = self.endian;
        let body = &self.buf[range.clone()];
        let short = || corrupt(at, "short enhanced packet block");
        let interface = self.interface_of(at, e.u32(body, 0).ok_or_else(short)?)?;
        let high = e.u32(body, 4).ok_or_else(short)?;
        let low = e.u32(body, 8).ok_or_else(short)?;
        let captured = e.u32(body, 12).ok_or_else(short)? as usize;
        let original = e.u32(body, 16).ok_or_else(short)? as usize;
        if body.len() < 20 || captured > body.len() - 20 {
            return Err(corrupt(at, "captured length exceeds the block"));
        }
        let options_at = 20 + captured.div_ceil(4) * 4;
        let comment = options_in(e, body, options_at)
            .find(|(code, _)| *code == OPT_COMMENT)
            .map(|(_, value)| value.start + range.start..value.end + range.start)
            .filter(|r| std::str::from_utf8(&self.buf[r.clone()]).is_ok());
        let data = range.start + 20..range.start + 20 + captured;
        Ok(PacketAt {
            time_unix_us: Some(Self::time(&interface, high, low)),
            linktype: interface.linktype,
            data,
            original_len: original.max(captured),
            comment,
        })
    }

    fn simple(&self, at: usize, range: Range<usize>) -> Result<PacketAt, ReadError> {
        let interface = self.interface_of(at, 0)?;
        let original =
            self.endian
                .u32(&self.buf[range.clone()], 0)
                .ok_or_else(|| corrupt(at, "short simple packet block"))? as usize;
        // The block pads to 4 bytes; the original length says where data ends.
        let len = (range.len() - 4).min(original);
        Ok(PacketAt {
            time_unix_us: None,
            linktype: interface.linktype,
            data: range.start + 4..range.start + 4 + len,
            original_len: original,
            comment: None,
        })
    }

    fn obsolete(&self, at: usize, range: Range<usize>) -> Result<PacketAt, ReadError> {
        let e = self.endian;
        let body = &self.buf[range.clone()];
        let short = || corrupt(at, "short packet block");
        let interface = self.interface_of(at, u32::from(e.u16(body, 0).ok_or_else(short)?))?;
        let high = e.u32(body, 4).ok_or_else(short)?;
        let low = e.u32(body, 8).ok_or_else(short)?;
        let captured = e.u32(body, 12).ok_or_else(short)? as usize;
        let original = e.u32(body, 16).ok_or_else(short)? as usize;
        if body.len() < 20 || captured > body.len() - 20 {
            return Err(corrupt(at, "captured length exceeds the block"));
        }
        Ok(PacketAt {
            time_unix_us: Some(Self::time(&interface, high, low)),
            linktype: interface.linktype,
            data: range.start + 20..range.start + 20 + captured,
            original_len: original.max(captured),
            comment: None,
        })
    }
}

fn corrupt(offset: usize, reason: &str) -> ReadError {
    ReadError::Corrupt {
        offset,
        reason: reason.to_string(),
    }
}

/// The options of a block: (code, value) until opt_endofopt or the end;
/// a malformed option ends the list rather than failing the packet.
fn options(e: Endian, bytes: &[u8]) -> impl Iterator<Item = (u16, &[u8])> {
    options_in(e, bytes, 0).map(move |(code, range)| (code, &bytes[range]))
}

/// Like [`options`], from `start`, with each value as a range of `bytes`.
fn options_in(
    e: Endian,
    bytes: &[u8],
    start: usize,
) -> impl Iterator<Item = (u16, Range<usize>)> + '_ {
    let mut at = start;
    std::iter::from_fn(move || {
        let code = e.u16(bytes, at)?;
        let len = usize::from(e.u16(bytes, at + 2)?);
        if code == 0 {
            return None;
        }
        let value = at + 4..at + 4 + len;
        bytes.get(value.clone())?;
        at += 4 + len.div_ceil(4) * 4;
        Some((code, value))
    })
}

impl PacketSource for PcapngPackets<'_> {
    fn next_packet(&mut self) -> Option<Result<Packet<'_>, ReadError>> {
        if self.done {
            return None;
        }
        match self.read_one() {
            Ok(Some(p)) => Some(Ok(Packet {
                time_unix_us: p.time_unix_us,
                linktype: p.linktype,
                data: &self.buf[p.data],
                original_len: p.original_len,
                comment: p
                    .comment
                    .and_then(|r| std::str::from_utf8(&self.buf[r]).ok()),
            })),
            Ok(None) => {
                self.done = true;
                None
            }
            Err(e) => {
                self.done = true;
                Some(Err(e))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::ethernet_udp;

    #[derive(Debug, PartialEq)]
    struct Owned {
        time_unix_us: Option<i64>,
        linktype: u32,
        data: Vec<u8>,
    }

    fn packets(bytes: &[u8]) -> Vec<Result<Owned, ReadError>> {
        let mut reader = PcapngPackets::new(Stream::new(bytes));
        let mut out = Vec::new();
        while let Some(item) = reader.next_packet() {
            out.push(item.map(|p| Owned {
                time_unix_us: p.time_unix_us,
                linktype: p.linktype,
                data: p.data.to_vec(),
            }));
        }
        out
    }

    /// A big-endian block.
    fn be_block(kind: u32, body: &[u8]) -> Vec<u8> {
        let mut body = body.to_vec();
        body.resize(body.len().div_ceil(4) * 4, 0);
        let total = (12 + body.len()) as u32;
        let mut out = kind.to_be_bytes().to_vec();
        out.extend_from_slice(&total.to_be_bytes());
        out.extend_from_slice(&body);
        out.extend_from_slice(&total.to_be_bytes());
        out
    }

    fn be_idb(linktype: u16, tsresol: Option<u8>) -> Vec<u8> {
        let mut body = linktype.to_be_bytes().to_vec();
        body.extend_from_slice(&[0, 0, 0, 0, 0xff, 0xff]);
        if let Some(r) = tsresol {
            body.extend_from_slice(&OPT_IF_TSRESOL.to_be_bytes());
            body.extend_from_slice(&1u16.to_be_bytes());
            body.extend_from_slice(&[r, 0, 0, 0]);
        }
        body.extend_from_slice(&[0, 0, 0, 0]);
        be_block(BLOCK_IDB, &body)
    }

    fn be_epb(interface: u32, ts: u64, data: &[u8]) -> Vec<u8> {
        let mut body = interface.to_be_bytes().to_vec();
        body.extend_from_slice(&((ts >> 32) as u32).to_be_bytes());
        body.extend_from_slice(&(ts as u32).to_be_bytes());
        body.extend_from_slice(&(data.len() as u32).to_be_bytes());
        body.extend_from_slice(&(data.len() as u32).to_be_bytes());
        body.extend_from_slice(data);
        be_block(BLOCK_EPB, &body)
    }

    /// Big-endian, two interfaces (Ethernet in ns, raw IP in µs), a name
    /// resolution block to skip, and a Simple Packet Block.
    #[test]
    fn big_endian_sections_interfaces_and_block_kinds() {
        let packet = ethernet_udp(
            "10.0.0.1:1".parse().unwrap(),
            "10.0.0.2:2".parse().unwrap(),
            b"one",
        );
        let raw = ethernet_udp(
            "10.0.0.3:3".parse().unwrap(),
            "10.0.0.4:4".parse().unwrap(),
            b"two",
        );
        let mut shb = BYTE_ORDER_MAGIC.to_be_bytes().to_vec();
        shb.extend_from_slice(&[0, 1, 0, 0]);
        shb.extend_from_slice(&(-1i64).to_be_bytes());
        let mut file = be_block(BLOCK_SHB, &shb);
        file.extend(be_idb(1, Some(9)));
        file.extend(be_idb(101, None));
        file.extend(be_block(4, &[0, 0, 0, 0])); // name resolution: skipped
        file.extend(be_epb(0, 1_702_563_600_123_456_789, &packet));
        file.extend(be_epb(1, 1_702_563_601_000_001, &raw[14..]));
        let mut spb = (packet.len() as u32).to_be_bytes().to_vec();
        spb.extend_from_slice(&packet);
        file.extend(be_block(BLOCK_SPB, &spb));
        assert!(looks_like(&file));

        let packets: Vec<Owned> = packets(&file).into_iter().map(Result::unwrap).collect();
        assert_eq!(packets.len(), 3);
        assert_eq!(packets[0].time_unix_us, Some(1_702_563_600_123_456));
        assert_eq!(packets[0].linktype, 1);
        assert_eq!(packets[0].data, &packet[..]);
        assert_eq!(packets[1].time_unix_us, Some(1_702_563_601_000_001));
        assert_eq!(packets[1].linktype, 101);
        assert_eq!(packets[2].time_unix_us, None);
        assert_eq!(packets[2].data, &packet[..]);
    }

    #[test]
    fn undeclared_interface_and_unknown_link_type_are_errors() {
        let mut file = crate::pcapng_write::file_header();
        let good = file.len();
        let mut epb = Vec::new();
        epb.extend_from_slice(&7u32.to_le_bytes());
        epb.extend_from_slice(&[0; 16]);
        let total = (12 + epb.len()) as u32;
        file.extend_from_slice(&BLOCK_EPB.to_le_bytes());
        file.extend_from_slice(&total.to_le_bytes());
        file.extend_from_slice(&epb);
        file.extend_from_slice(&total.to_le_bytes());
        let items = packets(&file);
        assert!(matches!(&items[..], [Err(ReadError::Corrupt { offset, .. })] if *offset == good));

        let mut shb = BYTE_ORDER_MAGIC.to_be_bytes().to_vec();
        shb.extend_from_slice(&[0, 1, 0, 0]);
        shb.extend_from_slice(&(-1i64).to_be_bytes());
        let mut file = be_block(BLOCK_SHB, &shb);
        file.extend(be_idb(147, None));
        let items = packets(&file);
        assert_eq!(items, vec![Err(ReadError::UnsupportedLinkType(147))]);
    }
}
