"""What the array hears: source signals, room impulse responses at the robot's pose, 0.1 s blocks.

Each source's image sources (pyroomacoustics' shoebox image-source model, to ``max_order``, wall
absorption from the scene's RT60 by Sabine's formula) are computed once; every block, the early
response from those images to each microphone at the robot's current pose is built with a
fractional-delay windowed sinc. Images arriving after the order limit leaves gaps (``t_cut``, where
the first image of the highest order arrives) are replaced by a diffuse tail: independent Gaussian
noise per microphone decaying at the scene's RT60, matched in level to the image-source energy just
before ``t_cut``. The tail barely depends on where the robot is, so it is convolved once over the
whole signal; the early part is convolved per block on the output side (the block's output samples
from the sources' past input), and the first ``fade`` samples of each block cross-fade from the
previous block's response to the new one, so a moving array gives no clicks.

Levels: ``level_db`` is the dBFS of the direct sound 1 m from the source while it sounds (image
amplitudes fall as 1 / (4 pi d)); sensor noise is white, ``noise_dbfs`` RMS per microphone.
"""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np
import numpy.typing as npt

from acousticdiffusion.odasloop.scene import LoopScene, SourceSpec, audio_path
from acousticdiffusion.scenes.library import hop_activity

log = logging.getLogger(__name__)

F64 = npt.NDArray[np.float64]
SAMPLE_RATE = 16000
BLOCK = 1600
"""Samples per block (0.1 s)."""
SPEED_OF_SOUND = 343.0
SINC_HALF = 16
TAPER_S = 0.02


def library_for(scene: LoopScene):  # type: ignore[no-untyped-def]
    from acousticdiffusion.scenes.library import LibraryConfig, get_library

    return get_library(LibraryConfig(), scene.library_split)


def _read_mono(path: str) -> F64:
    import soundfile as sf

    x, _ = sf.read(path, dtype="float64", always_2d=True)
    return x.mean(axis=1)


