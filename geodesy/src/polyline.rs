//! 2-D polylines in local metres: distance along a road ↔ x/y/heading, and
//! the projection of a point onto the road. One implementation for the
//! built-in corridor's lanes, SUMO's routes and (to come) the car's route.
//!
//! x points east, y north (a local east-north tangent plane, which
//! [`crate::Origin`] maps to WGS84). Headings are degrees clockwise from
//! north, the J2735 and SUMO convention.

/// A position on the plane with the direction of travel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// East, metres.
    pub x_m: f64,
    /// North, metres.
    pub y_m: f64,
    /// Direction of travel, degrees clockwise from north, in `[0, 360)`.
    pub heading_deg: f64,
}

/// Where a point lies relative to a polyline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// Distance along the polyline of the nearest point, metres.
    pub distance_m: f64,
    /// Distance from the point to the polyline, metres.
    pub offset_m: f64,
    /// The same distance signed: positive left of the direction of travel,
    /// negative right of it, metres.
    pub left_m: f64,
}

/// Why a list of points is not a usable polyline.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolylineError {
    /// Fewer than two distinct points.
    #[error("a polyline needs at least two distinct points")]
    TooFewPoints,
    /// A coordinate is NaN or infinite.
    #[error("point {index} is not finite")]
    NotFinite {
        /// Index of the offending point.
        index: usize,
    },
}

/// A piecewise-linear road centre line with its cumulative arc length.
#[derive(Debug, Clone, PartialEq)]
pub struct Polyline {
    points: Vec<[f64; 2]>,
    cumulative_m: Vec<f64>,
    /// Bounding box: (min east, min north, max east, max north).
    bounds_m: [f64; 4],
}

/// Consecutive points closer than this are merged: a zero-length segment has
/// no heading.
const MIN_SEGMENT_M: f64 = 1e-6;

impl Polyline {
    /// Builds a polyline; repeated points are dropped.
    pub fn new(points: &[[f64; 2]]) -> Result<Self, PolylineError> {
        let mut kept: Vec<[f64; 2]> = Vec::with_capacity(points.len());
        for (index, p) in points.iter().enumerate() {
            if !(p[0].is_finite() && p[1].is_finite()) {
                return Err(PolylineError::NotFinite { index });
            }
            match kept.last() {
                Some(q) if dist(*q, *p) < MIN_SEGMENT_M => {}
                _ => kept.push(*p),
            }
        }
        if kept.len() < 2 {
            return Err(PolylineError::TooFewPoints);
        }
        let mut cumulative_m = Vec::with_capacity(kept.len());
        let mut total = 0.0;
        cumulative_m.push(0.0);
        for w in kept.windows(2) {
            total += dist(w[0], w[1]);
            cumulative_m.push(total);
        }
        let bounds_m = kept.iter().fold(
            [
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ],
            |b, p| {
                [
                    b[0].min(p[0]),
                    b[1].min(p[1]),
                    b[2].max(p[0]),
                    b[3].max(p[1]),
                ]
            },
        );
        Ok(Polyline {
            points: kept,
            cumulative_m,
            bounds_m,
        })
    }

    /// Total length, metres.
    pub fn length_m(&self) -> f64 {
        *self.cumulative_m.last().unwrap_or(&0.0)
    }

    /// The points after dropping repeats.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }

    /// Index of the segment holding `distance_m` (clamped to the ends, so a
    /// distance beyond either end extends the end segment).
    fn segment_at(&self, distance_m: f64) -> usize {
        let n = self.points.len() - 1;
        let i = self.cumulative_m.partition_point(|&c| c <= distance_m);
        i.saturating_sub(1).min(n - 1)
    }

    /// The pose at `distance_m` along the line; beyond the ends the end
    /// segments are extended straight.
    pub fn pose_at(&self, distance_m: f64) -> Pose {
        let i = self.segment_at(distance_m);
        let a = self.points[i];
        let b = self.points[i + 1];
        let len = self.cumulative_m[i + 1] - self.cumulative_m[i];
        let f = (distance_m - self.cumulative_m[i]) / len;
        let dx = b[0] - a[0];
        let dy = b[1] - a[1];
        Pose {
            x_m: a[0] + f * dx,
            y_m: a[1] + f * dy,
            heading_deg: heading_deg(dx, dy),
        }
    }

