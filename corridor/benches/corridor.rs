//! How fast the built-in corridor runs: one hour of the default scenario's
//! traffic per iteration, baseline and optimal. The figure of merit is
//! simulated seconds per wall second (3600 s divided by the time shown);
//! the goal is above 1000x.
//!
//! `cargo bench -p corridor --bench corridor`

// criterion's macros define undocumented public functions.
#![allow(missing_docs)]

use corridor::{run, Mode, RunConfig, Scenario};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

const HOUR_S: f64 = 3600.0;

fn hour_of_traffic(c: &mut Criterion) {
    let scenario = Scenario::mcity_corridor();
    let mut group = c.benchmark_group("corridor_hour");
    group.sample_size(10);
    for mode in [Mode::Baseline, Mode::Optimal] {
        group.bench_function(mode.as_str(), |b| {
            b.iter(|| {
                let (report, _) = run(&scenario, RunConfig::new(mode, 1), HOUR_S, |_| {})
                    .expect("valid scenario");
                black_box(report)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, hour_of_traffic);
criterion_main!(benches);
