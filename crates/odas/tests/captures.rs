//! The four real ODAS captures parse completely and match their READMEs.
mod common;
use std::collections::BTreeMap;

use common::{scene, SCENES};
use odas::{read_capture, CaptureOptions, Extrinsic, OdasConfig};

fn array_frame() -> CaptureOptions {
    CaptureOptions {
        config: OdasConfig {
            extrinsic: Extrinsic::IDENTITY,
            ..Default::default()
        },
        ..Default::default()
    }
}

#[test]
fn every_capture_parses_exactly() {
    for name in SCENES {
        let cap = read_capture(scene(name), &CaptureOptions::default()).unwrap();
        assert!(cap.errors.is_empty(), "{name}: {:?}", cap.errors);
        assert_eq!(cap.ssl.len(), 1501, "{name} SSL");
        assert_eq!(cap.sst.len(), 1501, "{name} SST");
        let audio = cap.audio.as_ref().unwrap();
        assert_eq!(audio.channels, 4);
        assert_eq!(audio.frames(), 192128, "{name} audio frames");
        for (i, (a, b)) in cap.ssl.iter().zip(&cap.sst).enumerate() {
            assert_eq!(a.timestamp, i as u64 + 1);
            assert_eq!(b.timestamp, i as u64 + 1);
            assert_eq!(a.pots.len(), 4);
            assert_eq!(b.slots.len(), 4);
        }
        // The first SSL message is the dummy (0,0,1), E=0.
        let p = cap.ssl[0].pots[0];
        assert_eq!((p.x, p.y, p.z, p.energy), (0.0, 0.0, 1.0, 0.0));
    }
}

/// (id, slot, first timeStamp, last timeStamp) from the README tables.
fn readme_tracks(name: &str) -> Vec<(u64, usize, u64, u64)> {
    match name {
        "caller_only" => vec![(4, 0, 153, 1312)],
        "caller_vs_phone" => vec![(4, 0, 202, 1444)],
        "caller_vs_speaker" => vec![(6, 0, 90, 1491), (7, 1, 258, 1492), (9, 2, 581, 1491)],
        "rotating_caller" => vec![(1, 0, 78, 1501)],
        _ => unreachable!(),
    }
}

#[test]
fn sst_tracks_match_the_readme_tables() {
    for name in SCENES {
        let cap = read_capture(scene(name), &CaptureOptions::default()).unwrap();
        let mut seen: BTreeMap<u64, (usize, u64, u64)> = BTreeMap::new();
        for m in &cap.sst {
            for (slot, s) in m.slots.iter().enumerate() {
                if s.id == 0 {
                    assert_eq!(s.tag, "");
                    continue;
                }
                assert_eq!(s.tag, "dynamic");
                let e = seen.entry(s.id).or_insert((slot, m.timestamp, m.timestamp));
                assert_eq!(e.0, slot, "{name}: track {} changed slot", s.id);
                e.2 = m.timestamp;
            }
        }
        let got: Vec<_> = seen
            .into_iter()
            .map(|(id, (slot, a, b))| (id, slot, a, b))
            .collect();
        assert_eq!(got, readme_tracks(name), "{name}");
    }
}

#[test]
fn caller_only_tracks_lie_on_the_caller() {
    let cap = read_capture(scene("caller_only"), &array_frame()).unwrap();
    let cfg = OdasConfig {
        extrinsic: Extrinsic::IDENTITY,
        ..Default::default()
    };
    let (mut n, mut near) = (0, 0);
    for m in &cap.sst {
        for s in m.slots.iter().filter(|s| s.id != 0) {
            let b = cfg.bearing(s.x, s.y, s.z).unwrap();
            let err = (b.azimuth.to_degrees() - 60.0 + 540.0).rem_euclid(360.0) - 180.0;
            n += 1;
            near += (err.abs() <= 10.0) as usize;
        }
    }
    assert_eq!(n, 1160, "track-hops (README)");
    assert!(
        near as f64 >= 0.95 * n as f64,
        "{near} of {n} within 10 deg"
    );
}

