"""Canonicalization, ring buffers and the window scheduler."""

from __future__ import annotations

import numpy as np
import pytest
from acousticdiffusion.recognizer.canonicalize import (
    WindowSpec,
    canonicalize,
    downmix,
    to_float_audio,
)
from acousticdiffusion.resampling import resample
from acousticdiffusion.recognizer.ring_buffer import TrackAudioBuffers
from acousticdiffusion.recognizer.scheduler import WindowScheduler, decision_ends, decisions_due
from hypothesis import given, settings
from hypothesis import strategies as st

SPEC = WindowSpec()


def _peak_hz(x: np.ndarray, sr: int) -> float:
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size)))
    return float(np.fft.rfftfreq(x.size, 1.0 / sr)[np.argmax(spec)])


@pytest.mark.parametrize("rate", [44100, 48000, 22050, 8000])
def test_resampling_keeps_tone_frequency(rate: int) -> None:
    t = np.arange(int(3.0 * rate)) / rate
    x = 0.3 * np.sin(2 * np.pi * 1000.0 * t)
    w = canonicalize(x, rate, SPEC)
    assert w.samples.shape == (SPEC.window_samples,)
    real = w.samples[-w.valid :]
    assert abs(w.valid - 3 * 16000) <= 2
    assert abs(_peak_hz(real, 16000) - 1000.0) < 1.0


def test_dc_removed_and_rms_normalized() -> None:
    rng = np.random.default_rng(0)
    x = 0.5 + 0.01 * rng.standard_normal(32000)
    w = canonicalize(x, 16000, SPEC)
    real = w.samples[-w.valid :].astype(np.float64)
    assert abs(real.mean()) < 1e-6
    assert np.sqrt(np.mean(real**2)) == pytest.approx(SPEC.target_rms, rel=1e-3)
    assert w.input_rms == pytest.approx(0.01, rel=0.05)


def test_exact_window_length_long_and_short() -> None:
    rng = np.random.default_rng(1)
    long = rng.standard_normal(SPEC.window_samples + 5000) * 0.1
    marker = np.arange(SPEC.window_samples + 5000, dtype=np.float64)
    w = canonicalize(long, 16000, SPEC)
    assert w.samples.shape == (SPEC.window_samples,) and w.valid == SPEC.window_samples
    # the trailing part is kept: the last sample of a ramp stays the largest
    wr = canonicalize(marker, 16000, SPEC)
    assert np.argmax(wr.samples) == SPEC.window_samples - 1
    short = canonicalize(rng.standard_normal(1000) * 0.1, 16000, SPEC)
    assert short.samples.shape == (SPEC.window_samples,) and short.valid == 1000
    assert np.all(short.samples[:-1000] == 0.0)
    assert short.valid_mask.sum() == 1000 and short.valid_mask[-1]


def test_silence_does_not_divide_by_zero() -> None:
    with np.errstate(all="raise"):
        for x in (np.zeros(16000), np.full(16000, 0.25), np.zeros(0), np.zeros((100, 4), np.int16)):
            w = canonicalize(x, 16000, SPEC)
            assert w.silent
            assert np.all(np.isfinite(w.samples)) and np.all(w.samples == 0.0)


def test_peak_never_exceeds_full_scale() -> None:
    x = np.zeros(16000)
    x[100] = 1.0  # one click: RMS normalization alone would push it far above 1
    w = canonicalize(x, 16000, SPEC)
    assert np.max(np.abs(w.samples)) <= 1.0 + 1e-6


def test_int16_downmix_and_scaling() -> None:
    pcm = np.array([[16384, -16384], [32767, 32767]], dtype=np.int16)
    f = to_float_audio(pcm)
    assert f[0, 0] == pytest.approx(0.5) and f[1, 1] == pytest.approx(32767 / 32768)
    assert np.allclose(downmix(f), [0.0, 32767 / 32768])
    with pytest.raises(ValueError, match="shape"):
        downmix(np.zeros((2, 2, 2)))
    with pytest.raises(TypeError, match="dtype"):
        to_float_audio(np.array(["a"]))
    u8 = to_float_audio(np.array([0, 128, 255], dtype=np.uint8))
    assert np.allclose(u8, [-1.0, 0.0, 127 / 128])


def test_resample_length_and_identity() -> None:
    x = np.random.default_rng(2).standard_normal(44100)
    assert resample(x, 16000, 16000) is x
    assert abs(resample(x, 44100, 16000).shape[0] - 16000) <= 1
    assert abs(resample(np.zeros(48000), 48000, 16000).shape[0] - 16000) <= 1
    with pytest.raises(ValueError, match="sample rate"):
        resample(x, 0, 16000)


