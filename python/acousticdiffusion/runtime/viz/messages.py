"""Foxglove messages (``foxglove.messages``, the SDK's protobuf schemas) from what the core reports.

Each function turns one runtime value into one message; ``sink.py`` decides when to log it. Tracks
are arrows from the robot along their bearing, 1 m plus 1 m per unit of SST activity, coloured by
role: the preferred ATTRACT track bright green, other ATTRACT tracks pale green, NEUTRAL tracks
orange; the label is ``#id speech p distress p`` (p = probabilities of the track's recognition).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    FrameTransform,
    Grid,
    LinePrimitive,
    LinePrimitiveLineType,
    Log,
    LogLevel,
    PackedElementField,
    PackedElementFieldNumericType,
    Point3,
    Pose,
    PosesInFrame,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    TextPrimitive,
    Timestamp,
    Vector2,
    Vector3,
)

from acousticdiffusion.runtime.observer import TickView
from acousticdiffusion.runtime.viz.topics import BASE_FRAME, ODOM_FRAME
from acousticdiffusion.windows.layout import BEV_LOGODDS_SCALE, BEV_RESOLUTION

PREFERRED = (0.1, 0.95, 0.2, 1.0)
ATTRACT = (0.6, 0.9, 0.5, 0.9)
NEUTRAL = (1.0, 0.6, 0.1, 0.9)
SSL_ACCEPTED = (0.3, 0.6, 1.0, 0.8)
SSL_REJECTED = (0.5, 0.5, 0.5, 0.5)
TRUTH = (1.0, 0.1, 1.0, 1.0)
CANDIDATE = (0.6, 0.6, 0.6, 0.6)
WHITE = (1.0, 1.0, 1.0, 1.0)

RGBA = tuple[float, float, float, float]
_LOG_LEVEL = {"info": LogLevel.Info, "warning": LogLevel.Warning, "error": LogLevel.Error}


def color(rgba: RGBA) -> Color:
    r, g, b, a = rgba
    return Color(r=r, g=g, b=b, a=a)


def ns(t: float) -> int:
    """ODAS seconds -> nanoseconds (the stamp of every message)."""
    return int(round(t * 1e9))


def stamp(t: float) -> Timestamp:
    n = ns(t)
    return Timestamp(sec=n // 1_000_000_000, nsec=n % 1_000_000_000)


def yaw_pose(x: float, y: float, yaw: float, z: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)))


def sigmoid(x: float) -> float:
    return 1.0 / (1.0 + math.exp(-max(-60.0, min(60.0, x))))


def transform(t: float, pose: tuple[float, float, float]) -> FrameTransform:
    """odom -> base_link at the tick's odometry pose."""
    x, y, yaw = pose
    return FrameTransform(timestamp=stamp(t), parent_frame_id=ODOM_FRAME, child_frame_id=BASE_FRAME,
                          translation=Vector3(x=x, y=y, z=0.0),
                          rotation=Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)))


def belief_grids(t: float, belief: np.ndarray) -> list[Grid]:
    """One uint8 Grid per field channel, robot-centred in base_link: the policy's normalisation
    ``clip((L - max L) / 20, -1, 0)`` mapped to 0..255 (255 = the most believed cell, 0 = 20 log-odds
    below it or less; 1/255 steps, a quarter of float32's bytes on the tick). Row 0 is the lowest y,
    column 0 the lowest x (the BEV's own order)."""
    c, h, w = belief.shape
    top = belief.reshape(c, -1).max(axis=1)[:, None, None]
    norm = np.clip((belief - top) / BEV_LOGODDS_SCALE, -1.0, 0.0)
    cells = np.rint((norm + 1.0) * 255.0).astype(np.uint8)
    origin = yaw_pose(-w * BEV_RESOLUTION / 2, -h * BEV_RESOLUTION / 2, 0.0)
    field = [PackedElementField(name="belief", offset=0, type=PackedElementFieldNumericType.Uint8)]
    return [Grid(timestamp=stamp(t), frame_id=BASE_FRAME, pose=origin, column_count=w,
                 cell_size=Vector2(x=BEV_RESOLUTION, y=BEV_RESOLUTION), row_stride=w, cell_stride=1, fields=field,
                 data=cells[i].tobytes()) for i in range(c)]


