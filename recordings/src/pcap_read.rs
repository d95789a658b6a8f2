//! The classic pcap format (libpcap, tcpdump -w): a 24-byte file header,
//! then 16-byte record headers, in the writer's byte order, with
//! microsecond or nanosecond times. Read one record at a time.

use crate::error::ReadError;
use crate::link;
use crate::packets::{Endian, Packet, PacketSource};
use crate::stream::Stream;

/// Magic of microsecond pcap, as the writer's native u32.
const MAGIC_US: u32 = 0xa1b2_c3d4;
/// Magic of nanosecond pcap.
const MAGIC_NS: u32 = 0xa1b2_3c4d;
const FILE_HEADER: usize = 24;
const RECORD_HEADER: usize = 16;
/// Larger than any snap length tools use; a bigger record length is damage.
const MAX_RECORD: usize = 1 << 28;

/// Whether `bytes` start like a pcap file.
pub(crate) fn looks_like(bytes: &[u8]) -> bool {
    header(bytes).is_some()
}

/// Byte order and whether times are nanoseconds.
fn header(bytes: &[u8]) -> Option<(Endian, bool)> {
    let magic: [u8; 4] = bytes.get(..4)?.try_into().ok()?;
    for endian in [Endian::Little, Endian::Big] {
        match endian.u32(&magic, 0)? {
            MAGIC_US => return Some((endian, false)),
            MAGIC_NS => return Some((endian, true)),
            _ => {}
        }
    }
    None
}

/// Packets of a pcap file, in order; ends after the first error.
pub(crate) struct PcapPackets<'a> {
    stream: Stream<'a>,
    buf: Vec<u8>,
    endian: Endian,
    nanos: bool,
    linktype: u32,
    started: bool,
    done: bool,
}

impl<'a> PcapPackets<'a> {
    pub(crate) fn new(stream: Stream<'a>) -> PcapPackets<'a> {
        PcapPackets {
            stream,
            buf: Vec::new(),
            endian: Endian::Little,
            nanos: false,
            linktype: 0,
            started: false,
            done: false,
        }
    }

    /// Reads the file header; a file too short or of an unknown link type
    /// is that error.
    fn start(&mut self) -> Result<(), ReadError> {
        let got = self.stream.take(&mut self.buf, FILE_HEADER)?;
        let Some((endian, nanos)) = header(&self.buf) else {
            return Err(ReadError::Corrupt {
                offset: 0,
                reason: "not a pcap file (bad magic)".into(),
            });
        };
        if got < FILE_HEADER {
            return Err(ReadError::Truncated {
                offset: 0,
                what: "pcap file header",
                needed: FILE_HEADER,
                available: got,
            });
        }
        self.endian = endian;
        self.nanos = nanos;
        // The upper bits may hold FCS flags (pcap spec, LinkType field).
        self.linktype = endian.u32(&self.buf, 20).unwrap_or(0) & 0x0fff_ffff;
        if !link::supported(self.linktype) {
            return Err(ReadError::UnsupportedLinkType(self.linktype));
        }
        Ok(())
    }

    /// The next record's header and data into the buffer: (time, original
    /// length), or `None` at a clean end.
    fn read_one(&mut self) -> Result<Option<(i64, usize)>, ReadError> {
        if !self.started {
            self.started = true;
            self.start()?;
        }
        let at = self.stream.offset();
        let got = self.stream.take(&mut self.buf, RECORD_HEADER)?;
        if got == 0 {
            return Ok(None);
        }
        if got < RECORD_HEADER {
            return Err(ReadError::Truncated {
                offset: at,
                what: "pcap record header",
                needed: RECORD_HEADER,
                available: got,
            });
        }
        let e = self.endian;
        let field = |offset: usize| e.u32(&self.buf, offset).unwrap_or(0);
        let (sec, frac, incl, orig) = (field(0), field(4), field(8) as usize, field(12) as usize);
        if incl > MAX_RECORD {
            return Err(ReadError::Corrupt {
                offset: at,
                reason: format!("record length {incl} is implausible"),
            });
        }
        let got = self.stream.take(&mut self.buf, incl)?;
        if got < incl {
            return Err(ReadError::Truncated {
                offset: at,
                what: "pcap record",
                needed: RECORD_HEADER + incl,
                available: RECORD_HEADER + got,
            });
        }
        let frac_us = if self.nanos { frac / 1000 } else { frac };
        Ok(Some((
            i64::from(sec) * 1_000_000 + i64::from(frac_us),
            orig.max(incl),
        )))
    }
}

impl PacketSource for PcapPackets<'_> {
    fn next_packet(&mut self) -> Option<Result<Packet<'_>, ReadError>> {
        if self.done {
            return None;
        }
        match self.read_one() {
            Ok(Some((time_unix_us, original_len))) => Some(Ok(Packet {
                time_unix_us: Some(time_unix_us),
                linktype: self.linktype,
                data: &self.buf,
                original_len,
                comment: None,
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
