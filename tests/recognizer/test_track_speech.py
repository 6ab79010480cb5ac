"""The fast per-track speech decision: streamed Silero statistics and the track speech head."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from acousticdiffusion.recognizer.backends.embedded.silero import CHUNK, SileroVad
from acousticdiffusion.recognizer.track_speech import (
    TRACK_FEATURES,
    TrackSpeechHead,
    TrackSpeechSpec,
    TrackVad,
    clip_track_features,
    track_features,
)


@pytest.fixture(scope="module")
def vad() -> SileroVad:
    return SileroVad()


def _tone_bursts(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 16000
    return (0.1 * np.sin(2 * np.pi * 220 * t) * (np.sin(2 * np.pi * 3 * t) > 0) + 0.01 * rng.standard_normal(n)).astype(np.float32)


@given(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=400), st.integers(1, 2000))
@settings(max_examples=50, deadline=None)
def test_track_features_are_bounded(probs: list[float], age: int) -> None:
    spec = TrackSpeechSpec()
    f = track_features(np.array(probs), age, spec)
    assert f.shape == (len(TRACK_FEATURES),)
    assert -8.0 <= f[0] <= 8.0 and -8.0 <= f[1] <= f[0] + 1e-12  # mean <= top-20 % mean
    assert 0.0 <= f[2] <= 1.0 and 0.0 <= f[4] <= 1.0
    fired = sum(p > 0.5 for p in probs[-spec.window_frames:])
    assert f[5] == pytest.approx(math.log1p(fired))
    assert f[6] == pytest.approx(math.log(age * CHUNK / 16000 / 0.5))


def test_track_features_use_only_the_trailing_window_and_recent_part() -> None:
    spec = TrackSpeechSpec(window_s=1.024, recent_s=0.32)  # 32 and 10 frames
    p = np.r_[np.ones(100), np.zeros(22), np.ones(10)]
    f = track_features(p, 132, spec)
    assert f[2] == pytest.approx(10 / 32)  # only the last 32 frames count
    assert f[4] == pytest.approx(1.0)  # the last 10 all fired
    assert track_features(np.zeros(0), 0, spec)[2] == 0.0


def test_spec_and_head_refuse_bad_values() -> None:
    with pytest.raises(ValueError, match="recent_s"):
        TrackSpeechSpec(recent_s=20.0)
    with pytest.raises(ValueError, match="rms_tau_s"):
        TrackSpeechSpec(rms_tau_s=0.0)
    with pytest.raises(ValueError, match="threshold"):
        TrackSpeechHead(np.zeros(9), 0.0, 1.0)
    with pytest.raises(ValueError, match="weights"):
        TrackSpeechHead(np.zeros(3), 0.0, 0.5)
    head = TrackSpeechHead(np.r_[np.ones(7), 2.0, -1.0], 0.5, 0.5)
    assert head.latent_dim == 2 and head.threshold_logit == 0.0
    got = head.logits(np.ones((1, 7)), np.array([[1.0, 1.0]]))
    assert got[0] == pytest.approx(7 + 2 - 1 + 0.5)
    with pytest.raises(ValueError, match="latent"):
        head.logits(np.ones((1, 7)), np.ones((1, 3)))


def test_streaming_does_not_depend_on_how_the_audio_arrives(vad: SileroVad) -> None:
    x = _tone_bursts(16000 * 2)
    a = TrackVad(vad)
    a.push(1, x)
    a.run()
    b = TrackVad(vad)
    for s in range(0, x.size, 1000):  # odd pieces, run in between
        b.push(1, x[s : s + 1000])
        b.run()
    assert a.frames(1) == b.frames(1) == x.size // CHUNK
    np.testing.assert_allclose(a.probs(1), b.probs(1), atol=1e-6)
    np.testing.assert_allclose(a.features(1), b.features(1), atol=1e-6)


def test_batched_tracks_equal_tracks_alone(vad: SileroVad) -> None:
    x, y = _tone_bursts(12000, 1), _tone_bursts(20000, 2)
    both = TrackVad(vad)
    both.push(3, x)
    both.push(5, y)
    both.run()
    for tid, z in ((3, x), (5, y)):
        one = TrackVad(vad)
        one.push(tid, z)
        one.run()
        np.testing.assert_allclose(both.probs(tid), one.probs(tid), atol=1e-5)


def test_push_total_takes_only_new_audio_and_restarts_a_reused_id(vad: SileroVad) -> None:
    x = _tone_bursts(16000)
    tv = TrackVad(vad)
    tv.push_total(7, x[:8000], 8000, 0.5)
    tv.push_total(7, x[:16000][-12000:], 16000, 1.0)  # a trailing window: 8000 new samples
    tv.run()
    ref = TrackVad(vad)
    ref.push(7, x)
    ref.run()
    np.testing.assert_allclose(tv.probs(7), ref.probs(7), atol=1e-6)
    tv.push_total(7, x[:4000], 4000, 2.0)  # fewer samples than before: a new track with that id
    tv.run()
    assert tv.frames(7) == 4000 // CHUNK
    tv.forget_older(10.0, 5.0)
    assert 7 not in tv
    with pytest.raises(ValueError, match="NaN"):
        tv.push(1, np.array([np.nan], np.float32))


def test_silence_is_not_amplified_and_speechless_tone_stays_low(vad: SileroVad) -> None:
    f = clip_track_features(vad, [np.zeros(16000, np.float32), _tone_bursts(16000 * 3)], at_s=(0.5, 3.0))
    assert f.shape == (2, 2, len(TRACK_FEATURES))
    assert f[0, 1, 2] == 0.0  # silence never fires
    assert f[1, 1, 6] == pytest.approx(math.log(93 * CHUNK / 16000 / 0.5))  # 93 whole frames in 3 s
    assert f[0, 1, 6] == pytest.approx(math.log(31 * CHUNK / 16000 / 0.5))  # the 1 s clip ended at 31
    assert clip_track_features(vad, []).shape == (0, len(TRACK_FEATURES))
