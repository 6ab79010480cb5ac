//! RRT* in continuous space over a [`Costmap`].
//!
//! Each iteration samples a point (the goal with probability `goal_bias`, else uniform in the
//! sampling region), extends the nearest tree node towards it by at most `step_size`, picks the
//! cheapest collision-free parent among the k nearest nodes and rewires those neighbours through
//! the new node when that is cheaper (Karaman and Frazzoli 2011; OMPL's k-nearest variant with
//! `k = ceil(e * (1 + 1/2) * ln(n + 1))`). Edges are checked exactly against lethal cells and
//! costed by the integral of the cell cost multiplier (see [`Costmap::segment_cost`]). Nodes
//! within `step_size` of the goal with a free segment to it are goal candidates; the best
//! candidate gives the tree's path (`raw_cost`). An optional shortcut pass then replaces
//! sub-paths by straight segments when that is cheaper (greedy vertex shortcuts, then random
//! shortcuts between points on the path as in OMPL's `PathSimplifier::shortcutPath`).
//!
//! With an iteration budget and no time budget the result is a pure function of the inputs and
//! the seed; a run with more iterations extends the same tree, so `raw_cost` never increases.

use std::num::NonZero;
use std::time::Instant;

use kiddo::{MutableKdTree, SquaredEuclidean};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::costmap::Costmap;
use crate::{dist, polyline_length, Plan, PlannerError};

/// RRT* settings.
#[derive(Clone, Debug, PartialEq)]
pub struct RrtStarConfig {
    /// Longest extension, metres.
    pub step_size: f64,
    /// Probability of sampling the goal (OMPL: 0.05).
    pub goal_bias: f64,
    /// Neighbours considered for parent choice and rewiring; None: the RRT* formula
    /// `ceil(e * (1 + 1/d) * ln(n + 1))` with d = 2 and n the tree size.
    pub k_neighbors: Option<usize>,
    /// Iteration budget (one iteration = one sample).
    pub max_iterations: usize,
    /// Optional wall-time budget, seconds (makes the result depend on the machine).
    pub max_time_s: Option<f64>,
    /// Sampling region: the map bounds, or with `Some(r)` the square of half-side r around the
    /// start, cut to the map bounds.
    pub region_half_side: Option<f64>,
    /// Random shortcut attempts after the greedy vertex shortcut; None disables shortcutting.
    pub shortcut_iterations: Option<usize>,
    /// Seed of the sampler (the shortcut pass uses a separate stream of the same seed).
    pub seed: u64,
}

impl Default for RrtStarConfig {
    fn default() -> Self {
        RrtStarConfig {
            step_size: 1.5,
            goal_bias: 0.05,
            k_neighbors: None,
            max_iterations: 1000,
            max_time_s: None,
            region_half_side: None,
            shortcut_iterations: Some(100),
            seed: 0,
        }
    }
}

impl RrtStarConfig {
    pub fn validate(&self) -> Result<(), PlannerError> {
        let bad = |name, value, expected| {
            Err(PlannerError::BadParameter {
                name,
                value,
                expected,
            })
        };
        if !(self.step_size.is_finite() && self.step_size > 0.0) {
            return bad("step_size", self.step_size, "finite and > 0 (metres)");
        }
        if !(0.0..=1.0).contains(&self.goal_bias) {
            return bad("goal_bias", self.goal_bias, "in [0, 1]");
        }
        if self.k_neighbors == Some(0) {
            return bad("k_neighbors", 0.0, ">= 1 (or None for the RRT* formula)");
        }
        if self.max_iterations == 0 {
            return bad("max_iterations", 0.0, ">= 1");
        }
        if let Some(t) = self.max_time_s {
            if t.is_nan() || t <= 0.0 {
                return bad("max_time_s", t, "> 0 seconds (or None)");
            }
        }
        if let Some(r) = self.region_half_side {
            if !(r.is_finite() && r > 0.0) {
                return bad(
                    "region_half_side",
                    r,
                    "finite and > 0 metres (or None for the map bounds)",
                );
            }
        }
        Ok(())
    }
}

const NONE: u32 = u32::MAX;
/// k_rrt = e * (1 + 1 / d) for d = 2 (OMPL's `k_rrg`).
const K_RRT: f64 = std::f64::consts::E * 1.5;

