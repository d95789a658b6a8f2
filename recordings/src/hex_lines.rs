//! Lab scripts' text recordings: one datagram per line as hex, optionally
//! after a Unix time in seconds (`1702566000.123 0014...` or with a comma);
//! `#` starts a comment line.

use crate::error::ReadError;
use crate::line_reader::LineReader;
use crate::record::{unspecified, Record, Transport};
use crate::stream::Stream;

fn parse_line(number: usize, line: &str) -> Result<Record, ReadError> {
    let bad = |reason: String| ReadError::BadLine {
        line: number,
        reason,
    };
    // A first field is a time when it is a number with a '.', or before a
    // comma, or ten digits (Unix seconds 2001..2286); hex written byte by
    // byte ("00 14 ..") has two-character fields, so it is never mistaken.
    let (time, hex_part) = match line.split_once(|c: char| c == ',' || c.is_whitespace()) {
        Some((first, rest))
            if first.parse::<f64>().is_ok()
                && (first.contains('.')
                    || line.as_bytes().get(first.len()) == Some(&b',')
                    || first.len() == 10) =>
        {
            (Some(first), rest.trim())
        }
        _ => (None, line),
    };
    let compact: String = hex_part.split_whitespace().collect();
    let payload = hex::decode(&compact).map_err(|e| bad(format!("not hex: {e}")))?;
    let time_unix_us = match time {
        Some(t) => {
            let seconds: f64 = t.parse().map_err(|_| bad(format!("time {t:?}")))?;
            if !seconds.is_finite() {
                return Err(bad(format!("time {t:?}")));
            }
            Some((seconds * 1e6).round() as i64)
        }
        None => None,
    };
    Ok(Record {
        time_unix_us,
        direction: None,
        transport: Transport::Udp,
        src: unspecified(),
        dst: unspecified(),
        payload,
        topic: None,
    })
}

/// Reads hex lines (`#` lines are comments); a bad line is reported and
/// the reading goes on.
pub(crate) fn reader(stream: Stream<'_>) -> LineReader<'_> {
    LineReader::new(stream, parse_line, true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bare_and_timed_lines() {
        let text = "# comment\n00 14 aa bb\n1702566000.5 0014cc\n1702566001,0014dd\n1702566002 14\nzz\n0014";
        let items: Vec<_> = reader(Stream::new(text.as_bytes())).collect();
        assert_eq!(items.len(), 6);
        assert_eq!(
            items[0].as_ref().unwrap().payload,
            vec![0, 0x14, 0xaa, 0xbb]
        );
        assert_eq!(items[0].as_ref().unwrap().time_unix_us, None);
        assert_eq!(
            items[1].as_ref().unwrap().time_unix_us,
            Some(1_702_566_000_500_000)
        );
        assert_eq!(items[2].as_ref().unwrap().payload, vec![0, 0x14, 0xdd]);
        assert_eq!(items[3].as_ref().unwrap().payload, vec![0x14]);
        assert!(matches!(items[4], Err(ReadError::BadLine { line: 6, .. })));
        // The line after the bad one is still read.
        assert_eq!(items[5].as_ref().unwrap().payload, vec![0, 0x14]);
    }
}
