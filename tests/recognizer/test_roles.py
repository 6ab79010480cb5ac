"""Roles, logistic fitting, Silero runner and the weight-free latent."""

from __future__ import annotations

import numpy as np
import pytest
from acousticdiffusion.recognizer.backends.embedded import features as ef
from acousticdiffusion.recognizer.fit.logistic import balanced_threshold, fit_logistic
from acousticdiffusion.recognizer.roles import Role, assign_roles, logit, preference
from acousticdiffusion.recognizer.backends.embedded.silero import SileroVad, silero_model_path


def test_roles_gate_then_rank_never_avoid() -> None:
    ev = {
        1: (3.0, 0.95),  # distressed speaker
        2: (2.0, 0.0),  # calm speaker
        3: (-4.0, 1.0),  # non-speech with a (meaningless) high distress score
        4: (0.5, 0.5),
    }
    roles = assign_roles(ev, speech_threshold=0.6, beta=0.6)
    assert {r.role for r in roles.values()} <= {Role.ATTRACT, Role.NEUTRAL}
    assert roles[3].role is Role.NEUTRAL and roles[3].preference == 0.0
    assert roles[2].role is Role.ATTRACT and roles[2].preference == pytest.approx(0.6)
    assert roles[1].preference == pytest.approx(0.6 + 0.4 * 0.95)
    assert roles[4].role is Role.ATTRACT  # logit 0.5 >= logit(0.6) = 0.405
    assert [t for t, _ in sorted(roles.items(), key=lambda kv: kv[1].rank)] == [1, 4, 2, 3]
    assert roles[3].rank == max(r.rank for r in roles.values())
    for r in roles.values():
        assert r.role is Role.NEUTRAL or 0.6 <= r.preference <= 1.0


def test_roles_threshold_in_logit_space() -> None:
    thr = 0.7
    just_above, just_below = logit(thr) + 1e-6, logit(thr) - 1e-6
    roles = assign_roles({1: (just_above, 0.0), 2: (just_below, 0.0)}, speech_threshold=thr, beta=0.6)
    assert roles[1].role is Role.ATTRACT and roles[2].role is Role.NEUTRAL
    assert roles[1].speech_margin == pytest.approx(1e-6, abs=1e-9)
    # equal preference: the one with more speech evidence ranks first
    roles = assign_roles({1: (1.0, 0.2), 2: (5.0, 0.2)}, speech_threshold=0.5, beta=0.6)
    assert roles[2].rank == 0
    with pytest.raises(ValueError, match="beta"):
        preference(0.5, 1.5)
    with pytest.raises(ValueError, match="probability"):
        logit(1.0)
    with pytest.raises(ValueError, match="not finite"):
        assign_roles({1: (float("nan"), 0.0)}, 0.5, 0.6)


def test_fit_logistic_recovers_direction_and_threshold() -> None:
    rng = np.random.default_rng(0)
    x = rng.standard_normal((400, 3))
    true_w = np.array([2.0, -1.0, 0.0])
    y = (rng.random(400) < 1 / (1 + np.exp(-(x @ true_w + 0.5)))).astype(float)
    m = fit_logistic(x, y, l2=1e-3)
    cos = m.weights @ true_w / np.linalg.norm(m.weights) / np.linalg.norm(true_w)
    assert cos > 0.95 and abs(m.bias - 0.5) < 0.4
    with pytest.raises(ValueError, match="both classes"):
        fit_logistic(x, np.zeros(400))
    p = np.array([0.1, 0.2, 0.3, 0.8, 0.9])
    t = balanced_threshold(p, np.array([0, 0, 0, 1, 1]))
    assert 0.3 < t <= 0.8