/// Reusable RRT* planner (keeps its node buffers between plans).
#[derive(Clone, Debug, Default)]
pub struct RrtStar {
    config: RrtStarConfig,
    pos: Vec<[f64; 2]>,
    parent: Vec<u32>,
    cost: Vec<f64>,
    first_child: Vec<u32>,
    next_sibling: Vec<u32>,
    near: Vec<(u32, f64, f64, f64)>,
    stack: Vec<u32>,
}

impl RrtStar {
    pub fn new(config: RrtStarConfig) -> Result<Self, PlannerError> {
        config.validate()?;
        Ok(RrtStar {
            config,
            ..Default::default()
        })
    }

    pub fn config(&self) -> &RrtStarConfig {
        &self.config
    }

    /// Replace the configuration (validated).
    pub fn set_config(&mut self, config: RrtStarConfig) -> Result<(), PlannerError> {
        config.validate()?;
        self.config = config;
        Ok(())
    }

    fn add_node(&mut self, p: [f64; 2], parent: u32, cost: f64) -> u32 {
        let id = self.pos.len() as u32;
        self.pos.push(p);
        self.parent.push(parent);
        self.cost.push(cost);
        self.first_child.push(NONE);
        self.next_sibling.push(NONE);
        if parent != NONE {
            self.next_sibling[id as usize] = self.first_child[parent as usize];
            self.first_child[parent as usize] = id;
        }
        id
    }

    fn detach(&mut self, child: u32) {
        let p = self.parent[child as usize] as usize;
        let mut cur = self.first_child[p];
        if cur == child {
            self.first_child[p] = self.next_sibling[child as usize];
            return;
        }
        while cur != NONE {
            let next = self.next_sibling[cur as usize];
            if next == child {
                self.next_sibling[cur as usize] = self.next_sibling[child as usize];
                return;
            }
            cur = next;
        }
    }

    fn reparent(&mut self, child: u32, new_parent: u32, new_cost: f64) {
        self.detach(child);
        self.parent[child as usize] = new_parent;
        self.next_sibling[child as usize] = self.first_child[new_parent as usize];
        self.first_child[new_parent as usize] = child;
        let delta = new_cost - self.cost[child as usize];
        self.cost[child as usize] = new_cost;
        // propagate the (negative) change to the subtree
        self.stack.clear();
        let mut c = self.first_child[child as usize];
        while c != NONE {
            self.stack.push(c);
            c = self.next_sibling[c as usize];
        }
        while let Some(n) = self.stack.pop() {
            self.cost[n as usize] += delta;
            let mut c = self.first_child[n as usize];
            while c != NONE {
                self.stack.push(c);
                c = self.next_sibling[c as usize];
            }
        }
    }

