//! The proof of the pure core: the head unit drives the car model through
//! the Mcity corridor behind virtual leaders fed as BSMs, on a virtual clock.
//! It keeps each leader's merge-time spacing (Eqs. 7-8) and never leaves the
//! bounds.

use crate::common::{mcity, Bench, Sample, VirtualLeader, CYCLE_MS, T0_MS};
use car::head_unit::Guidance;
use car::route::ZoneRelation;
use car::safety::Mode;

const START_SPEED_MPS: f64 = 15.0;
const RUN_MS: i64 = 150_000;

/// When the car (the model, not the head unit's estimate) first reached `at_m`.
fn crossing_time_s(samples: &[Sample], at_m: f64) -> Option<f64> {
    let mut prev: Option<&Sample> = None;
    for s in samples {
        if s.distance_m >= at_m {
            let t_end = (s.now_ms + CYCLE_MS) as f64 / 1000.0;
            return Some(match prev {
                Some(p) if s.distance_m > p.distance_m => {
                    let t_start = t_end - CYCLE_MS as f64 / 1000.0;
                    t_start
                        + (at_m - p.distance_m) / (s.distance_m - p.distance_m) * (t_end - t_start)
                }
                _ => t_end,
            });
        }
        prev = Some(s);
    }
    None
}

/// Writes the run as CSV and as an SVG plot of speed over distance (limit,
/// command, car) with the zones shaded, for people to look at.
fn write_speed_plot(
    samples: &[Sample],
    route: &car::route::Route,
    name: &str,
) -> std::path::PathBuf {
    use std::fmt::Write as _;
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
    let mut csv = String::from("t_s,distance_m,limit_mps,command_mps,car_mps,zone,guidance\n");
    for s in samples {
        let _ = writeln!(
            csv,
            "{:.2},{:.2},{:.3},{:.3},{:.3},{},{:?}",
            (s.now_ms - T0_MS) as f64 / 1000.0,
            s.distance_m,
            s.rec.limit_mps,
            s.cmd.speed_mps(),
            s.speed_mps,
            s.rec.control_zone.unwrap_or(0),
            s.rec.guidance
        );
    }
    let _ = std::fs::write(dir.join(format!("{name}.csv")), csv);
    let (w, h, v_max) = (1000.0, 400.0, 20.0);
    let x = |d: f64| 40.0 + d / route.length_m() * (w - 60.0);
    let y = |v: f64| h - 30.0 - v / v_max * (h - 50.0);
    let mut svg = format!(
        "<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{h}' font-family='sans-serif' font-size='12'>\n"
    );
    for z in route.zones() {
        let _ = writeln!(
            svg,
            "<rect x='{:.1}' y='20' width='{:.1}' height='{:.1}' fill='#eef'/><rect x='{:.1}' y='20' width='{:.1}' height='{:.1}' fill='#fdd'/><text x='{:.1}' y='15'>z={}</text>",
            x(z.control_zone_start_m),
            x(z.merging_zone_entry_m) - x(z.control_zone_start_m),
            h - 50.0,
            x(z.merging_zone_entry_m),
            x(z.merging_zone_exit_m()) - x(z.merging_zone_entry_m),
            h - 50.0,
            x(z.control_zone_start_m),
            z.id
        );
    }
    type Series = (&'static str, fn(&Sample) -> f64);
    let series: [Series; 3] = [
        ("#999", |s| s.rec.limit_mps),
        ("#06c", |s| s.cmd.speed_mps()),
        ("#c30", |s| s.speed_mps),
    ];
    for (colour, f) in series {
        let points: Vec<String> = samples
            .iter()
            .step_by(5)
            .map(|s| format!("{:.1},{:.1}", x(s.distance_m), y(f(s))))
            .collect();
        let _ = writeln!(
            svg,
            "<polyline fill='none' stroke='{colour}' points='{}'/>",
            points.join(" ")
        );
    }
    let _ = writeln!(
        svg,
        "<text x='40' y='{:.0}'>distance 0..{:.0} m; speed 0..{v_max} m/s; grey limit, blue command, red car; blue band CZ, red band MZ</text></svg>",
        h - 8.0,
        route.length_m()
    );
    let path = dir.join(format!("{name}.svg"));
    let _ = std::fs::write(&path, svg);
    path
}

fn run(leaders: &[VirtualLeader]) -> Vec<Sample> {
    let mut bench = Bench::new(mcity(), 0.0, START_SPEED_MPS);
    bench.leaders = leaders.to_vec();
    bench.run_for(RUN_MS)
}

/// Each zone's leader speed (its speed at its merge).
fn leader_speed_mps(zone: u16) -> f64 {
    match zone {
        1 => 12.0,
        2 => 8.3,
        _ => 10.0,
    }
}

#[test]
fn keeps_the_leaders_spacing_and_the_bounds_through_the_corridor() {
    let config = mcity();
    let route = config.route().unwrap();
    let control = config.control;

    // Place each zone's leader one second ahead of where the car would
    // merge without it, so the spacing of Eqs. 7-8 must delay the car.
    let mut leaders: Vec<VirtualLeader> = Vec::new();
    for zone in route.zones() {
        let free = run(&leaders);
        let t_free = crossing_time_s(&free, zone.merging_zone_entry_m).expect("reaches the MZ");
        leaders.push(VirtualLeader {
            id: zone.id as u8,
            zone: zone.id,
            control_zone_length_m: zone.control_zone_length_m(),
            merging_zone_length_m: zone.merging_zone_length_m,
            speed_mps: leader_speed_mps(zone.id),
            merge_time_s: t_free - 1.0,
        });
    }
    let samples = run(&leaders);
    let plot = write_speed_plot(&samples, &route, "vehicle-corridor");
    println!("speed profile: {} (and .csv)", plot.display());
    let last = samples.last().unwrap();
    assert!(
        last.distance_m >= route.length_m(),
        "car finished the corridor: {}",
        last.distance_m
    );

    for (zone, leader) in route.zones().iter().zip(&leaders) {
        let entry_speed = samples
            .iter()
            .find(|s| s.rec.control_zone == Some(zone.id))
            .map(|s| s.speed_mps)
            .unwrap();
        let gap_m = match zone.relation {
            ZoneRelation::SameLane => {
                control.standstill_gap_m + control.time_headway_s * entry_speed
            }
            ZoneRelation::ConflictLane => zone.merging_zone_length_m,
        };
        let required_s = leader.merge_time_s + gap_m / leader.speed_mps;
        // The head unit followed this leader and assigned a merge time that keeps the gap.
        let assigned: Vec<f64> = samples
            .iter()
            .filter(|s| s.rec.guidance == Guidance::Leader && s.rec.control_zone == Some(zone.id))
            .filter_map(|s| s.rec.merge_time_s)
            .collect();
        assert!(!assigned.is_empty(), "zone {} had a leader", zone.id);
        // The tag carries the time to merge in 0.01 s steps; the gap's v0 is
        // the head unit's GPS speed, so allow a little slack.
        let min_assigned = assigned.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(
            min_assigned >= required_s - 0.05,
            "zone {}: assigned {min_assigned} < required {required_s}",
            zone.id
        );
        let actual = crossing_time_s(&samples, zone.merging_zone_entry_m).unwrap();
        let last_assigned = *assigned.last().unwrap();
        println!(
            "zone {}: leader merges {:.2} s, spacing requires >= {:.2} s, assigned {:.2} s, car entered the MZ at {:.2} s (tracking error {:+.2} s)",
            zone.id,
            leader.merge_time_s - T0_MS as f64 / 1000.0,
            required_s - T0_MS as f64 / 1000.0,
            last_assigned - T0_MS as f64 / 1000.0,
            actual - T0_MS as f64 / 1000.0,
            actual - last_assigned,
        );
        assert!(
            actual >= required_s - 0.2,
            "zone {}: the car entered the MZ at {actual}, spacing needs {required_s}",
            zone.id
        );
    }

    // Bounds: speed within [0, limit], acceleration and jerk within the safety layer's.
    let s = config.safety;
    let dt = CYCLE_MS as f64 / 1000.0;
    let mut max_over_limit: f64 = 0.0;
    for w in samples.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        assert_eq!(
            b.cmd.mode(),
            Mode::Active,
            "no watchdog trip at {}",
            b.now_ms
        );
        assert!(b.cmd.speed_mps() >= 0.0 && b.cmd.speed_mps() <= b.rec.limit_mps + 1e-9);
        let limit_dropped = b.rec.limit_mps < a.rec.limit_mps;
        let accel = (b.cmd.speed_mps() - a.cmd.speed_mps()) / dt;
        assert!(
            accel <= s.accel_max_mps2 + 1e-9,
            "accel {accel} at {}",
            b.now_ms
        );
        if !limit_dropped {
            assert!(
                accel >= -s.decel_max_mps2 - 1e-9,
                "decel {accel} at {}",
                b.now_ms
            );
            assert!((b.cmd.accel_mps2() - a.cmd.accel_mps2()).abs() <= s.jerk_max_mps3 * dt + 1e-9);
        }
        let true_limit = route.speed_limit_mps(b.distance_m);
        max_over_limit = max_over_limit.max(b.speed_mps - true_limit);
        assert!(b.speed_mps >= 0.0);
    }
    println!(
        "car model's worst speed over the limit at its true position: {max_over_limit:.2} m/s"
    );
    assert!(
        max_over_limit < 1.5,
        "the car stays near its limits: {max_over_limit}"
    );
}

#[test]
fn with_no_leader_the_car_uses_its_own_arrival_and_the_limit_outside_zones() {
    let samples = run(&[]);
    let guidance: Vec<Guidance> = samples.iter().map(|s| s.rec.guidance).collect();
    assert!(guidance.contains(&Guidance::OwnArrival));
    assert!(guidance.contains(&Guidance::SpeedLimit));
    assert!(guidance.contains(&Guidance::MergingZone));
    assert!(!guidance.contains(&Guidance::Leader));
    for s in samples
        .iter()
        .filter(|s| s.rec.guidance == Guidance::SpeedLimit)
    {
        assert_eq!(s.rec.speed_mps, s.rec.limit_mps);
        assert!(s.rec.control_zone.is_none());
    }
}
