"""A training window from an episode: the batch path through the shared builder, plus supervision.

Batch path: the episode's ODAS bytes are parsed whole (``odas.captures.parse_stream``, the same Rust parser as
the runtime's incremental one), grouped into 10 Hz ticks by ``assemble_batch`` and fed to the
``WindowBuilder``; the window is taken at the last tick. Supervision: the expert's 80 waypoints from
the robot's pose at that tick, the preferred source's position; metadata for evaluation.
"""

from __future__ import annotations

import math

import numpy as np

from acousticdiffusion.dataset.episode import DISTRACTOR_INDEX, Episode
from acousticdiffusion.expert.potential import ExpertConfig, preferred_target, scene_expert, to_robot_frame
from acousticdiffusion.occupancy.grid import OccupancyGrid
from acousticdiffusion.occupancy.lidar import LidarConfig, scan_grid
from acousticdiffusion.odas.captures import parse_stream
from acousticdiffusion.odas.link_config import OdasConfig
from acousticdiffusion.windows import layout as L
from acousticdiffusion.windows.assembler import TickClock, assemble_batch
from acousticdiffusion.windows.builder import WindowBuilder, WindowConfig, WindowInputs


def lidar_grid(lidar: LidarConfig, ep: Episode, pose: tuple[float, float, float], t: float) -> OccupancyGrid:
    """What the simulated 2-D lidar sees of the scene's obstacles from ``pose`` (odom frame)."""
    circles = np.array([(o.x, o.y, o.radius) for o in ep.scene.obstacles], dtype=np.float64).reshape(-1, 3)
    return scan_grid(lidar, pose, circles, t)


def batch_inputs(ep: Episode, wcfg: WindowConfig, odas: OdasConfig, speech_threshold: float, beta: float,
                 lidar: LidarConfig | None = None) -> WindowInputs:
    ssl = parse_stream(b"".join(ep.ssl_bytes), "ssl", odas)
    sst = parse_stream(b"".join(ep.sst_bytes), "sst", odas)
    errs = ssl.errors + sst.errors
    if errs:
        raise RuntimeError(f"simulated ODAS stream of scene {ep.scene.index} does not parse: {errs[:3]}")
    ticks = assemble_batch(ssl.messages, sst.messages, ep.odom, ep.recognitions,
                           TickClock(odas.hop_size, int(odas.sample_rate)))
    b = WindowBuilder(wcfg, speech_threshold, beta)
    b.run(ticks)
    if lidar is not None and b.pose is not None and b.tick_time is not None:
        b.set_occupancy(lidar_grid(lidar, ep, b.pose, b.tick_time))
    return b.window()


def supervision(ep: Episode, inputs: WindowInputs, expert: ExpertConfig) -> dict[str, np.ndarray]:
    """Target, source and metadata arrays (robot frame at the window tick)."""
    sc = ep.scene
    pose = inputs.pose
    out: dict[str, np.ndarray] = {}
    out["target"] = scene_expert(expert, sc, pose).astype(np.float32)
    tgt = preferred_target(sc.sources)
    out["source"] = (to_robot_frame(pose, np.array([tgt.x, tgt.y])) if tgt else np.zeros(2)).astype(np.float32)
    out["source_mask"] = np.float32(1.0 if tgt else 0.0)
    callers = sc.by_role("caller")
    comp = sc.by_role("competing")
    dis = sc.by_role("distractor")
    out["has_caller"] = np.int32(1 if callers else 0)
    out["caller_voice"] = np.int32(L.VOICE_NONE if not callers else (L.VOICE_FEMALE if callers[0].cls.endswith("female") else L.VOICE_MALE))
    cp = to_robot_frame(pose, np.array([callers[0].x, callers[0].y])) if callers else np.zeros(2)
    out["caller_pos"] = cp.astype(np.float32)
    out["caller_bearing"] = np.float32(math.atan2(cp[1], cp[0]) if callers else 0.0)
    out["has_competing"] = np.int32(1 if comp else 0)
    out["competing_pos"] = (to_robot_frame(pose, np.array([comp[0].x, comp[0].y])) if comp else np.zeros(2)).astype(np.float32)
    dc = np.zeros(L.MAX_DISTRACTORS, dtype=np.int32)
    dp = np.zeros((L.MAX_DISTRACTORS, 2), dtype=np.float32)
    for i, d in enumerate(dis[: L.MAX_DISTRACTORS]):
        dc[i] = DISTRACTOR_INDEX[d.cls] + 1
        dp[i] = to_robot_frame(pose, np.array([d.x, d.y]))
    out["distractor_class"] = dc
    out["distractor_pos"] = dp
    out["scene_index"] = np.int64(sc.index)
    return out
