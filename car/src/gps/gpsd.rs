//! gpsd's JSON protocol, client side: the `?WATCH` command that asks for
//! reports, and the TPV ("time-position-velocity") report read into a
//! [`GpsFix`]. Other report classes (VERSION, DEVICES, SKY, ...) are skipped.

use super::GpsFix;
use serde::Deserialize;

/// Asks gpsd to stream JSON reports on this connection.
pub const WATCH_COMMAND: &str = "?WATCH={\"enable\":true,\"json\":true};\n";

/// Why a gpsd line gave no fix.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GpsdError {
    /// The line is not JSON of the shape gpsd sends.
    #[error("not a gpsd JSON report: {0}")]
    Malformed(String),
    /// A report of another class, or a TPV without a 2D/3D fix.
    #[error("no fix in this report")]
    NoFix,
}

#[derive(Deserialize)]
struct Report {
    class: String,
    #[serde(default)]
    mode: u8,
    #[serde(default)]
    time: Option<String>,
    #[serde(default)]
    lat: Option<f64>,
    #[serde(default)]
    lon: Option<f64>,
    #[serde(default)]
    speed: Option<f64>,
    #[serde(default)]
    track: Option<f64>,
}

/// Reads one line gpsd sent.
pub fn parse_line(line: &str) -> Result<GpsFix, GpsdError> {
    let report: Report =
        serde_json::from_str(line.trim()).map_err(|e| GpsdError::Malformed(e.to_string()))?;
    // mode: 0 unknown, 1 no fix, 2 2D, 3 3D.
    if report.class != "TPV" || report.mode < 2 {
        return Err(GpsdError::NoFix);
    }
    let unix_ms = report
        .time
        .as_deref()
        .and_then(|t| chrono::DateTime::parse_from_rfc3339(t).ok())
        .map(|t| t.timestamp_millis());
    Ok(GpsFix {
        unix_ms,
        time_of_day_ms: unix_ms.map(|ms| ms.rem_euclid(86_400_000) as u32),
        latitude_deg: report.lat.filter(|x| x.is_finite()),
        longitude_deg: report.lon.filter(|x| x.is_finite()),
        speed_mps: report.speed.filter(|x| x.is_finite() && *x >= 0.0),
        course_deg: report.track.filter(|x| x.is_finite()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tpv_reports_become_fixes() {
        let line = r#"{"class":"TPV","device":"/dev/pts/1","mode":3,"time":"2023-12-14T15:00:00.500Z","ept":0.005,"lat":42.2995,"lon":-83.6983,"alt":270.0,"track":90.0,"speed":12.5}"#;
        let f = parse_line(line).unwrap();
        assert_eq!(f.unix_ms, Some(1_702_566_000_500));
        assert_eq!(f.latitude_deg, Some(42.2995));
        assert_eq!(f.speed_mps, Some(12.5));
        assert_eq!(f.course_deg, Some(90.0));
    }

    #[test]
    fn other_reports_and_garbage_are_refused() {
        assert_eq!(
            parse_line(r#"{"class":"VERSION","release":"3.22"}"#),
            Err(GpsdError::NoFix)
        );
        assert_eq!(
            parse_line(r#"{"class":"TPV","mode":1}"#),
            Err(GpsdError::NoFix)
        );
        assert!(matches!(parse_line("{nope"), Err(GpsdError::Malformed(_))));
    }
}
