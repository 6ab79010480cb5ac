"""Type stubs for the compiled core ``acousticdiffusion._core`` (checked by tests/test_stubs.py)."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

__version__: str

# --- bev_field ---------------------------------------------------------------------------------

class FieldError(ValueError):
    """Invalid BEV field configuration or input; the message names the field and the value."""

ArrayLike1 = npt.ArrayLike

class Readout:
    """Softmax readout of one channel (robot frame: x forward, y left; metres, radians)."""

    @property
    def centroid(self) -> tuple[float, float]: ...
    @property
    def covariance(self) -> tuple[tuple[float, float], tuple[float, float]]: ...
    @property
    def confidence(self) -> float: ...
    @property
    def entropy(self) -> float: ...
    @property
    def peak(self) -> float: ...
    @property
    def bearing(self) -> float: ...
    @property
    def range(self) -> float: ...

class BevField:
    """The BEV belief field. Channels: 0 agnostic, 1 attract, 2 neutral."""

    def __init__(
        self,
        *,
        size: int | None = None,
        resolution: float | None = None,
        kappa_min: float | None = None,
        kappa_max: float | None = None,
        strength_floor: float | None = None,
        half_life_s: float | None = None,
        clamp_min: float | None = None,
        clamp_max: float | None = None,
        prior: float | None = None,
        min_range: float | None = None,
        max_range: float | None = None,
        effective_sample_factor: float | None = None,
        parallel_min_cells: int | None = None,
    ) -> None: ...
    @property
    def config(self) -> dict[str, float | int]: ...
    @property
    def size(self) -> int: ...
    @property
    def resolution(self) -> float: ...
    @property
    def pose(self) -> tuple[float, float, float]: ...
    @property
    def ticks(self) -> int: ...
    @property
    def unobserved_level(self) -> tuple[float, float, float]: ...
    def reset(self) -> None: ...
    def predict(self, dx: float, dy: float, dyaw: float, dt: float) -> None: ...
    def observe(self, theta: ArrayLike1, kappa: ArrayLike1, channel: ArrayLike1) -> None: ...
    def kappa_for_strength(self, strength: float) -> float: ...
    def render(self) -> None: ...
    def view(self) -> npt.NDArray[np.float32]:
        """Zero-copy read-only (3, N, N) log-odds, ``[channel, iy, ix]``; live (later updates show)."""
    def readouts(self) -> list[Readout]: ...
    def readout_array(self) -> npt.NDArray[np.float64]:
        """(3, 10): cx, cy, var_x, cov_xy, var_y, confidence, entropy, peak, bearing, range."""
    def posterior(self, channel: int) -> npt.NDArray[np.float32]: ...
    def ray_maps(self, theta: ArrayLike1, kappa: ArrayLike1, channel: ArrayLike1) -> npt.NDArray[np.float32]: ...
    def store_grid(self, channel: int) -> tuple[npt.NDArray[np.float32], float, float]: ...

def warp_grid(
    grid: npt.NDArray[np.float32], resolution: float, dx: float, dy: float, dyaw: float, fill: float = 0.0
) -> npt.NDArray[np.float32]: ...
def field_config_defaults() -> dict[str, float | int]: ...

# --- odas --------------------------------------------------------------------------------------

class OdasError(Exception):
    """ODAS link error (odas::OdasError): the base of the three variant classes below."""

class OdasConfigError(OdasError, ValueError):
    """An invalid ODAS config value, listener setting or argument (odas::OdasError::Config); names the field and value."""

class OdasParseError(OdasError, ValueError):
    """Malformed ODAS input (odas::OdasError::Parse, MessageTooLarge, Garbage, Truncated, Audio)."""

class OdasIoError(OdasError, OSError):
    """A file or socket error on the ODAS link (odas::OdasError::Io)."""

class OdasBindError(OdasError, OSError):
    """A listener port that cannot be bound (in use, not permitted, not local); names the port field."""

# ``config`` dicts take the keys hop_size, sample_rate, max_message_bytes, extrinsic
# (tx, ty, tz, roll, pitch, yaw), near_vertical_elevation, min_activity, min_energy,
# max_timestamp_jump_s.
# Event dicts have a "type" key: "ssl", "sst", "audio", "connected" (+ "peer", "reading": the
# connection read then or None), "disconnected" (+ "reason", "was_read"), "handover" ("connection"
# now read, "from", "reason", "idle": the one before delivered nothing) or "error" (+ "kind", "offset", "message").

def check_host(host: str) -> None:
    """An IP address or a host name, checked without a lookup; ``OdasConfigError`` otherwise."""

def check_odas_config(config: dict[str, Any]) -> None:
    """Validate a ``config`` dict; ``OdasConfigError`` names the field and the value."""

def read_odas_capture(
    path: str, *, channels: int | None = None, sample_bits: int = 16, config: dict[str, Any] | None = None
) -> dict[str, Any]:
    """{"ssl": dict of arrays | None, "sst": ... | None, "audio": ... | None, "errors": [(file, offset, message)]}."""

def parse_odas(
    data: bytes, kind: str, *, derive: bool = True, config: dict[str, Any] | None = None
) -> dict[str, Any]:
    """{"messages": dict of arrays, "errors": [(offset, message)]} for kind "ssl" or "sst"."""

class OdasStreamParser:
    """Incremental parser of one ODAS JSON stream; any chunking gives the same events."""

    def __init__(self, kind: str, *, config: dict[str, Any] | None = None) -> None: ...
    def feed(self, data: bytes) -> list[dict[str, Any]]: ...
    def finish(self) -> list[dict[str, Any]]: ...
    @property
    def bytes_fed(self) -> int: ...
    @property
    def buffered(self) -> int: ...

class OdasListenerSettings:
    """Listener settings, validated on construction (nothing is bound); ``OdasConfigError`` names
    the field and the value. Ports None disable a stream, 0 picks a free port."""

    def __init__(
        self,
        *,
        host: str = "127.0.0.1",
        ssl_port: int | None = 9001,
        sst_port: int | None = 9000,
        separated_port: int | None = 10000,
        postfiltered_port: int | None = 10010,
        channels: int = 4,
        sample_bits: int = 16,
        queue_capacity: int = 8192,
        join_window: int = 1024,
        takeover_idle_s: float = 0.2,
        config: dict[str, Any] | None = None,
    ) -> None: ...

class OdasListener:
    """TCP server ODAS connects to (docs/odas.md: connection policy); binds on construction."""

    def __init__(self, settings: OdasListenerSettings) -> None: ...
    def port(self, stream: str) -> int | None: ...
    def next_event(self, timeout: float | None = None) -> dict[str, Any] | None: ...
    def poll(self, max_events: int = 4096) -> list[dict[str, Any]]: ...
    def status(self) -> list[dict[str, Any]]: ...
    def close(self) -> None: ...
    @property
    def closed(self) -> bool: ...
    def __enter__(self) -> OdasListener: ...
    def __exit__(self, *args: object) -> None: ...

# --- planners ----------------------------------------------------------------------------------
# Costmaps are 2-D uint8 arrays indexed [row, col] = [y, x]: 0..254 traversal cost, 255 lethal.
# Moving d metres through a cell of cost c costs d * (1 + 2.0 * c / 252) (Nav2 Smac 2D).

class PlannerError(ValueError):
    """Invalid planner input or configuration; the message names the field and the value."""

class PlannedPath:
    """A planned path in metres (costmap frame)."""

    @property
    def found(self) -> bool: ...
    @property
    def points(self) -> npt.NDArray[np.float64]: ...
    @property
    def cost(self) -> float: ...
    @property
    def length(self) -> float: ...
    @property
    def raw_cost(self) -> float: ...
    @property
    def iterations(self) -> int: ...
    @property
    def nodes(self) -> int: ...
    @property
    def elapsed_s(self) -> float: ...

class AStarPlanner:
    """Optimal 8-connected grid A* (no corner cutting); the path runs through cell centres."""

    def __init__(
        self,
        *,
        resolution: float = 0.1,
        origin: tuple[float, float] = (0.0, 0.0),
        heuristic: str = "euclidean",
    ) -> None: ...
    @property
    def resolution(self) -> float: ...
    @property
    def origin(self) -> tuple[float, float]: ...
    @property
    def heuristic(self) -> str: ...
    def plan(
        self, costmap_array: npt.NDArray[np.uint8], start: tuple[float, float], goal: tuple[float, float]
    ) -> PlannedPath: ...

class RrtStarPlanner:
    """Seeded RRT* (k-nearest rewiring, goal bias, exact segment checks, shortcut pass).

    None keeps the core default (step_size 1.5, goal_bias 0.05, max_iterations 1000);
    k_neighbors None uses the RRT* formula; shortcut_iterations -1 is the default (100), None
    disables shortcutting.
    """

    def __init__(
        self,
        *,
        resolution: float = 0.1,
        origin: tuple[float, float] = (0.0, 0.0),
        step_size: float | None = None,
        goal_bias: float | None = None,
        k_neighbors: int | None = None,
        max_iterations: int | None = None,
        max_time_s: float | None = None,
        region_half_side: float | None = None,
        shortcut_iterations: int | None = -1,
        seed: int = 0,
    ) -> None: ...
    @property
    def resolution(self) -> float: ...
    @property
    def origin(self) -> tuple[float, float]: ...
    @property
    def config(self) -> dict[str, float | int | None]: ...
    def plan(
        self,
        costmap_array: npt.NDArray[np.uint8],
        start: tuple[float, float],
        goal: tuple[float, float],
        *,
        seed: int | None = None,
    ) -> PlannedPath: ...

def planner_scenario(
    seed: int,
    *,
    size_m: float = 10.0,
    resolution: float = 0.1,
    obstacle_fraction: float = 0.18,
    min_side_m: float = 0.2,
    max_side_m: float = 1.5,
    start_goal_distance: float = 9.0,
    clearance_m: float = 0.2,
) -> tuple[npt.NDArray[np.uint8], tuple[float, float], tuple[float, float]]: ...
def costmap_segment_cost(
    costmap_array: npt.NDArray[np.uint8],
    a: tuple[float, float],
    b: tuple[float, float],
    *,
    resolution: float = 0.1,
    origin: tuple[float, float] = (0.0, 0.0),
) -> float | None: ...
