//! Reading the INPUT argument of `decode` and `encode`: a hex string, a file
//! (text lines or binary frames back to back), or `-` for stdin; for
//! `decode` also a recording (pcap, pcapng, JSON lines, ODE log).

use anyhow::Context;
use std::io::Read;
use std::path::Path;

/// What the user handed in.
pub enum Input {
    /// Text: one record per line, numbered from 1.
    Lines(Vec<(usize, String)>),
    /// Binary frames back to back.
    Binary(Vec<u8>),
}

/// True when every byte is printable ASCII or whitespace: a text file.
fn looks_like_text(bytes: &[u8]) -> bool {
    bytes
        .iter()
        .all(|&b| b.is_ascii_graphic() || b.is_ascii_whitespace())
}

fn from_bytes(bytes: Vec<u8>) -> Input {
    if looks_like_text(&bytes) {
        let text = String::from_utf8_lossy(&bytes);
        Input::Lines(numbered_lines(&text))
    } else {
        Input::Binary(bytes)
    }
}

fn numbered_lines(text: &str) -> Vec<(usize, String)> {
    text.lines()
        .enumerate()
        .map(|(i, line)| (i + 1, line.trim().to_string()))
        .filter(|(_, line)| !line.is_empty() && !line.starts_with('#'))
        .collect()
}

/// Reads INPUT. With no argument or `-`, stdin; an existing path, that file;
/// anything else is taken as the record itself.
pub fn read(arg: Option<&str>) -> anyhow::Result<Input> {
    match arg {
        None | Some("-") => {
            let mut bytes = Vec::new();
            std::io::stdin()
                .read_to_end(&mut bytes)
                .context("reading stdin")?;
            Ok(from_bytes(bytes))
        }
        Some(arg) if Path::new(arg).is_file() => {
            let bytes = std::fs::read(arg).with_context(|| format!("reading {arg}"))?;
            Ok(from_bytes(bytes))
        }
        Some(text) => Ok(Input::Lines(numbered_lines(text))),
    }
}

/// What `decode` was handed: a recording (capture, JSON lines, ODE log),
/// found by magic bytes or file name, or plain frames as [`read`] gives.
pub enum Source {
    /// A recording in a format the `recordings` crate reads.
    Recording {
        /// Its format.
        format: recordings::Format,
        /// The whole file.
        bytes: Vec<u8>,
    },
    /// Hex text or binary frames.
    Plain(Input),
}

/// What `bytes` (read from the file `name`, or stdin) hold.
pub fn classify(name: Option<&str>, bytes: Vec<u8>) -> Source {
    match recordings::detect(name, &bytes) {
        Some(format) if format.is_recording() => Source::Recording { format, bytes },
        // Hex lines with a time in front (lab scripts) keep their times;
        // plain hex lines stay on the line-by-line path, which goes on
        // after a bad line.
        Some(format @ recordings::Format::HexLines) if has_timed_line(&bytes) => {
            Source::Recording { format, bytes }
        }
        _ => Source::Plain(from_bytes(bytes)),
    }
}

fn has_timed_line(bytes: &[u8]) -> bool {
    recordings::read(recordings::Format::HexLines, bytes)
        .take(1)
        .any(|r| r.is_ok_and(|r| r.time_unix_us.is_some()))
}

/// Reads INPUT like [`read`], but recognises recordings: pcap/pcapng by
/// magic (from a file or stdin), JSON lines by content, ODE logs by their
/// file-name prefix (`bsmTx`, `rxMsg`).
pub fn read_source(arg: Option<&str>) -> anyhow::Result<Source> {
    match arg {
        None | Some("-") => {
            let mut bytes = Vec::new();
            std::io::stdin()
                .read_to_end(&mut bytes)
                .context("reading stdin")?;
            Ok(classify(None, bytes))
        }
        Some(arg) if Path::new(arg).is_file() => {
            let bytes = std::fs::read(arg).with_context(|| format!("reading {arg}"))?;
            Ok(classify(Some(arg), bytes))
        }
        Some(text) => Ok(Source::Plain(Input::Lines(numbered_lines(text)))),
    }
}
