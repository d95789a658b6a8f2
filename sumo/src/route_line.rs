//! A route as a polyline ([`geodesy::Polyline`]): route distance ↔ x/y,
//! with the road's lateral room. Pure geometry, used to place the real car
//! given by route distance or x/y and to find where a vehicle first seen
//! mid-route is along it.

use geodesy::Polyline;

/// A route's centre line and the room either side of it.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteLine {
    line: Polyline,
    /// Lateral room of the road, by route distance (ascending starts).
    spans: Vec<LaneSpan>,
}

/// How far left and right of the line a point still lies inside one of the
/// road's lanes, from `start_m` along the route on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneSpan {
    /// Route distance where this span begins, metres.
    pub start_m: f64,
    /// Room to the right of the line, metres (≤ 0).
    pub right_m: f64,
    /// Room to the left of the line, metres (≥ 0).
    pub left_m: f64,
}

/// Lateral room where no span is known: inside any lane at least 2 m wide.
pub const DEFAULT_HALF_ROOM_M: f64 = 1.0;

/// A point on the route.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoutePoint {
    /// East, metres.
    pub x_m: f64,
    /// North, metres.
    pub y_m: f64,
    /// Direction of travel, degrees clockwise from north.
    pub heading_deg: f64,
}

impl RouteLine {
    /// A line through `points` (consecutive duplicates dropped); `None` with
    /// fewer than two distinct points.
    pub fn new(points: Vec<(f64, f64)>) -> Option<RouteLine> {
        // SUMO's shapes may carry an invalid point; it is skipped, not fatal.
        let pts: Vec<[f64; 2]> = points
            .into_iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .map(|(x, y)| [x, y])
            .collect();
        Polyline::new(&pts).ok().map(|line| RouteLine {
            line,
            spans: Vec::new(),
        })
    }

    /// A line through consecutive sections (a route's lanes, edge by edge),
    /// and the route distances where each section begins and ends (the
    /// line joins one section's end to the next one's start straight).
    pub fn from_sections(sections: &[Vec<(f64, f64)>]) -> Option<(RouteLine, Vec<(f64, f64)>)> {
        let mut bounds = Vec::with_capacity(sections.len());
        let mut points = Vec::new();
        let mut run_m = 0.0;
        let mut prev: Option<(f64, f64)> = None;
        for section in sections {
            let mut start_m = None;
            for &p in section
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
            {
                if let Some(q) = prev {
                    run_m += hypot(q, p);
                }
                start_m.get_or_insert(run_m);
                prev = Some(p);
                points.push(p);
            }
            // An empty section starts and ends where the line stands.
            bounds.push((start_m.unwrap_or(run_m), run_m));
        }
        RouteLine::new(points).map(|l| (l, bounds))
    }

    /// The same line with the road's lateral room along it (spans sorted by
    /// their start here).
    pub fn with_spans(mut self, mut spans: Vec<LaneSpan>) -> RouteLine {
        spans.retain(|s| s.start_m.is_finite() && s.right_m <= 0.0 && s.left_m >= 0.0);
        spans.sort_by(|a, b| a.start_m.total_cmp(&b.start_m));
        self.spans = spans;
        self
    }

    /// `left_m` (signed, left positive) limited to the road's lateral room
    /// at `distance_m`: a point kept inside a lane.
    pub fn clamp_lateral(&self, distance_m: f64, left_m: f64) -> f64 {
        let span = match self.spans.partition_point(|s| s.start_m <= distance_m) {
            0 => self.spans.first(),
            n => self.spans.get(n - 1),
        };
        let (right, left) = span.map_or((-DEFAULT_HALF_ROOM_M, DEFAULT_HALF_ROOM_M), |s| {
            (s.right_m, s.left_m)
        });
        left_m.clamp(right, left)
    }

    /// Total length, metres.
    pub fn length_m(&self) -> f64 {
        self.line.length_m()
    }

    /// The point `distance_m` along the line, clamped to its ends.
    pub fn point_at(&self, distance_m: f64) -> RoutePoint {
        let p = self.line.pose_at(distance_m.clamp(0.0, self.length_m()));
        RoutePoint {
            x_m: p.x_m,
            y_m: p.y_m,
            heading_deg: p.heading_deg,
        }
    }

    /// The distance along the line of the point nearest to `(x_m, y_m)`,
    /// and how far from the line that point is, metres.
    pub fn project(&self, x_m: f64, y_m: f64) -> (f64, f64) {
        let p = self.line.project(x_m, y_m);
        (p.distance_m, p.offset_m)
    }

    /// The distance along the line of the point nearest to `(x_m, y_m)`,
    /// and the signed distance from the line there, left of the direction
    /// of travel positive, metres.
    pub fn locate(&self, x_m: f64, y_m: f64) -> (f64, f64) {
        let p = self.line.project(x_m, y_m);
        (p.distance_m, p.left_m)
    }

    /// The distance along the line of `(x_m, y_m)`, continuing the line
    /// straight past its ends: negative before its start, above its length
    /// past its end.
    pub fn along_extended(&self, x_m: f64, y_m: f64) -> f64 {
        let (along, _) = self.locate(x_m, y_m);
        let points = self.line.points();
        let n = points.len();
        let pt = |i: usize| (points[i][0], points[i][1]);
        let ahead = |a: (f64, f64), b: (f64, f64), from: (f64, f64)| {
            let len = hypot(a, b);
            ((x_m - from.0) * (b.0 - a.0) + (y_m - from.1) * (b.1 - a.1)) / len
        };
        if along >= self.length_m() - 1e-9 {
            let (a, b) = (pt(n - 2), pt(n - 1));
            self.length_m() + ahead(a, b, b).max(0.0)
        } else if along <= 1e-9 {
            let (a, b) = (pt(0), pt(1));
            ahead(a, b, a).min(0.0)
        } else {
            along
        }
    }

