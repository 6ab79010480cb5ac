"""Non-speech sounds generated in numpy: telephones, music, instruments, laughter-like bursts,
domestic noise and plain noise. Every generator is ``f(rng, n_samples, sample_rate) -> audio``."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Generator = Callable[[np.random.Generator, int, int], np.ndarray]


def _t(n: int, sr: int) -> np.ndarray:
    return np.arange(n) / sr


def _colored_noise(rng: np.random.Generator, n: int, exponent: float) -> np.ndarray:
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n)
    f[0] = f[1] if n > 1 else 1.0
    y = np.fft.irfft(spec / f ** (exponent / 2.0), n=n)
    return y / max(np.std(y), 1e-12)


def _bandpass(rng: np.random.Generator, x: np.ndarray, sr: int, lo: float, hi: float) -> np.ndarray:
    spec = np.fft.rfft(x)
    f = np.fft.rfftfreq(x.size, 1.0 / sr)
    spec[(f < lo) | (f > hi)] = 0.0
    return np.fft.irfft(spec, n=x.size)


def telephone(rng: np.random.Generator, n: int, sr: int) -> np.ndarray:
    """Ring and tone cadences: US ring, UK double ring, EU ring, modulated trill, ringtone melody."""
    t = _t(n, sr)
    kind = int(rng.integers(0, 5))
    if kind == 0:
        tone, on, off = np.sin(2 * np.pi * 440 * t) + np.sin(2 * np.pi * 480 * t), 2.0, 4.0
    elif kind == 1:
        tone, on, off = np.sin(2 * np.pi * 400 * t) + np.sin(2 * np.pi * 450 * t), 0.4, 0.2
    elif kind == 2:
        tone, on, off = np.sin(2 * np.pi * 425 * t), 1.0, 4.0
    elif kind == 3:
        f1, f2 = float(rng.uniform(900, 1100)), float(rng.uniform(1300, 1500))
        trill = (np.sin(2 * np.pi * 20 * t) > 0).astype(float)
        tone, on, off = trill * np.sin(2 * np.pi * f1 * t) + (1 - trill) * np.sin(2 * np.pi * f2 * t), 1.5, 2.5
    else:
        notes = rng.choice([523.3, 587.3, 659.3, 784.0, 880.0, 1046.5], size=8)
        seg = max(1, int(0.15 * sr))
        f = np.repeat(notes, seg)
        f = np.resize(f, n)
        tone = np.sign(np.sin(2 * np.pi * np.cumsum(f) / sr)) * 0.5 + np.sin(2 * np.pi * np.cumsum(2 * f) / sr) * 0.3
        on, off = 1.2, 0.8
    phase = float(rng.uniform(0, on + off))
    gate = (((t + phase) % (on + off)) < on).astype(float)
    if kind == 1:  # UK: two bursts then 2 s off
        cyc = (t + phase) % 3.0
        gate = ((cyc < 0.4) | ((cyc > 0.6) & (cyc < 1.0))).astype(float)
    return tone * gate


def _adsr(n: int, sr: int, attack: float, decay: float) -> np.ndarray:
    t = _t(n, sr)
    return np.minimum(t / max(attack, 1e-3), 1.0) * np.exp(-t / decay)


def music(rng: np.random.Generator, n: int, sr: int) -> np.ndarray:
    """Chords, a melody, a bass line and a noise-burst drum at a random tempo."""
    beat = 60.0 / float(rng.uniform(80, 150))
    nb = max(1, int(beat * sr))
    root = float(rng.uniform(110, 220))
    out = np.zeros(n)
    scale = np.array([0, 2, 4, 5, 7, 9, 11, 12])
    for k, start in enumerate(range(0, n, nb)):
        seg = min(nb * 2, n - start)
        env = _adsr(seg, sr, 0.01, beat * 0.9)
        t = _t(seg, sr)
        chord = root * 2 ** (scale[rng.choice(8, size=3, replace=False)] / 12.0)
        tone = sum(np.sin(2 * np.pi * f * t) + 0.4 * np.sin(4 * np.pi * f * t) for f in chord)
        mel = 2 * root * 2 ** (scale[int(rng.integers(0, 8))] / 12.0)
        tone = tone + 0.8 * np.sin(2 * np.pi * mel * t) + 0.6 * np.sin(np.pi * root * t)
        out[start : start + seg] += 0.3 * env * tone
        if k % 2 == 0:
            d = min(int(0.08 * sr), n - start)
            out[start : start + d] += rng.standard_normal(d) * np.exp(-np.arange(d) / (0.02 * sr)) * 0.8
    return out


def instrument(rng: np.random.Generator, n: int, sr: int) -> np.ndarray:
    """One instrument playing a melody: Karplus-Strong plucked string or a bowed/blown tone with vibrato."""
    out = np.zeros(n)
    note = max(1, int(float(rng.uniform(0.25, 0.7)) * sr))
    base = float(rng.uniform(150, 600))
    plucked = bool(rng.integers(0, 2))
    for start in range(0, n, note):
        f = base * 2 ** (int(rng.integers(-5, 8)) / 12.0)
        seg = min(note, n - start)
        if plucked:
            period = max(3, int(sr / f))
            y = np.zeros(seg + period + 1)
            y[:period] = rng.uniform(-1, 1, period)
            step = period - 1  # y[i] depends on y[i - period] and y[i - period + 1]: blocks of period-1
            for i in range(period, seg, step):
                j = min(i + step, seg)
                y[i:j] = 0.996 * 0.5 * (y[i - period : j - period] + y[i - period + 1 : j - period + 1])
            y = y[:seg]
        else:
            t = _t(seg, sr)
            ph = 2 * np.pi * np.cumsum(f * (1 + 0.006 * np.sin(2 * np.pi * 5.5 * t))) / sr
            y = sum((0.6**h) * np.sin((h + 1) * ph) for h in range(6)) * np.minimum(t / 0.05, 1.0)
        out[start : start + seg] = y
    return out


def laughter(rng: np.random.Generator, n: int, sr: int) -> np.ndarray:
    """Laughter-like bursts: breathy 'ha' syllables at 4-6 Hz in bouts, with pauses between bouts."""
    out = np.zeros(n)
    f0 = float(rng.uniform(180, 350))
    rate = float(rng.uniform(4.0, 6.0))
    pos = int(rng.integers(0, sr // 2))
    while pos < n:
        for _ in range(int(rng.integers(3, 8))):
            dur = int(sr / rate * 0.55)
            seg = min(dur, n - pos)
            if seg <= 0:
                break
            t = _t(seg, sr)
            f = f0 * (1 + 0.2 * rng.uniform(-1, 1)) * (1 - 0.3 * t / max(t[-1], 1e-3))
            pulses = np.sign(np.sin(2 * np.pi * np.cumsum(f) / sr)) * 0.3
            breath = _bandpass(rng, rng.standard_normal(seg), sr, 600, 5000)
            y = (pulses + 0.8 * breath) * np.sin(np.pi * t / max(t[-1], 1e-3)) ** 2
            out[pos : pos + seg] += y
            pos += int(sr / rate)
        pos += int(float(rng.uniform(0.5, 2.0)) * sr)
    return out


def domestic(rng: np.random.Generator, n: int, sr: int) -> np.ndarray:
    """Running water, a vacuum or fan, clattering dishes, knocks, or a microwave beep."""
    t = _t(n, sr)
    kind = int(rng.integers(0, 5))
    if kind == 0:  # water: band noise with fast random flutter
        flutter = np.abs(_bandpass(rng, rng.standard_normal(n), sr, 5, 40))
        return _bandpass(rng, rng.standard_normal(n), sr, 300, 6000) * (0.5 + flutter / max(flutter.std(), 1e-9))
    if kind == 1:  # vacuum / fan: motor hum harmonics + broadband noise
        f = float(rng.uniform(90, 250))
        hum = sum(np.sin(2 * np.pi * f * (h + 1) * t) / (h + 1) for h in range(8))
        return 0.5 * hum + _colored_noise(rng, n, 1.0)
    if kind in (2, 3):  # dishes or knocks: decaying resonances at random times
        out = 0.02 * rng.standard_normal(n)
        for _ in range(int(rng.integers(6, 25))):
            s = int(rng.integers(0, max(1, n - sr // 4)))
            seg = min(sr // 4, n - s)
            tt = _t(seg, sr)
            if kind == 2:
                f = rng.uniform(1500, 6000, 3)
                y = sum(np.sin(2 * np.pi * fi * tt) for fi in f) * np.exp(-tt / 0.05)
            else:
                y = np.sin(2 * np.pi * float(rng.uniform(80, 300)) * tt) * np.exp(-tt / 0.03)
                y[: int(0.003 * sr)] += rng.standard_normal(int(0.003 * sr))
            out[s : s + seg] += y
        return out
    f = float(rng.uniform(900, 2500))
    gate = ((t % 1.0) < 0.3).astype(float)
    return np.sin(2 * np.pi * f * t) * gate + 0.05 * _colored_noise(rng, n, 1.0)


def noise(rng: np.random.Generator, n: int, sr: int) -> np.ndarray:
    """White, pink or brown noise."""
    return _colored_noise(rng, n, float(rng.choice([0.0, 1.0, 2.0])))


GENERATORS: dict[str, Generator] = {
    "telephone": telephone,
    "music": music,
    "instrument": instrument,
    "laughter": laughter,
    "domestic": domestic,
    "noise": noise,
}
