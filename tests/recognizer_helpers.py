"""Test helpers for the recognizer tests: locate and read the real ODAS captures."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from acousticdiffusion.odas.captures import default_captures_dir
from acousticdiffusion.resources import models_dir

SHIPPED_CHECKPOINT = models_dir() / "recognizer" / "embedded"
ODAS_CHECKPOINT = models_dir() / "recognizer" / "embedded-odas"  # refitted on the real-ODAS corpus (issue 19)


def read_sst(path: Path) -> list[dict]:
    """Concatenated pretty-printed JSON objects -> list of messages."""
    text = path.read_text(encoding="utf-8")
    dec = json.JSONDecoder()
    out, i = [], 0
    while True:
        while i < len(text) and text[i].isspace():
            i += 1
        if i >= len(text):
            return out
        obj, i = dec.raw_decode(text, i)
        out.append(obj)


@dataclass(frozen=True)
class Capture:
    name: str
    slot_ids: np.ndarray  # (hops, slots) SST track id per slot
    slot_xyz: np.ndarray  # (hops, slots, 3) SST unit direction per slot
    audio: np.ndarray  # (frames, slots) float32 separated audio
    truth: dict
    hop: int = 128

    def track_azimuth_deg(self, track_id: int) -> float:
        """Median azimuth of a track over its life, degrees, atan2(y, x)."""
        mask = self.slot_ids == track_id
        xyz = self.slot_xyz[mask]
        return float(np.degrees(np.arctan2(np.median(xyz[:, 1]), np.median(xyz[:, 0]))))

    def nearest_source(self, track_id: int) -> dict:
        """The true source closest in azimuth to a track (a moving source: its closest trajectory point)."""
        az = self.track_azimuth_deg(track_id)

        def dist(src: dict) -> float:
            cands = [src["azimuth_deg"]] if src.get("azimuth_deg") is not None else src["trajectory"]["azimuth_deg"]
            return min(abs((az - c + 180.0) % 360.0 - 180.0) for c in cands)

        return min(self.truth["sources"], key=dist)

    def hops(self):
        for i in range(self.slot_ids.shape[0]):
            yield self.slot_ids[i], self.audio[i * self.hop : (i + 1) * self.hop]


def load_capture(name: str) -> Capture:
    d = default_captures_dir() / name
    msgs = read_sst(d / "sst.json")
    ids = np.array([[s["id"] for s in m["src"]] for m in msgs], dtype=np.int64)
    xyz = np.array([[[s["x"], s["y"], s["z"]] for s in m["src"]] for m in msgs], dtype=np.float64)
    raw = np.fromfile(d / "separated.raw", dtype="<i2").reshape(-1, ids.shape[1])
    truth = json.loads((d / "truth.json").read_text(encoding="utf-8"))
    return Capture(name, ids, xyz, raw.astype(np.float32) / 32768.0, truth)
