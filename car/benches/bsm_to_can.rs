//! BSM in to CAN frame out through the car computer `vrbridge vehicle`
//! runs: one received datagram (1609.2-wrapped BSM of the leader) through
//! [`CarComputer::on_datagram`] (envelope scan, decode, age gate, the head
//! unit's intake) and [`CarComputer::cycle`] (head unit, safety layer, DBC
//! packing of both frames), and their candump lines.
//!
//! `cargo bench -p car --bench bsm_to_can` prints p50/p99/max of a
//! timed loop first (criterion reports means, the goal is a p99 under
//! 1 ms), then runs criterion. Two cases: "steady" (the leader's merge time
//! holds, the cycle follows the plan) and "replan" (every BSM moves the
//! leader's merge time, so every cycle re-assigns and re-plans), the
//! latter also in the speed reduction zone, whose prescribed merge speed
//! makes planning search for a feasible merge time.

// criterion's macros define undocumented public functions.
#![allow(missing_docs)]

use car::can::candump::log_line;
use car::config::Config;
use car::gps::GpsFix;
use car::{CarComputer, CarSetup, CarTime};
use criterion::{criterion_group, Criterion};
use j2735::{sec_mark_of, wrap_ieee1609_unsecured, Bsm, VrTag};
use std::hint::black_box;
use std::time::Instant;

const T0_MS: i64 = 1_702_566_000_000;
const CYCLE_MS: i64 = 20;
/// Cycles before the car would leave the control zone; then start over.
const CYCLES_PER_RUN: i64 = 100;

struct Rig {
    template: CarComputer,
    car: CarComputer,
    k: i64,
    replan: bool,
    zone: u16,
}

impl Rig {
    /// A car 10 m into zone `zone`'s control zone at 15 m/s.
    fn new(replan: bool, zone: u16) -> Rig {
        let config = Config::parse(include_str!("../../vehicle/examples/mcity.toml")).unwrap();
        let route = config.route().unwrap();
        let mut car = CarComputer::new(CarSetup {
            route: route.clone(),
            control: config.control,
            safety: config.safety,
            can_rate_hz: config.io.can_rate_hz,
            bsm_rate_hz: config.io.bsm_rate_hz,
            gps_sets_clock: false,
            send_vr_tag: true,
        })
        .unwrap();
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
        car.on_gps_fix(&fix, CarTime::virtual_ms(T0_MS));
        Rig {
            template: car.clone(),
            car,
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
            self.car = self.template.clone();
        }
        let now = T0_MS + (self.k % CYCLES_PER_RUN) * CYCLE_MS;
        self.k += 1;
        (self.datagram(now), now)
    }

    /// The timed path: datagram in, two candump lines out.
    fn bsm_to_can(&mut self, datagram: &[u8], now_ms: i64) -> [String; 2] {
        let now = CarTime::virtual_ms(now_ms);
        self.car.on_datagram(datagram, now);
        let cycle = self.car.cycle(now);
        let [speed, status] = cycle.frames;
        [
            log_line(&speed, "can0", now.system_unix_us),
            log_line(&status, "can0", now.system_unix_us),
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
    let c = rig.car.stats().head_unit;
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
