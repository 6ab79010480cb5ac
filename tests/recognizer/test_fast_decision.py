"""The fast speech decision through ``Recognizer.process`` on the real-ODAS CI slice."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from acousticdiffusion.recognizer import RecognizerCheckpoint, load_recognizer
from acousticdiffusion.recognizer.checkpoint import CheckpointError
from acousticdiffusion.recognizer.fit.corpus_eval import replay_decisions, score
from acousticdiffusion.recognizer.fit.corpus_tracks import corpus_tracks
from acousticdiffusion.recognizer.interface import track_head
from acousticdiffusion.recognizer.scheduler import DueWindow
from acousticdiffusion.recognizer.track_speech import TRACK_FEATURES
from recognizer_helpers import ODAS_CHECKPOINT, SHIPPED_CHECKPOINT

SLICE = Path(__file__).resolve().parents[1] / "data" / "odas_corpus"


def _recent_fraction_head(tmp: Path, leak: float = 0.7, recent_s: float = 1.5) -> Path:
    """The shipped checkpoint with a hand-set track head: margin = 10 * recent fraction - 3."""
    ck = RecognizerCheckpoint.load(SHIPPED_CHECKPOINT)
    w = np.zeros(len(TRACK_FEATURES) + ck.latent_dim, np.float32)
    w[TRACK_FEATURES.index("recent_fraction")] = 10.0
    ck = dataclasses.replace(ck, tensors={**ck.tensors, "track_speech_w": w, "track_speech_b": np.array([-3.0], np.float32)},
                             options={**ck.options, "track_speech": {"threshold": 0.5, "leak": leak, "spec": {"recent_s": recent_s}}})
    return ck.save(tmp / "ck")


@pytest.fixture(scope="module")
def caller() -> np.ndarray:
    tr = next(t for t in corpus_tracks(SLICE) if t.role == "caller")
    return tr.audio


def _run(rec, audio: np.ndarray, tid: int = 3) -> list[float]:
    out = []
    n = rec.spec.window_samples
    for e in range(8000, audio.size + 1, 8000):
        got = rec.process([DueWindow(tid, e / 16000, audio[max(0, e - n) : e], e)])
        out.append(got[tid].speech_logit - rec.threshold_logit)
    return out


def test_speech_opens_at_once_and_a_silent_track_stops_attracting(tmp_path: Path, caller: np.ndarray) -> None:
    rec = load_recognizer(_recent_fraction_head(tmp_path))
    audio = np.r_[caller[16000 : 16000 * 5], np.zeros(16000 * 4, np.int16)]
    m = _run(rec, audio)
    assert m[1] > 0  # probable speech within 1 s of speech
    assert m[7] > 0 and all(x < 0 for x in m[-3:])  # speech ended 4 s ago: NEUTRAL again
    r = rec.process([DueWindow(3, 20.0, audio[-8000:], audio.size + 8000)])[3]
    assert 0.0 < r.confidence < 0.5 and r.is_speech is False


def test_one_misread_decision_does_not_open_the_gate(tmp_path: Path, caller: np.ndarray) -> None:
    rec = load_recognizer(_recent_fraction_head(tmp_path, recent_s=0.5))
    burst = caller[16000 * 2 : 16000 * 2 + 6000]  # 0.375 s of speech between silences, within one decision
    audio = np.r_[np.zeros(16000 * 3, np.int16), burst, np.zeros(16000 * 3 - burst.size, np.int16)]
    single = load_recognizer(_recent_fraction_head(tmp_path / "b", leak=0.0, recent_s=0.5))
    raw = _run(single, audio, 4)
    acc = _run(rec, audio, 4)
    assert max(raw) > 0  # read alone, one decision says speech
    assert max(acc) < 0  # with the evidence of the silent past it stays NEUTRAL


def test_reset_tracks_starts_a_track_afresh(tmp_path: Path, caller: np.ndarray) -> None:
    rec = load_recognizer(_recent_fraction_head(tmp_path))
    a = _run(rec, caller[: 16000 * 3])
    rec.reset_tracks()
    b = _run(rec, caller[: 16000 * 3])
    np.testing.assert_allclose(a, b, atol=1e-6)


def test_a_bad_track_head_is_a_checkpoint_error(tmp_path: Path) -> None:
    ck = RecognizerCheckpoint.load(_recent_fraction_head(tmp_path))
    bad = dataclasses.replace(ck, tensors={**ck.tensors, "track_speech_w": np.zeros(9, np.float32)})
    with pytest.raises(CheckpointError, match="latent"):
        track_head(bad)
    bad = dataclasses.replace(ck, options={**ck.options, "track_speech": {"leak": 0.5}})
    with pytest.raises(CheckpointError, match="track speech head"):
        track_head(bad)
    assert track_head(dataclasses.replace(ck, tensors={k: v for k, v in ck.tensors.items() if not k.startswith("track_")})) is None


def test_shipped_recognizer_on_the_slice_is_fast_and_right() -> None:
    """The shipped fast decision (``recognizer/embedded-odas``) on the CI slice: the caller attracts
    within 1 s of its first sound, every decision on the caller is ATTRACT and every decision on the
    domestic track NEUTRAL."""
    rec = load_recognizer(ODAS_CHECKPOINT)
    assert rec.track is not None, "the corpus-fitted checkpoint has a track speech head"
    s = score(replay_decisions(rec, corpus_tracks(SLICE)))
    assert s["latency_callers"] == 1 and s["latency_s"][0] <= 1.0
    assert s["per_class"]["caller_female"]["rate"] == 1.0
    assert s["per_class"]["domestic"]["rate"] >= 0.95


def test_an_early_decision_may_open_the_gate_but_never_holds_a_track_neutral(tmp_path: Path, caller: np.ndarray) -> None:
    rec = load_recognizer(_recent_fraction_head(tmp_path))
    n = rec.spec.window_samples
    speech = caller[16000 : 16000 * 4]
    quiet = np.r_[np.zeros(4000, np.int16), speech]  # a track born a quarter second before its speech

    def decide(tid: int, audio: np.ndarray, ends: list[int], open_only_below: int) -> list[float]:
        return [rec.process([DueWindow(tid, e / 16000, audio[max(0, e - n) : e], e)], open_only_below=open_only_below)[tid]
                .speech_logit - rec.threshold_logit for e in ends]

    ends = [4000, 8000, 16000, 24000]
    early = decide(5, quiet, ends, 8000)
    assert early[0] < 0  # a quarter second of silence reads as non-speech, and is reported so
    # ... but it is not remembered: the later decisions are those of a track without the early one
    np.testing.assert_allclose(early[1:], decide(6, quiet, ends[1:], 8000), atol=1e-6)
    held = decide(7, quiet, ends, 0)  # the same negative start counted as evidence holds the track back
    assert held[1] < early[1]
    # an early decision that reads as speech is kept: it opens the gate a quarter second sooner
    opened = decide(8, speech, ends, 8000)
    assert opened[0] > 0 and opened[1] > decide(9, speech, ends[1:], 8000)[0]
    # ... but makes no distress claim (lowest ATTRACT rank), and its reading stays out of the mean
    first = rec.process([DueWindow(10, 0.25, speech[:4000], 4000)], open_only_below=8000)[10]
    assert first.is_speech and first.distress_prob < 1e-6
    with_early = rec.process([DueWindow(10, 0.5, speech[:8000], 8000)], open_only_below=8000)[10]
    alone = rec.process([DueWindow(11, 0.5, speech[:8000], 8000)], open_only_below=8000)[11]
    assert with_early.distress_prob == pytest.approx(alone.distress_prob, abs=1e-9)
