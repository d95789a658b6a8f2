//! The USDOT ODE's JSON output: one `{metadata, payload}` object per
//! message, one per line or pretty-printed over many. Two payload forms
//! carry a BSM:
//!
//! - the raw envelope, `payload.data.bytes`: the frame's hex as the radio
//!   logged it (1609.2 and all), kept byte for byte;
//! - the decoded record, `payload.data.coreData` in engineering units
//!   (degrees, metres, m/s), encoded back into a MessageFrame. Part II is
//!   not rebuilt from the decoded form; the raw envelope keeps it.
//!
//! The time is `metadata.recordGeneratedAt` (when the radio made the
//! record), else `odeReceivedAt`; `recordType` `bsmTx` is a sent record,
//! `rxMsg` a received one.

use crate::error::ReadError;
use crate::record::{unspecified, Direction, Record, Transport};
use crate::stream::Stream;
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;

/// Whether `bytes` start like ODE JSON: an object with `metadata` and
/// `payload` keys among the first lines.
pub(crate) fn looks_like(bytes: &[u8]) -> bool {
    let text = String::from_utf8_lossy(&bytes[..bytes.len().min(16 * 1024)]);
    let trimmed = text.trim_start();
    trimmed.starts_with('{') && trimmed.contains("\"metadata\"") && trimmed.contains("\"payload\"")
}

/// Records of an ODE JSON file. A value that is JSON but no BSM is
/// reported and the reading goes on; broken JSON ends it.
pub(crate) struct OdeJsonReader<'a> {
    values: serde_json::StreamDeserializer<'a, serde_json::de::IoRead<Stream<'a>>, Value>,
    number: usize,
    done: bool,
}

impl<'a> OdeJsonReader<'a> {
    pub(crate) fn new(stream: Stream<'a>) -> OdeJsonReader<'a> {
        OdeJsonReader {
            values: serde_json::Deserializer::from_reader(stream).into_iter(),
            number: 0,
            done: false,
        }
    }
}

impl Iterator for OdeJsonReader<'_> {
    type Item = Result<Record, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let offset = self.values.byte_offset();
        match self.values.next()? {
            Ok(value) => {
                self.number += 1;
                Some(record_of(&value).map_err(|reason| ReadError::BadRecord {
                    record: self.number,
                    reason,
                }))
            }
            Err(e) => {
                self.done = true;
                Some(Err(ReadError::Corrupt {
                    offset,
                    reason: format!("ODE JSON, line {} column {}: {e}", e.line(), e.column()),
                }))
            }
        }
    }
}

fn record_of(value: &Value) -> Result<Record, String> {
    let metadata = &value["metadata"];
    let data = &value["payload"]["data"];
    let payload = match (data["bytes"].as_str(), data.get("coreData")) {
        (Some(hex_text), _) => {
            hex::decode(hex_text.trim()).map_err(|e| format!("payload.data.bytes: {e}"))?
        }
        (None, Some(core)) => core_to_bsm(core)?
            .encode()
            .map_err(|e| format!("payload.data.coreData: {e}"))?,
        (None, None) => {
            return Err(format!(
                "no BSM: payload.dataType {} has neither data.bytes nor data.coreData",
                value["payload"]["dataType"]
            ))
        }
    };
    let time_unix_us = ["recordGeneratedAt", "odeReceivedAt"]
        .iter()
        .find_map(|key| metadata[key].as_str().and_then(iso8601_unix_us));
    let direction = match metadata["recordType"].as_str() {
        Some("bsmTx") => Some(Direction::Tx),
        Some("rxMsg") => Some(Direction::Rx),
        _ => None,
    };
    Ok(Record {
        time_unix_us,
        direction,
        transport: Transport::Udp,
        src: unspecified(),
        dst: unspecified(),
        payload,
        topic: None,
    })
}

/// An ASN.1 enumerated value by its identifier, ignoring case: the ODE
/// writes `NEUTRAL` where the standard says `neutral`.
fn named<T: Serialize + DeserializeOwned + Copy>(all: &[T], text: &str) -> Option<T> {
    all.iter().copied().find(|v| {
        serde_json::to_value(v)
            .ok()
            .and_then(|n| n.as_str().map(|n| n.eq_ignore_ascii_case(text)))
            .unwrap_or(false)
    })
}

