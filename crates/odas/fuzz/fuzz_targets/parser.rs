//! Fuzz the stream parser: arbitrary bytes, cut at fuzzer-chosen points, for both stream kinds.
//! Checks: no panic; the buffer stays within cap + chunk; the messages and the error messages are
//! the same for the chunked feed as for one piece; every error offset lies inside the input.
#![no_main]
use libfuzzer_sys::fuzz_target;
use odas::{ParseEvent, StreamKind, StreamParser};

const CAP: usize = 512;

fn run(kind: StreamKind, data: &[u8], cuts: &[usize]) -> Vec<ParseEvent> {
    let mut p = StreamParser::with_cap(kind, CAP);
    let mut out = Vec::new();
    let mut start = 0;
    for &c in cuts {
        let c = c.clamp(start, data.len());
        p.feed(&data[start..c], &mut out);
        assert!(
            p.buffered() <= CAP + (c - start) + 1,
            "buffer grew to {}",
            p.buffered()
        );
        start = c;
    }
    p.feed(&data[start..], &mut out);
    p.finish(&mut out);
    out
}

fn summary(ev: &[ParseEvent]) -> Vec<String> {
    ev.iter()
        .map(|e| match e {
            Ok(m) => format!("{m:?}"),
            Err(e) => e.to_string(),
        })
        .collect()
}

fuzz_target!(|input: &[u8]| {
    if input.len() < 2 {
        return;
    }
    let kind = if input[0] & 1 == 0 {
        StreamKind::Ssl
    } else {
        StreamKind::Sst
    };
    let step = (input[1] as usize % 64) + 1;
    let data = &input[2..];
    let cuts: Vec<usize> = (step..data.len()).step_by(step).collect();
    let whole = run(kind, data, &[]);
    let chunked = run(kind, data, &cuts);
    assert_eq!(summary(&whole), summary(&chunked));
    for e in whole.iter().filter_map(|e| e.as_ref().err()) {
        if let Some(off) = e.offset() {
            assert!(
                off <= data.len() as u64,
                "offset {off} past the end ({})",
                data.len()
            );
        }
    }
});
