//! One GPS observation, whatever sentence or protocol it came from.

/// What a GPS sentence (or gpsd report) said. Fields a sentence lacks are
/// `None`: GGA has no speed, VTG no position.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GpsFix {
    /// UTC time of the fix, ms since the Unix epoch, when the date is known.
    pub unix_ms: Option<i64>,
    /// UTC time of day of the fix, ms since midnight (NMEA always has it).
    pub time_of_day_ms: Option<u32>,
    /// WGS84 latitude, degrees.
    pub latitude_deg: Option<f64>,
    /// WGS84 longitude, degrees.
    pub longitude_deg: Option<f64>,
    /// Speed over ground, m/s.
    pub speed_mps: Option<f64>,
    /// Course over ground, degrees clockwise from true north.
    pub course_deg: Option<f64>,
}

impl GpsFix {
    /// True when the fix carries a position or a speed the head unit can use.
    pub fn is_useful(&self) -> bool {
        self.latitude_deg.is_some() && self.longitude_deg.is_some() || self.speed_mps.is_some()
    }
}

/// Metres per second in one knot.
pub const MPS_PER_KNOT: f64 = 1852.0 / 3600.0;
