//! `cargo bench -p odas`: parser throughput on the real captures (ssl.json + sst.json of each).
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use odas::{parse_all, StreamKind};

fn captures() -> Vec<(String, Vec<u8>, StreamKind)> {
    let root = std::env::var_os("AD_ODAS_CAPTURES")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| {
            std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("../../../shared/odas-captures")
        });
    let mut out = Vec::new();
    for (file, kind) in [("ssl.json", StreamKind::Ssl), ("sst.json", StreamKind::Sst)] {
        let data = std::fs::read(root.join("caller_vs_speaker").join(file))
            .expect("ODAS captures (set AD_ODAS_CAPTURES)");
        out.push((file.to_string(), data, kind));
    }
    out
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("parse_capture");
    for (name, data, kind) in captures() {
        g.throughput(Throughput::Bytes(data.len() as u64));
        g.bench_function(&name, |b| {
            b.iter(|| parse_all(kind, 64 * 1024, std::hint::black_box(&data)).len())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
