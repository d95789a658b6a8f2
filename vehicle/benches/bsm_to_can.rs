//! BSM in to CAN frame out: one received datagram (1609.2-wrapped BSM of the
//! leader) through envelope scan, decode, the head unit's intake and cycle,
//! the safety layer, DBC packing of both frames and their candump lines.
//!
//! `cargo bench -p vehicle --bench bsm_to_can` prints p50/p99/max of a
//! timed loop first (criterion reports means, the goal is a p99 under
//! 1 ms), then runs criterion. Two cases: "steady" (the leader's merge time
//! holds, the cycle follows the plan) and "replan" (every BSM moves the
//! leader's merge time, so every cycle re-assigns and re-plans), the
//! latter also in the speed reduction zone, whose prescribed merge speed
//! makes planning search for a feasible merge time.

use criterion::{criterion_group, Criterion};
use j2735::{frames, sec_mark_of, wrap_ieee1609_unsecured, Bsm, VrTag};
use std::hint::black_box;
use std::time::Instant;
use vehicle::can::candump::log_line;
use vehicle::can::HeadUnitCan;
use vehicle::config::Config;
use vehicle::gps::GpsFix;
use vehicle::head_unit::HeadUnit;
use vehicle::safety::SafetyLayer;

const T0_MS: i64 = 1_702_566_000_000;
const CYCLE_MS: i64 = 20;
/// Cycles before the car would leave the control zone; then start over.
const CYCLES_PER_RUN: i64 = 100;

struct Rig {
    template: (HeadUnit, SafetyLayer),
    head_unit: HeadUnit,
    safety: SafetyLayer,
    can: HeadUnitCan,
    k: i64,
    replan: bool,
    zone: u16,
}

impl Rig {
    /// A car 10 m into zone `zone`'s control zone at 15 m/s.
    fn new(replan: bool, zone: u16) -> Rig {
        let config = Config::parse(include_str!("../examples/mcity.toml")).unwrap();
        let route = config.route().unwrap();
        let mut head_unit = HeadUnit::new(route.clone(), config.control);
        let mut safety = SafetyLayer::new(config.safety);
        let start_m = route
            .zones()
            .iter()
            .find(|z| z.id == zone)
            .map_or(0.0, |z| z.control_zone_start_m + 10.0);
        let (lat, lon, heading) = route.wgs84_at(start_m);
        let fix = GpsFix {
            latitude_deg: Some(lat),
            longitude_deg: Some(lon),
            speed_mps: Some(15.0),
            course_deg: Some(heading),
            ..GpsFix::default()
        };
        head_unit.on_gps(&fix, T0_MS);
        safety.note_gps(T0_MS);
        Rig {
            template: (head_unit.clone(), safety.clone()),
            head_unit,
            safety,
            can: HeadUnitCan::new().unwrap(),
            k: 0,
            replan,
            zone,
        }
    }

    fn datagram(&self, now_ms: i64) -> Vec<u8> {
        let shift_s = if self.replan {
            0.1 * (self.k % 2) as f64
        } else {
            0.0
        };
        let merge_ms = T0_MS + 6_000;
        let mut bsm = Bsm {
            temporary_id: [0x56, 0xFE, 0, 1],
            sec_mark_ms: Some(sec_mark_of(now_ms)),
            speed_mps: Some(12.0),
            latitude_deg: Some(42.3),
            longitude_deg: Some(-83.7),
            ..Bsm::default()
        };
        bsm.set_vr_tag(&VrTag {
            time_to_merge_s: Some((merge_ms - now_ms) as f64 / 1000.0 + shift_s),
            distance_to_mz_m: Some(((merge_ms - now_ms) as f64 / 1000.0 * 12.0).max(0.0)),
            control_zone: Some(self.zone),
        });
        wrap_ieee1609_unsecured(&bsm.encode().unwrap())
    }

    /// Prepares the next iteration's input (not timed).
    fn next_input(&mut self) -> (Vec<u8>, i64) {
        if self.k % CYCLES_PER_RUN == 0 {
            self.head_unit = self.template.0.clone();
            self.safety = self.template.1.clone();
        }
        let now = T0_MS + (self.k % CYCLES_PER_RUN) * CYCLE_MS;
        self.k += 1;
        (self.datagram(now), now)
    }

    /// The timed path: datagram in, two candump lines out.
    fn bsm_to_can(&mut self, datagram: &[u8], now_ms: i64) -> [String; 2] {
        for found in frames(datagram).flatten() {
            let bsm = Bsm::from_raw(&found.frame.value);
            self.safety.note_bsm(now_ms);
            let _ = self.head_unit.on_bsm(&bsm, now_ms);
        }
        self.safety.note_gps(now_ms);
        let rec = self.head_unit.step(now_ms);
        let cmd = self.safety.apply(&rec.request(), now_ms);
        let speed = self.can.speed_command(&cmd);
        let status = self.can.status(&rec, &cmd, now_ms);
        [
            log_line(&speed, "can0", now_ms * 1000),
            log_line(&status, "can0", now_ms * 1000),
        ]
    }
}

fn percentiles(name: &str, replan: bool, zone: u16) {
    let mut rig = Rig::new(replan, zone);
    let mut samples_ns: Vec<u64> = Vec::with_capacity(20_000);
    for i in 0..21_000 {
        let (datagram, now) = rig.next_input();
        let t = Instant::now();
        black_box(rig.bsm_to_can(black_box(&datagram), now));
        let ns = t.elapsed().as_nanos() as u64;
        if i >= 1_000 {
            samples_ns.push(ns);
        }
    }
    let c = rig.head_unit.counters();
    println!(
        "bsm_to_can/{name}: last run of {CYCLES_PER_RUN} cycles: {} merge assignments, {} plans",
        c.merge_assignments, c.plans
    );
    samples_ns.sort_unstable();
    let at = |q: f64| samples_ns[((samples_ns.len() - 1) as f64 * q) as usize] as f64 / 1000.0;
    println!(
        "bsm_to_can/{name}: n={} p50={:.1} µs p99={:.1} µs p99.9={:.1} µs max={:.1} µs",
        samples_ns.len(),
        at(0.5),
        at(0.99),
        at(0.999),
        at(1.0)
    );
}

fn bench(c: &mut Criterion) {
    for (name, replan, zone) in CASES {
        let mut rig = Rig::new(replan, zone);
        c.bench_function(&format!("bsm_to_can/{name}"), |b| {
            // Inputs are prepared outside the timed span, one at a time,
            // because each depends on the rig's state.
            b.iter_custom(|iters| {
                let mut total = std::time::Duration::ZERO;
                for _ in 0..iters {
                    let (datagram, now) = rig.next_input();
                    let t = Instant::now();
                    black_box(rig.bsm_to_can(black_box(&datagram), now));
                    total += t.elapsed();
                }
                total
            })
        });
    }
}

criterion_group!(benches, bench);

/// (name, leader moves every BSM, zone): zone 2 has a prescribed merge
/// speed, whose merge-time search is the costliest planning path.
const CASES: [(&str, bool, u16); 3] = [
    ("steady", false, 1),
    ("replan", true, 1),
    ("replan-fixed-speed", true, 2),
];

fn main() {
    for (name, replan, zone) in CASES {
        percentiles(name, replan, zone);
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
