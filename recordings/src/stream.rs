//! The input of every reader: a buffered byte stream read one block or one
//! line at a time, so memory stays bounded by the largest record, never the
//! file.

use crate::error::ReadError;
use std::io::{BufRead, Read};

/// A buffered input and how far into it the reading is.
pub(crate) struct Stream<'a> {
    input: Box<dyn BufRead + 'a>,
    offset: usize,
}

impl<'a> Stream<'a> {
    pub(crate) fn new(input: impl BufRead + 'a) -> Stream<'a> {
        Stream {
            input: Box::new(input),
            offset: 0,
        }
    }

    /// Bytes consumed so far: the file offset of the next byte.
    pub(crate) fn offset(&self) -> usize {
        self.offset
    }

    fn io(&self, e: std::io::Error) -> ReadError {
        ReadError::Io {
            offset: self.offset,
            reason: e.to_string(),
        }
    }

    /// Replaces `buf` with the next `n` bytes; fewer only at the end of the
    /// input. The buffer grows with what arrives, so a corrupt length
    /// never allocates more than the file holds.
    pub(crate) fn take(&mut self, buf: &mut Vec<u8>, n: usize) -> Result<usize, ReadError> {
        buf.clear();
        self.append(buf, n)
    }

    /// Appends up to `n` bytes to `buf`; returns how many came.
    pub(crate) fn append(&mut self, buf: &mut Vec<u8>, n: usize) -> Result<usize, ReadError> {
        let got = (&mut self.input)
            .take(n as u64)
            .read_to_end(buf)
            .map_err(|e| self.io(e))?;
        self.offset += got;
        Ok(got)
    }

    /// Reads one line (without its `\n`) into `buf`, keeping at most `max`
    /// bytes of it; the rest of a longer line is read and dropped. Returns
    /// `None` at the end of the input, else whether the line fitted.
    pub(crate) fn line(
        &mut self,
        buf: &mut Vec<u8>,
        max: usize,
    ) -> Result<Option<bool>, ReadError> {
        buf.clear();
        let mut fitted = true;
        let mut any = false;
        loop {
            let chunk = match self.input.fill_buf() {
                Ok(c) => c,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(self.io(e)),
            };
            if chunk.is_empty() {
                return Ok(any.then_some(fitted));
            }
            any = true;
            let (used, done) = match chunk.iter().position(|&b| b == b'\n') {
                Some(i) => (i, true),
                None => (chunk.len(), false),
            };
            let room = max.saturating_sub(buf.len());
            if used > room {
                fitted = false;
            }
            buf.extend_from_slice(&chunk[..used.min(room)]);
            let consumed = used + usize::from(done);
            self.input.consume(consumed);
            self.offset += consumed;
            if done {
                return Ok(Some(fitted));
            }
        }
    }
}

/// For parsers that pull bytes themselves (serde_json's stream of values).
impl std::io::Read for Stream<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let got = self.input.read(buf)?;
        self.offset += got;
        Ok(got)
    }
}
