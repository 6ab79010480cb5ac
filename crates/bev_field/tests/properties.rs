//! Property and unit tests of the field's math: warp, decay, softmax, ridge, config.

mod common;

use bev_field::{readout, warp_grid, Bearing, BevField, Channel, FieldConfig, FieldError};
use common::*;
use proptest::prelude::*;

const N: usize = 32;
const RES: f64 = 0.25;

fn smooth_grid(a: f64, b: f64, c: f64) -> Vec<f32> {
    (0..N * N)
        .map(|k| {
            let (x, y) = ((k % N) as f64 * RES, (k / N) as f64 * RES);
            (a * (0.7 * x).sin() + b * (0.5 * y).cos() + c * (0.3 * (x - y)).sin()) as f32
        })
        .collect()
}

proptest! {
    #[test]
    fn warp_by_identity_is_identity(vals in prop::collection::vec(-50.0f32..0.0, N * N)) {
        let mut out = vec![0f32; N * N];
        warp_grid(&vals, N, RES, (0.0, 0.0, 0.0), -99.0, &mut out).unwrap();
        prop_assert_eq!(out, vals);
    }

    #[test]
    fn whole_cell_translation_moves_values_exactly(
        vals in prop::collection::vec(-50.0f32..0.0, N * N), di in -5i64..6, dj in -5i64..6,
    ) {
        let mut out = vec![0f32; N * N];
        warp_grid(&vals, N, RES, (di as f64 * RES, dj as f64 * RES, 0.0), -99.0, &mut out).unwrap();
        for iy in 0..N as i64 {
            for ix in 0..N as i64 {
                let (sx, sy) = (ix + di, iy + dj);
                let want = if (0..N as i64).contains(&sx) && (0..N as i64).contains(&sy) {
                    vals[(sy * N as i64 + sx) as usize]
                } else {
                    -99.0
                };
                prop_assert_eq!(out[(iy * N as i64 + ix) as usize], want);
            }
        }
    }

    #[test]
    fn rotating_there_and_back_preserves_the_field(
        a in 0.5f64..3.0, b in 0.5f64..3.0, c in 0.5f64..3.0, angle in -0.8f64..0.8,
    ) {
        let src = smooth_grid(a, b, c);
        let (mut mid, mut back) = (vec![0f32; N * N], vec![0f32; N * N]);
        warp_grid(&src, N, RES, (0.0, 0.0, angle), 0.0, &mut mid).unwrap();
        warp_grid(&mid, N, RES, (0.0, 0.0, -angle), 0.0, &mut back).unwrap();
        // away from the border: the central disc that never leaves the grid
        let half = N as f64 / 2.0 - 0.5;
        let scale = a + b + c;
        for iy in 0..N {
            for ix in 0..N {
                let r = ((ix as f64 - half).powi(2) + (iy as f64 - half).powi(2)).sqrt();
                if r < half - 2.0 {
                    let d = (back[iy * N + ix] - src[iy * N + ix]).abs() as f64;
                    // two bilinear passes on a field with curvature <= 0.5 scale / cell^2
                    prop_assert!(d < 0.1 * scale, "cell ({ix},{iy}) differs by {d}");
                }
            }
        }
    }

    #[test]
    fn softmax_sums_to_one(vals in prop::collection::vec(-80.0f32..40.0, 64)) {
        let mut p = vec![0f32; 64];
        readout::posterior(&vals, &mut p);
        let s: f64 = p.iter().map(|&v| v as f64).sum();
        prop_assert!((s - 1.0).abs() < 1e-5);
        prop_assert!(p.iter().all(|&v| v >= 0.0));
    }

    #[test]
    fn rotating_the_robot_rotates_the_readout(angle in -3.0f64..3.0) {
        // A belief in the world does not change when the robot turns in place; its
        // robot-frame bearing turns by minus the angle and its range stays.
        let cfg = FieldConfig::default();
        let mut f = BevField::new(cfg).unwrap();
        for k in 0..30 {
            let pose = f.pose();
            let th = bearing_from(pose, 2.5, 1.5);
            f.observe(&[Bearing::new(th, 200.0, Channel::Attract)]).unwrap();
            f.predict(0.0, if k < 29 { 0.1 } else { 0.0 }, 0.0, 0.1).unwrap();
        }
        let before = f.readouts()[1];
        f.predict(0.0, 0.0, angle, 0.0).unwrap();
        let after = f.readouts()[1];
        let wrap = |a: f64| (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
        prop_assert!(wrap(after.bearing - (before.bearing - angle)).abs() < 0.02);
        prop_assert!((after.range - before.range).abs() < 0.05, "{} vs {}", after.range, before.range);
    }
}

#[test]
fn decay_halves_evidence_after_one_half_life() {
    let cfg = FieldConfig {
        half_life_s: 2.0,
        ..FieldConfig::default()
    };
    let mut f = BevField::new(cfg.clone()).unwrap();
    f.observe(&[Bearing::new(0.5, 40.0, Channel::Neutral)])
        .unwrap();
    let before = f.view().to_vec();
    for _ in 0..20 {
        f.predict(0.0, 0.0, 0.0, 0.1).unwrap();
    }
    let after = f.view().to_vec();
    for (a, b) in after.iter().zip(&before) {
        assert!(
            (a - 0.5 * b).abs() <= 1e-4 * b.abs().max(1.0),
            "{a} vs half of {b}"
        );
    }
    assert!((f.unobserved_level()[2] - 0.5 * -(0.5 * 40.0)).abs() < 1e-9);
}

#[test]
fn one_bearing_gives_a_ridge_uniform_in_range() {
    let cfg = FieldConfig::default();
    let n = cfg.size;
    let mut f = BevField::new(cfg.clone()).unwrap();
    f.observe(&[Bearing::new(
        std::f64::consts::FRAC_PI_4,
        80.0,
        Channel::Attract,
    )])
    .unwrap();
    let view = f.view()[n * n..2 * n * n].to_vec();
    // cells on the diagonal ix = iy (bearing exactly 45 deg) inside the sensing annulus
    let on_ray: Vec<f32> = (n / 2..n)
        .filter(|&i| {
            let r = bev_field::render::cell_center(i, n, cfg.resolution) * 2f64.sqrt();
            r >= cfg.min_range && r <= cfg.max_range
        })
        .map(|i| view[i * n + i])
        .collect();
    assert!(on_ray.len() > 40);
    for v in &on_ray {
        assert!(v.abs() < 1e-4, "ridge value {v} should be the maximum 0");
    }
    // and off the ray the evidence is lower
    assert!(view[(n / 2 + 10) * n + n - 5] < -5.0);
}

#[test]
fn config_errors_name_the_field_and_value() {
    let cases: Vec<(FieldConfig, &str)> = vec![
        (
            FieldConfig {
                size: 2,
                ..Default::default()
            },
            "`size` = 2",
        ),
        (
            FieldConfig {
                resolution: -1.0,
                ..Default::default()
            },
            "`resolution` = -1",
        ),
        (
            FieldConfig {
                half_life_s: 0.0,
                ..Default::default()
            },
            "`half_life_s` = 0",
        ),
        (
            FieldConfig {
                clamp_min: 1.0,
                ..Default::default()
            },
            "`clamp_min` = 1",
        ),
        (
            FieldConfig {
                max_range: 0.1,
                ..Default::default()
            },
            "`max_range` = 0.1",
        ),
        (
            FieldConfig {
                effective_sample_factor: 2.0,
                ..Default::default()
            },
            "`effective_sample_factor` = 2",
        ),
        (
            FieldConfig {
                kappa_max: f64::NAN,
                ..Default::default()
            },
            "`kappa_max` = NaN",
        ),
    ];
    for (cfg, want) in cases {
        let err = BevField::new(cfg).err().expect("must fail");
        assert!(
            err.to_string().contains(want),
            "{err} should contain {want}"
        );
    }
}

#[test]
fn non_finite_input_is_rejected() {
    let mut f = BevField::new(FieldConfig::default()).unwrap();
    let e = f.observe(&[
        Bearing::new(0.0, 1.0, Channel::Agnostic),
        Bearing::new(f64::NAN, 1.0, Channel::Agnostic),
    ]);
    assert!(
        matches!(e, Err(FieldError::NonFinite { ref field, .. }) if field == "theta[1]"),
        "{e:?}"
    );
    assert!(f.predict(f64::INFINITY, 0.0, 0.0, 0.1).is_err());
    assert!(f.predict(0.0, 0.0, 0.0, -1.0).is_err());
    assert!(f
        .observe(&[Bearing::new(0.0, -1.0, Channel::Agnostic)])
        .is_err());
}

#[test]
fn kappa_mapping_is_monotone_and_floored() {
    let cfg = FieldConfig::default();
    assert_eq!(cfg.kappa_for_strength(cfg.strength_floor), 0.0);
    assert_eq!(cfg.kappa_for_strength(0.0), 0.0);
    assert_eq!(cfg.kappa_for_strength(f64::NAN), 0.0);
    assert!((cfg.kappa_for_strength(1.0) - cfg.kappa_max).abs() < 1e-12);
    let mut last = 0.0;
    for k in 1..=100 {
        let v = cfg.kappa_for_strength(k as f64 / 100.0);
        assert!(v >= last);
        last = v;
    }
}

#[test]
fn ray_maps_peak_on_the_bearing() {
    let cfg = FieldConfig::default();
    let n = cfg.size;
    let f = BevField::new(cfg).unwrap();
    let maps = f
        .ray_maps(&[Bearing::new(0.0, 50.0, Channel::Neutral)])
        .unwrap();
    let neutral = &maps[2 * n * n..];
    assert!(maps[..2 * n * n].iter().all(|&v| v == 0.0));
    // cell just right of the robot on +x (y = +res/2: nearly on the ray)
    let on = neutral[(n / 2) * n + n - 10];
    let off = neutral[(n - 10) * n + n / 2];
    assert!(on > 0.9 && off < 1e-6, "on {on} off {off}");
    assert!(neutral.iter().all(|&v| (0.0..=1.0).contains(&v)));
    // many bearings at random angles, high kappa: still never above 1
    let many: Vec<Bearing> = (0..50)
        .map(|k| Bearing::new(k as f64 * 0.1237, 500.0, Channel::Attract))
        .collect();
    assert!(f
        .ray_maps(&many)
        .unwrap()
        .iter()
        .all(|&v| (0.0..=1.0).contains(&v)));
}
