//! What the receiver last said, field by field. One epoch of a receiver is
//! several sentences, each with some of the fields: a u-blox sends RMC, VTG
//! and then GGA, and GGA has no course or speed. Taking the course from the
//! last fix alone loses it every epoch; this keeps each field from whichever
//! sentence last carried it, and lets course and speed age out, so a
//! receiver that stops reporting them does not leave an old value standing.

use super::GpsFix;

/// The newest position, speed and course, each stamped with when it came.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsLatest {
    max_age_ms: i64,
    position_deg: Option<(f64, f64)>,
    speed: Option<(f64, i64)>,
    course: Option<(f64, i64)>,
}

impl Default for GpsLatest {
    fn default() -> Self {
        GpsLatest::new(GpsLatest::DEFAULT_MAX_AGE_MS)
    }
}

impl GpsLatest {
    /// Course and speed older than this are gone: two epochs of a 1 Hz
    /// receiver.
    pub const DEFAULT_MAX_AGE_MS: i64 = 2_000;

    /// Nothing known; course and speed kept for `max_age_ms`.
    pub fn new(max_age_ms: i64) -> GpsLatest {
        GpsLatest {
            max_age_ms,
            position_deg: None,
            speed: None,
            course: None,
        }
    }

    /// Takes in the fields `fix` carries, received at `now_ms`.
    pub fn on_fix(&mut self, fix: &GpsFix, now_ms: i64) {
        if let Some(p) = fix
            .latitude_deg
            .zip(fix.longitude_deg)
            .filter(|(lat, lon)| lat.is_finite() && lon.is_finite())
        {
            self.position_deg = Some(p);
        }
        if let Some(v) = fix.speed_mps.filter(|v| v.is_finite() && *v >= 0.0) {
            self.speed = Some((v, now_ms));
        }
        if let Some(c) = fix.course_deg.filter(|c| c.is_finite()) {
            self.course = Some((c.rem_euclid(360.0), now_ms));
        }
    }

    fn fresh(&self, field: Option<(f64, i64)>, now_ms: i64) -> Option<f64> {
        field
            .filter(|(_, at)| now_ms - at <= self.max_age_ms)
            .map(|(x, _)| x)
    }

    /// The last position reported (a BSM must carry one; the last known is
    /// the best there is).
    pub fn position_deg(&self) -> Option<(f64, f64)> {
        self.position_deg
    }

    /// Speed over ground, if reported within the max age.
    pub fn speed_mps(&self, now_ms: i64) -> Option<f64> {
        self.fresh(self.speed, now_ms)
    }

    /// Course over ground, degrees clockwise from north, if reported within
    /// the max age.
    pub fn course_deg(&self, now_ms: i64) -> Option<f64> {
        self.fresh(self.course, now_ms)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gps::nmea_in::NmeaDecoder;

    #[test]
    fn a_ublox_epoch_ending_with_gga_keeps_its_course_then_ages_it_out() {
        // u-blox default order: RMC, VTG, GGA.
        let epoch = concat!(
            "$GPRMC,150000.00,A,4217.97000,N,08341.89800,W,23.326,87.5,141223,,,A*4A\r\n",
            "$GPVTG,87.5,T,,M,23.326,N,43.200,K,A*34\r\n",
            "$GPGGA,150000.00,4217.97000,N,08341.89800,W,1,08,0.9,270.0,M,-34.0,M,,*5D\r\n",
        );
        let mut decoder = NmeaDecoder::new();
        let fixes = decoder.push(epoch.as_bytes());
        assert_eq!(fixes.len(), 3, "{:?}", decoder.counters());
        assert_eq!(fixes[2].course_deg, None, "GGA has no course");
        let mut latest = GpsLatest::default();
        for f in &fixes {
            latest.on_fix(f, 1_000);
        }
        assert!((latest.course_deg(1_000).unwrap() - 87.5).abs() < 1e-6);
        assert!((latest.speed_mps(1_000).unwrap() - 12.0).abs() < 0.01);
        assert!(latest.position_deg().is_some());
        assert!(latest.course_deg(3_000).is_some());
        assert_eq!(latest.course_deg(3_001), None);
        assert_eq!(latest.speed_mps(3_001), None);
    }
}
