"""A simulated scene as an ODAS capture folder, for replay and end-to-end demos.

``write_capture`` writes what ``odaslive`` would with file sinks (``ssl.json``, ``sst.json``,
``separated.raw``) plus ``truth.json`` (the scene, the robot's odometry and the track -> source map)
and ``recognitions.json`` (the cached recognizer outputs the dataset used). ``odas-emulate`` and
``acousticdiffusion.odas.read_capture`` take the folder like a real capture; ``replay_capture``
gives the same per-hop writes without touching the disk. A capture is a fresh ``odaslive`` run: its
timeStamps start at 1 (as in the real captures, and as the capture reader's audio join expects), so
the scene's messages are renumbered and the odometry and recognition times shifted to match.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from acousticdiffusion import atomic
from acousticdiffusion.dataset.episode import Episode, simulate_episode
from acousticdiffusion.dataset.config import SynthConfig
from acousticdiffusion.dataset.recognition import recognition_stats
from acousticdiffusion.odas.emulate import ReplayCapture
from acousticdiffusion.scenes.library import Library
from acousticdiffusion.scenes.scene import Scene
from acousticdiffusion.sim.odas_format import ssl_message, sst_message


def episode_with_audio(scene: Scene, library: Library, cfg: SynthConfig) -> Episode:
    return simulate_episode(scene, library, cfg.sim, cfg.expert, cfg.odas, with_audio=True,
                            recognition=recognition_stats(cfg.recognition))


def replay_capture(ep: Episode) -> ReplayCapture:
    if ep.separated is None:
        raise ValueError("the episode was simulated without audio; use episode_with_audio")
    st = ep.stream
    n = st.timestamp.shape[0]
    ssl = [ssl_message(h + 1, st.ssl[h]).encode() for h in range(n)]
    sst = [sst_message(h + 1, st.sst_id[h], st.sst_xyz[h], st.sst_activity[h]).encode() for h in range(n)]
    return ReplayCapture(ssl, sst, list(ep.separated))


def time_shift(ep: Episode) -> float:
    """Seconds to add to the episode's times to put them on the capture's time base."""
    return -(ep.scene.first_timestamp - 1) * ep.hop_s


def truth(ep: Episode) -> dict[str, Any]:
    sc = ep.scene
    return {
        "scene": f"synth-{sc.index}", "seed": sc.seed, "odas_hop": 128, "first_timestamp": sc.first_timestamp,
        "duration_s": sc.duration_s, "motion": sc.motion, "start_pose": list(sc.start), "frame": "odom frame, metres, radians",
        "sources": [dataclasses.asdict(s) for s in sc.sources], "obstacles": [dataclasses.asdict(o) for o in sc.obstacles],
        "track_source": {str(k): v for k, v in sorted(ep.stream.track_source.items())},
        "duplicates": sorted(ep.stream.duplicates),
        "odometry": [[o.t + time_shift(ep), o.x, o.y, o.yaw] for o in ep.odom],
    }


def write_capture(ep: Episode, folder: str | Path) -> Path:
    folder = Path(folder)
    rc = replay_capture(ep)
    atomic.write_bytes(folder / "ssl.json", b"".join(rc.ssl))
    atomic.write_bytes(folder / "sst.json", b"".join(rc.sst))
    atomic.write_bytes(folder / "separated.raw", b"".join(rc.audio))
    atomic.write_json(folder / "truth.json", truth(ep))
    atomic.write_json(folder / "recognitions.json", [
        {"t": r.t + time_shift(ep), "track_id": r.track_id, "speech_logit": r.speech_logit, "distress_prob": r.distress_prob,
         "latent": [float(v) for v in r.latent]} for r in ep.recognitions])
    return folder
