//! The field is exact under motion: no blur, no border pull-in, triangulation from parallax.

mod common;

use bev_field::{render::cell_center, warp_grid, Bearing, BevField, Channel, FieldConfig};
use common::*;
use rand::{rngs::StdRng, SeedableRng};
use rand_distr::{Distribution, Normal};

const SOURCE: (f64, f64) = (2.5, 4.0);

/// Drive a 5 m curve (600 ticks at 10 Hz) observing SOURCE; returns the field and the record.
fn drive_curve(cfg: &FieldConfig, kappa: f64) -> (BevField, Vec<Obs>) {
    let mut field = BevField::new(cfg.clone()).unwrap();
    let mut obs = Vec::new();
    let (v, w) = (5.0 / 600.0, 0.6 / 600.0 * 10.0); // 5 m of travel, ~34 deg of turn overall
    for _ in 0..600 {
        let pose = field.pose();
        let theta = bearing_from(pose, SOURCE.0, SOURCE.1);
        field
            .observe(&[Bearing::new(theta, kappa, Channel::Attract)])
            .unwrap();
        obs.push(Obs { pose, theta, kappa });
        field.predict(v, 0.0, w * 0.1, 0.1).unwrap();
    }
    (field, obs)
}

fn no_decay() -> FieldConfig {
    FieldConfig {
        half_life_s: f64::INFINITY,
        ..FieldConfig::default()
    }
}

#[test]
fn stored_evidence_equals_direct_evaluation_after_a_long_drive() {
    let cfg = no_decay();
    let (field, obs) = drive_curve(&cfg, 20.0);
    let (grid, m, x0, y0) = field.store_grid(Channel::Attract);
    let mut worst = 0f64;
    let mut checked = 0;
    for j in 0..m {
        for i in 0..m {
            let (x, y) = (
                x0 + i as f64 * cfg.resolution,
                y0 + j as f64 * cfg.resolution,
            );
            if (x - SOURCE.0).hypot(y - SOURCE.1) > 1.0 {
                continue;
            }
            let want = direct_at(&cfg, &obs, x, y);
            let got = grid[j * m + i] as f64;
            // relative to the magnitude that was accumulated (f32 sums of 600 terms)
            worst = worst.max((got - want).abs() / want.abs().max(1.0));
            checked += 1;
        }
    }
    assert!(checked > 150, "checked {checked} cells");
    assert!(
        worst < 1e-3,
        "stored grid deviates from direct evaluation by {worst:e} (relative)"
    );
}

/// The robot-centric view is rendered from exact evidence once per tick and never fed back. At the
/// final pose it matches the direct evaluation of every bearing from the pose it was observed at:
/// the posterior within 1e-3 everywhere, while the plain warp-every-tick field is far off. (The
/// log-odds themselves carry one bilinear interpolation, which the posterior check bounds; the
/// store, where no interpolation happens, is checked to 1e-3 above.)
#[test]
fn rendered_view_does_not_blur_with_repetition() {
    let cfg = no_decay();
    // kappa 1 per bearing at 10 Hz for 60 s: a belief a few cells wide, like ODAS-driven ones.
    let (mut field, obs) = drive_curve(&cfg, 1.0);
    let pose = field.pose();
    let n = cfg.size;
    let view = field.view().to_vec();
    let attract = &view[n * n..2 * n * n];

    // Plain variant: robot-centric grid warped (bilinear) at every tick.
    let mut plain = vec![cfg.prior as f32; n * n];
    let mut tmp = vec![0f32; n * n];
    let w = cfg.effective_sample_factor;
    for (k, o) in obs.iter().enumerate() {
        for iy in 0..n {
            for ix in 0..n {
                let (x, y) = (
                    cell_center(ix, n, cfg.resolution),
                    cell_center(iy, n, cfg.resolution),
                );
                let r = x.hypot(y);
                let e = if r >= cfg.min_range && r <= cfg.max_range {
                    w * o.kappa * ((y.atan2(x) - o.theta).cos() - 1.0)
                } else {
                    -w * o.kappa
                };
                plain[iy * n + ix] += e as f32;
            }
        }
        let next = obs.get(k + 1).map(|p| p.pose).unwrap_or(pose);
        let (dx, dy) = to_robot(o.pose, next.0, next.1);
        let dyaw = next.2 - o.pose.2;
        let fill = -((k + 1) as f64) * w * o.kappa;
        warp_grid(
            &plain,
            n,
            cfg.resolution,
            (dx, dy, dyaw),
            fill as f32,
            &mut tmp,
        )
        .unwrap();
        std::mem::swap(&mut plain, &mut tmp);
    }

    let want: Vec<f64> = (0..n * n)
        .map(|k| {
            let (x, y) = view_cell_world(&cfg, pose, k % n, k / n);
            direct_at(&cfg, &obs, x, y)
        })
        .collect();
    let softmax = |l: &[f64]| -> Vec<f64> {
        let mx = l.iter().cloned().fold(f64::MIN, f64::max);
        let z: f64 = l.iter().map(|v| (v - mx).exp()).sum();
        l.iter().map(|v| (v - mx).exp() / z).collect()
    };
    let p_want = softmax(&want);
    let p_plain = softmax(&plain.iter().map(|&v| v as f64).collect::<Vec<_>>());
    let p_ours = field.posterior(Channel::Attract);
    let (mut err_ours, mut err_plain, mut near) = (0f64, 0f64, 0usize);
    let (mut lerr_ours, mut lerr_plain) = (0f64, 0f64);
    for k in 0..n * n {
        err_ours = err_ours.max((p_ours[k] as f64 - p_want[k]).abs());
        err_plain = err_plain.max((p_plain[k] - p_want[k]).abs());
        let (x, y) = view_cell_world(&cfg, pose, k % n, k / n);
        if (x - SOURCE.0).hypot(y - SOURCE.1) <= 1.0 {
            near += 1;
            lerr_ours = lerr_ours.max((attract[k] as f64 - want[k]).abs());
            lerr_plain = lerr_plain.max((plain[k] as f64 - want[k]).abs());
        }
    }
    println!("posterior: ours {err_ours:.2e} plain {err_plain:.2e}; log-odds near source: ours {lerr_ours:.3} plain {lerr_plain:.3}");
    assert!(near > 150);
    assert!(err_ours < 1e-3, "posterior deviates by {err_ours}");
    assert!(
        err_plain > 10.0 * err_ours,
        "plain {err_plain} vs ours {err_ours}"
    );
    assert!(
        lerr_plain > 10.0 * lerr_ours,
        "plain {lerr_plain} vs ours {lerr_ours}"
    );
    // the belief is sharp enough that the test means something
    let r = field.readouts()[1];
    assert!(
        r.covariance[0][0].sqrt() < 1.0 && r.covariance[1][1].sqrt() < 1.0,
        "{r:?}"
    );
}

