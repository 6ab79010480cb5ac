//! One 10 Hz tick = predict + 4 observations + render + readouts, at 128x128 and 256x256.
//! Run with `cargo bench -p bev_field`.

use bev_field::{Bearing, BevField, Channel, FieldConfig};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::hint::black_box;

fn tick(c: &mut Criterion) {
    let mut group = c.benchmark_group("field_tick");
    for size in [128usize, 256] {
        let cfg = FieldConfig {
            size,
            resolution: 16.0 / size as f64,
            parallel_min_cells: usize::MAX, // one core
            ..FieldConfig::default()
        };
        let mut field = BevField::new(cfg).unwrap();
        let mut k = 0u64;
        group.bench_with_input(BenchmarkId::new("one_core", size), &size, |b, _| {
            b.iter(|| {
                k += 1;
                let t = k as f64 * 0.01;
                field.predict(0.03, 0.005, 0.02 * t.sin(), 0.1).unwrap();
                let obs = [
                    Bearing::new(0.6 + 0.1 * t.sin(), 90.0, Channel::Attract),
                    Bearing::new(-1.2, 40.0, Channel::Neutral),
                    Bearing::new(2.0, 20.0, Channel::Agnostic),
                    Bearing::new(2.9, 15.0, Channel::Agnostic),
                ];
                field.observe(&obs).unwrap();
                black_box(field.readouts());
            })
        });
    }
    group.finish();
}

criterion_group!(benches, tick);
criterion_main!(benches);
