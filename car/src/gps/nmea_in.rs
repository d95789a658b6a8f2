//! Reading NMEA 0183 from a byte stream (serial port or file): lines are cut
//! out of arbitrary chunks, checked (checksum, length) and parsed by the
//! `nmea` crate; GGA, RMC, VTG and ZDA (date and time only) become [`GpsFix`]es. Anything else is
//! counted and skipped, never fatal.

use super::{GpsFix, MPS_PER_KNOT};
use chrono::{Datelike, NaiveDate, NaiveTime, Timelike};
use nmea::sentences::rmc::RmcStatusOfFix;
use nmea::sentences::FixType;
use nmea::ParseResult;
use serde::Serialize;

/// NMEA 0183 caps a sentence at 82 characters; receivers that exceed it a
/// little exist, so allow some slack before calling a line garbage.
const MAX_LINE_BYTES: usize = 120;

/// What the decoder has seen so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct NmeaCounters {
    /// Lines that were well-formed GGA/RMC/VTG/ZDA sentences.
    pub sentences: u64,
    /// Fixes handed out.
    pub fixes: u64,
    /// Lines whose checksum did not match.
    pub bad_checksum: u64,
    /// Lines that are not a sentence we read (other talkers, partial lines,
    /// binary noise, sentences we do not use).
    pub skipped: u64,
    /// Lines longer than a sentence can be.
    pub overlong: u64,
    /// Sentences that said "no fix" (RMC status V, GGA quality 0).
    pub no_fix: u64,
}

/// Why one line gave no fix.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NmeaLineError {
    /// The checksum did not match.
    #[error("NMEA checksum mismatch")]
    BadChecksum,
    /// Not a sentence we read.
    #[error("not a GGA/RMC/VTG/ZDA sentence: {0}")]
    Skipped(String),
    /// The receiver reported no fix.
    #[error("receiver reports no fix")]
    NoFix,
}

/// Splits a byte stream into lines and decodes them.
#[derive(Debug, Clone, Default)]
pub struct NmeaDecoder {
    line: Vec<u8>,
    overlong: bool,
    last_date: Option<NaiveDate>,
    counters: NmeaCounters,
}

impl NmeaDecoder {
    /// A decoder with nothing buffered.
    pub fn new() -> NmeaDecoder {
        NmeaDecoder::default()
    }

    /// The counters so far.
    pub fn counters(&self) -> NmeaCounters {
        self.counters
    }

