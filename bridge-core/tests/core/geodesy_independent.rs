//! The tangent-plane geodesy against formulas written independently here:
//! Vincenty's direct geodesic on WGS84 (origin on the ellipsoid) and a
//! closed-form ECEF conversion (Bowring) for an origin above it. The error
//! must stay below 1 cm within 5 km of the origin.

use bridge_core::{LocalOrigin, Wgs84};

const A: f64 = 6_378_137.0;
const F: f64 = 1.0 / 298.257_223_563;

/// Vincenty direct: the point `s_m` from (lat, lon) at azimuth `az_deg`.
fn vincenty_direct(lat_deg: f64, lon_deg: f64, az_deg: f64, s_m: f64) -> (f64, f64) {
    let b = A * (1.0 - F);
    let (phi1, alpha1) = (lat_deg.to_radians(), az_deg.to_radians());
    let tan_u1 = (1.0 - F) * phi1.tan();
    let cos_u1 = 1.0 / (1.0 + tan_u1 * tan_u1).sqrt();
    let sin_u1 = tan_u1 * cos_u1;
    let sigma1 = tan_u1.atan2(alpha1.cos());
    let sin_alpha = cos_u1 * alpha1.sin();
    let cos2_alpha = 1.0 - sin_alpha * sin_alpha;
    let u2 = cos2_alpha * (A * A - b * b) / (b * b);
    let big_a = 1.0 + u2 / 16384.0 * (4096.0 + u2 * (-768.0 + u2 * (320.0 - 175.0 * u2)));
    let big_b = u2 / 1024.0 * (256.0 + u2 * (-128.0 + u2 * (74.0 - 47.0 * u2)));
    let mut sigma = s_m / (b * big_a);
    let mut cos_2sm;
    loop {
        cos_2sm = (2.0 * sigma1 + sigma).cos();
        let (sin_s, cos_s) = sigma.sin_cos();
        let delta = big_b
            * sin_s
            * (cos_2sm
                + big_b / 4.0
                    * (cos_s * (-1.0 + 2.0 * cos_2sm * cos_2sm)
                        - big_b / 6.0
                            * cos_2sm
                            * (-3.0 + 4.0 * sin_s * sin_s)
                            * (-3.0 + 4.0 * cos_2sm * cos_2sm)));
        let next = s_m / (b * big_a) + delta;
        if (next - sigma).abs() < 1e-14 {
            sigma = next;
            cos_2sm = (2.0 * sigma1 + sigma).cos();
            break;
        }
        sigma = next;
    }
    let (sin_s, cos_s) = sigma.sin_cos();
    let tmp = sin_u1 * sin_s - cos_u1 * cos_s * alpha1.cos();
    let phi2 = (sin_u1 * cos_s + cos_u1 * sin_s * alpha1.cos())
        .atan2((1.0 - F) * (sin_alpha * sin_alpha + tmp * tmp).sqrt());
    let lambda = (sin_s * alpha1.sin()).atan2(cos_u1 * cos_s - sin_u1 * sin_s * alpha1.cos());
    let c = F / 16.0 * cos2_alpha * (4.0 + F * (4.0 - 3.0 * cos2_alpha));
    let l = lambda
        - (1.0 - c)
            * F
            * sin_alpha
            * (sigma + c * sin_s * (cos_2sm + c * cos_s * (-1.0 + 2.0 * cos_2sm * cos_2sm)));
    (phi2.to_degrees(), lon_deg + l.to_degrees())
}

/// Horizontal distance between two nearby points, metres (local radii).
fn gap_m(a: (f64, f64), b: (f64, f64)) -> f64 {
    let e2 = F * (2.0 - F);
    let phi = a.0.to_radians();
    let w = (1.0 - e2 * phi.sin().powi(2)).sqrt();
    let m = A * (1.0 - e2) / (w * w * w);
    let n = A / w;
    let dn = (b.0 - a.0).to_radians() * m;
    let de = (b.1 - a.1).to_radians() * n * phi.cos();
    (dn * dn + de * de).sqrt()
}

