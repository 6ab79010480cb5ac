"""Candidate selection: collisions rejected, belief mass and consistency chosen, rotate / stay /
re-timing, and the sampler's batched, warm-started and inpainted draws."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from acousticdiffusion.field import ATTRACT, READOUT_FIELDS
from acousticdiffusion.occupancy.grid import OccupancyGrid
from acousticdiffusion.policy.config import PolicyConfig
from acousticdiffusion.policy.data import Stats
from acousticdiffusion.policy.normalize import RangeNormalizer
from acousticdiffusion.policy.sampler import SamplerSpec, sample_candidates
from acousticdiffusion.runtime.candidates import (CandidateConfig, CandidatePlanner, bearing_off, belief, mass_reached,
                                                  preferred_bearing, retime)
from acousticdiffusion.tomlconfig import ConfigError
from acousticdiffusion.windows import layout as L
from acousticdiffusion.windows.builder import TargetView, TrackView, WindowInputs
from hypothesis import given, settings
from hypothesis import strategies as st

CFG = PolicyConfig(prediction="sample")
STATS = Stats(RangeNormalizer((-4.0, -4.0), (4.0, 4.0)), (0.0,) * CFG.ego_dim, (1.0,) * CFG.ego_dim)


def lines(angles: np.ndarray, length: float = 2.5) -> np.ndarray:
    s = np.linspace(length / 80, length, 80)
    return np.stack([np.cos(angles)[:, None] * s, np.sin(angles)[:, None] * s], -1).astype(np.float32)


class FanPolicy:
    """A stand-in policy (x0 prediction) whose candidate i is a straight 2.5 m line at angles[i]."""

    def __init__(self, angles: np.ndarray, length: float = 2.5) -> None:
        self.cfg, self.stats = CFG, STATS
        self.sampler = SamplerSpec.ddim(CFG.inference_steps)
        self.x0 = STATS.traj.normalize(lines(angles, length))
        self.calls: list[int] = []

    def condition(self, bev, doa, ego, latent):  # type: ignore[no-untyped-def]
        return np.zeros((bev.shape[0], CFG.cond_dim), np.float32), np.zeros((bev.shape[0], 2), np.float32)

    def denoise(self, sample, timestep, cond):  # type: ignore[no-untyped-def]
        self.calls.append(sample.shape[0])
        return self.x0[: sample.shape[0]]


def window(t: float = 0.0, pose: tuple = (0.0, 0.0, 0.0), peak: tuple | None = None, grid: OccupancyGrid | None = None,
           confidence: float = 0.0, tracks: tuple = ()) -> WindowInputs:
    arrays = {k: np.zeros(s, d) for k, (s, d) in L.ARRAYS.items() if k in L.INPUT_ARRAYS}
    bev = np.full((L.BEV_CHANNELS, L.BEV_SIZE, L.BEV_SIZE), -1.0, np.float32)
    if peak is not None:  # a belief concentrated at this robot-frame point
        ix, iy = int(peak[0] / L.BEV_RESOLUTION + 32), int(peak[1] / L.BEV_RESOLUTION + 32)
        bev[ATTRACT, iy - 1:iy + 2, ix - 1:ix + 2] = 0.0
    arrays["bev"] = bev
    arrays["readout"][ATTRACT, READOUT_FIELDS.index("confidence")] = confidence
    arrays["readout"][ATTRACT, READOUT_FIELDS.index("bearing")] = 0.4
    return WindowInputs(int(round(t * 10)), t, pose, arrays, None, tracks, grid)


def wall(x: float, y0: float, y1: float) -> OccupancyGrid:
    """An odom grid (0.1 m cells over [-4, 4]^2) with a wall at x between y0 and y1."""
    d = np.zeros((80, 80), np.int8)
    for y in np.arange(y0, y1, 0.05):
        d[int((y + 4) / 0.1), int((x + 4) / 0.1)] = 100
    return OccupancyGrid(0.0, "odom", 0.1, (-4.0, -4.0, 0.0), d)


ANGLES = np.radians([-60.0, -30.0, 0.0, 30.0, 60.0, 90.0, 120.0, 150.0])


def planner(**kw: object) -> CandidatePlanner:
    return CandidatePlanner(FanPolicy(ANGLES), CandidateConfig(**{"k": 8, "align": False, **kw}))  # type: ignore[arg-type]


def test_all_candidates_come_from_one_batched_call_per_step() -> None:
    p = planner()
    res = p.plan(window(peak=(2.5, 0.0)), np.random.default_rng(0))
    assert p.policy.calls == [8] * CFG.inference_steps and res.candidates == 8


def test_the_candidate_reaching_the_belief_wins_unless_it_collides() -> None:
    w = window(peak=(2.5 * math.cos(ANGLES[3]), 2.5 * math.sin(ANGLES[3])))
    res = planner().plan(w, np.random.default_rng(0))
    assert res.action == "path" and res.rejected == 0
    assert math.atan2(res.path[-1, 1], res.path[-1, 0]) == pytest.approx(ANGLES[3], abs=1e-4)
    blocked = window(peak=(2.5 * math.cos(ANGLES[3]), 2.5 * math.sin(ANGLES[3])), grid=wall(1.2, 0.3, 1.0))
    res = planner().plan(blocked, np.random.default_rng(0))
    assert res.rejected >= 1 and res.action == "path"
    end = math.atan2(res.path[-1, 1], res.path[-1, 0])
    assert abs(end - ANGLES[3]) > 0.1  # the 30 deg line passes the wall: another one is driven
    odom = res.path.astype(np.float64)
    assert np.all(np.hypot(odom[:, 0] - 1.2, np.clip(odom[:, 1], 0.3, 1.0) - odom[:, 1]) > 0.2)


def test_every_candidate_colliding_turns_in_place_toward_the_belief_with_the_reason() -> None:
    d = np.zeros((80, 80), np.int8)
    yy, xx = np.mgrid[0:80, 0:80]
    r = np.hypot((xx + 0.5) * 0.1 - 4, (yy + 0.5) * 0.1 - 4)
    d[(r > 0.6) & (r < 0.7)] = 100  # a ring around the robot
    res = planner().plan(window(peak=(2.0, 0.0), grid=OccupancyGrid(0.0, "odom", 0.1, (-4.0, -4.0, 0.0), d)),
                         np.random.default_rng(0))
    assert res.action == "rotate" and res.path.shape == (0, 2) and res.rotate_rad == pytest.approx(0.4)
    assert "every one of 8 candidates" in res.reason


def test_a_robot_already_too_close_may_still_drive_away() -> None:
    grid = wall(-0.15, -1.0, 1.0)  # 0.15 m behind the robot: closer than the radius
    res = planner().plan(window(peak=(2.5, 0.0), grid=grid), np.random.default_rng(0))
    assert res.action == "path" and res.path[-1, 0] > 2.0


def test_consistency_keeps_the_path_being_driven_when_the_belief_does_not_decide() -> None:
    p = planner(mass_weight=0.0, consistency_weight=1.0)
    first = p.plan(window(t=0.0, peak=(2.5 * math.cos(ANGLES[4]), 2.5 * math.sin(ANGLES[4]))), np.random.default_rng(0))
    second = p.plan(window(t=0.7, pose=(0.0, 0.0, 0.0)), np.random.default_rng(1))
    # with no mass term the first pick is the first candidate; the second must agree with it
    assert math.atan2(second.path[-1, 1], second.path[-1, 0]) == pytest.approx(
        math.atan2(first.path[-1, 1], first.path[-1, 0]), abs=1e-4)
    q = planner(mass_weight=0.0, consistency_weight=1.0)
    q.plan(window(t=0.0), np.random.default_rng(0))
    q._prev.path_odom[:] = lines(ANGLES[5:6])[0]  # pretend the robot was driving the 90 deg path
    assert q._previous_here(window(t=0.0)) is not None
    res = q.plan(window(t=0.0), np.random.default_rng(0))
    assert math.atan2(res.path[-1, 1], res.path[-1, 0]) == pytest.approx(ANGLES[5], abs=1e-4)


def test_a_path_that_barely_moves_with_no_caller_is_an_explicit_stay() -> None:
    p = CandidatePlanner(FanPolicy(ANGLES, length=0.03), CandidateConfig(k=8, align=False))
    res = p.plan(window(), np.random.default_rng(0))
    assert res.action == "stay" and res.path.shape == (0, 2) and "no caller" in res.reason
    caller = (TrackView(3, 0.2, 1.0, True, 0.9),)
    assert p.plan(window(tracks=caller), np.random.default_rng(0)).action == "path"  # a caller: never stay


def test_a_confident_belief_drives_the_path_at_the_speed_limit() -> None:
    short = CandidatePlanner(FanPolicy(ANGLES, length=1.2), CandidateConfig(k=8, align=False, confident_min=0.3))
    slow = short.plan(window(peak=(1.2, 0.0), confidence=0.1), np.random.default_rng(0)).path
    fast = short.plan(window(t=5.0, peak=(1.2, 0.0), confidence=0.5), np.random.default_rng(0)).path
    assert np.hypot(*np.diff(slow, axis=0).T).mean() == pytest.approx(1.2 / 80, rel=0.05)
    steps = np.hypot(*np.diff(fast, axis=0).T)
    assert steps[:20].mean() == pytest.approx(0.035, rel=0.01) and fast[-1] == pytest.approx(slow[-1], abs=1e-5)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.05, 0.5))
def test_retime_keeps_the_polyline_and_its_end(seed: int, speed: float) -> None:
    rng = np.random.default_rng(seed)
    path = np.cumsum(rng.normal(0.02, 0.03, (80, 2)), axis=0)
    out = retime(path, speed)
    pts = np.vstack([[0.0, 0.0], path])
    seg = np.hypot(*np.diff(pts, axis=0).T)
    total = seg.sum()
    steps = np.hypot(*np.diff(np.vstack([[0.0, 0.0], out]), axis=0).T)
    assert np.all(steps <= speed * 0.1 + 1e-9)  # never faster than asked
    if speed * 8.0 <= total:
        assert np.allclose(np.cumsum(steps)[-1], speed * 8.0, rtol=0.2) or np.cumsum(steps)[-1] <= speed * 8.0 + 1e-9
    else:
        assert np.allclose(out[-1], path[-1])


def test_belief_mass_is_a_distribution_and_counts_what_lies_within_reach() -> None:
    w = window(peak=(2.0, 1.0))
    p = belief(w.arrays["bev"])
    assert p.sum() == pytest.approx(1.0)
    m = mass_reached(np.array([[2.0, 1.0], [-2.0, -1.0]]), p, 1.0)
    assert m[0] > 0.9 and m[1] < 0.01


def test_sampler_warm_start_and_inpainting() -> None:
    pol = FanPolicy(ANGLES)
    ins = [np.zeros((1, *s), np.float32) for s in ((6, 64, 64), (10, 4, 8), (60,), (128,))]
    paths, src = sample_candidates(pol, CFG, STATS, *ins, k=8, rng=np.random.default_rng(0))
    assert paths.shape == (8, 80, 2) and src.shape == (2,)
    assert np.allclose(paths, lines(ANGLES), atol=1e-5)  # x0 prediction: the final step returns x0
    pol.calls.clear()
    sample_candidates(pol, CFG, STATS, *ins, k=8, rng=np.random.default_rng(0), warm=lines(ANGLES[:1])[0], warm_t=40)
    assert len(pol.calls) == 7  # timesteps 36, 30, ..., 0
    prefix = np.full((7, 2), 0.5, np.float32)
    paths, _ = sample_candidates(pol, CFG, STATS, *ins, k=8, rng=np.random.default_rng(0), prefix=prefix)
    assert np.allclose(paths[:, :7], 0.5, atol=1e-5) and np.allclose(paths[:, 7:], lines(ANGLES)[:, 7:], atol=1e-5)
    with pytest.raises(ValueError, match="one window"):
        sample_candidates(pol, CFG, STATS, *[np.repeat(a, 2, 0) for a in ins], k=2, rng=np.random.default_rng(0))


def test_a_new_preferred_track_forgets_the_path_being_driven() -> None:
    p = planner(mass_weight=0.0, consistency_weight=1.0)
    w0 = window(t=0.0)
    p.plan(dataclasses.replace(w0, preferred_track=3), np.random.default_rng(0))
    assert p._previous_here(dataclasses.replace(window(t=0.7), preferred_track=3)) is not None
    assert p._previous_here(dataclasses.replace(window(t=0.7), preferred_track=5)) is None


def test_warm_start_and_inpainting_are_refused_with_the_one_step_sampler() -> None:
    from acousticdiffusion.tomlconfig import ConfigError

    pol = FanPolicy(ANGLES)
    pol.sampler = SamplerSpec.parse("onestep")
    for kw in ({"warm_start": True}, {"inpaint_prefix": 5}):
        with pytest.raises(ConfigError, match=r"warm_start.*inpaint_prefix.*sampler = \"ddim16\""):
            CandidatePlanner(pol, CandidateConfig(k=8, align=False, **kw))  # type: ignore[arg-type]
    CandidatePlanner(pol, CandidateConfig(k=8, align=False))  # type: ignore[arg-type]  # the default options are fine


class NoiseFanPolicy(FanPolicy):
    """A one-step stand-in: candidate i's line points along the sign of its noise's first value
    (0 deg if positive, 90 deg if not), and every noise it is given is recorded."""

    def __init__(self) -> None:
        super().__init__(ANGLES)
        self.sampler = SamplerSpec.parse("onestep")
        self.seen: list[np.ndarray] = []

    def onestep(self, sample, cond):  # type: ignore[no-untyped-def]
        self.seen.append(sample.copy())
        ends = np.where(sample[:, 0, 0] > 0, 0.0, math.pi / 2)
        return STATS.traj.normalize(lines(ends))


def test_carried_noise_starts_the_next_plan_from_the_chosen_candidate() -> None:
    pol = NoiseFanPolicy()
    p = CandidatePlanner(pol, CandidateConfig(k=4, align=False, carry_noise=True, consistency_weight=0.0))  # type: ignore[arg-type]
    p.plan(window(t=0.0, peak=(0.0, 2.5)), np.random.default_rng(0))  # the 90 deg candidates reach the belief
    first = pol.seen[-1]
    best = int(np.argmax(first[:, 0, 0] <= 0))  # the first 90 deg candidate wins the tie
    p.plan(window(t=0.7, peak=(0.0, 2.5)), np.random.default_rng(1))
    second = pol.seen[-1]
    np.testing.assert_array_equal(second[0], first[best])  # candidate 0 carries the chosen noise
    fresh = np.random.default_rng(1).standard_normal(second.shape).astype(np.float32)
    np.testing.assert_array_equal(second[1:], fresh[1:])  # the others are the plan's own draws
    # a new target carries nothing; without the option nothing is carried either
    p.plan(dataclasses.replace(window(t=1.4), preferred_track=7), np.random.default_rng(2))
    np.testing.assert_array_equal(pol.seen[-1], np.random.default_rng(2).standard_normal(second.shape).astype(np.float32))
    q = CandidatePlanner(pol, CandidateConfig(k=4, align=False))  # type: ignore[arg-type]
    q.plan(window(t=0.0, peak=(0.0, 2.5)), np.random.default_rng(0))
    q.plan(window(t=0.7, peak=(0.0, 2.5)), np.random.default_rng(1))
    np.testing.assert_array_equal(pol.seen[-1], fresh)


def test_sample_candidates_takes_explicit_noise_of_the_right_shape() -> None:
    pol = NoiseFanPolicy()
    ins = [np.zeros((1, *s), np.float32) for s in ((6, 64, 64), (10, 4, 8), (60,), (128,))]
    noise = np.ones((3, 80, 2), np.float32)
    noise[1] = -1.0
    paths, _ = sample_candidates(pol, CFG, STATS, *ins, k=3, rng=None, sampler=pol.sampler, noise=noise)  # type: ignore[arg-type]
    np.testing.assert_array_equal(pol.seen[-1], noise)
    assert np.allclose(paths, lines(np.array([0.0, math.pi / 2, 0.0])), atol=1e-5)
    for bad in (np.ones((2, 80, 2)), np.full((3, 80, 2), np.nan)):
        with pytest.raises(ValueError, match=r"noise: expected finite values of shape \(3, 80, 2\)"):
            sample_candidates(pol, CFG, STATS, *ins, k=3, rng=np.random.default_rng(0), sampler=pol.sampler, noise=bad)


def end_bearing(path: np.ndarray) -> float:
    return math.atan2(float(path[-1, 1]), float(path[-1, 0]))


def test_bearing_off_is_the_wrapped_angle_and_pi_for_a_path_that_barely_moves() -> None:
    ends = np.array([[1.0, 0.0], [0.0, 2.0], [-1.0, -0.01], [0.01, 0.01]])
    off = bearing_off(ends, math.radians(170.0))
    assert off[0] == pytest.approx(math.radians(170.0))
    assert off[1] == pytest.approx(math.radians(80.0))
    assert off[2] == pytest.approx(math.radians(10.0) + math.atan2(0.01, 1.0))  # across the +-180 deg seam
    assert off[3] == pytest.approx(math.pi)


def test_the_preferred_bearing_is_where_the_caller_was_last_heard_while_that_is_recent() -> None:
    heard = dataclasses.replace(window(), preferred_track=7, target=TargetView(7, -0.45, 1.5))
    assert preferred_bearing(heard, 2.0) == pytest.approx(-0.45)
    assert preferred_bearing(heard, 1.0) is None  # too old
    assert preferred_bearing(dataclasses.replace(heard, target=None), 2.0) is None


def caller_window(bearing: float, peak: tuple, tracks: tuple = ()) -> WindowInputs:
    """A window whose preferred track 7 was accepted at ``bearing`` in this tick."""
    return dataclasses.replace(window(peak=peak, tracks=tracks), preferred_track=7, target=TargetView(7, bearing, 0.0))


def test_the_target_term_drives_toward_the_recognized_caller_not_the_belief_peak() -> None:
    # the belief peaks on a calm talker at 90 deg; the recognizer prefers the caller at -30 deg
    caller, talker = TrackView(7, ANGLES[1], 1.0, True, 0.95), TrackView(6, ANGLES[5], 1.0, True, 0.6)
    w = caller_window(ANGLES[1], (0.0, 2.5), (talker, caller))
    blind = planner(target_weight=0.0).plan(w, np.random.default_rng(0))
    assert end_bearing(blind.path) == pytest.approx(ANGLES[5], abs=1e-4)
    res = planner(target_weight=2.0, target_tolerance_deg=0.0).plan(w, np.random.default_rng(0))
    assert end_bearing(res.path) == pytest.approx(ANGLES[1], abs=1e-4)
    res = planner(target_weight=2.0, target_tolerance_deg=30.0).plan(w, np.random.default_rng(0))
    assert abs(end_bearing(res.path) - ANGLES[1]) <= math.radians(30.0) + 1e-6  # toward the caller, not 90 deg
    # without a preferred track the term is off: the belief decides
    res = planner(target_weight=2.0).plan(dataclasses.replace(w, preferred_track=None, target=None),
                                          np.random.default_rng(0))
    assert end_bearing(res.path) == pytest.approx(ANGLES[5], abs=1e-4)


def test_within_the_tolerance_the_belief_chooses_not_one_tick_of_bearing() -> None:
    # the belief (many ticks) says 0 deg; this tick's ODAS bearing of the caller says -30 deg
    w = caller_window(ANGLES[1], (2.5, 0.0), (TrackView(7, ANGLES[1], 1.0, True, 0.95),))
    res = planner(target_weight=2.0, target_tolerance_deg=30.0).plan(w, np.random.default_rng(0))
    assert end_bearing(res.path) == pytest.approx(ANGLES[2], abs=1e-4)
    res = planner(target_weight=2.0, target_tolerance_deg=0.0).plan(w, np.random.default_rng(0))
    assert end_bearing(res.path) == pytest.approx(ANGLES[1], abs=1e-4)  # 2 x 0.52 rad outweighs the mass of 1


def test_a_caller_who_falls_silent_is_driven_to_until_silent_keep_s_then_a_stay() -> None:
    caller = (TrackView(3, ANGLES[2], 1.0, True, 0.9),)
    for keep, want in ((8.0, "path"), (0.0, "stay")):
        p = CandidatePlanner(FanPolicy(ANGLES), CandidateConfig(k=8, align=False, silent_keep_s=keep))
        first = p.plan(dataclasses.replace(window(peak=(2.5, 0.0), tracks=caller), preferred_track=3),
                       np.random.default_rng(0))
        assert end_bearing(first.path) == pytest.approx(0.0, abs=1e-4)
        p.policy = FanPolicy(ANGLES, length=0.03)  # the policy now answers "no caller"
        pose = (0.35, 0.0, 0.0)  # the robot drove 1 s of the plan
        res = p.plan(window(t=1.0, pose=pose), np.random.default_rng(1))
        assert res.action == want
        if want == "path":
            assert "no caller heard" in res.reason and res.path.shape == first.path.shape
            # the rest of the first plan, in the new robot frame: it ends where the first one ended
            assert res.path[-1, 0] + pose[0] == pytest.approx(first.path[-1, 0], abs=1e-5)
            assert res.path[0, 0] == pytest.approx(first.path[10, 0] - pose[0], abs=1e-5)
            later = p.plan(window(t=8.5, pose=pose), np.random.default_rng(2))
            assert later.action == "stay"  # more than silent_keep_s after the plan
    p = CandidatePlanner(FanPolicy(ANGLES), CandidateConfig(k=8, align=False, silent_keep_s=8.0))
    p.plan(dataclasses.replace(window(peak=(2.5, 0.0), tracks=caller), preferred_track=3), np.random.default_rng(0))
    p.policy = FanPolicy(ANGLES, length=0.03)
    blocked = window(t=1.0, grid=wall(1.5, -1.0, 1.0))  # something now stands on the rest of the plan
    assert p.plan(blocked, np.random.default_rng(1)).action == "stay"


def test_a_caller_far_off_the_heading_is_turned_to_in_place_before_driving() -> None:
    behind = caller_window(math.radians(150.0), (-2.5, 1.4))
    p = planner(turn_first_deg=90.0)
    res = p.plan(behind, np.random.default_rng(0))
    assert res.action == "rotate" and res.rotate_rad == pytest.approx(math.radians(150.0))
    assert "150 deg off the heading" in res.reason and res.path.shape == (0, 2)
    assert p.policy.calls == []  # nothing sampled for a turn
    turning = p.plan(caller_window(math.radians(100.0), (-0.4, 2.5)), np.random.default_rng(1))
    assert turning.action == "rotate"  # still more than 90 deg off: the turn goes on
    ahead = p.plan(caller_window(math.radians(60.0), (1.25, 2.2)), np.random.default_rng(2))
    assert ahead.action == "path" and end_bearing(ahead.path) == pytest.approx(ANGLES[4], abs=1e-4)
    # while a path is being driven a bearing swing does not stop the robot to turn
    assert p.plan(caller_window(math.radians(150.0), (-2.5, 1.4)), np.random.default_rng(3)).action == "path"
    # off (the default), and without a fresh target, nothing turns first
    assert planner().plan(behind, np.random.default_rng(0)).action == "path"
    stale = dataclasses.replace(behind, target=TargetView(7, math.radians(150.0), 5.0))
    assert planner(turn_first_deg=90.0).plan(stale, np.random.default_rng(0)).action == "path"


@pytest.mark.parametrize("key,value", [("target_weight", -1.0), ("target_max_age_s", float("nan")),
                                       ("target_tolerance_deg", -5.0),
                                       ("silent_keep_s", -0.5), ("turn_first_deg", -1.0), ("turn_first_deg", 200.0)])
def test_bad_target_and_silence_settings_name_the_key(key: str, value: float) -> None:
    with pytest.raises(ConfigError, match=rf"\[candidates\] `{key}`"):
        CandidateConfig(**{key: value})  # type: ignore[arg-type]


def _driving_60deg(**kw: object) -> tuple[CandidatePlanner, np.ndarray, tuple[float, float, float]]:
    """A planner that chose the 60 deg line at t = 0, the robot 0.5 m along it at t = 0.7 (facing +x)."""
    p = planner(keep_previous=True, **kw)
    end = (2.5 * math.cos(ANGLES[4]), 2.5 * math.sin(ANGLES[4]))
    first = p.plan(window(t=0.0, peak=end), np.random.default_rng(0))
    assert math.atan2(first.path[-1, 1], first.path[-1, 0]) == pytest.approx(ANGLES[4], abs=1e-4)
    pose = (0.5 * math.cos(ANGLES[4]), 0.5 * math.sin(ANGLES[4]), 0.0)
    return p, first.path.astype(np.float64), pose


def test_keep_previous_drives_on_the_same_path_from_the_point_nearest_the_robot() -> None:
    p, first, pose = _driving_60deg()
    end = first[-1]
    peak = (end[0] - pose[0], end[1] - pose[1])  # the belief still where the path ends (robot frame, yaw 0)
    res = p.plan(window(t=0.7, pose=pose, peak=peak), np.random.default_rng(1))
    assert res.action == "path" and "kept the path" in res.reason
    odom = res.path.astype(np.float64) + np.array(pose[:2])
    assert np.allclose(odom[-1], end, atol=1e-4)  # the same end point
    assert float(np.hypot(*(odom[0] - np.array(pose[:2])))) < 0.1  # starts where the robot is, not at the plan's clock
    assert p._prev is not None and p._prev.t == pytest.approx(0.7)  # it is the plan being driven now
    # the same planner without the option draws a fresh line from the new pose instead
    q, _, _ = _driving_60deg()
    q.cfg = dataclasses.replace(q.cfg, keep_previous=False)
    fresh = q.plan(window(t=0.7, pose=pose, peak=peak), np.random.default_rng(1))
    assert "kept" not in fresh.reason and not np.allclose(fresh.path[-1] + np.array(pose[:2]), end, atol=0.05)


def test_a_draw_reaching_more_belief_or_a_wall_replaces_the_kept_path() -> None:
    p, first, pose = _driving_60deg()
    other = (2.5 * math.cos(ANGLES[0]), 2.5 * math.sin(ANGLES[0]))  # the belief moved to the -60 deg line's end
    res = p.plan(window(t=0.7, pose=pose, peak=other), np.random.default_rng(1))
    assert "kept" not in res.reason
    assert math.atan2(res.path[-1, 1], res.path[-1, 0]) == pytest.approx(ANGLES[0], abs=1e-4)
    q, first, pose = _driving_60deg()
    end = first[-1]
    wall_x = float(first[60, 0])  # a wall across the rest of the 60 deg path
    grid = wall(wall_x, float(first[60, 1]) - 0.3, float(first[60, 1]) + 0.3)
    blocked = window(t=0.7, pose=pose, peak=(end[0] - pose[0], end[1] - pose[1]), grid=grid)
    res = q.plan(blocked, np.random.default_rng(1))
    assert "kept" not in res.reason and res.action == "path"
    # `rejected` counts the K drawn candidates only, not the refused kept path
    r, _, _ = _driving_60deg()
    r.cfg = dataclasses.replace(r.cfg, keep_previous=False)
    assert res.rejected == r.plan(blocked, np.random.default_rng(1)).rejected >= 1


def test_a_robot_off_the_driven_path_gets_no_kept_candidate() -> None:
    p, first, _ = _driving_60deg()
    off = (0.5 * math.cos(ANGLES[4]) + 0.3, 0.5 * math.sin(ANGLES[4]) - 0.2, 0.0)  # 0.35 m off the line
    assert p._rest_from_here(window(t=0.7, pose=off)) is None
    on = (0.5 * math.cos(ANGLES[4]), 0.5 * math.sin(ANGLES[4]), 0.0)
    rest = p._rest_from_here(window(t=0.7, pose=on))
    assert rest is not None and rest.shape == first.shape and np.allclose(rest[-1] + on[:2], first[-1], atol=1e-5)


def test_a_robot_held_up_behind_the_plans_clock_gets_no_kept_candidate() -> None:
    p, first, pose = _driving_60deg()
    assert p._rest_from_here(window(t=0.7, pose=pose)) is not None  # 0.5 m along at 0.7 s: keeping up
    start = (float(first[0, 0]), float(first[0, 1]), 0.0)
    assert p._rest_from_here(window(t=0.3, pose=start)) is not None  # 0.3 s behind: within the lag allowed
    assert p._rest_from_here(window(t=3.0, pose=start)) is None  # still at the start 3 s on: held up
