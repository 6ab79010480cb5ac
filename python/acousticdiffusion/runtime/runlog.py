"""The run log: every input the runtime core consumed and every plan it made, replayable bit for bit.

A run folder holds ``meta.json`` (config, models, versions; written atomically at start), ``inputs.jsonl``
(one core input per line, in the order the core consumed it: ssl, sst, odom, rec, health, reset, grid), ``plans.jsonl`` (one plan per line),
``separated.raw`` (the separated audio as received, ODAS's format, when recorded) and, at the end,
``latency.json``. JSON floats are written with ``repr`` and read back exactly; float32 arrays
(latents) round-trip through float64 exactly. Lines are flushed at least every ``flush_s`` seconds,
so a crash loses at most that much; a torn last line is skipped on reading.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, BinaryIO, TextIO

import numpy as np

from acousticdiffusion import atomic
from acousticdiffusion.occupancy.grid import OccupancyGrid
from acousticdiffusion.occupancy.wire import decode_json, encode_json
from acousticdiffusion.runtime.core import Health, Input, TrackReset
from acousticdiffusion.odas.observations import SslObs, SstObs
from acousticdiffusion.windows.observations import OdomObs, RecognitionObs

log = logging.getLogger(__name__)

INPUTS, PLANS, META, AUDIO, LATENCY = "inputs.jsonl", "plans.jsonl", "meta.json", "separated.raw", "latency.json"
_KINDS: dict[type, str] = {SslObs: "ssl", SstObs: "sst", OdomObs: "odom", RecognitionObs: "rec", Health: "health",
                           TrackReset: "reset"}
_TYPES = {v: k for k, v in _KINDS.items()}
_DTYPES = {"accepted": np.bool_, "ids": np.int64, "latent": np.float32}


def _logged_fields(cls: type) -> list[dataclasses.Field[Any]]:
    """The fields an input is logged with: transport metadata (``SslObs.received``) is not."""
    return [f for f in dataclasses.fields(cls) if f.metadata.get("logged", True)]


def encode_input(obs: Input) -> dict[str, Any]:
    if isinstance(obs, OccupancyGrid):
        return {"type": "grid", "line": encode_json(obs, b64=True)}  # exact: float64 repr, int8 bytes
    kind = _KINDS.get(type(obs))
    if kind is None:
        raise TypeError(f"not a runtime input: {type(obs).__name__}")
    d: dict[str, Any] = {"type": kind}
    for f in _logged_fields(type(obs)):
        v = getattr(obs, f.name)
        d[f.name] = v.tolist() if isinstance(v, np.ndarray) else v
    return d


def decode_input(d: dict[str, Any]) -> Input:
    d = dict(d)
    kind = d.pop("type", None)
    if kind == "grid":
        return decode_json(d["line"])
    cls = _TYPES.get(kind)  # type: ignore[arg-type]
    if cls is None:
        raise ValueError(f"run log: unknown input type {kind!r}")
    kwargs = {}
    for f in _logged_fields(cls):
        v = d[f.name]
        if isinstance(v, list):
            v = np.asarray(v, dtype=_DTYPES.get(f.name, np.float64))
        kwargs[f.name] = v
    return cls(**kwargs)


class RunLog:
    def __init__(self, folder: str | Path, meta: dict[str, Any], record_audio: bool = True, flush_s: float = 0.5) -> None:
        self.folder = Path(folder)
        if any((self.folder / f).exists() for f in (INPUTS, PLANS, AUDIO)):
            raise FileExistsError(f"run log folder {self.folder} already holds a run; give another folder "
                                  "(the old run is kept: mixing two runs would make neither replayable)")
        self.folder.mkdir(parents=True, exist_ok=True)
        atomic.write_json(self.folder / META, meta)
        self._inputs: TextIO = (self.folder / INPUTS).open("a", encoding="utf-8")
        self._plans: TextIO = (self.folder / PLANS).open("a", encoding="utf-8")
        self._audio: BinaryIO | None = (self.folder / AUDIO).open("ab") if record_audio else None
        self.flush_s = flush_s
        self._flushed = time.monotonic()
        self.inputs = 0
        self.plans = 0

    def input(self, obs: Input) -> None:
        self._inputs.write(json.dumps(encode_input(obs)) + "\n")
        self.inputs += 1
        self.maybe_flush()

    def plan(self, plan_json: dict[str, Any]) -> None:
        self._plans.write(json.dumps(plan_json) + "\n")
        self.plans += 1
        self.maybe_flush()

    def audio(self, hop: bytes) -> None:
        if self._audio is not None:
            self._audio.write(hop)
            self.maybe_flush()

    def maybe_flush(self) -> None:
        """Flush when ``flush_s`` has passed since the last flush (call it from an idle loop too)."""
        now = time.monotonic()
        if now - self._flushed >= self.flush_s:
            self.flush()
            self._flushed = now

    def flush(self) -> None:
        for fh in (self._inputs, self._plans, self._audio):
            if fh is not None:
                fh.flush()

    def close(self, latency: dict[str, Any] | None = None) -> None:
        self.flush()
        for fh in (self._inputs, self._plans, self._audio):
            if fh is not None:
                fh.close()
        if latency is not None:
            atomic.write_json(self.folder / LATENCY, latency)


def _lines(path: Path) -> Iterator[dict[str, Any]]:
    with path.open(encoding="utf-8") as fh:
        for n, line in enumerate(fh, 1):
            if not line.endswith("\n"):
                log.warning("%s:%d: torn last line skipped (the run ended mid-write)", path, n)
                return
            yield json.loads(line)


def read_inputs(folder: str | Path) -> Iterator[Input]:
    path = Path(folder) / INPUTS
    if not path.is_file():
        raise FileNotFoundError(f"{folder} is not a run log (no {INPUTS})")
    for d in _lines(path):
        yield decode_input(d)


def read_plans(folder: str | Path) -> list[dict[str, Any]]:
    path = Path(folder) / PLANS
    return list(_lines(path)) if path.is_file() else []


def is_run_log(folder: str | Path) -> bool:
    return (Path(folder) / INPUTS).is_file()
