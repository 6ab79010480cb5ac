"""The Foxglove channels of a run: topic names, frames and what each carries (no Foxglove import).

Every message is stamped on the ODAS time base: ``log_time`` and the message's own timestamp are the
ODAS time of the tick or input in nanoseconds (a live run's ODAS time counts from its first message,
so Foxglove shows times near 1970-01-01; ``replay`` and ``export-mcap`` give the same stamps as the
live run). docs/runtime.md has the table; ``layout.json`` beside this module opens them.
"""

from __future__ import annotations

ODOM_FRAME = "odom"
"""The odometry frame (fixed): paths, the driven path, simulated truth."""
BASE_FRAME = "base_link"
"""The robot frame (moves with ``/tf``): the belief grids, ODAS tracks and SSL potentials."""

BELIEF_CHANNELS = ("agnostic", "attract", "neutral")
"""The field's role channels (``acousticdiffusion.field``: AGNOSTIC, ATTRACT, NEUTRAL), one Grid each."""

TF = "/tf"
BELIEF = {name: f"/belief/{name}" for name in BELIEF_CHANNELS}
TRACKS = "/odas/tracks"
SSL = "/odas/ssl"
PATH = "/plan/path"
CANDIDATES = "/plan/candidates"
DRIVEN = "/odom/path"
TICK = "/runtime/tick"
PLAN = "/runtime/plan"
LOG = "/runtime/log"
TRUTH = "/truth"

SCHEMAS: dict[str, str] = {
    TF: "foxglove.FrameTransform",
    **{topic: "foxglove.Grid" for topic in BELIEF.values()},
    TRACKS: "foxglove.SceneUpdate",
    SSL: "foxglove.SceneUpdate",
    PATH: "foxglove.PosesInFrame",
    CANDIDATES: "foxglove.SceneUpdate",
    DRIVEN: "foxglove.PosesInFrame",
    TICK: "acousticdiffusion.Tick",
    PLAN: "acousticdiffusion.Plan",
    LOG: "foxglove.Log",
    TRUTH: "foxglove.SceneUpdate",
}
"""topic -> schema name (``foxglove.*``: protobuf, the SDK's well-known schemas; ``acousticdiffusion.*``: JSON)."""

PER_TICK = (TF, *BELIEF.values(), TRACKS, SSL, TICK)
"""Topics with one message per applied tick (``DRIVEN`` every ``DRIVEN_EVERY`` ticks, ``TRUTH`` per tick
where the truth is known)."""
PER_PLAN = (PATH, PLAN)
"""Topics with one message per plan or hold (a hold publishes an empty path)."""
DRIVEN_EVERY = 10
DRIVEN_KEEP = 600
"""The driven path is re-sent every 10 ticks (1 s) with the last 600 tick poses (60 s)."""
