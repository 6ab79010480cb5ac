"""Per-track ring buffers of separated audio, keyed by ODAS track id."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np


class _Ring:
    __slots__ = ("buf", "pos", "total")

    def __init__(self, capacity: int) -> None:
        self.buf = np.zeros(capacity, dtype=np.float32)
        self.pos = 0  # next write index
        self.total = 0  # samples ever written

    def push(self, x: np.ndarray) -> None:
        cap = self.buf.shape[0]
        if x.shape[0] >= cap:
            self.buf[:] = x[-cap:]
            self.pos = 0
        else:
            end = self.pos + x.shape[0]
            if end <= cap:
                self.buf[self.pos : end] = x
            else:
                k = cap - self.pos
                self.buf[self.pos :] = x[:k]
                self.buf[: end - cap] = x[k:]
            self.pos = end % cap
        self.total += x.shape[0]

    def latest(self) -> np.ndarray:
        cap = self.buf.shape[0]
        n = min(self.total, cap)
        if self.total < cap:
            return self.buf[:n].copy()
        return np.concatenate([self.buf[self.pos :], self.buf[: self.pos]])


class TrackAudioBuffers:
    """One fixed-capacity ring per track id; holds the most recent ``capacity`` samples of each."""

    def __init__(self, capacity: int) -> None:
        if capacity <= 0:
            raise ValueError(f"capacity must be > 0 samples, got {capacity}")
        self.capacity = int(capacity)
        self._rings: dict[int, _Ring] = {}

    def push(self, track_id: int, samples: np.ndarray) -> None:
        """Append mono float samples to ``track_id``'s ring (created on first use)."""
        if track_id <= 0:
            raise ValueError(f"track_id must be a live ODAS id (> 0), got {track_id}")
        x = np.asarray(samples, dtype=np.float32).reshape(-1)
        ring = self._rings.get(track_id)
        if ring is None:
            ring = self._rings[track_id] = _Ring(self.capacity)
        ring.push(x)

    def push_slots(self, slot_ids: Iterable[int], frames: np.ndarray) -> None:
        """Append one ODAS hop: ``frames`` is (hop, n_slots) separated audio, ``slot_ids`` the SST id
        of each slot (0 = empty slot, skipped)."""
        f = np.asarray(frames)
        ids = list(slot_ids)
        if f.ndim != 2 or f.shape[1] != len(ids):
            raise ValueError(f"frames must be (hop, {len(ids)}) for {len(ids)} slots, got {f.shape}")
        for k, tid in enumerate(ids):
            if tid > 0:
                self.push(int(tid), f[:, k])

    def latest(self, track_id: int) -> np.ndarray:
        """The most recent samples of a track, oldest first (at most ``capacity``)."""
        ring = self._rings.get(track_id)
        if ring is None:
            raise KeyError(f"no audio buffered for track id {track_id}")
        return ring.latest()

    def total_samples(self, track_id: int) -> int:
        ring = self._rings.get(track_id)
        return 0 if ring is None else ring.total

    def drop(self, track_id: int) -> None:
        self._rings.pop(track_id, None)

    def retain(self, live_ids: Iterable[int]) -> None:
        """Forget every track not in ``live_ids``."""
        keep = set(live_ids)
        for tid in [t for t in self._rings if t not in keep]:
            del self._rings[tid]

    def track_ids(self) -> list[int]:
        return sorted(self._rings)

    def __contains__(self, track_id: object) -> bool:
        return track_id in self._rings
