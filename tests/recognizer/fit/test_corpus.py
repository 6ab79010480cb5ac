"""Corpus tracks as the runtime receives them, decisions replayed on them, and their scores."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from acousticdiffusion.recognizer.fit.corpus_eval import TrackDecisions, level_bin, score
from acousticdiffusion.recognizer.fit.corpus_tracks import HOP, CorpusTrack, corpus_tracks, scene_tracks, track_hops

SLICE = Path(__file__).resolve().parents[2] / "data" / "odas_corpus"


def test_slice_tracks_follow_the_truth() -> None:
    tracks = corpus_tracks(SLICE)
    truth0 = json.loads((SLICE / "scenes" / "0000" / "truth.json").read_text())
    t0 = [t for t in tracks if t.scene == "0000"]
    assert [t.track_id for t in t0] == sorted(int(k) for k in truth0["tracks"])
    caller = t0[0]
    assert caller.cls == "caller_female" and caller.role == "caller" and caller.speech and not caller.duplicate
    assert caller.audio.dtype == np.int16 and caller.audio.size == caller.hop_t.size * HOP
    info = truth0["tracks"][str(caller.track_id)]
    # the first hop that carries the track ends one hop after the first SST message's time
    assert caller.birth_t == pytest.approx(info["first_t"] - HOP / 16000, abs=2 * HOP / 16000)
    assert caller.onset_t == pytest.approx(truth0["sources"][0]["start_s"])
    assert {t.split for t in tracks} == {"fit", "val"}
    assert all(t.split == "val" for t in corpus_tracks(SLICE, "val"))
    assert scene_tracks(SLICE / "scenes" / "0000", min_hops=10**6) == []


def test_track_hops_pair_sst_stamp_h_plus_1_with_hop_h() -> None:
    ts = np.array([1, 2, 4, 5, 9])  # no message for hops 2, 5-7
    ids = np.array([[7, 0, 0, 0], [0, 7, 0, 0], [3, 0, 0, 7], [0, 0, 0, 0], [7, 3, 0, 0]])
    hops, slots = track_hops(ts, ids, 8, 7)
    assert hops.tolist() == [0, 1, 3] and slots.tolist() == [0, 1, 3]
    assert track_hops(ts, ids, 10, 7)[0].tolist() == [0, 1, 3, 8]  # stamp 9 is hop 8, past n_hops=8 above
    assert track_hops(ts, ids, 10, 3)[1].tolist() == [0, 1]
    assert track_hops(ts, ids, 10, 42)[0].size == 0


def _track(cls: str, role: str, scene: str = "s", onset: float = 1.0, others: tuple[str, ...] = ()) -> CorpusTrack:
    return CorpusTrack(scene, "val", 1, cls, role, others, -25.0 if cls != "phantom" else None, False, onset,
                       np.array([1.5]), np.zeros(HOP, np.int16))


def test_score_rates_and_latency() -> None:
    dec = [
        TrackDecisions(_track("caller_male", "caller", "a", 1.0, ("music",)), np.array([1.5, 2.0, 2.5]), np.array([-1.0, 2.0, 1.0])),
        TrackDecisions(_track("caller_female", "caller", "b", 0.5), np.array([1.0, 1.5]), np.array([-1.0, -2.0])),
        TrackDecisions(_track("music", "distractor", "a", 0.0, ("caller_male",)), np.array([1.0, 1.5]), np.array([-1.0, 0.5])),
        TrackDecisions(_track("phantom", "phantom", "a"), np.array([1.0]), np.array([-3.0])),
    ]
    s = score(dec)
    assert s["per_class"]["caller_male"] == {"n": 3, "rate": pytest.approx(2 / 3)}
    assert s["per_class"]["music"]["rate"] == 0.5 and s["per_class"]["phantom"]["rate"] == 1.0
    assert s["per_distractor"]["caller_male | music"]["n"] == 3
    # by the number of other sources: the caller_male track (one other: music) and the lone caller apart
    assert s["per_other_sources"]["speech | 1"] == {"n": 3, "rate": pytest.approx(2 / 3)}
    assert s["per_other_sources"]["speech | 0"] == {"n": 2, "rate": 0.0}
    assert s["per_other_sources"]["non-speech | 1"]["n"] == 2 and s["per_other_sources"]["non-speech | 0"]["n"] == 1
    assert s["confusion"]["music"] == {"ATTRACT": 1, "NEUTRAL": 1}
    assert s["latency_callers"] == 2 and s["latency_missed"] == 1
    assert sorted(s["latency_s"]) == [pytest.approx(1.0), float("inf")]
    assert s["latency_p90_s"] == float("inf") and s["latency_finite_median_s"] == pytest.approx(1.0)
    assert s["speech_attract"]["n"] == 5 and s["nonspeech_neutral"]["rate"] == pytest.approx(2 / 3)
    assert level_bin(None) == "phantom" and level_bin(-25.0) == "-28..-24 dB"


def test_report_and_recognition_model_commands_on_the_slice(tmp_path: Path) -> None:
    from acousticdiffusion import cli

    assert cli.main(["recognizer-report", "--corpus", str(SLICE), "--split", "all", "--out", str(tmp_path / "r")]) == 0
    rep = json.loads((tmp_path / "r" / "shipped.json").read_text())
    assert rep["tracks"] == 3 and rep["score"]["latency_callers"] == 1
    md = (tmp_path / "r" / "report.md").read_text()
    assert "| class | competing source | decisions | correct |\n|---|---|---|---|" in md
    assert "| speech? | other sources in the scene | decisions | correct |\n|---|---|---|---|" in md
    assert (tmp_path / "r" / "latency.png").stat().st_size > 1000
    out = tmp_path / "stats.json"
    assert cli.main(["fit-recognition-model", "--corpus", str(SLICE), "--split", "all", "--out", str(out)]) == 0
    from acousticdiffusion.dataset.recognition import RecognitionConfig, load_stats

    st = load_stats(RecognitionConfig(model="odas", stats=str(out)))
    assert {"caller_female", "domestic", "speech", "non-speech"} <= set(st.classes)