    /// Plan from `start` to `goal` (exact points, not cell centres). `found` is false when no
    /// goal candidate was reached within the budget.
    pub fn plan(
        &mut self,
        map: &Costmap,
        start: [f64; 2],
        goal: [f64; 2],
    ) -> Result<Plan, PlannerError> {
        let t0 = Instant::now();
        map.check_point("start", start)?;
        map.check_point("goal", goal)?;
        let cfg = self.config.clone();
        let [mut x0, mut x1, mut y0, mut y1] = map.bounds();
        if let Some(r) = cfg.region_half_side {
            x0 = x0.max(start[0] - r);
            x1 = x1.min(start[0] + r);
            y0 = y0.max(start[1] - r);
            y1 = y1.min(start[1] + r);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        self.pos.clear();
        self.parent.clear();
        self.cost.clear();
        self.first_child.clear();
        self.next_sibling.clear();
        let mut tree: MutableKdTree<f64, 2> = MutableKdTree::default();
        self.add_node(start, NONE, 0.0);
        tree.add(&start, 0).expect("kd-tree insert");
        let mut goal_candidates: Vec<(u32, f64)> = Vec::new();
        if let Some(c) = (dist(start, goal) <= cfg.step_size)
            .then(|| map.segment_cost(start, goal))
            .flatten()
        {
            goal_candidates.push((0, c));
        }
        let step = cfg.step_size;
        let mut iterations = 0usize;
        for it in 0..cfg.max_iterations {
            if let Some(tmax) = cfg.max_time_s {
                if it % 16 == 0 && t0.elapsed().as_secs_f64() >= tmax {
                    break;
                }
            }
            iterations = it + 1;
            let sample = if rng.random::<f64>() < cfg.goal_bias {
                goal
            } else {
                [rng.random_range(x0..x1), rng.random_range(y0..y1)]
            };
            let nearest = tree
                .query(&sample)
                .nearest_one::<SquaredEuclidean<f64>>()
                .execute();
            let np = self.pos[nearest.item as usize];
            let d = nearest.distance.sqrt();
            if d < 1e-9 {
                continue;
            }
            let q = if d > step {
                [
                    np[0] + (sample[0] - np[0]) * step / d,
                    np[1] + (sample[1] - np[1]) * step / d,
                ]
            } else {
                sample
            };
            if map
                .cell_of(q)
                .is_none_or(|(r, c)| map.cost(r, c) == crate::LETHAL)
            {
                continue;
            }
            let n = self.pos.len();
            let k = cfg
                .k_neighbors
                .unwrap_or_else(|| (K_RRT * ((n + 1) as f64).ln()).ceil() as usize)
                .clamp(1, n);
            let near = tree
                .query(&q)
                .nearest_n::<SquaredEuclidean<f64>>(NonZero::new(k).unwrap())
                .execute();
            // (node, distance, lower bound cost[j] + distance, segment cost: NaN unchecked, inf blocked)
            self.near.clear();
            if near.iter().any(|item| item.distance < 1e-18) {
                continue; // q duplicates a node
            }
            for item in &near {
                let j = item.item;
                let d = item.distance.sqrt();
                self.near.push((j, d, self.cost[j as usize] + d, f64::NAN));
            }
            // choose the parent: segment cost >= distance (multipliers >= 1), so scan by the lower
            // bound and stop once it cannot beat the best found
            self.near.sort_unstable_by(|a, b| a.2.total_cmp(&b.2));
            let mut best: Option<(u32, f64)> = None;
            for e in self.near.iter_mut() {
                if best.is_some_and(|(_, b)| e.2 >= b) {
                    break;
                }
                let c = map
                    .segment_cost(self.pos[e.0 as usize], q)
                    .unwrap_or(f64::INFINITY);
                e.3 = c;
                let total = self.cost[e.0 as usize] + c;
                if total.is_finite() && best.is_none_or(|(_, b)| total < b) {
                    best = Some((e.0, total));
                }
            }
            let Some((par, qcost)) = best else { continue };
            let id = self.add_node(q, par, qcost);
            tree.add(&q, id).expect("kd-tree insert");
            // rewire: only neighbours whose lower bound through q improves need a segment check
            for i in 0..self.near.len() {
                let (j, d, _, c) = self.near[i];
                if j == par || qcost + d >= self.cost[j as usize] - 1e-12 {
                    continue;
                }
                let c = if c.is_nan() {
                    map.segment_cost(q, self.pos[j as usize])
                        .unwrap_or(f64::INFINITY)
                } else {
                    c
                };
                if qcost + c < self.cost[j as usize] - 1e-12 {
                    self.reparent(j, id, qcost + c);
                }
            }
            if dist(q, goal) <= step {
                if let Some(c) = map.segment_cost(q, goal) {
                    goal_candidates.push((id, c));
                }
            }
        }
        let nodes = self.pos.len();
        let best = goal_candidates
            .iter()
            .map(|&(n, c)| (n, self.cost[n as usize] + c))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((last, raw_cost)) = best else {
            return Ok(Plan::not_found(
                iterations,
                nodes,
                t0.elapsed().as_secs_f64(),
            ));
        };
        let mut points = vec![goal];
        let mut n = last;
        while n != NONE {
            points.push(self.pos[n as usize]);
            n = self.parent[n as usize];
        }
        points.reverse();
        if dist(points[points.len() - 2], goal) < 1e-12 {
            points.pop(); // the last node sits on the goal
            points.pop();
            points.push(goal);
        }
        if let Some(shortcuts) = cfg.shortcut_iterations {
            let mut srng = ChaCha8Rng::seed_from_u64(cfg.seed);
            srng.set_stream(1);
            points = shortcut(map, points, shortcuts, &mut srng);
        }
        let cost = map
            .polyline_cost(&points)
            .expect("planned path stays collision-free");
        Ok(Plan {
            found: true,
            length: polyline_length(&points),
            points,
            cost,
            raw_cost,
            iterations,
            nodes,
            elapsed_s: t0.elapsed().as_secs_f64(),
        })
    }
}

/// Greedy vertex shortcut, then `random` random shortcuts between points on two segments.
/// Every accepted change is collision-free and lowers the cost.
fn shortcut(
    map: &Costmap,
    mut pts: Vec<[f64; 2]>,
    random: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<[f64; 2]> {
    let seg = |a, b| map.segment_cost(a, b).expect("path segment is free");
    // greedy: from each kept vertex jump to the furthest later vertex it sees more cheaply
    let mut prefix = vec![0.0];
    for w in pts.windows(2) {
        prefix.push(prefix.last().unwrap() + seg(w[0], w[1]));
    }
    let mut out = vec![pts[0]];
    let mut i = 0;
    while i + 1 < pts.len() {
        let mut next = i + 1;
        for j in (i + 2..pts.len()).rev() {
            if map
                .segment_cost(pts[i], pts[j])
                .is_some_and(|c| c < prefix[j] - prefix[i] - 1e-12)
            {
                next = j;
                break;
            }
        }
        out.push(pts[next]);
        i = next;
    }
    pts = out;
    // random shortcuts between interior points of segments ia < ib
    for _ in 0..random {
        let m = pts.len() - 1; // segments
        if m < 2 {
            break;
        }
        let ia = rng.random_range(0..m);
        let ib = rng.random_range(0..m);
        let (ia, ib) = if ia < ib {
            (ia, ib)
        } else if ib < ia {
            (ib, ia)
        } else {
            continue;
        };
        let ta: f64 = rng.random();
        let tb: f64 = rng.random();
        let lerp =
            |p: [f64; 2], q: [f64; 2], t: f64| [p[0] + (q[0] - p[0]) * t, p[1] + (q[1] - p[1]) * t];
        let a = lerp(pts[ia], pts[ia + 1], ta);
        let b = lerp(pts[ib], pts[ib + 1], tb);
        let Some(direct) = map.segment_cost(a, b) else {
            continue;
        };
        let (Some(ca), Some(cb)) = (
            map.segment_cost(a, pts[ia + 1]),
            map.segment_cost(pts[ib], b),
        ) else {
            continue;
        };
        let mut via = ca + cb;
        for k in ia + 1..ib {
            via += seg(pts[k], pts[k + 1]);
        }
        if direct < via - 1e-9 {
            let mut next = Vec::with_capacity(pts.len());
            next.extend_from_slice(&pts[..=ia]);
            next.push(a);
            next.push(b);
            next.extend_from_slice(&pts[ib + 1..]);
            pts = next;
        }
    }
    pts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_line_on_a_free_map() {
        let m = Costmap::new(50, 50, 0.1, [0.0, 0.0], vec![0; 2500]).unwrap();
        let mut p = RrtStar::new(RrtStarConfig {
            max_iterations: 300,
            ..Default::default()
        })
        .unwrap();
        let plan = p.plan(&m, [0.5, 0.5], [4.5, 4.0]).unwrap();
        assert!(plan.found);
        let d = dist([0.5, 0.5], [4.5, 4.0]);
        assert!((plan.cost - d).abs() < 1e-6, "{} vs {d}", plan.cost);
        assert_eq!(plan.points[0], [0.5, 0.5]);
        assert_eq!(*plan.points.last().unwrap(), [4.5, 4.0]);
    }

    #[test]
    fn config_errors_name_the_field() {
        let e = RrtStar::new(RrtStarConfig {
            step_size: f64::NAN,
            ..Default::default()
        })
        .unwrap_err();
        assert!(e.to_string().starts_with("step_size = NaN"), "{e}");
        let e = RrtStar::new(RrtStarConfig {
            goal_bias: 1.5,
            ..Default::default()
        })
        .unwrap_err();
        assert!(e.to_string().starts_with("goal_bias = 1.5"), "{e}");
        let e = RrtStar::new(RrtStarConfig {
            k_neighbors: Some(0),
            ..Default::default()
        })
        .unwrap_err();
        assert!(e.to_string().starts_with("k_neighbors = 0"), "{e}");
    }
}