    /// Feeds bytes as they came; returns the fixes of every line completed.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<GpsFix> {
        let mut fixes = Vec::new();
        for &b in bytes {
            if b == b'\n' {
                let line = std::mem::take(&mut self.line);
                if std::mem::take(&mut self.overlong) {
                    self.counters.overlong += 1;
                } else if let Some(fix) = self.finish_line(&line) {
                    fixes.push(fix);
                }
            } else if self.line.len() >= MAX_LINE_BYTES {
                self.overlong = true;
            } else {
                self.line.push(b);
            }
        }
        fixes
    }

    fn finish_line(&mut self, line: &[u8]) -> Option<GpsFix> {
        let text = String::from_utf8_lossy(line);
        let text = text.trim();
        if text.is_empty() {
            return None;
        }
        match self.decode_line(text) {
            Ok(fix) => {
                self.counters.sentences += 1;
                self.counters.fixes += 1;
                Some(fix)
            }
            Err(NmeaLineError::BadChecksum) => {
                self.counters.bad_checksum += 1;
                None
            }
            Err(NmeaLineError::NoFix) => {
                self.counters.sentences += 1;
                self.counters.no_fix += 1;
                None
            }
            Err(NmeaLineError::Skipped(_)) => {
                self.counters.skipped += 1;
                None
            }
        }
    }

    /// Decodes one complete line (without its line end). A line cut at its
    /// start (as the first read from a serial port often is) has no `$` or a
    /// failing checksum, and is refused.
    pub fn decode_line(&mut self, line: &str) -> Result<GpsFix, NmeaLineError> {
        let line = line.trim();
        if !line.starts_with('$') {
            return Err(NmeaLineError::Skipped("no leading '$'".into()));
        }
        match nmea::parse_str(line) {
            Ok(ParseResult::GGA(gga)) => {
                if matches!(gga.fix_type, None | Some(FixType::Invalid)) {
                    return Err(NmeaLineError::NoFix);
                }
                let time_of_day_ms = gga.fix_time.map(ms_of_day);
                Ok(GpsFix {
                    unix_ms: self.unix_ms(gga.fix_time),
                    time_of_day_ms,
                    latitude_deg: gga.latitude,
                    longitude_deg: gga.longitude,
                    ..GpsFix::default()
                })
            }
            Ok(ParseResult::RMC(rmc)) => {
                if rmc.status_of_fix == RmcStatusOfFix::Invalid {
                    return Err(NmeaLineError::NoFix);
                }
                if rmc.fix_date.is_some() {
                    self.last_date = rmc.fix_date;
                }
                Ok(GpsFix {
                    unix_ms: self.unix_ms(rmc.fix_time),
                    time_of_day_ms: rmc.fix_time.map(ms_of_day),
                    latitude_deg: rmc.lat,
                    longitude_deg: rmc.lon,
                    speed_mps: rmc.speed_over_ground.map(|k| f64::from(k) * MPS_PER_KNOT),
                    course_deg: rmc.true_course.map(f64::from),
                })
            }
            Ok(ParseResult::VTG(vtg)) => {
                if vtg.speed_over_ground.is_none() {
                    return Err(NmeaLineError::NoFix);
                }
                Ok(GpsFix {
                    speed_mps: vtg.speed_over_ground.map(|k| f64::from(k) * MPS_PER_KNOT),
                    course_deg: vtg.true_course.map(f64::from),
                    ..GpsFix::default()
                })
            }
            Ok(ParseResult::ZDA(zda)) => {
                // Date and time only: it feeds the car's clock and the date
                // of the GGAs that follow.
                let (Some(date), Some(time)) = (zda.utc_date(), zda.utc_time) else {
                    return Err(NmeaLineError::NoFix);
                };
                self.last_date = Some(date);
                Ok(GpsFix {
                    unix_ms: self.unix_ms(Some(time)),
                    time_of_day_ms: Some(ms_of_day(time)),
                    ..GpsFix::default()
                })
            }
            Ok(other) => Err(NmeaLineError::Skipped(format!("{other:?}"))),
            Err(nmea::Error::ChecksumMismatch { .. }) => Err(NmeaLineError::BadChecksum),
            Err(e) => Err(NmeaLineError::Skipped(e.to_string())),
        }
    }

    fn unix_ms(&self, time: Option<NaiveTime>) -> Option<i64> {
        let date = self.last_date?;
        let time = time?;
        let days = i64::from(date.num_days_from_ce()) - 719_163;
        Some(days * 86_400_000 + i64::from(ms_of_day(time)))
    }
}

fn ms_of_day(t: NaiveTime) -> u32 {
    t.num_seconds_from_midnight() * 1000 + t.nanosecond() / 1_000_000
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_split_across_reads_is_joined() {
        let mut d = NmeaDecoder::new();
        let s = "$GPRMC,225446,A,4916.45,N,12311.12,W,000.5,054.7,191194,020.3,E*68\r\n";
        let (a, b) = s.split_at(20);
        assert!(d.push(a.as_bytes()).is_empty());
        let fixes = d.push(b.as_bytes());
        assert_eq!(fixes.len(), 1);
        let f = fixes[0];
        assert!((f.latitude_deg.unwrap() - (49.0 + 16.45 / 60.0)).abs() < 1e-9);
        assert!((f.speed_mps.unwrap() - 0.5 * MPS_PER_KNOT).abs() < 1e-6);
        // 1994-11-19 22:54:46 UTC.
        assert_eq!(f.unix_ms, Some(785_285_686_000));
    }

    #[test]
    fn zda_gives_the_date_and_time() {
        let mut d = NmeaDecoder::new();
        let zda = "$GPZDA,150000.50,14,12,2023,00,00*";
        let sum = zda[1..zda.len() - 1].bytes().fold(0u8, |a, b| a ^ b);
        let fixes = d.push(format!("{zda}{sum:02X}\r\n").as_bytes());
        assert_eq!(fixes.len(), 1, "{:?}", d.counters());
        assert_eq!(fixes[0].unix_ms, Some(1_702_566_000_500));
        assert!(!fixes[0].is_useful(), "a time alone steers nothing");
    }

    #[test]
    fn overlong_lines_are_counted_not_kept() {
        let mut d = NmeaDecoder::new();
        let junk = vec![b'x'; 500];
        assert!(d.push(&junk).is_empty());
        assert!(d.push(b"\n").is_empty());
        assert_eq!(d.counters().overlong, 1);
    }
}
