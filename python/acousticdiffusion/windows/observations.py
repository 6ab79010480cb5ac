"""The window builder's time-stamped inputs that do not come from ODAS: odometry and recognitions.

The ODAS streams' observations are ``acousticdiffusion.odas.observations.SslObs`` / ``SstObs`` (built
from the parser's events or arrays, with its ``accepted`` flag).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt


@dataclasses.dataclass(frozen=True)
class OdomObs:
    t: float  # seconds on the ODAS time base
    x: float
    y: float
    yaw: float


@dataclasses.dataclass(frozen=True)
class RecognitionObs:
    """A recognizer result for one track, usable from time ``t`` on."""

    t: float
    track_id: int
    speech_logit: float
    distress_prob: float
    latent: npt.NDArray[np.float32]  # (128,)