/// Points on rings up to 5 km, every 30°.
fn ring_points() -> Vec<(f64, f64)> {
    let mut points = Vec::new();
    for r in [10.0, 500.0, 1500.0, 3000.0, 5000.0] {
        for k in 0..12 {
            let az = (k as f64 * 30.0f64).to_radians();
            points.push((r * az.sin(), r * az.cos()));
        }
    }
    points
}

#[test]
fn within_1_cm_of_vincenty_direct_within_5_km() {
    for &(lat0, lon0) in &[
        (42.2995, -83.6985),
        (0.0, 0.0),
        (-33.9, 151.2),
        (64.1, -21.9),
    ] {
        let origin = LocalOrigin::new(
            Wgs84 {
                latitude_deg: lat0,
                longitude_deg: lon0,
            },
            0.0,
        );
        let mut worst = 0.0f64;
        for (x, y) in ring_points() {
            let ours = origin.to_wgs84(x, y);
            let az = x.atan2(y).to_degrees();
            let s = (x * x + y * y).sqrt();
            let theirs = vincenty_direct(lat0, lon0, az, s);
            worst = worst.max(gap_m((ours.latitude_deg, ours.longitude_deg), theirs));
        }
        eprintln!(
            "origin ({lat0}, {lon0}): worst gap to Vincenty {:.2} mm",
            worst * 1000.0
        );
        assert!(worst < 0.01, "origin ({lat0}, {lon0}): worst gap {worst} m");
    }
}

/// Geodetic → ECEF, written out here.
fn to_ecef(lat_deg: f64, lon_deg: f64, h: f64) -> [f64; 3] {
    let e2 = F * (2.0 - F);
    let (p, l) = (lat_deg.to_radians(), lon_deg.to_radians());
    let n = A / (1.0 - e2 * p.sin() * p.sin()).sqrt();
    [
        (n + h) * p.cos() * l.cos(),
        (n + h) * p.cos() * l.sin(),
        (n * (1.0 - e2) + h) * p.sin(),
    ]
}

/// ECEF → geodetic latitude/longitude by Bowring's closed form.
fn from_ecef_bowring(p: [f64; 3]) -> (f64, f64) {
    let b = A * (1.0 - F);
    let e2 = F * (2.0 - F);
    let ep2 = (A * A - b * b) / (b * b);
    let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
    let theta = (p[2] * A).atan2(r * b);
    let lat = (p[2] + ep2 * b * theta.sin().powi(3)).atan2(r - e2 * A * theta.cos().powi(3));
    (lat.to_degrees(), p[1].atan2(p[0]).to_degrees())
}

#[test]
fn within_1_cm_of_an_independent_ecef_tangent_plane_above_the_ellipsoid() {
    let (lat0, lon0, h0) = (42.2995, -83.6985, 250.0);
    let origin = LocalOrigin::new(
        Wgs84 {
            latitude_deg: lat0,
            longitude_deg: lon0,
        },
        h0,
    );
    let o = to_ecef(lat0, lon0, h0);
    let (sp, cp) = lat0.to_radians().sin_cos();
    let (sl, cl) = lon0.to_radians().sin_cos();
    let east = [-sl, cl, 0.0];
    let north = [-sp * cl, -sp * sl, cp];
    let mut worst = 0.0f64;
    for (x, y) in ring_points() {
        let p = [
            o[0] + x * east[0] + y * north[0],
            o[1] + x * east[1] + y * north[1],
            o[2] + x * east[2] + y * north[2],
        ];
        let theirs = from_ecef_bowring(p);
        let ours = origin.to_wgs84(x, y);
        let gap = gap_m((ours.latitude_deg, ours.longitude_deg), theirs);
        worst = worst.max(gap);
        assert!(gap < 0.01, "({x}, {y}): {gap} m");
        // And back: the car's lat/long → local metres.
        let (bx, by) = origin.to_local(ours);
        assert!(
            ((bx - x).powi(2) + (by - y).powi(2)).sqrt() < 0.01,
            "back ({bx}, {by}) for ({x}, {y})"
        );
    }
    eprintln!(
        "origin 250 m up: worst gap to the independent ECEF {:.3} mm",
        worst * 1000.0
    );
}
