"""A simulated scene as an ODAS capture folder: read back by the ODAS link like a real capture, and the
online window path on real ODAS captures."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from synth_helpers import library, needs_espeak

from acousticdiffusion.dataset.capture import episode_with_audio, replay_capture, write_capture
from acousticdiffusion.odas import read_capture
from acousticdiffusion.odas.captures import default_captures_dir
from acousticdiffusion.odas.emulate import ReplayCapture
from acousticdiffusion.odas.link_config import OdasConfig
from acousticdiffusion.scenes.scene import Recipe, sample_scene
from acousticdiffusion.windows.builder import WindowConfig
from acousticdiffusion.windows.observations import OdomObs
from acousticdiffusion.windows.online import OnlineWindows


@needs_espeak
def test_simulated_scene_is_a_readable_capture(tmp_path_factory: pytest.TempPathFactory, tmp_path: Path) -> None:
    cfg, lib = library(tmp_path_factory)
    sc = sample_scene(cfg.scene, {c: lib.count(c) for c in lib.audio}, 77, 0, Recipe("male", True))
    ep = episode_with_audio(sc, lib, cfg)
    folder = write_capture(ep, tmp_path / "cap")
    cap = read_capture(folder)
    assert cap.errors == []
    assert cap.sst is not None and cap.ssl is not None and cap.audio is not None
    assert len(cap.sst) == len(ep.sst_bytes) == cap.audio.samples.shape[0]
    loaded = ReplayCapture.load(folder)
    rc = replay_capture(ep)
    assert loaded.ssl == rc.ssl and loaded.sst == rc.sst and loaded.audio == rc.audio
    n = len(ep.sst_bytes)
    checked = 0
    for tid, src in ep.stream.track_source.items():  # the separated audio follows each track id
        if src < 0:
            continue
        s = sc.sources[src]
        signal = np.resize(np.roll(lib.audio[s.cls][s.clip], -s.offset_hops * 128), n * 128).reshape(n, 128) * s.level
        ts, audio = cap.audio.track(tid)
        hops = ts - 1  # a capture folder pairs audio hop h with the h-th SST message (timeStamp h + 1 in real captures)
        ref = signal[hops].ravel()
        if np.abs(ref).max() > 0.01:
            assert np.corrcoef(audio.ravel(), ref)[0, 1] > 0.95
            checked += 1
    assert checked >= 1


CAPTURES = default_captures_dir()


@pytest.mark.skipif(not (CAPTURES / "caller_only" / "sst.json").is_file(), reason="real ODAS captures not found")
def test_online_windows_on_a_real_odas_capture() -> None:
    """Real ODAS bytes through the runtime's path (paper-robot extrinsic: array yaw 180 deg): the caller at
    array azimuth 60 deg is at base-frame bearing -120 deg; without recognitions it is NEUTRAL."""
    on = OnlineWindows(WindowConfig(), OdasConfig(), 0.5, 0.6)
    on.push_odom(OdomObs(0.0, 0.0, 0.0, 0.0))
    on.push_odom(OdomObs(1e6, 0.0, 0.0, 0.0))  # standing still
    for name in ("ssl", "sst"):
        data = (CAPTURES / "caller_only" / f"{name}.json").read_bytes()
        for i in range(0, len(data), 4096):
            on.feed(name, data[i : i + 4096])
    on.finish()
    assert on.errors == [] and on.ticks_applied >= 119
    w = on.window().arrays
    neutral = w["readout"][2]
    assert abs(math.degrees(math.remainder(neutral[8] - math.radians(-120.0), 2 * math.pi))) < 10.0
    assert w["latent_mask"] == 0.0