    /// The nearest point of the line to `(x_m, y_m)`.
    pub fn project(&self, x_m: f64, y_m: f64) -> Projection {
        self.project_within(x_m, y_m, f64::NEG_INFINITY, f64::INFINITY)
    }

    /// The nearest point of the line to `(x_m, y_m)` among distances in
    /// `[from_m, to_m]`; used to stay on the right leg where a road passes
    /// near itself. Falls back to the whole line when the window is empty.
    pub fn project_within(&self, x_m: f64, y_m: f64, from_m: f64, to_m: f64) -> Projection {
        let mut best: Option<Projection> = None;
        for i in 0..self.points.len() - 1 {
            let (c0, c1) = (self.cumulative_m[i], self.cumulative_m[i + 1]);
            if c1 < from_m || c0 > to_m {
                continue;
            }
            let a = self.points[i];
            let b = self.points[i + 1];
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len2 = dx * dx + dy * dy;
            let f = (((x_m - a[0]) * dx + (y_m - a[1]) * dy) / len2).clamp(0.0, 1.0);
            let (px, py) = (a[0] + f * dx, a[1] + f * dy);
            let offset_m = ((x_m - px).powi(2) + (y_m - py).powi(2)).sqrt();
            let distance_m = (c0 + f * (c1 - c0)).clamp(from_m.max(0.0), to_m.min(c1));
            if best.is_none_or(|b| offset_m < b.offset_m) {
                // Left of travel: the cross product of direction and offset.
                let side = dx * (y_m - py) - dy * (x_m - px);
                best = Some(Projection {
                    distance_m,
                    offset_m,
                    left_m: if side < 0.0 { -offset_m } else { offset_m },
                });
            }
        }
        match best {
            Some(p) => p,
            None => self.project(x_m, y_m),
        }
    }
}

