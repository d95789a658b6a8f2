//! Our JSON-lines recording: one object per datagram,
//! `{"time_unix_ms":..,"direction":"tx|rx","transport":"udp|mqtt","peer":"ip:port","local":"ip:port","topic":"..","hex":".."}`
//! (`topic` only for MQTT records that name it).
//! `local` is ours beyond the minimum and optional on reading, so lab
//! scripts can write the short form.

use crate::error::ReadError;
use crate::flush::{FlushClock, FlushPolicy};
use crate::line_reader::LineReader;
use crate::record::{unspecified, Direction, Record, Transport};
use crate::stream::Stream;
use serde::Deserialize;
use std::io::{self, Write};
use std::net::SocketAddr;

/// The line of one record.
pub(crate) fn line_of(record: &Record) -> String {
    let time = match record.time_unix_us {
        // Whole milliseconds print as integers; finer times keep their microseconds.
        Some(us) if us % 1000 == 0 => serde_json::Value::from(us / 1000),
        Some(us) => serde_json::Value::from(us as f64 / 1000.0),
        None => serde_json::Value::Null,
    };
    let mut object = serde_json::Map::new();
    object.insert("time_unix_ms".into(), time);
    if let Some(d) = record.direction {
        object.insert("direction".into(), d.as_str().into());
    }
    object.insert("transport".into(), record.transport.as_str().into());
    object.insert("peer".into(), record.peer().to_string().into());
    object.insert("local".into(), record.local().to_string().into());
    if let Some(topic) = &record.topic {
        object.insert("topic".into(), topic.clone().into());
    }
    object.insert("hex".into(), hex::encode(&record.payload).into());
    serde_json::Value::Object(object).to_string()
}

/// Writes records as JSON lines, flushing per [`FlushPolicy`].
pub struct JsonLinesWriter<W: Write> {
    out: io::BufWriter<W>,
    flush: FlushClock,
}

impl<W: Write> JsonLinesWriter<W> {
    /// A writer on `out`.
    pub fn new(out: W, policy: FlushPolicy) -> JsonLinesWriter<W> {
        JsonLinesWriter {
            out: io::BufWriter::new(out),
            flush: FlushClock::new(policy),
        }
    }

    /// Appends one record; `now_unix_us` decides only when to flush.
    pub fn write(&mut self, record: &Record, now_unix_us: i64) -> io::Result<()> {
        // One write_all per line, so a flush never splits a line.
        let mut line = line_of(record);
        line.push('\n');
        self.out.write_all(line.as_bytes())?;
        self.flush.buffered(now_unix_us);
        self.tick(now_unix_us)
    }

    /// Flushes if the policy says it is time.
    pub fn tick(&mut self, now_unix_us: i64) -> io::Result<()> {
        if self.flush.due(now_unix_us) {
            self.out.flush()?;
        }
        Ok(())
    }

    /// When [`tick`](Self::tick) must next be called for the policy's
    /// bound to hold (µs, the callers' clock); `None` when nothing waits.
    pub fn flush_due_us(&self) -> Option<i64> {
        self.flush.due_at()
    }

    /// Flushes everything and returns the inner writer.
    pub fn finish(self) -> io::Result<W> {
        self.out.into_inner().map_err(|e| e.into_error())
    }
}

#[derive(Deserialize)]
struct Line {
    time_unix_ms: Option<f64>,
    direction: Option<String>,
    transport: Option<String>,
    peer: Option<String>,
    local: Option<String>,
    topic: Option<String>,
    hex: String,
}

fn parse_line(number: usize, text: &str) -> Result<Record, ReadError> {
    let bad = |reason: String| ReadError::BadLine {
        line: number,
        reason,
    };
    let line: Line = serde_json::from_str(text).map_err(|e| bad(format!("not a record: {e}")))?;
    let direction = match line.direction.as_deref() {
        None => None,
        Some(d) => Some(Direction::parse(d).ok_or_else(|| bad(format!("direction {d:?}")))?),
    };
    let transport = match line.transport.as_deref() {
        None => Transport::Udp,
        Some(t) => Transport::parse(t).ok_or_else(|| bad(format!("transport {t:?}")))?,
    };
    let address = |text: Option<String>| -> Result<SocketAddr, ReadError> {
        match text {
            None => Ok(unspecified()),
            Some(t) => t.parse().map_err(|_| bad(format!("address {t:?}"))),
        }
    };
    let peer = address(line.peer)?;
    let local = address(line.local)?;
    let payload = hex::decode(&line.hex).map_err(|e| bad(format!("hex: {e}")))?;
    let time_unix_us = match line.time_unix_ms {
        Some(ms) if ms.is_finite() => Some((ms * 1000.0).round() as i64),
        Some(_) => return Err(bad("time_unix_ms is not finite".into())),
        None => None,
    };
    let (src, dst) = match direction {
        Some(Direction::Tx) => (local, peer),
        _ => (peer, local),
    };
    Ok(Record {
        time_unix_us,
        direction,
        transport,
        src,
        dst,
        payload,
        topic: line.topic,
    })
}

/// Whether `bytes` look like our JSON lines: one of the first lines that
/// are not blank is an object with a `hex` key (the first may be the bad one).
pub(crate) fn looks_like(bytes: &[u8]) -> bool {
    let text = String::from_utf8_lossy(&bytes[..bytes.len().min(16 * 1024)]);
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .take(16)
        .any(|l| l.starts_with('{') && l.contains("\"hex\""))
}

/// Reads JSON lines; blank lines are skipped; a bad line is reported and
/// the reading goes on.
pub(crate) fn reader(stream: Stream<'_>) -> LineReader<'_> {
    LineReader::new(stream, parse_line, false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let record = Record::tx(
            1_702_566_000_123_456,
            Transport::Udp,
            "10.0.0.1:40000".parse().unwrap(),
            "10.0.0.2:1516".parse().unwrap(),
            vec![0, 0x14, 1, 2],
        );
        let line = line_of(&record);
        assert!(line.contains("\"direction\":\"tx\""), "{line}");
        assert!(line.contains("\"peer\":\"10.0.0.2:1516\""), "{line}");
        let back: Vec<_> = reader(Stream::new(line.as_bytes())).collect();
        assert_eq!(back, vec![Ok(record)]);
    }

    #[test]
    fn topic_round_trip() {
        let record = Record::rx(
            1_702_566_000_123_000,
            Transport::Mqtt,
            "10.0.0.1:0".parse().unwrap(),
            "10.0.0.2:1883".parse().unwrap(),
            vec![0, 0x14, 1, 2],
        )
        .with_topic("vr/bsm/ego/0000002A");
        let line = line_of(&record);
        assert!(line.contains("\"topic\":\"vr/bsm/ego/0000002A\""), "{line}");
        let back: Vec<_> = reader(Stream::new(line.as_bytes())).collect();
        assert_eq!(back, vec![Ok(record)]);
    }

    #[test]
    fn short_form_and_a_cut_last_line() {
        let text = "{\"time_unix_ms\":1000,\"direction\":\"rx\",\"transport\":\"mqtt\",\"peer\":\"127.0.0.1:1883\",\"hex\":\"0014\"}\n{\"time_unix_ms\":11";
        let items: Vec<_> = reader(Stream::new(text.as_bytes())).collect();
        assert_eq!(items.len(), 2);
        let first = items[0].as_ref().unwrap();
        assert_eq!(first.time_unix_us, Some(1_000_000));
        assert_eq!(first.src, "127.0.0.1:1883".parse().unwrap());
        assert!(matches!(items[1], Err(ReadError::BadLine { line: 2, .. })));
    }
}
