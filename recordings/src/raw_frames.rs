//! Raw binary files: J2735 frames back to back, bare or in 1609.2 / WSMP
//! envelopes, maybe with other bytes between them. The file is read in
//! windows and the frame finder of the `j2735` crate runs over each, so
//! memory stays bounded; the bytes in which it finds no frame are counted,
//! not decoded into frames, and reported once at the end.

use crate::error::ReadError;
use crate::record::{unspecified, Record, Transport};
use crate::stream::Stream;
use j2735::{DecodeError, Envelope};
use std::collections::VecDeque;

/// How much of the file is searched at a time.
const WINDOW: usize = 1 << 18;
/// What stays for the next window: more than any frame (a 16 KiB open type
/// and its headers), so a frame that starts in a window is whole in it.
const MARGIN: usize = 1 << 16;

/// Records of a raw binary file, one per frame found (its bare
/// MessageFrame bytes), then, if some bytes held no frame, one
/// [`ReadError::Skipped`] with their total.
pub(crate) struct RawFrames<'a> {
    stream: Stream<'a>,
    buf: Vec<u8>,
    /// File offset of `buf[0]`.
    base: usize,
    eof: bool,
    pending: VecDeque<Result<Record, ReadError>>,
    skipped_bytes: usize,
    runs: usize,
    /// File offset where the last skipped run ended, to join a run that a
    /// window boundary split.
    run_end: Option<usize>,
    done: bool,
}

impl<'a> RawFrames<'a> {
    pub(crate) fn new(stream: Stream<'a>) -> RawFrames<'a> {
        RawFrames {
            stream,
            buf: Vec::with_capacity(WINDOW),
            base: 0,
            eof: false,
            pending: VecDeque::new(),
            skipped_bytes: 0,
            runs: 0,
            run_end: None,
            done: false,
        }
    }

    fn skip(&mut self, start: usize, len: usize) {
        if len == 0 {
            return;
        }
        if self.run_end != Some(start) {
            self.runs += 1;
        }
        self.skipped_bytes += len;
        self.run_end = Some(start + len);
    }

    /// Searches one window; returns how many of its bytes are done with.
    fn search(&mut self) -> usize {
        let limit = if self.eof {
            self.buf.len()
        } else {
            self.buf.len() - MARGIN
        };
        let base = self.base;
        let mut skips = Vec::new();
        let mut consumed = self.buf.len();
        for item in j2735::frames(&self.buf) {
            match item {
                Ok(found) => {
                    let (start, skipped) = match found.envelope {
                        Envelope::Scanned { skipped } => (found.offset + skipped, skipped),
                        _ => (found.offset, 0),
                    };
                    skips.push((base + found.offset, skipped));
                    if start >= limit {
                        // Found again, whole, from the next window.
                        consumed = start;
                        break;
                    }
                    self.pending.push_back(Ok(Record {
                        time_unix_us: None,
                        direction: None,
                        transport: Transport::Udp,
                        src: unspecified(),
                        dst: unspecified(),
                        payload: self.buf[found.frame_range].to_vec(),
                        topic: None,
                    }));
                }
                Err(e) if e.offset >= limit => {
                    // Maybe only cut by the window's end: try it again whole.
                    consumed = e.offset;
                    break;
                }
                Err(e) => match e.error {
                    DecodeError::NoFrame(_) => {
                        // No frame up to the end of the buffer: what lies
                        // past the limit is searched again with what follows.
                        skips.push((base + e.offset, limit - e.offset));
                        consumed = limit;
                        break;
                    }
                    error => self.pending.push_back(Err(ReadError::BadFrame {
                        offset: base + e.offset,
                        reason: error.to_string(),
                    })),
                },
            }
        }
        for (start, len) in skips {
            self.skip(start, len);
        }
        consumed
    }
}

impl Iterator for RawFrames<'_> {
    type Item = Result<Record, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(item) = self.pending.pop_front() {
                return Some(item);
            }
            if self.done {
                return None;
            }
            if !self.eof {
                let want = WINDOW.saturating_sub(self.buf.len());
                match self.stream.append(&mut self.buf, want) {
                    Ok(got) => self.eof = got < want,
                    Err(e) => {
                        self.done = true;
                        return Some(Err(e));
                    }
                }
            }
            if self.buf.is_empty() {
                self.done = true;
                if self.skipped_bytes > 0 {
                    return Some(Err(ReadError::Skipped {
                        bytes: self.skipped_bytes,
                        runs: self.runs,
                    }));
                }
                return None;
            }
            let consumed = self.search();
            self.buf.drain(..consumed);
            self.base += consumed;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FRAME: &str =
        "00142500404080c100005ad2748035a4e900080000000000800000007e7d07d07f80000aaa008008";

    fn read(bytes: &[u8]) -> Vec<Result<Record, ReadError>> {
        RawFrames::new(Stream::new(bytes)).collect()
    }

    #[test]
    fn frames_across_window_boundaries_and_counted_gaps() {
        let frame = hex::decode(FRAME).unwrap();
        let mut file = Vec::new();
        let mut count = 0;
        // Frames back to back over several windows, a gap of 0xff in the middle.
        while file.len() < WINDOW * 3 {
            file.extend_from_slice(&frame);
            count += 1;
            if count == 5000 {
                file.extend_from_slice(&[0xff; 1000]);
            }
        }
        let items = read(&file);
        let frames = items.iter().filter(|i| i.is_ok()).count();
        assert_eq!(frames, count);
        assert_eq!(
            items.last(),
            Some(&Err(ReadError::Skipped {
                bytes: 1000,
                runs: 1
            }))
        );
        assert!(items.iter().all(|i| match i {
            Ok(r) => r.payload == frame,
            Err(e) => matches!(e, ReadError::Skipped { .. }),
        }));
    }

    #[test]
    fn bytes_without_frames_are_one_run() {
        let file = vec![0xffu8; WINDOW * 2 + 17];
        assert_eq!(
            read(&file),
            vec![Err(ReadError::Skipped {
                bytes: file.len(),
                runs: 1
            })]
        );
        assert!(read(&[]).is_empty());
    }
}
