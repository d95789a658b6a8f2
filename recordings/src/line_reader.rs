//! Text recordings, one record per line (JSON lines, ODE JSON, hex lines),
//! read line by line: blank lines are skipped, a bad line is reported with
//! its number and the lines after it are still read.

use crate::error::ReadError;
use crate::record::Record;
use crate::stream::Stream;

/// Parses one line (numbered from 1) into a record.
pub(crate) type ParseLine = fn(usize, &str) -> Result<Record, ReadError>;

/// Longest line kept: far above any record (a 2 KB frame is 4 KB of hex),
/// and what bounds the memory a file without newlines can take.
pub(crate) const MAX_LINE: usize = 1 << 20;

/// Records of a line-per-record text.
pub(crate) struct LineReader<'a> {
    stream: Stream<'a>,
    buf: Vec<u8>,
    number: usize,
    parse: ParseLine,
    /// Whether `#` lines are comments (hex lines) or records (JSON lines).
    comments: bool,
    done: bool,
}

impl<'a> LineReader<'a> {
    /// Reads `stream` with `parse`; `comments` skips lines starting with `#`.
    pub(crate) fn new(stream: Stream<'a>, parse: ParseLine, comments: bool) -> LineReader<'a> {
        LineReader {
            stream,
            buf: Vec::new(),
            number: 0,
            parse,
            comments,
            done: false,
        }
    }
}

impl Iterator for LineReader<'_> {
    type Item = Result<Record, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.done {
            let fitted = match self.stream.line(&mut self.buf, MAX_LINE) {
                Ok(Some(fitted)) => fitted,
                Ok(None) => {
                    self.done = true;
                    return None;
                }
                Err(e) => {
                    self.done = true;
                    return Some(Err(e));
                }
            };
            self.number += 1;
            let bad = |reason: String| {
                Some(Err(ReadError::BadLine {
                    line: self.number,
                    reason,
                }))
            };
            if !fitted {
                return bad(format!("longer than {MAX_LINE} bytes"));
            }
            let Ok(text) = std::str::from_utf8(&self.buf) else {
                return bad("not UTF-8 text".into());
            };
            let line = text.trim();
            if line.is_empty() || (self.comments && line.starts_with('#')) {
                continue;
            }
            return Some((self.parse)(self.number, line));
        }
        None
    }
}
