//! The watchdog on the bench: GPS stops, BSMs stop, garbage arrives — the
//! command is in safe mode within one cycle of the input going stale, and
//! leaves it only on fresh input. The alive counter behaves as the DBC says.

use crate::common::{mcity, Bench, Sample, CYCLE_MS};
use car::can::checksum;
use car::safety::Mode;

const STALE_MS: i64 = 200;

/// Checks that every cycle is safe exactly when `last_input_ms` is older
/// than the timeout (so the switch happens in the first stale cycle).
fn assert_safe_exactly_when_stale(samples: &[Sample], last_input_ms: impl Fn(i64) -> i64) {
    for s in samples {
        let age = s.now_ms - last_input_ms(s.now_ms);
        let expected = if age > STALE_MS {
            Mode::Safe
        } else {
            Mode::Active
        };
        assert_eq!(
            s.cmd.mode(),
            expected,
            "at {} (input age {age} ms)",
            s.now_ms
        );
    }
}

/// When the last periodic input was fed before the cycle at `now_ms`
/// (inputs are fed at multiples of `period_ms` from the start).
fn last_input_before(now_ms: i64, period_ms: i64) -> i64 {
    let since = (now_ms - crate::common::T0_MS) % period_ms;
    if since == 0 {
        now_ms - period_ms
    } else {
        now_ms - since
    }
}

fn warmed_up() -> Bench {
    let mut b = Bench::new(mcity(), 50.0, 15.0);
    let warm = b.run_for(5_000);
    assert!(warm[10..].iter().all(|s| s.cmd.mode() == Mode::Active));
    b
}

#[test]
fn gps_stopping_trips_safe_mode_within_one_cycle_and_fresh_gps_recovers() {
    let mut b = warmed_up();
    let last_fix_ms = last_input_before(b.now_ms, crate::common::GPS_PERIOD_MS);
    b.gps_on = false;
    let outage = b.run_for(2_000);
    assert_safe_exactly_when_stale(&outage, |_| last_fix_ms);
    let first_safe = outage.iter().find(|s| s.cmd.mode() == Mode::Safe).unwrap();
    assert!(first_safe.now_ms - last_fix_ms <= STALE_MS + CYCLE_MS);
    assert!(first_safe.cmd.reasons().gps_stale && !first_safe.cmd.reasons().bsm_stale);
    // The safe stop slows the command at no more than the safe deceleration.
    let safe: Vec<&Sample> = outage
        .iter()
        .filter(|s| s.cmd.mode() == Mode::Safe)
        .collect();
    for w in safe.windows(2) {
        let decel = (w[0].cmd.speed_mps() - w[1].cmd.speed_mps()) / (CYCLE_MS as f64 / 1000.0);
        assert!(decel <= b.config.safety.safe_decel_mps2 + 1e-9, "{decel}");
    }
    assert!(safe.last().unwrap().cmd.speed_mps() < first_safe.cmd.speed_mps());
    // Recovery only with a fresh fix: the first cycle after one is active.
    b.gps_on = true;
    let back = b.run_for(1_000);
    let first_active = back
        .iter()
        .position(|s| s.cmd.mode() == Mode::Active)
        .unwrap();
    assert_eq!(
        (back[first_active].now_ms - crate::common::T0_MS) % crate::common::GPS_PERIOD_MS,
        0
    );
    assert!(back[..first_active]
        .iter()
        .all(|s| s.cmd.mode() == Mode::Safe));
    assert!(back[first_active..]
        .iter()
        .all(|s| s.cmd.mode() == Mode::Active));
}

#[test]
fn bsm_link_stopping_trips_safe_mode_within_one_cycle() {
    let mut b = warmed_up();
    let last_bsm_ms = last_input_before(b.now_ms, crate::common::BSM_PERIOD_MS);
    b.bsm_on = false;
    let outage = b.run_for(1_000);
    assert_safe_exactly_when_stale(&outage, |_| last_bsm_ms);
    let first_safe = outage.iter().find(|s| s.cmd.mode() == Mode::Safe).unwrap();
    assert!(first_safe.cmd.reasons().bsm_stale && !first_safe.cmd.reasons().gps_stale);
    b.bsm_on = true;
    let back = b.run_for(500);
    let first_active = back
        .iter()
        .position(|s| s.cmd.mode() == Mode::Active)
        .unwrap();
    assert_eq!(
        (back[first_active].now_ms - crate::common::T0_MS) % crate::common::BSM_PERIOD_MS,
        0
    );
}

#[test]
fn garbage_bsms_do_not_keep_the_link_alive() {
    let mut b = warmed_up();
    let last_bsm_ms = last_input_before(b.now_ms, crate::common::BSM_PERIOD_MS);
    b.garbage_only = true;
    let outage = b.run_for(1_000);
    assert!(
        b.bsm_rejected() > 0,
        "the garbage was looked at and refused"
    );
    assert_safe_exactly_when_stale(&outage, |_| last_bsm_ms);
}

#[test]
fn garbage_nmea_does_not_keep_gps_alive() {
    let mut b = warmed_up();
    let last_fix_ms = last_input_before(b.now_ms, crate::common::GPS_PERIOD_MS);
    b.gps_on = false;
    let mut samples = Vec::new();
    for k in 0..100 {
        // A corrupted sentence, a partial one and binary noise every cycle.
        let junk: &[u8] = match k % 3 {
            0 => b"$GPRMC,150000.00,A,4217.97000,N,08341.89800,W,34.000,90.0,141223,,,A*00\r\n",
            1 => b"97000,N,08341.89800,W,1,08,0.9,270.0,M,-34.0,M,,*5C\r\n",
            _ => b"\x00\xff\x13\x37\r\n",
        };
        let now = b.now();
        b.car.on_nmea(junk, now);
        samples.push(b.cycle());
    }
    let c = b.car.stats().nmea;
    assert!(c.bad_checksum >= 33 && c.skipped >= 33, "{c:?}");
    assert_safe_exactly_when_stale(&samples, |_| last_fix_ms);
}

#[test]
fn alive_counter_and_checksum_hold_across_mode_changes() {
    let mut b = warmed_up();
    b.gps_on = false;
    let mut samples = b.run_for(1_000);
    b.gps_on = true;
    samples.extend(b.run_for(1_000));
    assert!(samples.iter().any(|s| s.cmd.mode() == Mode::Safe));
    for w in samples.windows(2) {
        for k in 0..2 {
            let (a, c) = (&w[0].frames[k], &w[1].frames[k]);
            assert_eq!(
                c.data[6] & 0x0F,
                ((a.data[6] & 0x0F) + 1) % 16,
                "one step per frame, 15 wraps to 0"
            );
            assert_eq!(c.data[7], checksum(c));
        }
    }
}
