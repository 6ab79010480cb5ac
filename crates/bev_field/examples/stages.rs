//! Per-stage timing of one field tick (diagnostic): `cargo run --release -p bev_field --example stages`.
use bev_field::{Bearing, BevField, Channel, FieldConfig};
use std::time::Instant;

fn main() {
    let size: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(128);
    let cfg = FieldConfig {
        size,
        resolution: 16.0 / size as f64,
        parallel_min_cells: usize::MAX,
        ..FieldConfig::default()
    };
    let mut f = BevField::new(cfg).unwrap();
    let (mut tp, mut to, mut tr, mut tx) = (0f64, 0f64, 0f64, 0f64);
    let iters: usize = std::env::var("ITERS")
        .map(|v| v.parse().unwrap())
        .unwrap_or(2000);
    for k in 0..iters {
        let t = k as f64 * 0.01;
        let a = Instant::now();
        f.predict(0.03, 0.005, 0.02 * t.sin(), 0.1).unwrap();
        let b = Instant::now();
        f.observe(&[
            Bearing::new(0.6 + 0.1 * t.sin(), 90.0, Channel::Attract),
            Bearing::new(-1.2, 40.0, Channel::Neutral),
            Bearing::new(2.0, 20.0, Channel::Agnostic),
            Bearing::new(2.9, 15.0, Channel::Agnostic),
        ])
        .unwrap();
        let c = Instant::now();
        std::hint::black_box(f.view());
        let d = Instant::now();
        let v = f.view_buffer();
        let n = size;
        for ch in 0..3 {
            std::hint::black_box(bev_field::readout::readout(
                &v[ch * n * n..(ch + 1) * n * n],
                n,
                0.125,
            ));
        }
        tx += d.elapsed().as_secs_f64();
        tp += (b - a).as_secs_f64();
        to += (c - b).as_secs_f64();
        tr += (d - c).as_secs_f64();
    }
    let us = |v: f64| v / iters as f64 * 1e6;
    let g: Vec<f32> = (0..size * size)
        .map(|k| -((k % 977) as f32) * 0.05)
        .collect();
    let t0 = Instant::now();
    for _ in 0..iters {
        std::hint::black_box(bev_field::readout::readout(
            std::hint::black_box(&g),
            size,
            0.125,
        ));
    }
    println!(
        "readout alone: {:.2} ns/cell",
        t0.elapsed().as_secs_f64() / iters as f64 / (size * size) as f64 * 1e9
    );
    println!("size {size}: predict {:.1} us, observe {:.1} us, render+readout {:.1} us, (extra 3 readouts {:.1} us)", us(tp), us(to), us(tr), us(tx));
}

#[allow(dead_code)]
fn micro() {}
