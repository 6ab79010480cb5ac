"""Fit the DoA simulator to the real ODAS captures and publish the comparison (``acousticdiffusion sim-fit``).

1. Statistics of the four real captures (``stats.stream_stats``, array frame, ground truth from
   truth.json).
2. Moment fits: SSL noise, detection, energies, clutter; per-track bias, jitter and elevation bias;
   duplicate rate, elevation offset and activity; activity while sounding; id jumps; rates of events
   never seen in the captures (phantom tracks, spontaneous dropouts) by the median-unbiased estimate
   for zero counts, ln 2 / exposure.
3. Grid fits by simulation: the probation window on the birth delays, the tracker gains (alpha, beta)
   on the rotating capture's per-hop track error (lag while turning, coasting in pauses).
4. Each capture scene is simulated with the fitted parameters for several seeds, serialized to ODAS
   bytes, parsed back with the ODAS parser, and summarized like the real one. The report
   (docs/simulator.md, docs/simulator_fit.json, docs/img/simulator_*.png) lists real and simulated
   values, the simulated range over seeds and a tolerance per statistic; the tests check that fresh
   simulations stay within the published range and that the defaults equal the fitted parameters.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from acousticdiffusion import _core, atomic
from acousticdiffusion.odas.captures import default_captures_dir
from acousticdiffusion.odas.link_config import ARRAY_FRAME
from acousticdiffusion.sim.doa import SimSource, simulate
from acousticdiffusion.sim.odas_format import ssl_messages, sst_messages
from acousticdiffusion.sim.params import SimParams
from acousticdiffusion.sim.report import RotationTrace, write_report
from acousticdiffusion.sim.stats import (
    CAPTURES,
    ROTATING,
    STATIC,
    TruthSource,
    rotation_error_series,
    stream_stats,
    truth_from_json,
)

log = logging.getLogger(__name__)
FIT_SEED = 20261213
# statistic -> (absolute tolerance between real and the simulated mean, unit)
TOLERANCES: dict[str, tuple[float, str]] = {
    "track_err_abs_median_static_deg": (1.5, "deg"),
    "track_err_abs_p90_static_deg": (3.0, "deg"),
    "track_err_abs_median_rotating_deg": (2.5, "deg"),
    "track_err_abs_p90_rotating_deg": (5.0, "deg"),
    "lifetime_mean_s": (1.5, "s"),
    "linger_mean_s": (0.4, "s"),  # ODAS's inactivity limits are 0.4 s apart; 4 real lingers
    "birth_delay_mean_s": (0.08, "s"),
    "duplicates_per_track": (0.2, ""),
    "phantom_tracks_per_min": (1.3, "1/min"),  # one event in the captures' 48 s is 1.25/min
    "activity_on_frac": (0.1, ""),
    "ssl_within10": (0.08, ""),
    "ssl_source_energy_mean": (0.08, ""),
    "ssl_source_peak_energy_mean": (0.05, ""),
    "ssl_idle_energy_mean": (0.02, ""),
    "ssl_idle_high_elev_frac": (0.1, ""),
    "ssl_near_vertical_pot_frac": (0.03, ""),
}


def parse(ssl_bytes: bytes, sst_bytes: bytes) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    cfg = ARRAY_FRAME.core_dict()
    a = _core.parse_odas(ssl_bytes, "ssl", config=cfg)
    b = _core.parse_odas(sst_bytes, "sst", config=cfg)
    if a["errors"] or b["errors"]:
        raise RuntimeError(f"ODAS parse errors: {(a['errors'] + b['errors'])[:3]}")
    return a["messages"], b["messages"]


def load_real(root: Path) -> dict[str, tuple[dict[str, np.ndarray], dict[str, np.ndarray], list[TruthSource]]]:
    out = {}
    for name in CAPTURES:
        d = root / name
        ssl, sst = parse((d / "ssl.json").read_bytes(), (d / "sst.json").read_bytes())
        out[name] = (ssl, sst, truth_from_json(d / "truth.json", len(sst["timestamp"])))
    return out


def sim_sources(truth: list[TruthSource], params: SimParams) -> list[SimSource]:
    tel = params.distractor_detectability[4]
    return [SimSource(s.az, s.el, s.active, 1.0, tel if s.cls == "telephone" else 1.0) for s in truth]


def simulate_capture(truth: list[TruthSource], params: SimParams, seed: int) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """A capture scene through the simulator, ODAS bytes and the ODAS parser."""
    p = dataclasses.replace(params, id_start_max=1)  # a capture starts ODAS fresh (ids from 1)
    st = simulate(sim_sources(truth, p), p, np.random.default_rng(seed), first_timestamp=1, n_hops=truth[0].az.shape[0])
    return parse(b"".join(ssl_messages(st)), b"".join(sst_messages(st)))


def _abs_q(x: list[float], q: float) -> float:
    a = np.abs(np.asarray(x, dtype=np.float64))
    return float(np.percentile(a, q)) if a.size else float("nan")


def summarize(stats: dict[str, dict[str, Any]]) -> dict[str, float]:
    """Scalars pooled over the captures."""
    static_err = sum((stats[n]["track_err_deg"] for n in STATIC if n in stats), [])
    rot_err = stats[ROTATING]["track_err_deg"] if ROTATING in stats else []
    pool = lambda key: sum((s[key] for s in stats.values()), [])  # noqa: E731
    prim = sum(s["primary_tracks"] for s in stats.values())
    minutes = sum(s["duration_s"] for s in stats.values()) / 60.0
    mean = lambda x: float(np.mean(x)) if len(x) else float("nan")  # noqa: E731
    return {
        "track_err_abs_median_static_deg": _abs_q(static_err, 50),
        "track_err_abs_p90_static_deg": _abs_q(static_err, 90),
        "track_err_abs_median_rotating_deg": _abs_q(rot_err, 50),
        "track_err_abs_p90_rotating_deg": _abs_q(rot_err, 90),
        "lifetime_mean_s": mean(pool("lifetime_s")),
        "linger_mean_s": mean(pool("linger_s")),
        "birth_delay_mean_s": mean(pool("birth_delay_s")),
        "duplicates_per_track": sum(s["duplicates"] for s in stats.values()) / max(prim, 1),
        "phantom_tracks_per_min": sum(s["phantoms"] for s in stats.values()) / minutes,
        "activity_on_frac": mean(pool("activity_on_frac")),
        "ssl_within10": mean([s["ssl_within10"] for s in stats.values()]),
        "ssl_source_energy_mean": mean(pool("ssl_source_energy")),
        "ssl_source_peak_energy_mean": mean(pool("ssl_source_peak_energy")),
        "ssl_idle_energy_mean": mean(pool("ssl_idle_energy")),
        "ssl_idle_high_elev_frac": mean([s["ssl_idle_high_elev_frac"] for s in stats.values()]),
        "ssl_near_vertical_pot_frac": mean([s["ssl_near_vertical_pot_frac"] for s in stats.values()]),
    }


def moment_fit(real: dict[str, dict[str, Any]], classes: dict[str, list[str]], base: SimParams) -> SimParams:
    """``classes``: each capture's true source classes, in truth order."""
    pool = lambda key, names=CAPTURES: sum((real[n][key] for n in names), [])  # noqa: E731
    top = np.asarray(pool("ssl_top_err_deg"))
    top = top[np.abs(top) < 20.0]
    single = [n for n in CAPTURES if sum(c != "telephone" for c in classes[n]) == 1]
    multi = [n for n in CAPTURES if sum(c != "telephone" for c in classes[n]) >= 2]
    det_speech = [d for n in single for d, s in zip(real[n]["ssl_source_detect"], classes[n]) if s != "telephone"]
    det_multi = [d for n in multi for d, s in zip(real[n]["ssl_source_detect"], classes[n]) if s != "telephone"]
    det_phone = [d for n in CAPTURES for d, s in zip(real[n]["ssl_source_detect"], classes[n]) if s == "telephone"]
    pdet = float(np.nanmean(det_speech))
    idle = np.asarray(pool("ssl_idle_energy"))
    peak = np.asarray(pool("ssl_source_peak_energy"))
    med = np.asarray(pool("track_median_err_deg", STATIC))
    jit = np.asarray(pool("track_jitter_deg", STATIC))
    elv = np.asarray(pool("track_elev_err_deg"))
    prim = sum(real[n]["primary_tracks"] for n in CAPTURES)
    dups = sum(real[n]["duplicates"] for n in CAPTURES)
    jumps = [real[n]["first_id"] - 1 for n in CAPTURES] + pool("id_jumps")
    minutes_s = sum(real[n]["duration_s"] for n in CAPTURES)
    active_s = sum(sum(real[n]["lifetime_s"]) for n in CAPTURES)
    dis = list(base.distractor_detectability)
    if det_phone:
        dis[4] = round(float(np.nanmean(det_phone)) / pdet, 3)
    phantoms = sum(real[n]["phantoms"] for n in CAPTURES)
    return dataclasses.replace(
        base,
        ssl_detect_prob=round(pdet, 3),
        ssl_multi_source_factor=round(float(np.nanmean(det_multi)) / pdet, 3) if det_multi else base.ssl_multi_source_factor,
        ssl_sigma_deg=round(float(1.4826 * np.median(np.abs(top - np.median(top)))), 2),
        ssl_energy_quantiles=tuple(round(float(q), 3) for q in np.percentile(peak, np.linspace(0, 100, 11))),  # type: ignore[arg-type]
        clutter_energy_mean=round(float(idle.mean()), 3), clutter_energy_std=round(float(idle.std()), 3),
        clutter_high_elev_frac=round(float(np.mean([real[n]["ssl_idle_high_elev_frac"] for n in CAPTURES])), 3),
        track_bias_sigma_deg=round(float(np.sqrt(np.mean(med**2))), 2),
        track_jitter_deg=round(float(np.mean(jit)), 2),
        track_elev_bias_deg=round(float(elv.mean()), 2), track_elev_sigma_deg=round(float(elv.std()), 2),
        activity_on_frac=round(float(np.mean(pool("activity_on_frac"))), 3),
        duplicate_prob=round(dups / max(prim, 1), 3),
        duplicate_elev_offset_deg=round(float(np.mean(pool("duplicate_elev_offset_deg"))), 1) if dups else base.duplicate_elev_offset_deg,
        duplicate_activity_frac=round(float(np.mean(pool("duplicate_activity_on_frac"))), 3) if dups else base.duplicate_activity_frac,
        id_jump_mean=round(float(np.mean(jumps)), 3),
        phantom_rate_per_s=round((phantoms if phantoms else math.log(2.0)) / minutes_s, 4),
        dropout_rate_per_s=round(math.log(2.0) / active_s, 4),
        distractor_detectability=tuple(dis),  # type: ignore[arg-type]
    )


