//! Parser throughput over capture files: `cargo run --release -p odas --example throughput -- FILE...`
use std::time::Instant;

use odas::{parse_all, StreamKind};

fn main() {
    let files: Vec<String> = std::env::args().skip(1).collect();
    let inputs: Vec<(Vec<u8>, StreamKind)> = files
        .iter()
        .map(|f| {
            (
                std::fs::read(f).expect(f),
                if f.ends_with("sst.json") {
                    StreamKind::Sst
                } else {
                    StreamKind::Ssl
                },
            )
        })
        .collect();
    let total: usize = inputs.iter().map(|(d, _)| d.len()).sum();
    let mut best = f64::INFINITY;
    let mut n = 0;
    for _ in 0..20 {
        let t0 = Instant::now();
        n = inputs
            .iter()
            .map(|(d, k)| parse_all(*k, 64 * 1024, d).len())
            .sum::<usize>();
        best = best.min(t0.elapsed().as_secs_f64());
    }
    println!(
        "{n} messages, {total} bytes: {:.1} MB/s, {:.0} messages/s",
        total as f64 / best / 1e6,
        n as f64 / best
    );
}
