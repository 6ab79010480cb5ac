"""The optimizer, schedule and checkpoint settings that training and distillation share.

``TrainConfig`` (``[train]``) and ``DistillConfig`` (``[distill]``) extend :class:`OptimConfig`; each
names its TOML table in ``SECTION`` and may give its own defaults. Checkpoints store ``to_dict()``,
and a resumed run compares those dicts, so a field's place in the class does not matter.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, ClassVar, TypeVar

from acousticdiffusion.tomlconfig import ConfigError, check_int, check_numbers, from_mapping, load

C = TypeVar("C", bound="OptimConfig")


@dataclasses.dataclass(frozen=True)
class OptimConfig:
    """AdamW with linear warm-up and cosine decay, an EMA of the weights, periodic validation and
    atomic checkpoints (``train.py``, ``distill.py``)."""

    SECTION: ClassVar[str] = "optim"

    steps: int = 3000
    batch_size: int = 64
    lr: float = 3e-4
    weight_decay: float = 1e-6
    warmup_steps: int = 200
    ema_power: float = 0.75
    seed: int = 0
    ckpt_every: int = 250
    val_every: int = 500
    keep_checkpoints: int = 2
    threads: int = 2
    device: str = "cpu"
    """'cpu' or a torch device such as 'cuda' or 'cuda:1'."""

    def __post_init__(self) -> None:
        table = self.SECTION
        if not isinstance(self.device, str) or not (self.device == "cpu" or self.device.startswith("cuda")):
            raise ConfigError(f"[{table}] `device` = {self.device!r}: must be 'cpu' or 'cuda[:N]'")
        for name in ("steps", "batch_size", "ckpt_every", "val_every", "keep_checkpoints", "threads"):
            check_int(table, self, name, 1)
        check_int(table, self, "warmup_steps", 0)
        check_numbers(table, self, "lr")
        check_numbers(table, self, "ema_power")
        check_numbers(table, self, "weight_decay", strict=False)

    @classmethod
    def from_toml(cls: type[C], path: str | Path) -> C:
        """The ``[SECTION]`` table of a TOML file (missing keys keep their defaults)."""
        return load(cls, path, cls.SECTION)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able values (tuples as lists), as stored in checkpoints."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()}

    @classmethod
    def from_dict(cls: type[C], d: dict[str, Any]) -> C:
        """Inverse of :meth:`to_dict`; unknown keys or wrong types raise a ConfigError naming the table."""
        return from_mapping(cls, d, f"[{cls.SECTION}]")
