"""The recognizer stage: separated audio in, per-track recognitions out, inline or on a worker thread.

``RecognitionStage`` owns the window scheduler (a trailing 10.24 s window per active track every
``hop_s`` of its audio, the first after ``first_s``; a first decision before one hop can open the gate,
never close it) and the recognizer; ``recognize`` turns due windows into ``RecognitionObs``
stamped with the ODAS time of the hop that completed them. ``RecognitionWorker`` runs ``recognize``
on its own thread so the 10 Hz tick never waits for it; the service drains its results each loop.
"""

from __future__ import annotations

import logging
import queue
import threading
import time

import numpy as np

from acousticdiffusion.recognizer.interface import Recognizer
from acousticdiffusion.recognizer.scheduler import DueWindow, WindowScheduler
from acousticdiffusion.runtime.latency import LatencyStats
from acousticdiffusion.runtime.queues import drain
from acousticdiffusion.windows.observations import RecognitionObs

log = logging.getLogger(__name__)


class RecognitionStage:
    def __init__(self, recognizer: Recognizer, hop_s: float = 0.5, first_s: float | None = None) -> None:
        self.recognizer = recognizer
        self.hop_s = hop_s
        self.first_s = hop_s if first_s is None else first_s
        spec = recognizer.spec
        self.scheduler = WindowScheduler(spec.window_samples, spec.sample_rate, hop_s, self.first_s)
        self.sample_rate = spec.sample_rate

    def reset(self) -> None:
        """Forget every track's audio and speech evidence (ODAS restarted: its track ids start again)."""
        spec = self.recognizer.spec
        self.scheduler = WindowScheduler(spec.window_samples, spec.sample_rate, self.hop_s, self.first_s)
        self.recognizer.reset_tracks()

    @property
    def speech_threshold(self) -> float:
        return self.recognizer.checkpoint.thresholds.speech

    @property
    def beta(self) -> float:
        return self.recognizer.checkpoint.beta

    def feed(self, track_ids: np.ndarray, samples: np.ndarray) -> list[DueWindow]:
        """One hop: ``samples`` (channels, hop) with each channel's track id (0 = empty slot)."""
        return self.scheduler.feed(np.asarray(track_ids).tolist(), np.asarray(samples, dtype=np.float32).T)

    def recognize(self, due: list[DueWindow], t: float) -> list[RecognitionObs]:
        if not due:
            return []
        recs = self.recognizer.process(due, self.sample_rate, open_only_below=self.scheduler.hop_samples)
        return [RecognitionObs(t, tid, r.speech_logit, r.distress_prob, r.latent) for tid, r in sorted(recs.items())]


class RecognitionWorker:
    """``submit`` due windows; ``drain`` finished recognitions. Keeps at most ``backlog`` batches:
    when the recognizer falls behind, the oldest batch is dropped (and counted), never the tick.
    ``new_generation()`` (after an ODAS restart) discards results of windows submitted before it."""

    def __init__(self, stage: RecognitionStage, backlog: int = 4) -> None:
        self.stage = stage
        self._in: queue.Queue[tuple[list[DueWindow], float, int] | None] = queue.Queue()
        self._out: queue.Queue[tuple[int, RecognitionObs]] = queue.Queue()
        self.generation = 0
        self.backlog = backlog
        self.dropped = 0
        self.latency = LatencyStats()
        self._thread = threading.Thread(target=self._loop, name="recognizer", daemon=True)
        self._thread.start()

    def submit(self, due: list[DueWindow], t: float) -> None:
        if not due:
            return
        while self._in.qsize() >= self.backlog:
            try:
                self._in.get_nowait()
                self.dropped += 1
                log.warning("recognizer behind: dropped a batch of windows (%d so far)", self.dropped)
            except queue.Empty:
                break
        self._in.put((due, t, self.generation))

    def new_generation(self) -> None:
        self.generation += 1

    def drain(self) -> list[RecognitionObs]:
        return [r for g, r in drain(self._out) if g == self.generation]

    def _loop(self) -> None:
        while True:
            item = self._in.get()
            if item is None:
                return
            due, t, gen = item
            t0 = time.perf_counter()
            try:
                for r in self.stage.recognize(due, t):
                    self._out.put((gen, r))
            except Exception:  # keep the runtime alive; the error is logged with its traceback
                log.exception("recognizer failed on %d window(s)", len(due))
            self.latency.add("recognizer", (time.perf_counter() - t0) * 1e3)

    def close(self) -> None:
        self._in.put(None)
        self._thread.join(timeout=5.0)
