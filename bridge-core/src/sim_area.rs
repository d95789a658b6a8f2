//! Where a car may be: the simulated area (the network's bounding box in
//! local metres) plus a margin. A BSM placing a car far outside it (a bad
//! GPS fix, latitude ±90°, another test site's traffic) is not taken in.

/// An axis-aligned box in local east-north metres that always holds the
/// origin, grown by every point given to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimArea {
    min_x_m: f64,
    max_x_m: f64,
    min_y_m: f64,
    max_y_m: f64,
}

impl Default for SimArea {
    /// Just the origin.
    fn default() -> SimArea {
        SimArea {
            min_x_m: 0.0,
            max_x_m: 0.0,
            min_y_m: 0.0,
            max_y_m: 0.0,
        }
    }
}

impl SimArea {
    /// The box around the origin and `points` (x east, y north, metres);
    /// points that are not finite are left out.
    pub fn around(points: impl IntoIterator<Item = (f64, f64)>) -> SimArea {
        let mut area = SimArea::default();
        for (x_m, y_m) in points {
            area.include(x_m, y_m);
        }
        area
    }

    /// Grows the box to hold (`x_m`, `y_m`), if finite.
    pub fn include(&mut self, x_m: f64, y_m: f64) {
        if x_m.is_finite() && y_m.is_finite() {
            self.min_x_m = self.min_x_m.min(x_m);
            self.max_x_m = self.max_x_m.max(x_m);
            self.min_y_m = self.min_y_m.min(y_m);
            self.max_y_m = self.max_y_m.max(y_m);
        }
    }

    /// Whether (`x_m`, `y_m`) lies within `margin_m` of the box (false for
    /// a point that is not finite).
    pub fn contains(&self, x_m: f64, y_m: f64, margin_m: f64) -> bool {
        x_m >= self.min_x_m - margin_m
            && x_m <= self.max_x_m + margin_m
            && y_m >= self.min_y_m - margin_m
            && y_m <= self.max_y_m + margin_m
    }

    /// West, south, east and north edges, metres.
    pub fn bounds_m(&self) -> [f64; 4] {
        [self.min_x_m, self.min_y_m, self.max_x_m, self.max_y_m]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_the_origin_and_its_points_plus_the_margin() {
        let a = SimArea::around([(900.0, 0.0), (700.0, 400.0), (f64::NAN, 1e9)]);
        assert_eq!(a.bounds_m(), [0.0, 0.0, 900.0, 400.0]);
        assert!(a.contains(-199.0, 599.0, 200.0));
        assert!(!a.contains(1101.0, 0.0, 200.0));
        assert!(!a.contains(f64::NAN, 0.0, 200.0));
        assert!(!a.contains(0.0, f64::INFINITY, 200.0));
    }
}
