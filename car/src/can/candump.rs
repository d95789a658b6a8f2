//! can-utils' candump log format, one frame a line:
//! `(1702566000.123456) can0 2F0#0102030405060708`, which `log2asc` and
//! `canplayer` read.

use super::CanFrame;
use std::fmt::Write as _;

/// The log line (without line end) of `frame` sent on `interface` at
/// `unix_us` (µs since the Unix epoch).
pub fn log_line(frame: &CanFrame, interface: &str, unix_us: i64) -> String {
    let mut line = String::with_capacity(48);
    let secs = unix_us.div_euclid(1_000_000);
    let micros = unix_us.rem_euclid(1_000_000);
    let _ = write!(line, "({secs}.{micros:06}) {interface} ");
    if frame.extended {
        let _ = write!(line, "{:08X}#", frame.id & 0x1FFF_FFFF);
    } else {
        let _ = write!(line, "{:03X}#", frame.id & 0x7FF);
    }
    for b in frame.payload() {
        let _ = write!(line, "{b:02X}");
    }
    line
}

/// Reads a log line back: `(unix_us, interface, frame)`.
pub fn parse_line(line: &str) -> Option<(i64, String, CanFrame)> {
    let rest = line.trim().strip_prefix('(')?;
    let (stamp, rest) = rest.split_once(") ")?;
    let (secs, micros) = stamp.split_once('.')?;
    let unix_us = secs.parse::<i64>().ok()? * 1_000_000 + micros.parse::<i64>().ok()?;
    let (interface, frame) = rest.split_once(' ')?;
    let (id_hex, data_hex) = frame.trim().split_once('#')?;
    let id = u32::from_str_radix(id_hex, 16).ok()?;
    let bytes = hex_bytes(data_hex)?;
    if bytes.len() > 8 {
        return None;
    }
    let mut data = [0u8; 8];
    data[..bytes.len()].copy_from_slice(&bytes);
    Some((
        unix_us,
        interface.to_string(),
        CanFrame {
            id,
            extended: id_hex.len() > 3,
            len: bytes.len() as u8,
            data,
        },
    ))
}

fn hex_bytes(text: &str) -> Option<Vec<u8>> {
    if !text.len().is_multiple_of(2) {
        return None;
    }
    (0..text.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(text.get(i..i + 2)?, 16).ok())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_the_documented_layout_and_reads_it_back() {
        let f = CanFrame {
            id: 0x2F0,
            extended: false,
            len: 8,
            data: [1, 2, 3, 4, 5, 6, 7, 8],
        };
        let line = log_line(&f, "can0", 1_702_566_000_123_456);
        assert_eq!(line, "(1702566000.123456) can0 2F0#0102030405060708");
        assert_eq!(
            parse_line(&line),
            Some((1_702_566_000_123_456, "can0".into(), f))
        );
        let x = CanFrame {
            id: 0x18FF_0001,
            extended: true,
            len: 2,
            data: [0xAB, 0xCD, 0, 0, 0, 0, 0, 0],
        };
        assert_eq!(log_line(&x, "vcan0", 5), "(0.000005) vcan0 18FF0001#ABCD");
        assert!(parse_line("garbage").is_none());
    }
}