#[test]
fn audio_follows_sst_slots() {
    let cap = read_capture(scene("caller_vs_speaker"), &CaptureOptions::default()).unwrap();
    let a = cap.audio.unwrap();
    let n = a.hop_size;
    let mut occupied_nonzero = 0usize;
    let mut empty_zero = 0usize;
    let mut empty_total = 0usize;
    for hop in 0..a.hops {
        let ts = hop as u64 + 1;
        let msg = &cap.sst[hop];
        assert_eq!(msg.timestamp, ts);
        for ch in 0..a.channels {
            assert_eq!(a.track_ids[hop * a.channels + ch], msg.slots[ch].id);
            let x = &a.samples[(hop * a.channels + ch) * n..(hop * a.channels + ch + 1) * n];
            let energy: f32 = x.iter().map(|v| v * v).sum();
            if msg.slots[ch].id != 0 {
                occupied_nonzero += (energy > 0.0) as usize;
            } else {
                empty_total += 1;
                empty_zero += (energy == 0.0) as usize;
            }
        }
    }
    // Empty slots are exact zeros except the one last hop after a track leaves (README).
    assert!(
        empty_total - empty_zero <= 8,
        "{} nonzero empty-slot hops",
        empty_total - empty_zero
    );
    assert_eq!(
        occupied_nonzero, 3548,
        "occupied track-hops carry audio (README: 3548)"
    );
}

#[test]
fn derived_time_and_paper_extrinsic() {
    let cfg = OdasConfig::default();
    assert!((cfg.time_of(125) - 1.0).abs() < 1e-12);
    assert!((cfg.time_of(1) - 0.008).abs() < 1e-12);
    // Paper robot: yaw 180 deg, so an array-frame bearing of +60 deg is -120 deg from base_link.
    let (az, el) = (60f64.to_radians(), 10f64.to_radians());
    let b = cfg
        .bearing(az.cos() * el.cos(), az.sin() * el.cos(), el.sin())
        .unwrap();
    assert!(
        (b.azimuth.to_degrees() + 120.0).abs() < 1e-9,
        "{}",
        b.azimuth.to_degrees()
    );
    assert!((b.elevation.to_degrees() - 10.0).abs() < 1e-9);
    assert!(!b.near_vertical);
    assert!(cfg.bearing(0.0, 0.0, 1.0).unwrap().near_vertical);
    assert!(cfg.bearing(0.0, 0.0, 0.0).is_none());
    assert_eq!(Extrinsic::paper_robot().translation, [-0.25, 0.0, 0.30]);
    // A pitch rotates directions too: pitch +90 deg maps array +x onto base -z.
    let pitched = OdasConfig {
        extrinsic: Extrinsic {
            pitch: std::f64::consts::FRAC_PI_2,
            ..Extrinsic::IDENTITY
        },
        ..cfg
    };
    assert!(
        (pitched
            .bearing(1.0, 0.0, 0.0)
            .unwrap()
            .elevation
            .to_degrees()
            + 90.0)
            .abs()
            < 1e-6
    );
}

#[test]
fn acceptance_is_active_and_not_near_vertical() {
    use odas::{accepted, Pot, Slot};
    let cfg = OdasConfig::default();
    let slot = |id: u64, activity: f64, z: f64| Slot {
        id,
        tag: "dynamic".into(),
        x: 1.0,
        y: 0.0,
        z,
        activity,
    };
    assert!(cfg.slot_accepted(&slot(3, 0.9, 0.1)));
    assert!(
        !cfg.slot_accepted(&slot(0, 0.9, 0.1)),
        "an empty slot is never evidence"
    );
    assert!(
        !cfg.slot_accepted(&slot(3, 0.0, 0.1)),
        "a quiet slot is inactive"
    );
    assert!(!cfg.slot_accepted(&slot(3, 0.9, 10.0)), "near-vertical");
    assert!(!cfg.slot_accepted(&slot(3, f64::NAN, 0.1)));
    let pot = |energy: f64, z: f64| Pot {
        x: 1.0,
        y: 0.0,
        z,
        energy,
    };
    assert!(cfg.pot_accepted(&pot(0.9, 0.1)));
    assert!(!cfg.pot_accepted(&pot(0.01, 0.1)), "below min_energy");
    assert!(!cfg.pot_accepted(&pot(0.9, 10.0)), "near-vertical");
    // the rule itself
    assert!(accepted(false, false));
    assert!(!accepted(true, false) && !accepted(false, true) && !accepted(true, true));
}