def source_signal(scene: LoopScene, s: SourceSpec, rng: np.random.Generator, library=None) -> tuple[F64, int]:  # type: ignore[no-untyped-def]
    """(signal over the scene's duration, scaled so the direct sound at 1 m has ``level_db`` while the
    source sounds; the library clip index, or -1 for a file)."""
    n = int(round(scene.duration_s * SAMPLE_RATE))
    if s.audio:
        x = _read_mono(str(audio_path(scene, s)))
        clip = -1
        active = hop_activity(x)
    else:
        lib = library if library is not None else library_for(scene)
        count = lib.count(s.cls)
        clip = int(rng.integers(count)) if s.clip < 0 else s.clip
        if clip >= count:
            raise ValueError(f"{scene.origin or scene.name} source {s.name!r}: `clip` = {clip}: the {s.cls} library has {count} clips")
        x = lib.audio[s.cls][clip].astype(np.float64)
        active = lib.activity[s.cls][clip]
    if x.size == 0 or not active.any():
        raise ValueError(f"{scene.origin or scene.name} source {s.name!r}: its audio is silent")
    hops = np.repeat(active, 128)[: x.size]
    rms = float(np.sqrt(np.mean(x[: hops.size][hops] ** 2)))
    offset = int(rng.integers(x.size))
    y = np.tile(np.roll(x, -offset), -(-n // x.size) + 1)[:n]
    t = np.arange(n) / SAMPLE_RATE
    on = (t >= s.start_s) & ((t < s.stop_s) if s.stop_s > 0 else True)
    return y * on * (10 ** (s.level_db / 20) * 4 * math.pi / rms), clip


@dataclasses.dataclass
class _Images:
    pos: F64  # (K, 3)
    gain: F64  # (K,) wall damping
    t_cut: float  # seconds after emission where the image model gets sparse
    tail: F64  # (M, L) diffuse tail per microphone, starting at sample 0 = t = 0


def absorption_for(scene: LoopScene) -> float:
    """Energy absorption of the walls for the scene's RT60 (Sabine)."""
    import pyroomacoustics as pra

    e, _ = pra.inverse_sabine(scene.room.rt60_s, list(scene.room.size_m))
    return float(e)


def _image_sources(scene: LoopScene, position: tuple[float, float, float], ref_mic: F64, rng: np.random.Generator,
                   n_mics: int) -> _Images:
    import pyroomacoustics as pra

    room = pra.ShoeBox(list(scene.room.size_m), fs=SAMPLE_RATE, materials=pra.Material(absorption_for(scene)),
                       max_order=scene.room.max_order, air_absorption=False)
    room.add_source(list(position))
    room.add_microphone_array(ref_mic.reshape(3, 1))
    room.image_source_model()
    src = room.sources[0]
    pos = np.asarray(src.images, dtype=np.float64).T
    gain = np.asarray(src.damping, dtype=np.float64).reshape(-1, pos.shape[0]).mean(axis=0)
    orders = np.asarray(src.orders)
    d = np.linalg.norm(pos - ref_mic, axis=1)
    top = orders == orders.max()
    t_cut = float(d[top].min() / SPEED_OF_SOUND) if scene.room.max_order > 0 else float(d.min() / SPEED_OF_SOUND) + 0.005
    # image-source energy (per sample) in the 20 ms before t_cut sets the tail's level there
    delay = d / SPEED_OF_SOUND
    sel = (delay > t_cut - 0.02) & (delay <= t_cut)
    e_per_sample = float(np.sum((gain[sel] / (4 * math.pi * d[sel])) ** 2)) / (0.02 * SAMPLE_RATE)
    if e_per_sample <= 0.0:  # no image in that window (order 0): continue from the direct sound's level
        e_per_sample = float((gain[0] / (4 * math.pi * d.min())) ** 2) / (0.02 * SAMPLE_RATE)
    decay = 3 * math.log(10) / scene.room.rt60_s  # amplitude: exp(-decay t) is -60 dB at RT60
    t_end = max(scene.room.rt60_s, t_cut + 0.05)
    t = np.arange(int(t_end * SAMPLE_RATE)) / SAMPLE_RATE
    env = math.sqrt(e_per_sample) * np.exp(-decay * (t - t_cut))
    ramp = np.clip((t - t_cut) / TAPER_S, 0.0, 1.0)
    env *= 0.5 - 0.5 * np.cos(math.pi * ramp)  # fades in over the taper while the images fade out
    tail = rng.standard_normal((n_mics, t.size)) * env
    return _Images(pos, gain, t_cut, tail)


def early_rir(images: _Images, mics: F64) -> F64:
    """(M, L) early response from the image sources to microphones ``mics`` (M, 3): direct path and
    reflections up to ``t_cut``, faded out over the next ``TAPER_S``."""
    length = int(math.ceil((images.t_cut + TAPER_S) * SAMPLE_RATE)) + 2 * SINC_HALF + 1
    taps = np.arange(-SINC_HALF + 1, SINC_HALF + 1)
    window = 0.5 + 0.5 * np.cos(math.pi * taps / (SINC_HALF + 1))
    out = np.zeros((mics.shape[0], length))
    for m, mic in enumerate(mics):
        d = np.linalg.norm(images.pos - mic, axis=1)
        tau = d / SPEED_OF_SOUND
        keep = tau < images.t_cut + TAPER_S
        d, tau, g = d[keep], tau[keep], images.gain[keep]
        fade = 0.5 + 0.5 * np.cos(math.pi * np.clip((tau - images.t_cut) / TAPER_S, 0.0, 1.0))
        amp = g * fade / (4 * math.pi * d)
        pos = tau * SAMPLE_RATE
        base = np.floor(pos).astype(np.int64)
        idx = base[:, None] + taps[None, :]
        vals = amp[:, None] * np.sinc(idx - pos[:, None]) * window[None, :]
        ok = (idx >= 0) & (idx < length)
        out[m] = np.bincount(idx[ok], vals[ok], minlength=length)
    return out


class RoomRenderer:
    """Renders a scene block by block; ``block(b, mics)`` is what the 4 mics at ``mics`` (room frame,
    (4, 3)) hear during block ``b`` (samples [b * BLOCK, (b + 1) * BLOCK)), as float (BLOCK, 4)."""

    def __init__(self, scene: LoopScene, signals: list[F64], start_mics: F64, seed: int, fade: int = 160) -> None:
        if len(signals) != len(scene.sources):
            raise ValueError(f"{len(signals)} signals for {len(scene.sources)} sources")
        self.scene = scene
        self.fade = fade
        self.n_mics = start_mics.shape[0]
        rng = np.random.default_rng([seed, 1])
        self._noise = np.random.default_rng([seed, 2])
        self.noise_rms = 10 ** (scene.room.noise_dbfs / 20)
        self.images = [_image_sources(scene, s.position_m, start_mics.mean(axis=0), rng, self.n_mics) for s in scene.sources]
        self.signals = [np.asarray(x, dtype=np.float64) for x in signals]
        n = max(x.size for x in self.signals)
        self.blocks = n // BLOCK
        self.early_len = max(int(math.ceil((im.t_cut + TAPER_S) * SAMPLE_RATE)) + 2 * SINC_HALF + 1 for im in self.images)
        self._nfft = 1 << int(math.ceil(math.log2(BLOCK + self.early_len)))
        from scipy.signal import oaconvolve

        # the diffuse tails, once over the whole signal
        self._tail = np.zeros((self.n_mics, n))
        for im, x in zip(self.images, self.signals):
            for m in range(self.n_mics):
                self._tail[m] += oaconvolve(x, im.tail[m])[:n]
        self._prev: list[npt.NDArray[np.complex128]] | None = None
        self.cpu_s = 0.0

    def _spectra(self, mics: F64) -> list[npt.NDArray[np.complex128]]:
        out = []
        for im in self.images:
            h = early_rir(im, mics)
            out.append(np.fft.rfft(h, self._nfft, axis=1))
        return out

    def block(self, b: int, mics: F64) -> F64:
        import time

        c0 = time.process_time()
        if not 0 <= b < self.blocks:
            raise IndexError(f"block {b} outside 0..{self.blocks - 1}")
        spectra = self._spectra(mics)
        prev = self._prev if self._prev is not None else spectra
        start, end = b * BLOCK, (b + 1) * BLOCK
        lead = self.early_len - 1
        y = np.zeros((self.n_mics, BLOCK))
        y_prev = np.zeros((self.n_mics, self.fade))
        for x, h_new, h_old in zip(self.signals, spectra, prev):
            lo = start - lead
            seg = x[max(lo, 0):end]
            if lo < 0:
                seg = np.concatenate([np.zeros(-lo), seg])
            X = np.fft.rfft(seg, self._nfft)
            y += np.fft.irfft(X[None, :] * h_new, self._nfft, axis=1)[:, lead:lead + BLOCK]
            if h_old is not h_new:
                y_prev += np.fft.irfft(X[None, :] * h_old, self._nfft, axis=1)[:, lead:lead + self.fade]
        if self._prev is not None:
            w = (np.arange(self.fade) + 0.5) / self.fade
            y[:, : self.fade] = (1 - w) * y_prev + w * y[:, : self.fade]
        self._prev = spectra
        y += self._tail[:, start:end]
        y += self._noise.standard_normal(y.shape) * self.noise_rms
        self.cpu_s += time.process_time() - c0
        return y.T


def to_s16le(block: F64) -> tuple[bytes, int]:
    """(interleaved s16le bytes, number of clipped samples) of a (frames, channels) float block."""
    q = np.round(block * 32767.0)
    clipped = int(np.count_nonzero(np.abs(q) > 32767))
    return np.clip(q, -32768, 32767).astype("<i2").tobytes(), clipped
