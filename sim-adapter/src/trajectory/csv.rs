//! Trajectory CSV: a header line naming the columns, then one sample per
//! line.
//!
//! Required columns (case-insensitive, units in SI): `time` (s), `id`
//! (vehicle number), `x`, `y` (metres), `speed` (m/s), `heading` (degrees
//! clockwise from north). Optional: `accel` (m/s², default 0), `length`,
//! `width` (metres, default 4.3 × 1.8), `route`. The `_s`, `_m`, `_mps`,
//! `_deg`, `_mps2` suffixed names are accepted too. Lines starting with `#`
//! and blank lines are skipped. Fields are plain: no quoting.

use super::fields::{Header, Row};
use super::{Sample, Trajectories, TrajectoryError, RECORDED_ROUTE};

/// Vehicle size used when the file records none, metres.
pub(super) const DEFAULT_LENGTH_M: f64 = 4.3;
/// Vehicle width used when the file records none, metres.
pub(super) const DEFAULT_WIDTH_M: f64 = 1.8;

/// Parses trajectory CSV text.
pub fn parse_csv(text: &str) -> Result<Trajectories, TrajectoryError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (header_line, header_text) = lines.next().ok_or(TrajectoryError::MissingHeader {
        expected: "time,id,x,y,speed,heading",
    })?;
    let h = Header::parse(header_text, ',', header_line);
    let time = h.require("time", &["TIME", "TIME_S", "T"])?;
    let id = h.require("id", &["ID", "VEHICLE_ID", "VEHICLE"])?;
    let x = h.require("x", &["X", "X_M"])?;
    let y = h.require("y", &["Y", "Y_M"])?;
    let speed = h.require("speed", &["SPEED", "SPEED_MPS"])?;
    let heading = h.require("heading", &["HEADING", "HEADING_DEG"])?;
    let accel = h.find(&["ACCEL", "ACCEL_MPS2", "ACCELERATION"]);
    let length = h.find(&["LENGTH", "LENGTH_M"]);
    let width = h.find(&["WIDTH", "WIDTH_M"]);
    let route = h.find(&["ROUTE"]);
    let mut rows = Vec::new();
    for (line, l) in lines {
        let r = Row::parse(l, ',', line, &h)?;
        let sample = Sample {
            time_s: r.f64(time, &h)?,
            x_m: r.f64(x, &h)?,
            y_m: r.f64(y, &h)?,
            speed_mps: r.f64(speed, &h)?,
            heading_deg: r.f64(heading, &h)?.rem_euclid(360.0),
            accel_mps2: r.f64_or(accel, &h, 0.0)?,
            length_m: r.f64_or(length, &h, DEFAULT_LENGTH_M)?,
            width_m: r.f64_or(width, &h, DEFAULT_WIDTH_M)?,
        };
        let route_name = route
            .map(|i| r.text(i))
            .filter(|t| !t.is_empty())
            .unwrap_or(RECORDED_ROUTE)
            .to_string();
        rows.push((r.line(), r.id(id, &h)?, route_name, sample));
    }
    Trajectories::from_rows(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_with_optional_columns_and_comments() {
        let t = parse_csv(
            "# recorded run\nTime_s,ID,x_m,y_m,speed_mps,heading_deg,route\n\
             0.0,1,0,0,10,45,main\n0.1,1,0.7,0.7,10,45,main\n0.0,2,5,5,8,-90,\n",
        )
        .unwrap();
        let tracks = t.tracks();
        assert_eq!(tracks.len(), 2);
        assert_eq!(tracks[&1].route, "main");
        assert_eq!(tracks[&2].route, RECORDED_ROUTE);
        assert_eq!(tracks[&2].samples[0].heading_deg, 270.0);
        assert_eq!(tracks[&1].samples[1].length_m, DEFAULT_LENGTH_M);
    }

    #[test]
    fn malformed_input_is_a_typed_error_with_its_line() {
        let head = "time,id,x,y,speed,heading\n";
        type Check = fn(&TrajectoryError) -> bool;
        let cases: [(&str, Check); 6] = [
            ("", |e| matches!(e, TrajectoryError::MissingHeader { .. })),
            ("time,id,x,y,speed\n0,1,0,0,0\n", |e| {
                matches!(
                    e,
                    TrajectoryError::MissingColumn {
                        column: "heading",
                        line: 1
                    }
                )
            }),
            ("\n0,1,0,0,0\n", |e| {
                matches!(
                    e,
                    TrajectoryError::FieldCount {
                        line: 3,
                        expected: 6,
                        found: 5
                    }
                )
            }),
            (
                "0,1,0,zero,0,0\n",
                |e| matches!(e, TrajectoryError::BadValue { line: 2, column, .. } if column == "Y"),
            ),
            ("0,-1,0,0,0,0\n", |e| {
                matches!(e, TrajectoryError::BadValue { line: 2, .. })
            }),
            ("0,1,0,0,0,0\n0,1,1,1,0,0\n", |e| {
                matches!(e, TrajectoryError::DuplicateTime { line: 3, id: 1, .. })
            }),
        ];
        for (i, (body, ok)) in cases.iter().enumerate() {
            let text = if i < 2 {
                body.to_string()
            } else {
                format!("{head}{body}")
            };
            let e = parse_csv(&text).expect_err(body);
            assert!(ok(&e), "case {i}: {e}");
        }
        assert!(matches!(parse_csv(head), Err(TrajectoryError::Empty)));
        assert!(parse_csv(&format!("{head}0,1,0,0,NaN,0\n")).is_err());
    }
}