def test_silero_model_is_found_and_separates_tone_from_noise() -> None:
    path = silero_model_path()
    assert path.name == "silero_vad.onnx" and path.stat().st_size > 1_000_000
    vad = SileroVad()
    rng = np.random.default_rng(0)
    x = (rng.standard_normal((2, 512 * 20)) * 0.05).astype(np.float32)
    probs = vad.frame_probs(x)
    assert probs.shape == (2, 20) and np.all((probs >= 0) & (probs <= 1))
    assert probs.max() < 0.5  # white noise is not speech
    with pytest.raises(ValueError, match="512"):
        vad.frame_probs(np.zeros((1, 1000), np.float32))


def test_pitch_tracks_a_harmonic_tone() -> None:
    t = np.arange(16000) / 16000
    x = sum(np.sin(2 * np.pi * 180.0 * (h + 1) * t) / (h + 1) for h in range(5))
    f0, voicing = ef.pitch(x)
    assert np.median(f0[5:-5]) == pytest.approx(180.0, rel=0.03)
    assert np.median(voicing) > 0.8


def test_latent_is_level_invariant_and_finite() -> None:
    rng = np.random.default_rng(1)
    x = rng.standard_normal(48000) * 0.05
    vad = np.zeros(48000 // 512)
    a = ef.latent(x, vad, 0.3)
    b = ef.latent(x * 3.0, vad, 0.3)
    assert a.shape == (128,) and np.all(np.isfinite(a))
    assert np.allclose(a[: ef.N_MELS], b[: ef.N_MELS], atol=1e-4)  # means are level-free
    assert a[-1] == pytest.approx(0.3)
    assert np.all(ef.latent(np.zeros(100), np.zeros(0), 0.0) == 0.0)
    pooled = ef.pool_speech(np.array([0.9, 0.9, 0.1, 0.1, 0.1]))
    assert pooled[2] == pytest.approx(0.4) and pooled[0] > pooled[1]


def test_effort_tilt_keeps_level_and_changes_spectrum() -> None:
    from acousticdiffusion.audiosynth.speech import effort_tilt

    x = np.random.default_rng(4).standard_normal(16000)
    for amount in (-0.8, 0.5):
        y = effort_tilt(x, amount)
        assert np.sqrt(np.mean(y**2)) == pytest.approx(np.sqrt(np.mean(x**2)), rel=1e-9)
    hi = lambda z: np.abs(np.fft.rfft(z))[6000:].sum() / np.abs(np.fft.rfft(z)).sum()
    assert hi(effort_tilt(x, 0.8)) > hi(x) > hi(effort_tilt(x, -0.8))


def test_default_checkpoint_dir_env_override(monkeypatch, tmp_path) -> None:
    from acousticdiffusion.recognizer.interface import CHECKPOINT_ENV, default_checkpoint_dir
    from recognizer_helpers import SHIPPED_CHECKPOINT

    monkeypatch.delenv(CHECKPOINT_ENV, raising=False)
    assert default_checkpoint_dir() == SHIPPED_CHECKPOINT
    monkeypatch.setenv(CHECKPOINT_ENV, str(tmp_path))
    assert default_checkpoint_dir() == tmp_path


def test_embedded_backend_accepts_any_window_length() -> None:
    from acousticdiffusion.recognizer import Recognizer, RecognizerCheckpoint, WindowSpec
    from acousticdiffusion.recognizer.backends.embedded.backend import EmbeddedBackend
    from recognizer_helpers import SHIPPED_CHECKPOINT

    ck = RecognizerCheckpoint.load(SHIPPED_CHECKPOINT)
    ck.window = WindowSpec(window_samples=16000 * 3 + 100)  # not a multiple of the 512-sample VAD chunk
    rec = Recognizer(EmbeddedBackend(ck), ck)
    rng = np.random.default_rng(0)
    out = rec.recognize_audio([rng.standard_normal(60000) * 0.1, rng.standard_normal(9000) * 0.1], 16000)
    assert len(out) == 2 and all(r.latent.shape == (128,) for r in out)
    with pytest.raises(ValueError, match="shape"):
        rec.recognize([rec.canonicalize(np.zeros(10), 16000).__class__(np.zeros(5, np.float32), 5, 0.0, True)])
