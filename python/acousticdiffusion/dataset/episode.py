"""One episode: a scene rendered into what the robot would receive (ODAS bytes, odometry, recognitions).

The robot moves for the scene's observation time (``scenes.motion``); for every ODAS hop the true
direction of each source is computed from the microphone array's pose (the configured extrinsic:
0.25 m behind, 0.30 m above base_link, rotated 180 deg) and expressed in the array frame, exactly as
ODAS would report it; ``sim.doa`` turns that into SSL/SST, ``sim.odas_format`` into ODAS's bytes.
Recognitions: the recognizer's scheduler emits a track's first window 0.5 s after the track appears;
its outputs are the library clip's cached ones (phantom tracks carry a ``noise`` clip).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from acousticdiffusion.expert.potential import ExpertConfig
from acousticdiffusion.odas.link_config import OdasConfig
from acousticdiffusion.scenes.library import HOP, Library
from acousticdiffusion.expert.motion import robot_motion
from acousticdiffusion.scenes.scene import Scene
from acousticdiffusion.sim.doa import PHANTOM, SimSource, SimStream, simulate
from acousticdiffusion.sim.geometry import array_directions
from acousticdiffusion.sim.odas_format import separated_hops, ssl_messages, sst_messages
from acousticdiffusion.sim.params import SimParams
from acousticdiffusion.windows.layout import DISTRACTOR_CLASSES
from acousticdiffusion.windows.observations import OdomObs, RecognitionObs
from acousticdiffusion.dataset.recognition import RecognitionStats, track_recognitions
from acousticdiffusion.scenes.library import CALLER_CLASSES, SPEAKER_CLASSES

SPEECH_CLASSES = CALLER_CLASSES + SPEAKER_CLASSES

RECOGNITION_DELAY_S = 0.5
DISTRACTOR_INDEX = {c: i for i, c in enumerate(DISTRACTOR_CLASSES)}


@dataclasses.dataclass
class Episode:
    scene: Scene
    stream: SimStream
    ssl_bytes: list[bytes]  # one ODAS message each
    sst_bytes: list[bytes]
    separated: list[bytes] | None  # one hop each
    odom: list[OdomObs]
    recognitions: list[RecognitionObs]
    hop_s: float
    t0: float  # time of the first hop


def detectability(params: SimParams, cls: str) -> float:
    i = DISTRACTOR_INDEX.get(cls)
    return 1.0 if i is None else params.distractor_detectability[i]


def cached_recognition(scene: Scene, library: Library, source: int, track_id: int, t: float) -> RecognitionObs:
    """The recognizer output for a track of ``source`` (PHANTOM: a noise clip), usable from ``t``."""
    if source == PHANTOM:
        cls, clip = "noise", track_id % library.count("noise")
    else:
        cls, clip = scene.sources[source].cls, scene.sources[source].clip
    r = library.recognition[cls][clip]
    return RecognitionObs(t, track_id, r.speech_logit, r.distress_prob, r.latent)


def simulate_episode(scene: Scene, library: Library, params: SimParams, expert: ExpertConfig, odas: OdasConfig,
                     with_audio: bool = False, recognition: RecognitionStats | None = None) -> Episode:
    """``recognition``: None for the oracle recognitions (one per track, 0.5 s after birth), else the
    corpus-fitted model of ``dataset.recognition``."""
    rng = np.random.default_rng([scene.seed, 1])
    t_rel, poses = robot_motion(scene, expert, rng)
    hop_s = params.hop_s
    n = int(math.floor(scene.duration_s / hop_s)) + 1
    th = np.arange(n) * hop_s
    # robot pose per hop (zero-order hold on the 100 Hz motion)
    idx = np.minimum(np.floor(th / (t_rel[1] - t_rel[0]) + 1e-9).astype(int), len(t_rel) - 1)
    az_all, el_all = array_directions(scene.sources, poses[idx], odas)
    sources: list[SimSource] = []
    for i, s in enumerate(scene.sources):
        az, el = az_all[i], el_all[i]
        hops = library.activity[s.cls].shape[1]
        k = (s.offset_hops + np.arange(n)) % hops
        active = library.activity[s.cls][s.clip][k]
        quiet = (th >= scene.duration_s - scene.caller_silent_s) if s.role == "caller" and scene.caller_silent_s > 0 else None
        if quiet is not None:
            active = active & ~quiet
        audio = None
        if with_audio:
            clip = library.audio[s.cls][s.clip]
            start = s.offset_hops * HOP
            audio = (np.resize(np.roll(clip, -start), n * HOP) * s.level).astype(np.float32)
            if quiet is not None:
                audio[np.repeat(quiet, HOP)] = 0.0
        sources.append(SimSource(az, el, active, s.level, detectability(params, s.cls), audio))
    stream = simulate(sources, params, rng, first_timestamp=scene.first_timestamp, n_hops=n)
    t0 = scene.first_timestamp * hop_s
    odom = [OdomObs(float(t0 + t), float(p[0]), float(p[1]), float(p[2])) for t, p in zip(t_rel, poses)]
    recs: list[RecognitionObs] = []
    rec_rng = np.random.default_rng([scene.seed, 2])
    thr_logit = math.log(library.speech_threshold / (1 - library.speech_threshold))
    for tid in sorted(stream.track_source):
        hops_alive = np.nonzero((stream.sst_id == tid).any(axis=1))[0]
        if hops_alive.size == 0:
            continue
        birth = float(stream.timestamp[hops_alive[0]]) * hop_s
        src = stream.track_source[tid]
        base = cached_recognition(scene, library, src, tid, birth + RECOGNITION_DELAY_S)
        if recognition is None:
            recs.append(base)
            continue
        cls = "phantom" if src == PHANTOM else scene.sources[src].cls
        death = float(stream.timestamp[hops_alive[-1]]) * hop_s
        recs += track_recognitions(recognition, cls, cls in SPEECH_CLASSES, base, birth, death, thr_logit, rec_rng)
    recs.sort(key=lambda r: (r.t, r.track_id))
    return Episode(scene, stream, ssl_messages(stream), sst_messages(stream),
                   separated_hops(stream) if stream.separated is not None else None, odom, recs, hop_s, t0)