impl Polyline {
    /// The nearest point of the line to `(x_m, y_m)` if it is at most
    /// `max_offset_m` away, else None. Meant for many points of which most
    /// are far (every BSM heard): a point outside the line's bounding box
    /// grown by `max_offset_m`, and segments outside the point's reach, are
    /// rejected before any distance is computed. Agrees with
    /// [`Polyline::project`] wherever that is within `max_offset_m`.
    pub fn project_near(&self, x_m: f64, y_m: f64, max_offset_m: f64) -> Option<Projection> {
        if !(x_m.is_finite() && y_m.is_finite()) || max_offset_m.is_nan() {
            return None;
        }
        let [min_x, min_y, max_x, max_y] = self.bounds_m;
        let m = max_offset_m;
        if x_m < min_x - m || x_m > max_x + m || y_m < min_y - m || y_m > max_y + m {
            return None;
        }
        let mut best: Option<(usize, f64, f64)> = None; // (segment, f, squared offset)
        let mut limit2 = if m.is_finite() { m * m } else { f64::INFINITY };
        for (i, w) in self.points.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            let reach = limit2.sqrt();
            if x_m < a[0].min(b[0]) - reach
                || x_m > a[0].max(b[0]) + reach
                || y_m < a[1].min(b[1]) - reach
                || y_m > a[1].max(b[1]) + reach
            {
                continue;
            }
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let f = (((x_m - a[0]) * dx + (y_m - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
            let d2 = (x_m - a[0] - f * dx).powi(2) + (y_m - a[1] - f * dy).powi(2);
            if d2 <= limit2 && best.is_none_or(|(_, _, b2)| d2 < b2) {
                best = Some((i, f, d2));
                limit2 = d2;
            }
        }
        best.map(|(i, f, d2)| {
            let (a, b) = (self.points[i], self.points[i + 1]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let (px, py) = (a[0] + f * dx, a[1] + f * dy);
            let offset_m = d2.sqrt();
            let side = dx * (y_m - py) - dy * (x_m - px);
            Projection {
                distance_m: self.cumulative_m[i]
                    + f * (self.cumulative_m[i + 1] - self.cumulative_m[i]),
                offset_m,
                left_m: if side < 0.0 { -offset_m } else { offset_m },
            }
        })
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt()
}

/// Heading of the direction `(dx east, dy north)`, degrees clockwise from
/// north in `[0, 360)`.
pub fn heading_deg(dx: f64, dy: f64) -> f64 {
    let h = dx.atan2(dy).to_degrees();
    if h < 0.0 {
        h + 360.0
    } else if h >= 360.0 {
        h - 360.0
    } else {
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn l_shape() -> Polyline {
        // 100 m north, then 50 m east.
        Polyline::new(&[[0.0, 0.0], [0.0, 100.0], [50.0, 100.0]]).unwrap()
    }

    #[test]
    fn pose_follows_the_segments() {
        let p = l_shape();
        assert_eq!(p.length_m(), 150.0);
        let a = p.pose_at(40.0);
        assert_eq!((a.x_m, a.y_m, a.heading_deg), (0.0, 40.0, 0.0));
        let b = p.pose_at(120.0);
        assert!((b.x_m - 20.0).abs() < 1e-12 && (b.y_m - 100.0).abs() < 1e-12);
        assert!((b.heading_deg - 90.0).abs() < 1e-12);
        // Beyond the end: straight on.
        let c = p.pose_at(160.0);
        assert!((c.x_m - 60.0).abs() < 1e-12);
    }

    #[test]
    fn headings_are_clockwise_from_north() {
        assert_eq!(heading_deg(0.0, 1.0), 0.0);
        assert!((heading_deg(1.0, 0.0) - 90.0).abs() < 1e-12);
        assert!((heading_deg(0.0, -1.0) - 180.0).abs() < 1e-12);
        assert!((heading_deg(-1.0, 0.0) - 270.0).abs() < 1e-12);
    }

    #[test]
    fn projection_finds_distance_and_offset() {
        let p = l_shape();
        let q = p.project(3.0, 30.0);
        assert!((q.distance_m - 30.0).abs() < 1e-12);
        assert!((q.offset_m - 3.0).abs() < 1e-12);
        // Northward first leg: east is right.
        assert_eq!(q.left_m, -3.0);
        let q = p.project(25.0, 104.0);
        assert!((q.distance_m - 125.0).abs() < 1e-12);
        assert!((q.offset_m - 4.0).abs() < 1e-12);
        // Eastward second leg: north is left.
        assert!((q.left_m - 4.0).abs() < 1e-12);
    }

    #[test]
    fn bounded_projection_agrees_with_the_whole_line_within_its_bound() {
        let p = l_shape();
        let mut inside = 0;
        for ix in -20..=80 {
            for iy in -20..=130 {
                let (x, y) = (ix as f64, iy as f64);
                let all = p.project(x, y);
                match p.project_near(x, y, 6.0) {
                    Some(q) => {
                        inside += 1;
                        assert!(all.offset_m <= 6.0);
                        assert!((q.distance_m - all.distance_m).abs() < 1e-9, "{x} {y}");
                        assert!((q.left_m - all.left_m).abs() < 1e-9, "{x} {y}");
                    }
                    None => assert!(all.offset_m > 6.0, "{x} {y}: {all:?}"),
                }
            }
        }
        assert!(inside > 500, "{inside}");
        assert_eq!(p.project_near(f64::NAN, 0.0, 6.0), None);
    }

    #[test]
    fn bad_points_are_rejected() {
        assert_eq!(
            Polyline::new(&[[0.0, 0.0], [0.0, 0.0]]),
            Err(PolylineError::TooFewPoints)
        );
        assert_eq!(
            Polyline::new(&[[0.0, 0.0], [f64::NAN, 1.0]]),
            Err(PolylineError::NotFinite { index: 1 })
        );
    }
}
