"""The BEV belief field: configuration and construction of the compiled ``BevField``.

The field itself is Rust (``acousticdiffusion._core.BevField``, crate ``bev_field``); this module
holds its TOML-loadable configuration. Channels: 0 agnostic (untracked SSL potentials), 1 attract,
2 neutral (tracked SST bearings by role). See docs/field.md for the model and its choices.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from acousticdiffusion import _core
from acousticdiffusion.tomlconfig import load

AGNOSTIC, ATTRACT, NEUTRAL = 0, 1, 2
CHANNEL_NAMES = ("agnostic", "attract", "neutral")
READOUT_FIELDS = (
    "cx", "cy", "var_x", "cov_xy", "var_y", "confidence", "entropy", "peak", "bearing", "range",
)


@dataclasses.dataclass(frozen=True)
class FieldConfig:
    """Configuration of the belief field (TOML table ``[field]``); defaults equal the Rust core's."""

    size: int = 128
    """Cells per side of the robot-centric view."""
    resolution: float = 0.125
    """Cell edge in metres (128 x 0.125 m = +-8 m)."""
    kappa_min: float = 8.0
    """Von Mises concentration of the weakest accepted detection."""
    kappa_max: float = 130.0
    """Concentration of a detection of strength 1 (about 5 deg of bearing noise)."""
    strength_floor: float = 0.1
    """Energy/activity at or below which a detection carries no evidence."""
    half_life_s: float = 8.0
    """Evidence half-life in seconds; inf disables decay."""
    clamp_min: float = -60.0
    clamp_max: float = 60.0
    prior: float = 0.0
    min_range: float = 0.3
    max_range: float = 12.0
    effective_sample_factor: float = 0.5
    """Scale of each observation's log-likelihood: 10 Hz bearings of one track are correlated."""
    parallel_min_cells: int = 1 << 20
    """Store size (cells, about 2 N^2) from which rayon parallelizes the per-cell store passes."""

    @classmethod
    def from_toml(cls, path: str | Path) -> FieldConfig:
        return load(cls, path, "field")

    def build(self) -> _core.BevField:
        """A new field with this configuration (raises ``FieldError`` naming a bad value)."""
        return _core.BevField(**dataclasses.asdict(self))

    @property
    def extent_m(self) -> float:
        """Half-width of the robot-centric view in metres."""
        return self.size * self.resolution / 2.0

    def decay(self, dt: float) -> float:
        """rho = 0.5^(dt / half_life)."""
        return 1.0 if math.isinf(self.half_life_s) else 0.5 ** (dt / self.half_life_s)
