"""What every recognizer backend returns for a batch of canonical windows."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from acousticdiffusion.recognizer.canonicalize import CanonicalWindow


@dataclass(frozen=True)
class BackendOutput:
    speech_logit: np.ndarray  # (batch,)
    distress_logit: np.ndarray  # (batch,)
    latent: np.ndarray  # (batch, 128)


class Backend(Protocol):
    name: str

    def infer(self, windows: Sequence[CanonicalWindow]) -> BackendOutput: ...