def _arrow(bearing: float, length: float, rgba: RGBA, diameter: float = 0.06) -> ArrowPrimitive:
    head = min(0.3, 0.4 * length)
    return ArrowPrimitive(pose=yaw_pose(0.0, 0.0, bearing, 0.05), shaft_length=length - head, shaft_diameter=diameter,
                          head_length=head, head_diameter=2.5 * diameter, color=color(rgba))


def _text(x: float, y: float, text: str, rgba: RGBA = WHITE) -> TextPrimitive:
    return TextPrimitive(pose=yaw_pose(x, y, 0.0, 0.3), billboard=True, font_size=12.0, scale_invariant=True,
                         color=color(rgba), text=text)


def tracks(tick: TickView) -> SceneUpdate:
    arrows, texts = [], []
    for tr in tick.tracks:
        rgba = (PREFERRED if tr.track_id == tick.preferred_track else ATTRACT) if tr.attract else NEUTRAL
        length = 1.0 + max(0.0, min(1.0, tr.activity))
        arrows.append(_arrow(tr.bearing, length, rgba, 0.1 if tr.track_id == tick.preferred_track else 0.06))
        rec = tick.recognitions.get(tr.track_id)
        label = f"#{tr.track_id} " + ("not recognized" if rec is None else f"speech {sigmoid(rec[0]):.2f} distress {rec[1]:.2f}")
        texts.append(_text((length + 0.2) * math.cos(tr.bearing), (length + 0.2) * math.sin(tr.bearing), label, rgba))
    return SceneUpdate(entities=[SceneEntity(timestamp=stamp(tick.t), frame_id=BASE_FRAME, id="tracks", frame_locked=True,
                                             arrows=arrows, texts=texts)])


def ssl_potentials(tick: TickView, radius: float = 2.5) -> SceneUpdate:
    """The tick's SSL potentials as spheres on a circle of ``radius`` m, sized by energy."""
    spheres = []
    if tick.ssl is not None:
        for az, el, e, ok in zip(tick.ssl.azimuth.tolist(), tick.ssl.elevation.tolist(), tick.ssl.energy.tolist(),
                                 tick.ssl.accepted.tolist()):
            r = radius * math.cos(el)
            d = 0.05 + 0.3 * max(0.0, min(1.0, e))
            spheres.append(SpherePrimitive(pose=yaw_pose(r * math.cos(az), r * math.sin(az), 0.0, radius * math.sin(el)),
                                           size=Vector3(x=d, y=d, z=d), color=color(SSL_ACCEPTED if ok else SSL_REJECTED)))
    return SceneUpdate(entities=[SceneEntity(timestamp=stamp(tick.t), frame_id=BASE_FRAME, id="ssl", frame_locked=True,
                                             spheres=spheres)])


def to_odom(pose: tuple[float, float, float], path: np.ndarray) -> np.ndarray:
    """A robot-frame path (K, 2) at ``pose`` -> odom-frame points."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    return np.stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]], axis=1)


def _poses(points: np.ndarray) -> list[Pose]:
    """Poses along a polyline, each facing the next point (the last faces as the one before it)."""
    d = np.diff(points, axis=0)
    yaws = np.arctan2(d[:, 1], d[:, 0]).tolist() if len(points) > 1 else [0.0]
    yaws.append(yaws[-1])
    return [yaw_pose(x, y, yaw) for (x, y), yaw in zip(points.tolist(), yaws)]


def path(t: float, pose: tuple[float, float, float] | None, points: np.ndarray) -> PosesInFrame:
    """The published path in odom (fixed where the robot was at the tick); a hold: no poses."""
    pts = to_odom(pose, points) if pose is not None and len(points) else np.zeros((0, 2))
    return PosesInFrame(timestamp=stamp(t), frame_id=ODOM_FRAME, poses=_poses(pts))


def driven(t: float, poses: Sequence[tuple[float, float, float]]) -> PosesInFrame:
    return PosesInFrame(timestamp=stamp(t), frame_id=ODOM_FRAME, poses=[yaw_pose(x, y, yaw) for x, y, yaw in poses])


def candidates(t: float, pose: tuple[float, float, float], paths: Iterable[np.ndarray]) -> SceneUpdate:
    """Candidate paths (robot frame at ``pose``) as grey line strips in odom."""
    lines = [LinePrimitive(type=LinePrimitiveLineType.LineStrip, thickness=0.03,
                           points=[Point3(x=x, y=y, z=0.02) for x, y in to_odom(pose, p).tolist()], color=color(CANDIDATE))
             for p in paths]
    return SceneUpdate(entities=[SceneEntity(timestamp=stamp(t), frame_id=ODOM_FRAME, id="candidates", lines=lines)])


def truth_bearing(t: float, bearing: float, length: float = 3.0) -> SceneUpdate:
    """The caller's true bearing (robot frame) as a magenta arrow."""
    return SceneUpdate(entities=[SceneEntity(timestamp=stamp(t), frame_id=BASE_FRAME, id="truth", frame_locked=True,
                                             arrows=[_arrow(bearing, length, TRUTH, 0.04)],
                                             texts=[_text(length * math.cos(bearing), length * math.sin(bearing), "caller (truth)",
                                                          TRUTH)])])