fn core_to_bsm(core: &Value) -> Result<j2735::Bsm, String> {
    use j2735::raw;
    let number = |v: &Value| v.as_f64();
    let mut bsm = j2735::Bsm {
        msg_count: core["msgCnt"]
            .as_u64()
            .and_then(|n| u8::try_from(n).ok())
            .ok_or("coreData.msgCnt missing or out of range")?,
        ..j2735::Bsm::default()
    };
    let id = core["id"].as_str().ok_or("coreData.id missing")?;
    bsm.temporary_id = hex::decode(id)
        .ok()
        .and_then(|b| b.try_into().ok())
        .ok_or_else(|| format!("coreData.id {id:?} is not 8 hex digits"))?;
    bsm.sec_mark_ms = core["secMark"]
        .as_u64()
        .filter(|&ms| ms < 65535)
        .map(|ms| ms as u16);
    let position = &core["position"];
    bsm.latitude_deg = number(&position["latitude"]);
    bsm.longitude_deg = number(&position["longitude"]);
    bsm.elevation_m = number(&position["elevation"]);
    let accuracy = &core["accuracy"];
    bsm.accuracy.semi_major_m = number(&accuracy["semiMajor"]);
    bsm.accuracy.semi_minor_m = number(&accuracy["semiMinor"]);
    bsm.accuracy.orientation_deg = number(&accuracy["orientation"]);
    bsm.transmission = core["transmission"]
        .as_str()
        .and_then(|t| named(raw::TransmissionState::ALL, t));
    bsm.speed_mps = number(&core["speed"]);
    bsm.heading_deg = number(&core["heading"]);
    bsm.steering_wheel_angle_deg = number(&core["angle"]);
    let accel = &core["accelSet"];
    bsm.accel_long_mps2 = number(&accel["accelLong"]);
    bsm.accel_lat_mps2 = number(&accel["accelLat"]);
    bsm.accel_vert_mps2 = number(&accel["accelVert"]);
    bsm.yaw_rate_deg_per_s = number(&accel["accelYaw"]).unwrap_or(0.0);
    let brakes = &core["brakes"];
    let wheels = &brakes["wheelBrakes"];
    if wheels.is_object() {
        let bit = |name: &str| wheels[name].as_bool().unwrap_or(false);
        bsm.brakes.wheel_brakes = j2735::BitString::from_bits(vec![
            bit("unavailable"),
            bit("leftFront"),
            bit("leftRear"),
            bit("rightFront"),
            bit("rightRear"),
        ]);
    }
    let text = |name: &str| brakes[name].as_str().unwrap_or("unavailable");
    let status = |name: &str| {
        named(raw::BrakeControlStatus::ALL, text(name))
            .unwrap_or(raw::BrakeControlStatus::Unavailable)
    };
    bsm.brakes.traction = status("traction");
    bsm.brakes.abs = status("abs");
    bsm.brakes.scs = status("scs");
    bsm.brakes.brake_boost = named(raw::BrakeBoostApplied::ALL, text("brakeBoost"))
        .unwrap_or(raw::BrakeBoostApplied::Unavailable);
    bsm.brakes.aux_brakes = named(raw::AuxiliaryBrakeStatus::ALL, text("auxBrakes"))
        .unwrap_or(raw::AuxiliaryBrakeStatus::Unavailable);
    // VehicleSize in the ODE is in centimetres, as on the wire.
    let size = &core["size"];
    bsm.width_m = number(&size["width"]).unwrap_or(0.0) / 100.0;
    bsm.length_m = number(&size["length"]).unwrap_or(0.0) / 100.0;
    Ok(bsm)
}

/// Days from 1970-01-01 to a civil date (Howard Hinnant's algorithm).
fn days_from_civil(year: i64, month: i64, day: i64) -> i64 {
    let y = if month <= 2 { year - 1 } else { year };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (month + 9) % 12;
    let doy = (153 * mp + 2) / 5 + day - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// `2017-08-10T20:08:54.300Z[UTC]` (the ODE's form: ISO 8601, fraction and
/// offset optional, a zone name in brackets ignored) as µs since the epoch.
pub(crate) fn iso8601_unix_us(text: &str) -> Option<i64> {
    let text = text.split('[').next()?.trim();
    let (date, time) = text.split_once(['T', ' '])?;
    let mut d = date.splitn(3, '-').map(|p| p.parse::<i64>().ok());
    let (year, month, day) = (d.next()??, d.next()??, d.next()??);
    if !(1..=12).contains(&month) || !(1..=31).contains(&day) {
        return None;
    }
    // The offset: Z, +HH:MM or -HH:MM after the seconds.
    let (clock, offset_s) = match time.find(['Z', '+', '-']) {
        Some(i) => {
            let zone = &time[i..];
            let offset = if zone == "Z" {
                0
            } else {
                let sign = if zone.starts_with('-') { -1 } else { 1 };
                let (h, m) = zone[1..].split_once(':').unwrap_or((&zone[1..], "0"));
                sign * (h.parse::<i64>().ok()? * 3600 + m.parse::<i64>().ok()? * 60)
            };
            (&time[..i], offset)
        }
        None => (time, 0),
    };
    let mut c = clock.splitn(3, ':');
    let (h, m, s) = (c.next()?, c.next()?, c.next()?);
    let (whole, fraction) = s.split_once('.').unwrap_or((s, ""));
    let (h, m, whole) = (
        h.parse::<i64>().ok()?,
        m.parse::<i64>().ok()?,
        whole.parse::<i64>().ok()?,
    );
    if h > 23 || m > 59 || whole > 60 || !fraction.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let mut micros = 0i64;
    for (i, digit) in fraction.bytes().take(6).enumerate() {
        micros += i64::from(digit - b'0') * 10i64.pow(5 - i as u32);
    }
    let seconds = days_from_civil(year, month, day) * 86_400 + h * 3600 + m * 60 + whole - offset_s;
    Some(seconds * 1_000_000 + micros)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ode_times() {
        assert_eq!(
            iso8601_unix_us("2017-08-10T20:08:54.300Z[UTC]"),
            Some(1_502_395_734_300_000)
        );
        assert_eq!(iso8601_unix_us("1970-01-01T00:00:00Z"), Some(0));
        assert_eq!(
            iso8601_unix_us("2023-12-14T15:20:00.5+01:00"),
            Some(1_702_563_600_500_000)
        );
        assert_eq!(iso8601_unix_us("not a time"), None);
    }
}