fn world_centroid(field: &mut BevField) -> (f64, f64) {
    let pose = field.pose();
    let r = field.readouts()[Channel::Attract.index()];
    to_world(pose, r.centroid[0], r.centroid[1])
}

#[test]
fn turning_does_not_pull_the_centroid_to_the_border() {
    let cfg = FieldConfig::default();
    let mut field = BevField::new(cfg).unwrap();
    let source = (4.0, 0.5);
    let mut rng = StdRng::seed_from_u64(7);
    let noise = Normal::new(0.0, 3f64.to_radians()).unwrap();
    // converge: drive 2 m sideways while observing
    for _ in 0..40 {
        let pose = field.pose();
        let theta = bearing_from(pose, source.0, source.1) + noise.sample(&mut rng);
        field
            .observe(&[Bearing::new(theta, 100.0, Channel::Attract)])
            .unwrap();
        field.predict(0.0, 0.05, 0.0, 0.1).unwrap();
    }
    let before = world_centroid(&mut field);
    // 15 deg turn plus 1 m of travel, in ten steps, no observations
    for _ in 0..10 {
        field.predict(0.1, 0.0, 1.5f64.to_radians(), 0.1).unwrap();
    }
    let after = world_centroid(&mut field);
    let moved = (after.0 - before.0).hypot(after.1 - before.1);
    assert!(
        moved < 0.3,
        "centroid moved {moved:.3} m: {before:?} -> {after:?}"
    );
}

fn triangulate(baseline: f64, seed: u64, w: f64) -> (f64, f64) {
    let cfg = FieldConfig {
        effective_sample_factor: w,
        ..FieldConfig::default()
    };
    let mut field = BevField::new(cfg).unwrap();
    let source = (4.0, 0.0);
    let mut rng = StdRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 3f64.to_radians()).unwrap();
    let kappa = 1.0 / 3f64.to_radians().powi(2);
    let n = 40;
    field.predict(0.0, -baseline / 2.0, 0.0, 0.0).unwrap();
    for _ in 0..n {
        let pose = field.pose();
        let theta = bearing_from(pose, source.0, source.1) + noise.sample(&mut rng);
        field
            .observe(&[Bearing::new(theta, kappa, Channel::Attract)])
            .unwrap();
        field
            .predict(0.0, baseline / (n - 1) as f64, 0.0, 0.1)
            .unwrap();
    }
    let (cx, cy) = world_centroid(&mut field);
    let r = field.readouts()[Channel::Attract.index()];
    // spread along the line of sight (range direction)
    let (c, s) = (r.bearing.cos(), r.bearing.sin());
    let cov = r.covariance;
    let var_range = c * c * cov[0][0] + 2.0 * c * s * cov[0][1] + s * s * cov[1][1];
    ((cx - source.0).hypot(cy - source.1), var_range.sqrt())
}

/// Independent 3 deg bearings (effective-sample factor 1, since the draws are independent) over a
/// 2 m baseline triangulate; from one pose they leave the range open. With the default factor
/// (for correlated 10 Hz ODAS bearings) the belief stays wider but still centred near the source.
#[test]
fn parallax_triangulates_and_one_pose_does_not() {
    for seed in 0..5 {
        let (err, spread) = triangulate(2.0, seed, 1.0);
        assert!(
            err < 0.5,
            "seed {seed}: centroid error {err:.3} m (spread {spread:.3})"
        );
        let (_, spread_one) =
            triangulate(0.0, seed, FieldConfig::default().effective_sample_factor);
        assert!(
            spread_one > 1.5,
            "seed {seed}: one-pose range spread {spread_one:.3} m"
        );
        let (err_t, spread_t) =
            triangulate(2.0, seed, FieldConfig::default().effective_sample_factor);
        assert!(
            spread_t > 1.2 * spread,
            "tempering must widen the belief: {spread_t} vs {spread}"
        );
        assert!(
            err_t < 0.75,
            "seed {seed}: tempered centroid error {err_t:.3} m"
        );
    }
}