def log(t: float, level: str, message: str) -> Log:
    return Log(timestamp=stamp(t), level=_LOG_LEVEL[level], message=message, name="acousticdiffusion.runtime")


def tick_json(tick: TickView) -> dict[str, Any]:
    """The numbers of the tick, for plots (``acousticdiffusion.Tick``)."""
    ssl = tick.ssl
    return {
        "k": tick.k, "t": tick.t, "x": tick.pose[0], "y": tick.pose[1], "yaw": tick.pose[2],
        "preferred_track": -1 if tick.preferred_track is None else tick.preferred_track, "held": tick.held or "",
        "tracks": [{"id": tr.track_id, "bearing_deg": math.degrees(tr.bearing), "activity": tr.activity,
                    "attract": tr.attract, "preference": tr.preference,
                    "speech": sigmoid(tick.recognitions[tr.track_id][0]) if tr.track_id in tick.recognitions else -1.0,
                    "distress": tick.recognitions[tr.track_id][1] if tr.track_id in tick.recognitions else -1.0}
                   for tr in tick.tracks],
        "ssl": [] if ssl is None else [{"azimuth_deg": math.degrees(a), "energy": e, "accepted": ok} for a, e, ok in
                                       zip(ssl.azimuth.tolist(), ssl.energy.tolist(), ssl.accepted.tolist())],
    }


_NUMBER = {"type": "number"}
TICK_SCHEMA: dict[str, Any] = {
    "type": "object", "title": "acousticdiffusion.Tick",
    "properties": {
        "k": {"type": "integer"}, "t": _NUMBER, "x": _NUMBER, "y": _NUMBER, "yaw": _NUMBER,
        "preferred_track": {"type": "integer", "description": "-1: no caller"}, "held": {"type": "string"},
        "tracks": {"type": "array", "items": {"type": "object", "properties": {
            "id": {"type": "integer"}, "bearing_deg": _NUMBER, "activity": _NUMBER, "attract": {"type": "boolean"},
            "preference": _NUMBER, "speech": _NUMBER, "distress": _NUMBER}}},
        "ssl": {"type": "array", "items": {"type": "object", "properties": {
            "azimuth_deg": _NUMBER, "energy": _NUMBER, "accepted": {"type": "boolean"}}}},
    },
}
PLAN_SCHEMA: dict[str, Any] = {
    "type": "object", "title": "acousticdiffusion.Plan",
    "description": "a plan or hold as published (plans.jsonl), without the path; stages_ms: per-stage latency",
    "properties": {
        "type": {"type": "string"}, "seq": {"type": "integer"}, "k": {"type": ["integer", "null"]},
        "t": {"type": ["number", "null"]}, "reason": {"type": "string"}, "planner": {"type": "string"},
        "preferred_track": {"type": ["integer", "null"]}, "aligned_rad": _NUMBER, "heading_deg": {"type": ["number", "null"]},
        "stages_ms": {"type": "object", "additionalProperties": _NUMBER},
        "field": {"type": ["object", "null"]},
    },
}
