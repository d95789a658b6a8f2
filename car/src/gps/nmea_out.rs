//! Writing NMEA 0183 sentences (GGA, RMC, VTG): what the car model's GPS
//! receiver emits on the bench, checksummed as a real receiver's.

use super::MPS_PER_KNOT;

/// The checksum of a sentence body (between `$` and `*`): XOR of its bytes.
pub fn checksum(body: &str) -> u8 {
    body.bytes().fold(0, |acc, b| acc ^ b)
}

/// `$body*CS\r\n`.
pub fn sentence(body: &str) -> String {
    format!("${body}*{:02X}\r\n", checksum(body))
}

/// Degrees as NMEA `ddmm.mmmmm` (or `dddmm.mmmmm`) and hemisphere letter.
fn angle(value_deg: f64, degree_digits: usize, positive: char, negative: char) -> (String, char) {
    let hemisphere = if value_deg < 0.0 { negative } else { positive };
    let a = value_deg.abs();
    let mut degrees = a.trunc();
    let mut minutes = (a - degrees) * 60.0;
    // Rounding 59.999996 to five decimals would print "60.00000".
    if (minutes * 1e5).round() >= 60.0 * 1e5 {
        degrees += 1.0;
        minutes = 0.0;
    }
    (
        format!(
            "{:0dw$}{:08.5}",
            degrees as u32,
            minutes,
            dw = degree_digits
        ),
        hemisphere,
    )
}

/// `hhmmss.ss` of a UTC time of day.
fn clock(unix_ms: i64) -> String {
    let ms = unix_ms.rem_euclid(86_400_000);
    let (h, m, s, cs) = (
        ms / 3_600_000,
        ms / 60_000 % 60,
        ms / 1000 % 60,
        ms % 1000 / 10,
    );
    format!("{h:02}{m:02}{s:02}.{cs:02}")
}

/// `ddmmyy` of a UTC date.
fn date(unix_ms: i64) -> String {
    let days = unix_ms.div_euclid(86_400_000);
    // Civil-from-days (H. Hinnant), valid for the whole i64 range we use.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{d:02}{m:02}{:02}", y.rem_euclid(100))
}

/// What one receiver epoch reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Epoch {
    /// UTC time, ms since the Unix epoch.
    pub unix_ms: i64,
    /// Latitude, degrees.
    pub latitude_deg: f64,
    /// Longitude, degrees.
    pub longitude_deg: f64,
    /// Speed over ground, m/s.
    pub speed_mps: f64,
    /// Course over ground, degrees.
    pub course_deg: f64,
}

/// The GGA, RMC and VTG sentences of one epoch, in that order.
pub fn epoch_sentences(e: &Epoch) -> [String; 3] {
    let (lat, ns) = angle(e.latitude_deg, 2, 'N', 'S');
    let (lon, ew) = angle(e.longitude_deg, 3, 'E', 'W');
    let t = clock(e.unix_ms);
    let knots = e.speed_mps.max(0.0) / MPS_PER_KNOT;
    let kmh = e.speed_mps.max(0.0) * 3.6;
    let course = e.course_deg.rem_euclid(360.0);
    [
        sentence(&format!(
            "GPGGA,{t},{lat},{ns},{lon},{ew},1,08,0.9,270.0,M,-34.0,M,,"
        )),
        sentence(&format!(
            "GPRMC,{t},A,{lat},{ns},{lon},{ew},{knots:.3},{course:.1},{},,,A",
            date(e.unix_ms)
        )),
        sentence(&format!("GPVTG,{course:.1},T,,M,{knots:.3},N,{kmh:.3},K,A")),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checksum_matches_a_real_receiver() {
        // The classic GGA example sentence with its published checksum 47.
        let body = "GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,";
        assert_eq!(checksum(body), 0x47);
    }

    #[test]
    fn fields_format() {
        assert_eq!(clock(1_702_566_000_123), "150000.12");
        assert_eq!(date(1_702_566_000_123), "141223");
        assert_eq!(date(951_782_400_000), "290200"); // 2000-02-29
        assert_eq!(angle(-83.5, 3, 'E', 'W'), ("08330.00000".into(), 'W'));
        assert_eq!(angle(42.999_999_999, 2, 'N', 'S').0, "4300.00000");
    }
}
