"""What the runtime core tells an observer (the Foxglove view, a recorder): a Protocol and the tick.

``RuntimeCore`` calls an observer it was given, after every input it consumed, with what it already
has: the input, the plans it made from it, and, when the input closed 10 Hz ticks, a ``TickView`` of
the newest one. The observer must not change the core; it is called on the core's thread, so it
must be quick (the Foxglove sink renders the belief and queues the rest for its own thread), and it
must call ``belief()`` before it returns (the field moves on with the next input). Nothing here
imports a visualization package: a core without an observer calls nothing.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Protocol

import numpy as np
import numpy.typing as npt

from acousticdiffusion.odas.observations import SslObs
from acousticdiffusion.windows.builder import TrackView

if TYPE_CHECKING:
    from acousticdiffusion.runtime.core import Input, Plan


@dataclasses.dataclass(frozen=True)
class TickView:
    """The newest applied tick as the core sees it.

    ``tracks``: its accepted SST tracks with their roles; ``recognitions``: track id -> (speech logit,
    distress probability) of the tracks of this tick that have a recognition (inherited ones
    included); ``ssl``: the tick's SSL message, if any; ``held``: the hold reason while held;
    ``belief()``: the field rendered at this tick, (3, H, W) log-odds per channel (agnostic, attract,
    neutral), computed only when called."""

    k: int
    t: float
    pose: tuple[float, float, float]
    tracks: tuple[TrackView, ...]
    recognitions: Mapping[int, tuple[float, float]]
    ssl: SslObs | None
    preferred_track: int | None
    held: str | None
    belief: Callable[[], npt.NDArray[np.float32]]


class TickObserver(Protocol):
    def on_push(self, obs: Input, plans: list[Plan], tick: TickView | None) -> None:
        """After the core consumed ``obs``: the plans it made and, if it closed ticks, the newest."""
        ...

    def close(self) -> None: ...
