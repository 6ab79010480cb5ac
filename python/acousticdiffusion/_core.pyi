"""Type stubs for the compiled core ``acousticdiffusion._core`` (checked by tests/test_stubs.py)."""

from __future__ import annotations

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