    /// The point `distance_m` along the line (clamped to its ends), moved
    /// `left_m` to the left of the direction of travel (right if negative).
    pub fn offset_point(&self, distance_m: f64, left_m: f64) -> RoutePoint {
        let p = self.point_at(distance_m);
        let h = p.heading_deg.to_radians();
        // Heading is clockwise from north: travel is (sin h, cos h), its
        // left (-cos h, sin h).
        RoutePoint {
            x_m: p.x_m - left_m * h.cos(),
            y_m: p.y_m + left_m * h.sin(),
            heading_deg: p.heading_deg,
        }
    }
}

fn hypot(a: (f64, f64), b: (f64, f64)) -> f64 {
    (b.0 - a.0).hypot(b.1 - a.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ell() -> RouteLine {
        RouteLine::new(vec![(0.0, 0.0), (0.0, 100.0), (0.0, 100.0), (50.0, 100.0)]).unwrap()
    }

    #[test]
    fn points_along_and_headings() {
        let l = ell();
        assert_eq!(l.length_m(), 150.0);
        let p = l.point_at(40.0);
        assert_eq!((p.x_m, p.y_m, p.heading_deg), (0.0, 40.0, 0.0));
        let p = l.point_at(125.0);
        assert_eq!((p.x_m, p.y_m, p.heading_deg), (25.0, 100.0, 90.0));
        assert_eq!(l.point_at(-5.0).y_m, 0.0);
        assert_eq!(l.point_at(1e9).x_m, 50.0);
    }

    #[test]
    fn projection_inverts_point_at() {
        let l = ell();
        for d in [0.0, 12.5, 99.0, 101.0, 150.0] {
            let p = l.point_at(d);
            let (back, off) = l.project(p.x_m, p.y_m);
            assert!((back - d).abs() < 1e-9 && off < 1e-9, "{d} {back} {off}");
        }
        let (d, off) = l.project(3.0, 50.0);
        assert_eq!((d, off), (50.0, 3.0));
    }

    #[test]
    fn locate_is_signed_and_offset_point_inverts_it() {
        let l = ell();
        // Northward first leg: west is left.
        assert_eq!(l.locate(-3.0, 50.0), (50.0, 3.0));
        assert_eq!(l.locate(2.0, 50.0), (50.0, -2.0));
        // Eastward second leg: north is left.
        let (d, left) = l.locate(125.0 - 100.0, 104.0);
        assert!((d - 125.0).abs() < 1e-9 && (left - 4.0).abs() < 1e-9);
        for (d, left) in [(30.0, 1.5), (70.0, -2.5), (130.0, 0.75), (140.0, -1.0)] {
            let p = l.offset_point(d, left);
            let (d2, left2) = l.locate(p.x_m, p.y_m);
            assert!(
                (d2 - d).abs() < 1e-9 && (left2 - left).abs() < 1e-9,
                "{d} {left} -> {d2} {left2}"
            );
        }
    }

    #[test]
    fn along_extended_runs_on_past_the_ends() {
        let l = ell();
        assert_eq!(l.along_extended(60.0, 101.0), 160.0);
        assert_eq!(l.along_extended(1.0, -7.0), -7.0);
        assert_eq!(l.along_extended(0.5, 30.0), 30.0);
    }

    #[test]
    fn sections_give_their_starts_and_spans_bound_the_offset() {
        let (l, bounds) = RouteLine::from_sections(&[
            vec![(0.0, 0.0), (0.0, 100.0)],
            vec![(0.0, 104.0), (50.0, 104.0)],
        ])
        .unwrap();
        assert_eq!(bounds, vec![(0.0, 100.0), (104.0, 154.0)]);
        assert_eq!(l.length_m(), 154.0);
        // No spans: a metre either side.
        assert_eq!(l.clamp_lateral(10.0, 3.0), DEFAULT_HALF_ROOM_M);
        assert_eq!(l.clamp_lateral(10.0, -3.0), -DEFAULT_HALF_ROOM_M);
        let l = l.with_spans(vec![
            LaneSpan {
                start_m: 104.0,
                right_m: -1.5,
                left_m: 4.7,
            },
            LaneSpan {
                start_m: 0.0,
                right_m: -1.5,
                left_m: 1.5,
            },
        ]);
        assert_eq!(l.clamp_lateral(50.0, 3.0), 1.5);
        assert_eq!(l.clamp_lateral(50.0, -0.5), -0.5);
        assert_eq!(l.clamp_lateral(120.0, 3.0), 3.0);
        assert_eq!(l.clamp_lateral(120.0, 9.0), 4.7);
        assert_eq!(l.clamp_lateral(-5.0, -9.0), -1.5);
    }

    #[test]
    fn degenerate_lines_are_refused() {
        assert!(RouteLine::new(vec![(1.0, 1.0), (1.0, 1.0)]).is_none());
        assert!(RouteLine::new(vec![(f64::NAN, 0.0), (1.0, 1.0)]).is_none());
    }
}