def test_window_spec_rejects_bad_fields() -> None:
    with pytest.raises(ValueError, match="window_samples"):
        WindowSpec(window_samples=0)
    with pytest.raises(ValueError, match="target_rms"):
        WindowSpec(target_rms=2.0)
    with pytest.raises(ValueError, match="silence_rms"):
        WindowSpec(silence_rms=0.5)


@settings(max_examples=40, deadline=None)
@given(chunks=st.lists(st.integers(min_value=0, max_value=700), min_size=1, max_size=30))
def test_ring_buffer_matches_concatenation(chunks: list[int]) -> None:
    buf = TrackAudioBuffers(capacity=1000)
    pushed = []
    start = 0
    for n in chunks:
        x = np.arange(start, start + n, dtype=np.float32)
        start += n
        buf.push(7, x)
        pushed.append(x)
    everything = np.concatenate(pushed)
    assert np.array_equal(buf.latest(7), everything[-1000:])
    assert buf.total_samples(7) == everything.size


def test_ring_buffers_keyed_by_track_and_slots() -> None:
    buf = TrackAudioBuffers(capacity=10)
    frames = np.stack([np.full(4, 1.0), np.full(4, 2.0), np.full(4, 3.0)], axis=1)
    buf.push_slots([5, 0, 9], frames)
    assert buf.track_ids() == [5, 9]
    assert np.all(buf.latest(9) == 3.0) and 0 not in buf
    assert 5 in buf
    buf.drop(5)
    assert 5 not in buf and buf.total_samples(5) == 0
    buf.push(5, np.ones(4))
    buf.retain([9])
    assert buf.track_ids() == [9]
    with pytest.raises(KeyError, match="track id 5"):
        buf.latest(5)
    with pytest.raises(ValueError, match="track_id"):
        buf.push(0, np.zeros(3))
    with pytest.raises(ValueError, match="frames"):
        buf.push_slots([1, 2], np.zeros((4, 3)))


def test_scheduler_emits_trailing_window_every_half_second() -> None:
    sch = WindowScheduler(window_samples=16000, sample_rate=16000, hop_s=0.5)
    emitted: dict[int, list[float]] = {}
    hop = 128
    total = 0
    for i in range(int(3.0 * 16000 / hop)):
        ids = [3, 8 if i * hop >= 8000 else 0, 0, 0]
        frames = np.zeros((hop, 4), np.float32)
        frames[:, 0] = np.arange(total, total + hop)
        total += hop
        for d in sch.feed(ids, frames):
            emitted.setdefault(d.track_id, []).append(d.time_s)
            if d.track_id == 3:
                assert d.audio.shape[0] == min(total, 16000)
                assert d.audio[-1] == total - 1  # trailing: ends at the newest sample
    t3 = np.array(emitted[3])
    assert np.allclose(np.diff(t3), 0.5, atol=hop / 16000)
    assert len(t3) == 6  # 3 s of audio / 0.5 s
    assert len(emitted[8]) == (3 * 16000 - 63 * hop) // 8000  # joined at hop 63: 4.99 hops of audio
    # a track that leaves SST is forgotten and restarts if it comes back
    sch.feed([0, 0, 0, 0], np.zeros((hop, 4), np.float32))
    assert sch.buffers.track_ids() == []
    with pytest.raises(ValueError, match="hop_s"):
        WindowScheduler(16000, hop_s=0.0)



def test_an_early_first_decision_comes_after_first_s_then_the_hops_go_on() -> None:
    sch = WindowScheduler(window_samples=16000, sample_rate=16000, hop_s=0.5, first_s=0.25)
    hop, got = 128, []
    for i in range(int(2.0 * 16000 / hop)):
        for d in sch.feed([5, 0, 0, 0], np.zeros((hop, 4), np.float32)):
            got.append(d.total)
    # a decision at the first hop of ODAS audio that holds 0.25 s, then at every multiple of 0.5 s
    assert got == [32 * hop, 63 * hop, 125 * hop, 188 * hop, 250 * hop]
    assert got[0] >= 4000 and all(b // 8000 > a // 8000 for a, b in zip(got[1:], got[2:]))
    assert decision_ends(32000, 8000, 4000) == [4000, 8000, 16000, 24000, 32000]
    assert decision_ends(32000, 8000, 8000) == [8000, 16000, 24000, 32000]  # first_s = one hop: as before
    assert decision_ends(3000, 8000, 4000) == []
    for total in (0, 3999, 4000, 7999, 8000, 20000):
        assert decisions_due(total, 8000, 4000) == len(decision_ends(total, 8000, 4000))
    for bad in (0.0, 0.6):
        with pytest.raises(ValueError, match="first_s"):
            WindowScheduler(16000, hop_s=0.5, first_s=bad)
