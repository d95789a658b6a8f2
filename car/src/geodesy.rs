//! Local east-north metres ↔ WGS84 through a configured origin, by the
//! shared `geodesy` crate's tangent plane: the same projection the bridge
//! uses, so the car's own BSM and the virtual traffic's agree to the
//! millimetre.

use geodesy::{LocalOrigin, Wgs84};
use serde::Deserialize;

/// The WGS84 point that local `(0, 0)` stands for.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub struct GeoOrigin {
    /// Latitude, degrees north.
    pub latitude_deg: f64,
    /// Longitude, degrees east.
    pub longitude_deg: f64,
}

impl GeoOrigin {
    fn plane(&self) -> LocalOrigin {
        LocalOrigin::new(
            Wgs84 {
                latitude_deg: self.latitude_deg,
                longitude_deg: self.longitude_deg,
            },
            0.0,
        )
    }

    /// Local `(east_m, north_m)` of a WGS84 point.
    pub fn to_local(&self, latitude_deg: f64, longitude_deg: f64) -> (f64, f64) {
        self.plane().to_local(Wgs84 {
            latitude_deg,
            longitude_deg,
        })
    }

    /// WGS84 `(latitude_deg, longitude_deg)` of a local point.
    pub fn to_wgs84(&self, east_m: f64, north_m: f64) -> (f64, f64) {
        let p = self.plane().to_wgs84(east_m, north_m);
        (p.latitude_deg, p.longitude_deg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_exact_to_the_millimetre() {
        let o = GeoOrigin {
            latitude_deg: 42.2995,
            longitude_deg: -83.6983,
        };
        let (lat, lon) = o.to_wgs84(900.0, -400.0);
        let (e, n) = o.to_local(lat, lon);
        assert!(
            (e - 900.0).abs() < 1e-3 && (n + 400.0).abs() < 1e-3,
            "{e} {n}"
        );
        // 0.01 degree of latitude at 42.3 N is 1110.79 m of meridian arc
        // (WGS84); the tangent plane is within a millimetre of it here.
        let (_, n) = o.to_local(42.3095, -83.6983);
        assert!((n - 1110.79).abs() < 0.01, "{n}");
    }
}
