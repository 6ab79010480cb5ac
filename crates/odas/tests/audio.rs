//! Audio demux and the slot-to-track join.
mod common;
use odas::{AudioDemux, AudioHop, SampleFormat, TrackJoiner};

fn interleaved_s16(hops: usize, ch: usize, n: usize) -> Vec<u8> {
    let mut out = Vec::new();
    for h in 0..hops {
        for f in 0..n {
            for c in 0..ch {
                let v = (h as i32 * 1000 + c as i32 * 100 + f as i32 - 3000) as i16;
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    out
}

#[test]
fn s16_demux_is_chunking_invariant_and_scaled() {
    let data = interleaved_s16(5, 3, 128);
    let mut whole = Vec::new();
    AudioDemux::new(3, 128, SampleFormat::S16Le)
        .unwrap()
        .feed(&data, &mut whole);
    let mut d = AudioDemux::new(3, 128, SampleFormat::S16Le).unwrap();
    let mut pieces = Vec::new();
    for c in data.chunks(77) {
        d.feed(c, &mut pieces);
    }
    assert!(d.finish().is_none());
    assert_eq!(whole, pieces);
    assert_eq!(whole.len(), 5);
    let h: &AudioHop = &whole[2];
    assert_eq!((h.hop_index, h.timestamp()), (2, 3));
    assert_eq!(h.channel(1)[5], (2000 + 100 + 5 - 3000) as f32 / 32768.0);
}

#[test]
fn s32_demux_and_partial_hop() {
    let mut data = Vec::new();
    for f in 0..4 {
        for c in 0..2i32 {
            data.extend_from_slice(&((c * 2 - 1) * (f + 1) * (1 << 28)).to_le_bytes());
        }
    }
    data.extend_from_slice(&[1, 2, 3]);
    let mut d = AudioDemux::new(2, 4, SampleFormat::S32Le).unwrap();
    let mut out = Vec::new();
    d.feed(&data, &mut out);
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].channel(0), &[-0.125, -0.25, -0.375, -0.5]);
    assert_eq!(out[0].channel(1), &[0.125, 0.25, 0.375, 0.5]);
    let err = d.finish().unwrap().to_string();
    assert!(
        err.contains("3 of 32 bytes") && err.contains("byte 32"),
        "{err}"
    );
    assert!(AudioDemux::new(0, 128, SampleFormat::S16Le).is_err());
    assert!(SampleFormat::from_bits(24)
        .unwrap_err()
        .to_string()
        .contains("sample_bits = 24"));
}

fn hop(i: u64, ch: usize) -> AudioHop {
    AudioHop {
        hop_index: i,
        channels: ch,
        hop_size: 2,
        samples: (0..ch * 2).map(|k| (i * 10 + k as u64) as f32).collect(),
    }
}

#[test]
fn audio_follows_the_track_when_slots_change_owner() {
    let mut j = TrackJoiner::new(16);
    let mut out = Vec::new();
    // Audio runs ahead of SST: held until its SST message arrives.
    j.push_audio(hop(0, 2), &mut out);
    j.push_audio(hop(1, 2), &mut out);
    assert!(out.is_empty());
    j.push_sst(1, vec![5, 0], &mut out);
    j.push_sst(2, vec![0, 5], &mut out); // track 5 moved from slot 0 to slot 1
    assert_eq!(out.len(), 2);
    assert_eq!(out[0].track(5).unwrap(), out[0].hop.channel(0));
    assert_eq!(out[1].track(5).unwrap(), out[1].hop.channel(1));
    assert!(
        out[1].track(0).is_none(),
        "id 0 is an empty slot, not a track"
    );
    // SST ahead of audio: released at once.
    j.push_sst(3, vec![7, 5], &mut out);
    j.push_audio(hop(2, 2), &mut out);
    assert_eq!(out[2].track_ids.as_deref(), Some(&[7, 5][..]));
    // An audio hop whose SST message was lost is released unmatched once a later one arrives.
    j.push_audio(hop(3, 2), &mut out);
    j.push_audio(hop(4, 2), &mut out);
    j.push_sst(6, vec![1, 2], &mut out);
    assert_eq!(out.len(), 5);
    assert_eq!(out[3].track_ids, None);
    assert_eq!(out[4].track_ids, None);
    // The window bounds what waits.
    let mut j = TrackJoiner::new(3);
    let mut out = Vec::new();
    for i in 0..10 {
        j.push_audio(hop(i, 1), &mut out);
    }
    assert_eq!(out.len(), 7);
    j.flush(&mut out);
    assert_eq!(
        out.iter().map(|t| t.hop.hop_index).collect::<Vec<_>>(),
        (0..10).collect::<Vec<_>>()
    );
}

fn run(
    j: &mut TrackJoiner,
    conn: u64,
    hops: std::ops::Range<u64>,
    out: &mut Vec<odas::TrackAudio>,
) {
    for i in hops {
        j.push_audio_from(conn, hop(i, 1), out);
    }
}

#[test]
fn after_an_odas_restart_audio_never_takes_the_old_runs_ids() {
    let mut j = TrackJoiner::new(1024);
    let mut out = Vec::new();
    for ts in 1..=500 {
        j.push_sst_from(1, ts, vec![7], &mut out);
    }
    run(&mut j, 1, 0..500, &mut out);
    assert!(out.iter().all(|a| a.track_ids.as_deref() == Some(&[7][..])));
    out.clear();
    // ODAS restarts; its new audio connection is read before its new SST connection.
    run(&mut j, 2, 0..20, &mut out);
    assert!(out.is_empty(), "held until SST starts over");
    for ts in 1..=20 {
        j.push_sst_from(2, ts, vec![9], &mut out);
    }
    assert_eq!(out.len(), 20);
    assert!(
        out.iter().all(|a| a.track_ids.as_deref() == Some(&[9][..])),
        "the new run's ids"
    );
}

#[test]
fn audio_that_reconnects_without_a_restart_is_unmatched_not_wrong() {
    let mut j = TrackJoiner::new(64);
    let mut out = Vec::new();
    for ts in 1..=500 {
        j.push_sst_from(1, ts, vec![ts], &mut out);
    }
    run(&mut j, 1, 0..500, &mut out);
    out.clear();
    // Every socket drops and reconnects; audio's hop count starts over while SST goes on.
    run(&mut j, 2, 0..100, &mut out);
    for ts in 501..=600 {
        j.push_sst_from(2, ts, vec![ts], &mut out);
    }
    j.flush_from(2, &mut out);
    assert_eq!(out.len(), 100);
    assert!(out.iter().all(|a| a.track_ids.is_none()));
}

#[test]
fn a_restart_with_sst_far_ahead_of_audio_still_pairs() {
    let mut j = TrackJoiner::new(4096);
    let mut out = Vec::new();
    for ts in 1..=100 {
        j.push_sst_from(1, ts, vec![1], &mut out);
    }
    run(&mut j, 1, 0..100, &mut out);
    // ODAS restarts; its SST runs 600 hops ahead of its audio (a loaded reader).
    for ts in 1..=600 {
        j.push_sst_from(2, ts, vec![2], &mut out);
    }
    out.clear();
    run(&mut j, 2, 0..600, &mut out);
    assert_eq!(out.len(), 600);
    assert!(out.iter().all(|a| a.track_ids.as_deref() == Some(&[2][..])));
}
