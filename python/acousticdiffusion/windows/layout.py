"""The window layout (DESIGN.md section 7): every array the policy sees, its shape, order and meaning.

The dataset (issue 5), the policy (issue 6) and the robot runtime (issue 8) all use these constants
unchanged. ``LAYOUT_VERSION`` is stored in dataset manifests, shard metadata and (later) policy
checkpoints; ``check_layout_version`` turns a mismatch into a clear error. Change any constant here
and bump the version. See docs/windows.md.
"""

from __future__ import annotations

import math

from acousticdiffusion.errors import LayoutError

LAYOUT_VERSION = "ad-windows-2"
COMPATIBLE_LAYOUTS = ("ad-windows-1",)
"""Older layouts whose arrays are a subset of this one, unchanged: ad-windows-1 had no ``occupancy``
array. A model made with one of them (one that does not read ``occupancy``) runs on this layout."""

# --- BEV stack [BEV_CHANNELS, BEV_SIZE, BEV_SIZE] float32 -----------------------------------------
BEV_SIZE = 64
"""Cells per side of the window field (robot-centric, +-8 m at 0.25 m)."""
BEV_RESOLUTION = 0.25
BEV_CHANNELS = 6
BEV_CHANNEL_NAMES = (
    "field_agnostic", "field_attract", "field_neutral",  # normalized log-odds (L - max_c) / 20, in [-1, 0]
    "rays_agnostic", "rays_attract", "rays_neutral",  # this tick's ray maps, in [0, 1]
)
BEV_LOGODDS_SCALE = 20.0
"""Field channels are ``clip((L - max(L_c)) / BEV_LOGODDS_SCALE, -1, 0)`` per channel."""

OCCUPANCY_NAME = "occupancy"
"""``occupancy [BEV_SIZE, BEV_SIZE]`` float32, the BEV's robot-centric obstacle channel (same cells as
the field channels): 1 where the local occupancy grid (lidar) has an occupied cell, 0 free or unknown.
A policy that declares ``occupancy = true`` reads it as a 7th BEV channel."""

# --- DoA tokens [DOA_HISTORY, DOA_SLOTS, DOA_FEATURES] float32 -----------------------------------
TICK_HZ = 10.0
TICK_S = 1.0 / TICK_HZ
DOA_HISTORY = 10
"""Ticks of history (1 s at 10 Hz); index DOA_HISTORY - 1 is the current tick."""
DOA_SLOTS = 4
"""ODAS SST slots; token s is slot s (ODAS keeps a track in one slot while it lives)."""
DOA_FEATURE_NAMES = (
    "cos_bearing", "sin_bearing",  # robot-frame bearing at that tick
    "elevation",  # radians, base frame
    "activity",  # SST activity in [0, 1]
    "attract",  # 1 for ATTRACT, 0 for NEUTRAL (or no recognition yet)
    "speech_logit",  # latest speech logit of the track, clipped to [-SPEECH_LOGIT_CLIP, +]; 0 if none
    "preference",  # role preference (in [beta, 1] for ATTRACT, 0 otherwise)
    "mask",  # 1 where the slot held an accepted observation this tick, else the row is all 0
)
DOA_FEATURES = len(DOA_FEATURE_NAMES)
SPEECH_LOGIT_CLIP = 10.0

# --- ego state ------------------------------------------------------------------------------------
EGO_HISTORY = DOA_HISTORY
"""Pose history ticks: ``ego_pose[h] = (x, y, yaw)`` of tick h in the current robot frame (last = 0)."""
EGO_POSE_FEATURES = 3
READOUT_SHAPE = (3, 10)
"""``BevField.readout_array()``: per channel cx, cy, var_x, cov_xy, var_y, confidence, entropy, peak,
bearing, range (docs/field.md)."""

# --- audio latent ---------------------------------------------------------------------------------
LATENT_DIM = 128

# --- supervision ----------------------------------------------------------------------------------
TRAJ_STEPS = 80
"""Expert waypoints: 8 s at 10 Hz, robot frame at the window tick, waypoint j at t + (j + 1) / 10 s."""
TRAJ_DIMS = 2

# --- per-window metadata (evaluation) -------------------------------------------------------------
MAX_DISTRACTORS = 4
VOICE_NONE, VOICE_FEMALE, VOICE_MALE = 0, 1, 2
DISTRACTOR_CLASSES = ("domestic", "laughter", "music", "instrument", "telephone")
"""The paper's non-speech classes (Table I); index + 1 is the class code, 0 = no distractor."""

# name -> (shape, dtype); the leading window axis is added in shards
ARRAYS: dict[str, tuple[tuple[int, ...], str]] = {
    "bev": ((BEV_CHANNELS, BEV_SIZE, BEV_SIZE), "float32"),
    "doa": ((DOA_HISTORY, DOA_SLOTS, DOA_FEATURES), "float32"),
    "ego_pose": ((EGO_HISTORY, EGO_POSE_FEATURES), "float32"),
    "readout": (READOUT_SHAPE, "float32"),
    "latent": ((LATENT_DIM,), "float32"),
    "latent_mask": ((), "float32"),
    "occupancy": ((BEV_SIZE, BEV_SIZE), "float32"),
    # supervision (dataset only; the runtime leaves them empty)
    "target": ((TRAJ_STEPS, TRAJ_DIMS), "float32"),
    "source": ((2,), "float32"),
    "source_mask": ((), "float32"),
    # metadata, robot frame at the window tick
    "has_caller": ((), "int32"),
    "caller_voice": ((), "int32"),  # VOICE_*
    "caller_pos": ((2,), "float32"),
    "caller_bearing": ((), "float32"),
    "has_competing": ((), "int32"),
    "competing_pos": ((2,), "float32"),
    "distractor_class": ((MAX_DISTRACTORS,), "int32"),  # 0 none, else DISTRACTOR_CLASSES index + 1
    "distractor_pos": ((MAX_DISTRACTORS, 2), "float32"),
    "scene_index": ((), "int64"),
}
INPUT_ARRAYS = ("bev", "doa", "ego_pose", "readout", "latent", "latent_mask", "occupancy")
SUPERVISION_ARRAYS = ("target", "source", "source_mask")
METADATA_ARRAYS = tuple(k for k in ARRAYS if k not in INPUT_ARRAYS + SUPERVISION_ARRAYS)


def model_layout_ok(model: object, runtime: object) -> bool:
    """A model made with layout ``model`` runs on windows of layout ``runtime``: the same version, or
    this code's layout and a compatible older one."""
    return model == runtime or (runtime == LAYOUT_VERSION and model in COMPATIBLE_LAYOUTS)


def check_layout_version(found: object, where: str) -> None:
    """Raise ``LayoutError`` unless ``found`` equals ``LAYOUT_VERSION``."""
    if found != LAYOUT_VERSION:
        raise LayoutError(
            f"{where}: window layout version {found!r} does not match this code's {LAYOUT_VERSION!r}; "
            "regenerate the data (acousticdiffusion synth) or use the matching code version"
        )