def grid_fit(real_raw: dict[str, Any], real: dict[str, dict[str, Any]], params: SimParams, seeds: int = 3) -> tuple[SimParams, dict[str, Any]]:
    """Probation window on the birth delays, then tracker gains on the rotating capture."""
    target_birth = float(np.mean(sum((real[n]["birth_delay_s"] for n in CAPTURES), [])))
    best: tuple[float, SimParams] | None = None
    for hops in (8, 12, 16, 20, 25, 30):
        for frac in (0.5, 0.6, 0.7, 0.8):
            p = dataclasses.replace(params, probation_hops=hops, probation_frac=frac)
            births = []
            for name in CAPTURES:
                for k in range(2 * seeds):  # a mean of few short delays: more runs than the tracker grid
                    ssl, sst = simulate_capture(real_raw[name][2], p, FIT_SEED + 100 * k)
                    births += stream_stats(ssl, sst, real_raw[name][2])["birth_delay_s"]
            cost = abs(float(np.mean(births)) - target_birth) if births else 1e9
            if best is None or cost < best[0]:
                best = (cost, p)
    assert best is not None
    params = best[1]
    _ssl, sst_r, truth = real_raw[ROTATING]
    real_series = rotation_error_series(sst_r, truth)
    grid = []
    best2: tuple[float, SimParams] | None = None
    for alpha in (0.002, 0.005, 0.01, 0.02, 0.04, 0.08, 0.15):
        for beta in (0.0, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3):
            p = dataclasses.replace(params, track_alpha=alpha, track_beta=beta)
            costs = []
            for k in range(seeds):
                _s, sst = simulate_capture(truth, p, FIT_SEED + 7 + 100 * k)
                sim_series = rotation_error_series(sst, truth)
                both = ~np.isnan(real_series) & ~np.isnan(sim_series)
                costs.append(float(np.mean(np.abs(sim_series[both] - real_series[both]))) if both.sum() > 100 else 1e9)
            c = float(np.mean(costs))
            grid.append({"alpha": alpha, "beta": beta, "cost_deg": round(c, 3)})
            if best2 is None or c < best2[0]:
                best2 = (c, p)
    assert best2 is not None
    return best2[1], {"birth_target_s": target_birth, "probation_cost_s": best[0], "tracker_grid": grid, "tracker_cost_deg": best2[0]}


