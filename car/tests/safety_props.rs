//! Properties of the safety layer over random input sequences — requests
//! (speeds, limits, the vehicle ahead, invalid values), GPS and BSM
//! arrivals, measured speeds and time steps — under the limits of the
//! shipped example config (`vehicle/examples/mcity.toml`):
//! - the command stays within `[0, limit]`;
//! - between consecutive commands the speed changes by at most the
//!   acceleration bounds times the step, except a lower limit, which
//!   applies at once;
//! - the acceleration changes by at most the jerk bound times the step,
//!   except where the layer says it does not smooth (braking for the
//!   vehicle ahead, a tighter bound, landing on the target, at 0 or at the
//!   limit);
//! - the mode is SAFE exactly when GPS or the BSM link has been silent for
//!   longer than its timeout (or the request is unusable): no input for
//!   longer than the watchdog timeout is SAFE, and only fresh input leaves
//!   it;
//! - silent inputs stop the car at no more than the safe-mode deceleration.

use car::config::Config;
use car::following::VehicleAhead;
use car::safety::{Mode, Request, SafeCommand, SafetyConfig, SafetyLayer};
use proptest::prelude::*;

const EPS: f64 = 1e-9;

fn shipped() -> SafetyConfig {
    Config::parse(include_str!("../../vehicle/examples/mcity.toml"))
        .expect("the shipped example config parses")
        .safety
}

/// One step of input: what arrived, then one cycle after `dt_ms`.
#[derive(Debug, Clone)]
struct Step {
    dt_ms: i64,
    gps: bool,
    bsm: bool,
    measured_mps: Option<f64>,
    request: Request,
}

fn speed() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -5.0..40.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
    ]
}

fn limit() -> impl Strategy<Value = f64> {
    prop_oneof![
        10 => 0.0..30.0f64,
        1 => Just(f64::NAN),
    ]
}

fn ahead() -> impl Strategy<Value = Option<VehicleAhead>> {
    prop_oneof![
        2 => Just(None),
        1 => (-5.0..200.0f64, 0.0..30.0f64, -4.0..2.0f64).prop_map(|(gap_m, speed_mps, accel_mps2)| {
            Some(VehicleAhead {
                temporary_id: [0x56, 0, 0, 1],
                gap_m,
                speed_mps,
                accel_mps2,
            })
        }),
    ]
}

fn step() -> impl Strategy<Value = Step> {
    (
        prop_oneof![6 => Just(20i64), 6 => 15..=25i64, 2 => 0..=150i64, 1 => Just(200i64), 1 => Just(201i64)],
        prop::bool::weighted(0.8),
        prop::bool::weighted(0.8),
        prop::option::weighted(0.2, 0.0..30.0f64),
        speed(),
        limit(),
        ahead(),
    )
        .prop_map(|(dt_ms, gps, bsm, measured_mps, s, l, a)| Step {
            dt_ms,
            gps,
            bsm,
            measured_mps,
            request: Request {
                speed_mps: s,
                limit_mps: l,
                ahead: a,
            },
        })
}

/// Runs `steps` from t = 0; returns (request, command, dt_s, was the
/// command re-seeded by a measured speed before it, GPS / BSM silent
/// longer than their timeouts) per cycle.
struct Run {
    out: Vec<(Request, SafeCommand, f64, bool, bool, bool)>,
}

fn run(config: SafetyConfig, start_mps: f64, steps: &[Step]) -> Run {
    let mut layer = SafetyLayer::new(config);
    layer.seed_speed(start_mps);
    let (mut now, mut last_gps, mut last_bsm, mut last_cycle) =
        (0i64, None::<i64>, None::<i64>, None::<i64>);
    let mut out = Vec::new();
    for s in steps {
        now += s.dt_ms;
        if s.gps {
            layer.note_gps(now);
            last_gps = Some(now);
        }
        if s.bsm {
            layer.note_bsm(now);
            last_bsm = Some(now);
        }
        let mut reseeded = false;
        if let Some(v) = s.measured_mps {
            reseeded = !layer.engaged();
            layer.note_measured_speed(v);
        }
        let cmd = layer.apply(&s.request, now);
        let dt_s = last_cycle.map_or(0.0, |t| ((now - t) as f64 / 1000.0).clamp(0.0, 0.1));
        last_cycle = Some(now);
        let silent = |last: Option<i64>, after: i64| last.is_none_or(|t| now - t > after);
        out.push((
            s.request,
            cmd,
            dt_s,
            reseeded,
            silent(last_gps, config.gps_stale_after_ms),
            silent(last_bsm, config.bsm_stale_after_ms),
        ));
    }
    Run { out }
}

