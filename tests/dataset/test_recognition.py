"""The dataset's recognition model: oracle (today) or fitted on the real-ODAS corpus."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from acousticdiffusion.dataset.config import SynthConfig
from acousticdiffusion.dataset.recognition import (
    ClassStats,
    RecognitionConfig,
    RecognitionStats,
    load_stats,
    recognition_stats,
    track_recognitions,
)
from acousticdiffusion.dataset.recognition_fit import fit_stats
from acousticdiffusion.recognizer.fit.corpus_eval import TrackDecisions
from acousticdiffusion.recognizer.fit.corpus_tracks import HOP, CorpusTrack
from acousticdiffusion.tomlconfig import ConfigError
from acousticdiffusion.windows.observations import RecognitionObs

BASE = RecognitionObs(0.0, 5, 1.0, 0.7, np.zeros(128, np.float32))


def _stats(**rows: ClassStats) -> RecognitionStats:
    return RecognitionStats(0.5, 0.5, dict(rows), {})


def test_a_perfect_class_always_reads_right_and_the_chain_keeps_errors_in_runs() -> None:
    rng = np.random.default_rng(0)
    st = _stats(caller_male=ClassStats(1.0, 0.0, 0.0, (3.0, 1.0), (0.5, 0.5)),
                music=ClassStats(0.0, 0.0, 0.0, (3.0, 2.0), (0.1, 0.1)))
    recs = track_recognitions(st, "caller_male", True, BASE, 10.0, 14.0, 0.0, rng)
    assert [r.t for r in recs] == pytest.approx(list(np.arange(10.5, 14.01, 0.5)))
    assert all(r.speech_logit > 0 and r.track_id == 5 and r.distress_prob == 0.7 for r in recs)
    wrong = track_recognitions(st, "music", False, BASE, 0.0, 3.0, 0.0, rng)
    assert all(r.speech_logit > 0 for r in wrong)  # a music track misread as speech all along
    assert track_recognitions(st, "music", False, BASE, 0.0, 0.2, 0.0, rng) == []  # died before its first decision


def test_error_rates_follow_the_chain() -> None:
    rng = np.random.default_rng(1)
    st = _stats(noise=ClassStats(0.8, 0.1, 0.5, (3.0, 1.0), (0.5, 0.5)))
    ok = []
    for _ in range(400):
        ok += [r.speech_logit < 0 for r in track_recognitions(st, "noise", False, BASE, 0.0, 5.0, 0.0, rng)]
    stationary = 0.5 / (0.5 + 0.1)
    assert 0.78 < np.mean(ok) < stationary + 0.03


def test_stats_round_trip_and_bad_files(tmp_path: Path) -> None:
    st = _stats(phantom=ClassStats(0.5, 0.2, 0.3, (2.0, 1.0), (1.0, 0.5)))
    p = tmp_path / "s.json"
    p.write_text(json.dumps(st.to_json()))
    back = load_stats(RecognitionConfig(model="odas", stats=str(p)))
    assert back.classes == st.classes and back.first_s == 0.5
    with pytest.raises(ValueError, match="no class"):
        back.row("music")
    p.write_text(json.dumps({**st.to_json(), "format": "x"}))
    with pytest.raises(ValueError, match="format"):
        load_stats(RecognitionConfig(model="odas", stats=str(p)))
    with pytest.raises(FileNotFoundError, match="fit-recognition-model"):
        load_stats(RecognitionConfig(model="odas", stats=str(tmp_path / "none.json")))
    with pytest.raises(ConfigError, match="model"):
        RecognitionConfig(model="perfect")
    with pytest.raises(ValueError, match="p_first"):
        ClassStats(1.5, 0.0, 0.0, (1.0, 1.0), (1.0, 1.0))
    assert recognition_stats(RecognitionConfig()) is None


def test_shipped_stats_load_and_cover_every_class() -> None:
    st = load_stats(RecognitionConfig(model="odas"))
    for c in ("caller_female", "caller_male", "speech_female", "speech_male", "noise", "laughter", "phantom"):
        assert 0.0 <= st.row(c).p_first <= 1.0
    assert st.hop_s == 0.5 and 0.0 < st.first_s < 2.0


def test_the_oracle_default_keeps_the_config_hash_and_odas_changes_it() -> None:
    cfg = SynthConfig()
    odas = dataclasses.replace(cfg, recognition=RecognitionConfig(model="odas"))
    assert cfg.content_hash() != odas.content_hash()
    d = cfg.as_dict()
    assert d["recognition"] == {"model": "oracle", "stats": ""}


def _track(cls: str, role: str, duplicate: bool = False) -> CorpusTrack:
    return CorpusTrack("s", "fit", 1, cls, role, ("music",), None, duplicate, 0.0, np.array([0.008, 5.0]),
                       np.zeros(2 * HOP, np.int16))


def test_fit_counts_first_break_and_mend() -> None:
    dec = [TrackDecisions(_track("caller_male", "caller"), np.array([0.5, 1.0, 1.5, 2.0]), np.array([-1.0, 2.0, 2.0, -1.0])),
           TrackDecisions(_track("caller_male", "caller", True), np.array([0.5, 1.0]), np.array([3.0, 3.0])),
           TrackDecisions(_track("phantom", "phantom"), np.array([0.5]), np.array([-2.0]))]
    st = fit_stats(dec)
    row = st.row("caller_male")
    assert row.p_first == pytest.approx((1 + 1) / (2 + 2))
    assert row.p_break == pytest.approx((1 + 1) / (3 + 2))  # correct->correct twice, correct->wrong once
    assert row.p_mend == pytest.approx((1 + 1) / (1 + 2))
    assert row.mag_mean[0] == pytest.approx(np.mean([2, 2, 3, 3]))
    assert st.report["per_class"]["caller_male"]["latency_birth_to_correct_median_s"] == pytest.approx(1.0)
    assert st.report["duplicate_tracks"] == {"decisions": 2, "error_rate": 0.0}
    assert st.report["rebirth"]["sources_with_several_tracks"] == 1
    assert st.first_s == pytest.approx(0.5)


def test_episodes_carry_a_recognition_per_decision_with_the_odas_model(tmp_path_factory) -> None:  # type: ignore[no-untyped-def]
    from acousticdiffusion.dataset.episode import simulate_episode
    from acousticdiffusion.dataset.shards import scene_seed
    from acousticdiffusion.scenes.scene import sample_scene
    from synth_helpers import library, needs_espeak

    if needs_espeak.args[0]:
        pytest.skip("espeak-ng is not installed")
    cfg, lib = library(tmp_path_factory, "train")
    counts = {c: lib.count(c) for c in lib.audio}
    sc = sample_scene(cfg.scene, counts, scene_seed(3, "train", 0), 0)
    oracle = simulate_episode(sc, lib, cfg.sim, cfg.expert, cfg.odas)
    st = load_stats(RecognitionConfig(model="odas"))
    odas = simulate_episode(sc, lib, cfg.sim, cfg.expert, cfg.odas, recognition=st)
    assert len({r.track_id for r in oracle.recognitions}) == len(oracle.recognitions)
    assert {r.track_id for r in odas.recognitions} <= {r.track_id for r in oracle.recognitions}
    assert len(odas.recognitions) > len(oracle.recognitions)
    assert [r.t for r in odas.recognitions] == sorted(r.t for r in odas.recognitions)
    assert oracle.stream.sst_id.tolist() == odas.stream.sst_id.tolist()  # ODAS itself is not touched


def test_a_class_without_tracks_uses_the_pooled_row() -> None:
    dec = [TrackDecisions(_track("noise", "distractor"), np.array([0.5, 1.0]), np.array([-2.0, 1.0]))]
    st = fit_stats(dec)
    assert st.row("music", False) == st.row("non-speech") and st.row("noise").p_first == pytest.approx(2 / 3)
    with pytest.raises(ValueError, match="no class"):
        st.row("music")
    assert st.report["tracks"] == 1


# ---------------------------------------------------------------- distress as real tracks read it


def test_distress_fit_recovers_what_it_samples() -> None:
    from acousticdiffusion.dataset.recognition import DistressStats
    from acousticdiffusion.dataset.recognition_fit import fit_distress

    truth = DistressStats((-0.5, 0.0, 0.5, 1.0, 1.5), (1.0, 0.8, 0.6, 0.5, 0.4), 0.8)
    rng = np.random.default_rng(3)
    tracks = [truth.sample(int(rng.integers(2, 30)), rng) for _ in range(3000)]
    got = fit_distress(tracks)
    assert got is not None
    assert np.allclose(got.mean, truth.mean, atol=0.05) and np.allclose(got.std, truth.std, atol=0.05)
    assert got.rho == pytest.approx(0.8, abs=0.03)
    # independent decisions fit rho near 0; too few decisions fit nothing
    flat = fit_distress([DistressStats(truth.mean, truth.std, 0.0).sample(20, rng) for _ in range(500)])
    assert flat is not None and flat.rho < 0.05
    assert fit_distress([np.array([0.5]), np.array([0.6])]) is None


def test_a_distress_fit_replaces_the_cached_distress_and_is_read_back() -> None:
    from acousticdiffusion.dataset.recognition import DistressStats

    calm = DistressStats((-3.0,) * 5, (0.0,) * 5, 0.0)  # every decision reads sigmoid(-3)
    st = _stats(caller_male=ClassStats(1.0, 0.0, 0.0, (3.0, 1.0), (0.5, 0.5), calm),
                speech=ClassStats(1.0, 0.0, 0.0, (3.0, 1.0), (0.5, 0.5), DistressStats((2.0,) * 5, (0.0,) * 5, 0.0)),
                noise=ClassStats(1.0, 0.0, 0.0, (3.0, 1.0), (0.5, 0.5)))
    rng = np.random.default_rng(0)
    recs = track_recognitions(st, "caller_male", True, BASE, 0.0, 3.0, 0.0, rng)
    assert recs and all(r.distress_prob == pytest.approx(1 / (1 + np.exp(3.0))) for r in recs)
    pooled = track_recognitions(st, "caller_female", True, BASE, 0.0, 2.0, 0.0, rng)  # no row: the pooled speech fit
    assert all(r.distress_prob == pytest.approx(1 / (1 + np.exp(-2.0))) for r in pooled)
    kept = track_recognitions(st, "noise", False, BASE, 0.0, 2.0, 0.0, rng)  # no fit anywhere: the clip's
    assert all(r.distress_prob == 0.7 for r in kept)
    back = RecognitionStats.from_json(json.loads(json.dumps(st.to_json())))
    assert back.classes == st.classes


def test_bad_distress_stats_name_the_field() -> None:
    from acousticdiffusion.dataset.recognition import DistressStats

    with pytest.raises(ValueError, match="rho"):
        DistressStats((0.0,) * 5, (1.0,) * 5, 1.0)
    with pytest.raises(ValueError, match="expected 5"):
        DistressStats((0.0,) * 3, (1.0,) * 3, 0.5)
    with pytest.raises(ValueError, match="std"):
        DistressStats((0.0,) * 5, (1.0, 1.0, -1.0, 1.0, 1.0), 0.5)


def test_the_shipped_stats_sample_distress_for_every_speech_class() -> None:
    st = load_stats(RecognitionConfig(model="odas"))
    for c in ("caller_female", "caller_male", "speech_female", "speech_male"):
        fit = st.row(c).distress
        assert fit is not None and all(s > 0 for s in fit.std), c


def test_refitted_statistics_change_the_dataset_hash(tmp_path: Path) -> None:
    st = _stats(noise=ClassStats(0.9, 0.1, 0.5, (3.0, 1.0), (0.5, 0.5)))
    p = tmp_path / "s.json"
    p.write_text(json.dumps(st.to_json()))
    cfg = dataclasses.replace(SynthConfig(), recognition=RecognitionConfig(model="odas", stats=str(p)))
    before = cfg.content_hash()
    assert cfg.content_hash() == before  # stable for the same bytes
    p.write_text(json.dumps(_stats(noise=ClassStats(0.8, 0.1, 0.5, (3.0, 1.0), (0.5, 0.5))).to_json()))
    assert cfg.content_hash() != before
    p.unlink()
    with pytest.raises(FileNotFoundError, match="fit-recognition-model"):
        cfg.content_hash()



def test_distress_curves_and_the_plot(tmp_path: Path) -> None:
    from acousticdiffusion.dataset.recognition_fit import distress_curves, plot_stats

    rng = np.random.default_rng(0)
    dec = [TrackDecisions(_track(c, "caller" if c.startswith("caller") else "speaker"), 0.5 * np.arange(1, n + 1),
                          rng.normal(2.0, 1.0, n), rng.uniform(0.05, 0.95, n))
           for c in ("caller_female", "speech_male") for n in (8, 6, 3)]
    dec.append(TrackDecisions(_track("noise", "distractor"), np.array([0.5, 1.0]), np.array([-2.0, -1.0]),
                              np.array([0.1, 0.2])))
    st = fit_stats(dec)
    curves = distress_curves(st, dec, 10)
    assert set(curves) == {"caller_female", "speech_male"}  # speech classes only, pooled rows left out
    emp, fit = curves["caller_female"]
    mine = [d.distress for d in dec if d.track.cls == "caller_female"]
    assert emp[0] == pytest.approx(np.median([m[0] for m in mine]))
    assert emp[5] == pytest.approx(np.median([m[5] for m in mine if m.size > 5]))
    assert np.isnan(emp[8]) and np.isnan(emp[9])  # no track has a 9th decision
    d = st.row("caller_female").distress
    assert d is not None
    assert fit[0] == pytest.approx(1 / (1 + np.exp(-d.mean[0]))) and fit[9] == pytest.approx(1 / (1 + np.exp(-d.mean[-1])))
    out = plot_stats(st, dec, tmp_path / "sub" / "model.png")
    assert out.is_file() and out.stat().st_size > 10_000