def simulated_summaries(real_raw: dict[str, Any], params: SimParams, seeds: int, seed0: int = FIT_SEED + 999) -> tuple[list[dict[str, float]], list[dict[str, dict[str, Any]]]]:
    sums, all_stats = [], []
    for k in range(seeds):
        st = {}
        for name in CAPTURES:
            truth = real_raw[name][2]
            ssl, sst = simulate_capture(truth, params, seed0 + 1000 * k + CAPTURES.index(name))
            st[name] = stream_stats(ssl, sst, truth)
        all_stats.append(st)
        sums.append(summarize(st))
    return sums, all_stats


def run_fit(captures: Path | None, docs: Path | None, seeds: int) -> dict[str, Any]:
    root = Path(captures) if captures else default_captures_dir()
    docs = Path(docs) if docs else Path("docs")
    real_raw = load_real(root)
    classes = {n: [s.cls for s in real_raw[n][2]] for n in CAPTURES}
    real = {n: stream_stats(*real_raw[n]) for n in CAPTURES}
    real_sum = summarize(real)
    params = moment_fit(real, classes, SimParams())
    params, grid = grid_fit(real_raw, real, params)
    sums, sim_stats = simulated_summaries(real_raw, params, seeds)
    table = {}
    for key, (tol, unit) in TOLERANCES.items():
        vals = np.array([s[key] for s in sums])
        table[key] = {"real": round(real_sum[key], 4), "sim_mean": round(float(vals.mean()), 4),
                      "sim_min": round(float(vals.min()), 4), "sim_max": round(float(vals.max()), 4),
                      "sim_p10": round(float(np.percentile(vals, 10)), 4), "sim_p90": round(float(np.percentile(vals, 90)), 4),
                      "tolerance": tol, "unit": unit, "within": bool(abs(vals.mean() - real_sum[key]) <= tol)}
    fit = {"params": dataclasses.asdict(params), "statistics": table, "seeds": seeds, "grid": grid,
           "captures": list(CAPTURES)}
    atomic.write_json(docs / "simulator_fit.json", fit)
    _ssl, sst_r, truth = real_raw[ROTATING]
    rotation = RotationTrace(rotation_error_series(sst_r, truth),
                             rotation_error_series(simulate_capture(truth, params, 4242)[1], truth), truth[0].active)
    write_report(docs, fit, real, sim_stats, rotation)
    log.info("fit written to %s; %d/%d statistics within tolerance", docs, sum(r["within"] for r in table.values()), len(table))
    return fit