fn limit_of(r: &Request) -> f64 {
    if r.limit_mps.is_finite() {
        r.limit_mps.max(0.0)
    } else {
        0.0
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn commands_stay_in_bounds_and_within_rate_and_jerk(
        start in 0.0..25.0f64,
        steps in prop::collection::vec(step(), 1..300),
    ) {
        let c = shipped();
        let run = run(c, start, &steps);
        for (req, cmd, _, _, _, _) in &run.out {
            let limit = limit_of(req);
            prop_assert!(cmd.speed_mps().is_finite() && cmd.accel_mps2().is_finite(), "{cmd:?}");
            prop_assert!(cmd.speed_mps() >= 0.0 && cmd.speed_mps() <= limit + EPS, "{cmd:?} limit {limit}");
            prop_assert!(cmd.accel_mps2() <= c.accel_max_mps2 + EPS, "{cmd:?}");
            prop_assert!(cmd.accel_mps2() >= -c.decel_max_mps2 - EPS, "{cmd:?}");
            prop_assert_eq!(cmd.accel_max_mps2(), c.accel_max_mps2);
            let decel_bound = match cmd.mode() {
                Mode::Active => c.decel_max_mps2,
                Mode::Safe => c.safe_decel_mps2.min(c.decel_max_mps2),
            };
            prop_assert_eq!(cmd.decel_max_mps2(), decel_bound);
            prop_assert!(cmd.accel_mps2() >= -decel_bound - EPS, "{cmd:?}");
        }
        for w in run.out.windows(2) {
            let (_, a, _, _, _, _) = &w[0];
            let (req, b, dt, reseeded, _, _) = &w[1];
            if *reseeded {
                // Before engaging, the command follows the measured speed.
                continue;
            }
            let dv = b.speed_mps() - a.speed_mps();
            prop_assert!(dv <= c.accel_max_mps2 * dt + EPS, "up {dv} in {dt} s: {a:?} -> {b:?}");
            let lowered_limit = (b.speed_mps() - limit_of(req)).abs() < EPS && limit_of(req) < a.speed_mps();
            if !lowered_limit {
                prop_assert!(dv >= -b.decel_max_mps2() * dt - EPS, "down {dv} in {dt} s: {a:?} -> {b:?}");
            }
            // Jerk, where the layer smooths.
            let target = match b.mode() {
                Mode::Active => req.speed_mps.clamp(0.0, limit_of(req)),
                Mode::Safe => 0.0,
            };
            let unsmoothed = b.following()
                || a.decel_max_mps2() != b.decel_max_mps2()
                || b.speed_mps() == target
                || b.speed_mps() == 0.0
                || (b.speed_mps() - limit_of(req)).abs() < EPS;
            if !unsmoothed {
                let da = b.accel_mps2() - a.accel_mps2();
                prop_assert!(da.abs() <= c.jerk_max_mps3 * dt + EPS, "jerk {da} in {dt} s: {a:?} -> {b:?}");
            }
        }
    }

    #[test]
    fn safe_exactly_when_an_input_is_silent_past_its_timeout_or_the_request_is_unusable(
        start in 0.0..25.0f64,
        steps in prop::collection::vec(step(), 1..300),
    ) {
        let c = shipped();
        prop_assert!(c.require_bsm_link);
        for (req, cmd, _, _, gps_silent, bsm_silent) in run(c, start, &steps).out {
            let invalid = !(req.speed_mps.is_finite() && req.limit_mps.is_finite());
            let r = cmd.reasons();
            prop_assert_eq!(r.gps_stale, gps_silent);
            prop_assert_eq!(r.bsm_stale, bsm_silent);
            prop_assert_eq!(r.invalid_request, invalid);
            let expected = if gps_silent || bsm_silent || invalid { Mode::Safe } else { Mode::Active };
            prop_assert_eq!(cmd.mode(), expected);
            if cmd.mode() == Mode::Safe {
                prop_assert!(!cmd.following());
            }
        }
    }

    #[test]
    fn silent_inputs_stop_the_car_gently_and_only_fresh_input_recovers(
        start in 0.0..25.0f64,
        warm in prop::collection::vec(step(), 0..100),
        silence_cycles in 1..1_500usize,
        gps_returns in any::<bool>(),
    ) {
        let c = shipped();
        let cycle_ms = 20;
        let cruise = Request { speed_mps: 15.0, limit_mps: 25.0, ahead: None };
        let silent = Step { dt_ms: cycle_ms, gps: false, bsm: false, measured_mps: None, request: cruise };
        let mut steps = warm.clone();
        steps.extend(std::iter::repeat_n(silent.clone(), silence_cycles));
        // One input comes back, then the other.
        let half = Step { gps: gps_returns, bsm: !gps_returns, ..silent.clone() };
        let both = Step { gps: true, bsm: true, ..silent.clone() };
        steps.push(half);
        steps.push(both);
        let out = run(c, start, &steps).out;
        let silence = &out[warm.len()..warm.len() + silence_cycles];
        let timeout_cycles = (c.gps_stale_after_ms.max(c.bsm_stale_after_ms) / cycle_ms) as usize;
        for (k, (_, cmd, _, _, _, _)) in silence.iter().enumerate() {
            if k >= timeout_cycles {
                prop_assert_eq!(cmd.mode(), Mode::Safe, "silent for {} ms", (k + 1) as i64 * cycle_ms);
            }
        }
        // Safe, the command brakes no harder than the safe-mode stop and
        // comes to a standstill (below 1 cm/s: the tracking approaches 0
        // exponentially) within the time that stop takes, plus the jerk
        // ramp and 2 s of that approach.
        let safe_decel = c.safe_decel_mps2.min(c.decel_max_mps2);
        let stop_cycles = (((start.max(30.0) / safe_decel)
            + 2.0 * (c.accel_max_mps2 + safe_decel) / c.jerk_max_mps3
            + 2.0)
            * 1000.0 / cycle_ms as f64)
            .ceil() as usize
            + timeout_cycles;
        for w in silence.windows(2) {
            let (a, b) = (&w[0].1, &w[1].1);
            if a.mode() == Mode::Safe && b.mode() == Mode::Safe {
                let dv = b.speed_mps() - a.speed_mps();
                prop_assert!(dv >= -safe_decel * 0.02 - EPS, "{a:?} -> {b:?}");
            }
        }
        if silence_cycles > stop_cycles {
            prop_assert!(silence[stop_cycles..].iter().all(|s| s.1.speed_mps() < 0.01), "{:?}", silence[stop_cycles].1);
        }
        // Half the inputs back is still SAFE; both back is ACTIVE at once.
        let n = out.len();
        if silence_cycles > timeout_cycles {
            prop_assert_eq!(out[n - 2].1.mode(), Mode::Safe);
        }
        prop_assert_eq!(out[n - 1].1.mode(), Mode::Active);
    }
}
