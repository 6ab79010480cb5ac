"""The synthesis configuration: one TOML file (the shipped synth.toml) with a table per part."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path
from typing import Any

from acousticdiffusion.dataset.recognition import RecognitionConfig, stats_fingerprint
from acousticdiffusion.expert.potential import ExpertConfig
from acousticdiffusion.occupancy.lidar import LidarConfig
from acousticdiffusion.odas.link_config import OdasConfig
from acousticdiffusion.resources import shipped_config
from acousticdiffusion.scenes.library import LibraryConfig
from acousticdiffusion.scenes.scene import SceneConfig
from acousticdiffusion.sim.params import SimParams
from acousticdiffusion.tomlconfig import ConfigError, load_tables
from acousticdiffusion.windows.builder import WindowConfig

VAL_WINDOWS = 414
VAL_FEMALE, VAL_MALE, VAL_NO_CALLER = 160, 136, 118
VAL_COMPETING_FEMALE, VAL_COMPETING_MALE = 60, 52
"""Paper Sec. IV-A: 414 = 296 caller windows (160 female, 136 male; 112 with a competing speaker) + 118
without a caller. The paper does not split the 112 by voice: 60/52 is proportional (160:136)."""


@dataclasses.dataclass(frozen=True)
class ShardConfig:
    """TOML table ``[dataset]``."""

    shard_size: int = 64

    def __post_init__(self) -> None:
        if self.shard_size < 1:
            raise ConfigError(f"[dataset] `shard_size` = {self.shard_size}: must be >= 1")


@dataclasses.dataclass(frozen=True)
class SynthConfig:
    scene: SceneConfig = SceneConfig()
    library: LibraryConfig = LibraryConfig()
    sim: SimParams = SimParams()
    expert: ExpertConfig = ExpertConfig()
    windows: WindowConfig = WindowConfig()
    odas: OdasConfig = OdasConfig()
    dataset: ShardConfig = ShardConfig()
    recognition: RecognitionConfig = RecognitionConfig()
    lidar: LidarConfig = LidarConfig()

    @classmethod
    def from_toml(cls, path: str | Path) -> SynthConfig:
        return load_tables(cls, path)

    def as_dict(self) -> dict[str, Any]:
        return {f.name: dataclasses.asdict(getattr(self, f.name)) for f in dataclasses.fields(self)}

    def content_hash(self) -> str:
        d = self.as_dict()
        d["library"].pop("cache_dir", None)
        if d["recognition"]["model"] == "oracle":  # today's recognitions: the hash of existing datasets stays
            d.pop("recognition")
        else:  # the fitted statistics are part of the recipe: refitting them makes another dataset
            d["recognition"]["stats_sha256"] = stats_fingerprint(self.recognition)
        return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:16]


def default_config_path() -> Path:
    """The shipped ``synth.toml`` (it holds the simulator's fit to the real captures)."""
    return shipped_config("synth")
