//! Linear interpolation between recorded samples.

use super::Sample;

/// The state at `time_s`: a sample itself at its own time, linear between
/// neighbours (heading along the shorter way round), `None` outside the
/// recording.
pub(super) fn sample_at(samples: &[Sample], time_s: f64) -> Option<Sample> {
    let first = samples.first()?;
    let last = samples.last()?;
    if !(time_s >= first.time_s && time_s <= last.time_s) {
        return None;
    }
    // The bracket starts at the last sample at or before time_s, so a
    // sample time hits f = 0 and is returned unchanged.
    let i = samples.partition_point(|s| s.time_s <= time_s) - 1;
    let a = &samples[i];
    let Some(b) = samples.get(i + 1) else {
        return Some(a.clone());
    };
    let f = (time_s - a.time_s) / (b.time_s - a.time_s);
    if f == 0.0 {
        return Some(a.clone());
    }
    let lerp = |p: f64, q: f64| p + f * (q - p);
    let turn = (b.heading_deg - a.heading_deg + 180.0).rem_euclid(360.0) - 180.0;
    Some(Sample {
        time_s,
        x_m: lerp(a.x_m, b.x_m),
        y_m: lerp(a.y_m, b.y_m),
        speed_mps: lerp(a.speed_mps, b.speed_mps),
        heading_deg: (a.heading_deg + f * turn).rem_euclid(360.0),
        accel_mps2: lerp(a.accel_mps2, b.accel_mps2),
        length_m: lerp(a.length_m, b.length_m),
        width_m: lerp(a.width_m, b.width_m),
    })
}

/// Fills headings that were not recorded from the direction of motion
/// towards the next sample (the previous one's for the last, or while
/// standing).
pub(super) fn headings_from_motion(samples: &mut [Sample]) {
    let n = samples.len();
    let mut last_deg = 0.0;
    let dirs: Vec<Option<f64>> = (0..n)
        .map(|i| {
            let (a, b) = if i + 1 < n {
                (&samples[i], &samples[i + 1])
            } else if i > 0 {
                (&samples[i - 1], &samples[i])
            } else {
                return None;
            };
            let (dx, dy) = (b.x_m - a.x_m, b.y_m - a.y_m);
            (dx.hypot(dy) > 1e-6).then(|| dx.atan2(dy).to_degrees().rem_euclid(360.0))
        })
        .collect();
    for (s, d) in samples.iter_mut().zip(dirs) {
        if let Some(d) = d {
            last_deg = d;
        }
        s.heading_deg = last_deg;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(t: f64, x: f64, h: f64) -> Sample {
        Sample {
            time_s: t,
            x_m: x,
            y_m: -x,
            speed_mps: x / 10.0,
            heading_deg: h,
            accel_mps2: 0.0,
            length_m: 4.3,
            width_m: 1.8,
        }
    }

    #[test]
    fn exact_at_samples_and_linear_between() {
        let v = vec![s(0.1, 1.0, 10.0), s(0.3, 2.7, 20.0), s(0.7, 9.1, 30.0)];
        for smp in &v {
            assert_eq!(sample_at(&v, smp.time_s).as_ref(), Some(smp));
        }
        let m = sample_at(&v, 0.5).unwrap();
        assert!((m.x_m - 5.9).abs() < 1e-12 && (m.heading_deg - 25.0).abs() < 1e-12);
        assert!(sample_at(&v, 0.0999).is_none() && sample_at(&v, 0.70001).is_none());
        assert!(sample_at(&v, f64::NAN).is_none());
    }

    #[test]
    fn heading_takes_the_short_way_round() {
        let v = vec![s(0.0, 0.0, 350.0), s(1.0, 1.0, 10.0)];
        let m = sample_at(&v, 0.75).unwrap();
        assert!((m.heading_deg - 5.0).abs() < 1e-9, "{}", m.heading_deg);
    }

    #[test]
    fn headings_follow_motion() {
        let mut v = vec![s(0.0, 0.0, 0.0), s(1.0, 0.0, 0.0), s(2.0, 3.0, 0.0)];
        v[1].y_m = 0.0;
        v[2].y_m = 0.0;
        headings_from_motion(&mut v);
        // Standing first, then east.
        assert_eq!(v[0].heading_deg, 0.0);
        assert!((v[1].heading_deg - 90.0).abs() < 1e-9);
        assert!((v[2].heading_deg - 90.0).abs() < 1e-9);
    }
}
