//! Reading the INPUT argument of `decode` and `encode`: a hex string, a file
//! (text lines or binary frames back to back), or `-` for stdin; for
//! `decode` also a recording (pcap, pcapng, JSON lines, ODE log or JSON).
//! Files and stdin are streamed: a line or a block at a time, whatever
//! their size; gzip-compressed input is decompressed on the way.

use anyhow::Context;
use std::io::{BufRead, BufReader, Cursor, Read};
use std::path::Path;

/// A buffered input of any origin.
pub(crate) type Reader = Box<dyn BufRead>;

/// What the user handed in.
pub(crate) enum Input {
    /// Text: one record per line, numbered from 1.
    Lines(Lines),
    /// Binary data (its first bytes): `encode` refuses it.
    Binary(Vec<u8>),
}

/// Longest line kept; the rest of a longer one is dropped (it is no frame).
const MAX_LINE: usize = 1 << 20;

/// The non-blank, non-`#` lines of a text, trimmed, with their numbers
/// from 1, read one at a time.
pub(crate) struct Lines {
    input: Reader,
    number: usize,
    done: bool,
}

impl Lines {
    fn new(input: Reader) -> Lines {
        Lines {
            input,
            number: 0,
            done: false,
        }
    }

    /// The next raw line, at most [`MAX_LINE`] bytes of it; `None` at the end.
    fn raw_line(&mut self) -> Option<Vec<u8>> {
        let mut line = Vec::new();
        let mut any = false;
        loop {
            let chunk = match self.input.fill_buf() {
                Ok(c) => c,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    // The shell's own stream: say so and end, as at a clean end.
                    eprintln!("error: reading input after line {}: {e}", self.number);
                    return None;
                }
            };
            if chunk.is_empty() {
                return any.then_some(line);
            }
            any = true;
            let (used, done) = match chunk.iter().position(|&b| b == b'\n') {
                Some(i) => (i, true),
                None => (chunk.len(), false),
            };
            let room = MAX_LINE.saturating_sub(line.len());
            line.extend_from_slice(&chunk[..used.min(room)]);
            self.input.consume(used + usize::from(done));
            if done {
                return Some(line);
            }
        }
    }
}

impl Iterator for Lines {
    type Item = (usize, String);

    fn next(&mut self) -> Option<(usize, String)> {
        while !self.done {
            let Some(raw) = self.raw_line() else {
                self.done = true;
                break;
            };
            self.number += 1;
            let line = String::from_utf8_lossy(&raw).trim().to_string();
            if !line.is_empty() && !line.starts_with('#') {
                return Some((self.number, line));
            }
        }
        None
    }
}

/// True when every byte is printable ASCII or whitespace: a text file.
fn looks_like_text(bytes: &[u8]) -> bool {
    bytes
        .iter()
        .all(|&b| b.is_ascii_graphic() || b.is_ascii_whitespace())
}

/// An opened input: the file's name (none for stdin) and its bytes.
type Opened = (Option<String>, Box<dyn Read>);

/// Opens INPUT: stdin for none or `-`, else the file, else `None` (the
/// argument is the record itself).
fn open(arg: Option<&str>) -> anyhow::Result<Option<Opened>> {
    match arg {
        None | Some("-") => Ok(Some((None, Box::new(std::io::stdin())))),
        Some(arg) if Path::new(arg).is_file() => {
            let file = std::fs::File::open(arg).with_context(|| format!("reading {arg}"))?;
            Ok(Some((Some(arg.to_string()), Box::new(file))))
        }
        Some(_) => Ok(None),
    }
}

/// The first bytes of `input` (enough to tell its format), and the whole
/// input again, those bytes included.
fn prefix_of(input: Box<dyn Read>, what: &str) -> anyhow::Result<(Vec<u8>, Reader)> {
    let mut input = recordings::gunzipped(input).with_context(|| format!("reading {what}"))?;
    let mut prefix = Vec::with_capacity(recordings::DETECT_PREFIX);
    (&mut input)
        .take(recordings::DETECT_PREFIX as u64)
        .read_to_end(&mut prefix)
        .with_context(|| format!("reading {what}"))?;
    let whole = Cursor::new(prefix.clone()).chain(input);
    Ok((prefix, Box::new(BufReader::with_capacity(64 * 1024, whole))))
}

fn text_lines(text: &str) -> Lines {
    Lines::new(Box::new(Cursor::new(text.as_bytes().to_vec())))
}

/// Reads INPUT. With no argument or `-`, stdin; an existing path, that file;
/// anything else is taken as the record itself.
pub(crate) fn read(arg: Option<&str>) -> anyhow::Result<Input> {
    let Some((name, input)) = open(arg)? else {
        return Ok(Input::Lines(text_lines(arg.unwrap_or(""))));
    };
    let (prefix, reader) = prefix_of(input, name.as_deref().unwrap_or("stdin"))?;
    if looks_like_text(&prefix) {
        Ok(Input::Lines(Lines::new(reader)))
    } else {
        Ok(Input::Binary(prefix))
    }
}

/// What `decode` was handed: a recording (capture, JSON lines, ODE log,
/// raw binary frames), told by its content, or hex lines as [`read`] gives.
pub(crate) enum Source {
    /// A recording in a format the `recordings` crate reads.
    Recording {
        /// Its format.
        format: recordings::Format,
        /// The whole input, to stream through `recordings::read_from`.
        input: Reader,
    },
    /// Hex text.
    Plain(Input),
}

fn has_timed_line(prefix: &[u8]) -> bool {
    recordings::read(recordings::Format::HexLines, prefix)
        .take(1)
        .any(|r| r.is_ok_and(|r| r.time_unix_us.is_some()))
}

/// Reads INPUT like [`read`], but recognises recordings by their content
/// (from a file or stdin): pcap/pcapng by magic, JSON lines and ODE JSON by
/// their keys, ODE logs by their record layout, timed hex lines, and
/// binary that is none of these as raw frames.
pub(crate) fn read_source(arg: Option<&str>) -> anyhow::Result<Source> {
    let Some((name, input)) = open(arg)? else {
        return Ok(Source::Plain(Input::Lines(text_lines(arg.unwrap_or("")))));
    };
    source_of(name.as_deref(), input)
}

/// What an opened input (the file `name`, or stdin) holds, as [`read_source`].
pub(crate) fn source_of(name: Option<&str>, input: Box<dyn Read>) -> anyhow::Result<Source> {
    let (prefix, reader) = prefix_of(input, name.unwrap_or("stdin"))?;
    Ok(match recordings::detect(name, &prefix) {
        Some(format) if format.is_recording() => Source::Recording {
            format,
            input: reader,
        },
        // Hex lines with a time in front (lab scripts) keep their times;
        // plain hex lines stay on the line-by-line path, which names the
        // line of each bad frame.
        Some(format @ recordings::Format::HexLines) if has_timed_line(&prefix) => {
            Source::Recording {
                format,
                input: reader,
            }
        }
        _ => Source::Plain(Input::Lines(Lines::new(reader))),
    })
}
