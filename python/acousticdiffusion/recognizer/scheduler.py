"""Window scheduler: a trailing window per active track every ``hop_s`` of that track's audio.

Time comes from the audio itself (samples received per track, i.e. ODAS hops), never from arrival.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from acousticdiffusion.recognizer.ring_buffer import TrackAudioBuffers


@dataclass(frozen=True)
class DueWindow:
    track_id: int
    time_s: float  # stream time of the window's last sample
    audio: np.ndarray  # raw trailing audio, oldest first, at most the window length
    total: int | None = None  # samples the track has delivered in all (None: ``audio`` is all of it)


def decisions_due(total: int, hop_samples: int, first_samples: int) -> int:
    """How many decisions a track with ``total`` samples has had: one at ``first_samples`` (when that is
    earlier than the first hop), then one at every multiple of ``hop_samples``."""
    early = 1 if first_samples < hop_samples and total >= first_samples else 0
    return early + total // hop_samples


def decision_ends(n_samples: int, hop_samples: int, first_samples: int) -> list[int]:
    """The sample counts at which a track of ``n_samples`` gets its decisions (the scheduler's schedule)."""
    ends = [first_samples] if first_samples < hop_samples and n_samples >= first_samples else []
    return ends + list(range(hop_samples, n_samples + 1, hop_samples))


class WindowScheduler:
    """Feeds ODAS hops into :class:`TrackAudioBuffers` and says which windows are due.

    A track emits its first window once it has ``first_s`` of audio (default ``hop_s``), then one at
    every multiple of ``hop_s``; each window is the trailing ``window_samples`` (or everything so far
    while the track is younger). Tracks that leave SST are forgotten.
    """

    def __init__(self, window_samples: int, sample_rate: int = 16000, hop_s: float = 0.5,
                 first_s: float | None = None) -> None:
        if hop_s <= 0:
            raise ValueError(f"hop_s must be > 0, got {hop_s}")
        self.sample_rate = int(sample_rate)
        self.hop_samples = int(round(hop_s * sample_rate))
        if self.hop_samples <= 0:
            raise ValueError(f"hop_s={hop_s} is shorter than one sample at {sample_rate} Hz")
        first = hop_s if first_s is None else first_s
        if not 0.0 < first <= hop_s:
            raise ValueError(f"first_s = {first_s} must be in (0, hop_s = {hop_s}]")
        self.first_samples = max(1, int(round(first * sample_rate)))
        self.buffers = TrackAudioBuffers(window_samples)
        self._emitted: dict[int, int] = {}  # decisions emitted per track (an early one counts)
        self._stream_samples = 0

    def feed(self, slot_ids: Iterable[int], frames: np.ndarray) -> list[DueWindow]:
        """Push one hop of separated audio ((hop, n_slots)) with its slots' track ids; return the
        windows due after it, in slot order."""
        ids = [int(i) for i in slot_ids]
        self.buffers.push_slots(ids, frames)
        self._stream_samples += int(np.asarray(frames).shape[0])
        live = [i for i in ids if i > 0]
        self.buffers.retain(live)
        for tid in [t for t in self._emitted if t not in set(live)]:
            del self._emitted[tid]
        due: list[DueWindow] = []
        t = self._stream_samples / self.sample_rate
        for tid in live:
            count = decisions_due(self.buffers.total_samples(tid), self.hop_samples, self.first_samples)
            if count > self._emitted.get(tid, 0):
                self._emitted[tid] = count
                due.append(DueWindow(tid, t, self.buffers.latest(tid), self.buffers.total_samples(tid)))
        return due
