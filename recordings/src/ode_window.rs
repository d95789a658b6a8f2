//! A bounded look-ahead over a byte stream: the ODE reader needs a whole
//! record (and, to resynchronise, the one after it) in view, never more.

use std::io::{self, Read};

/// Bytes read from the source per call.
const CHUNK: usize = 8192;

/// The unread bytes of a stream, at most what was asked for plus a chunk.
pub(crate) struct Window<'a> {
    source: Box<dyn Read + 'a>,
    buf: Vec<u8>,
    start: usize,
    /// Stream offset of `buf[start]`.
    offset: u64,
    eof: bool,
    error: Option<io::Error>,
}

impl<'a> Window<'a> {
    pub(crate) fn new(source: Box<dyn Read + 'a>) -> Window<'a> {
        Window {
            source,
            buf: Vec::new(),
            start: 0,
            offset: 0,
            eof: false,
            error: None,
        }
    }

    /// Brings the next `n` bytes into view, or fewer when the stream ends
    /// (or fails) first; returns how many are in view.
    pub(crate) fn fill(&mut self, n: usize) -> usize {
        while self.buf.len() - self.start < n && !self.eof {
            if self.start > 0 && self.start >= self.buf.len() / 2 {
                self.buf.drain(..self.start);
                self.start = 0;
            }
            let len = self.buf.len();
            self.buf.resize(len + CHUNK, 0);
            match self.source.read(&mut self.buf[len..]) {
                Ok(0) => {
                    self.buf.truncate(len);
                    self.eof = true;
                }
                Ok(got) => self.buf.truncate(len + got),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => self.buf.truncate(len),
                Err(e) => {
                    self.buf.truncate(len);
                    self.error = Some(e);
                    self.eof = true;
                }
            }
        }
        (self.buf.len() - self.start).min(n)
    }

    /// The bytes in view, up to `n`.
    pub(crate) fn peek(&self, n: usize) -> &[u8] {
        let end = (self.start + n).min(self.buf.len());
        &self.buf[self.start..end]
    }

    /// Whether the stream has ended (or failed) within the bytes in view.
    pub(crate) fn ended(&self) -> bool {
        self.eof
    }

    /// Drops the next `n` bytes (at most those in view).
    pub(crate) fn advance(&mut self, n: usize) {
        let n = n.min(self.buf.len() - self.start);
        self.start += n;
        self.offset += n as u64;
    }

    /// Stream offset of the next byte.
    pub(crate) fn offset(&self) -> u64 {
        self.offset
    }

    /// The read error that ended the stream, once.
    pub(crate) fn take_error(&mut self) -> Option<io::Error> {
        self.error.take()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_no_more_than_it_was_asked_for() {
        let data: Vec<u8> = (0..100_000u32).map(|i| i as u8).collect();
        let mut window = Window::new(Box::new(&data[..]));
        let mut seen = 0u64;
        while window.fill(3000) > 0 {
            assert_eq!(window.peek(1)[0], seen as u8);
            assert!(window.buf.len() <= 2 * (3000 + CHUNK));
            window.advance(1000);
            seen += 1000;
        }
        assert_eq!(window.offset(), 100_000);
        assert!(window.ended());
    }
}
