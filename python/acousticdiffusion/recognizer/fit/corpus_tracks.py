"""Labelled separated tracks of the real-ODAS corpus (docs/corpus.md), as the runtime receives them.

A track's audio is what the recognizer's scheduler would buffer for it: the 128-sample hops of every
separated channel whose SST slot holds the track's id (hop ``h`` pairs with SST ``timeStamp`` h + 1),
in order. Its label is the class of the source it follows (``truth.json`` ``tracks``), or
``phantom`` when it follows none; ``duplicate`` marks a second track on a source already followed.
"""

from __future__ import annotations

import json
import lzma
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from acousticdiffusion.odas.captures import parse_stream

HOP = 128
SAMPLE_RATE = 16000
SPEECH_CLASSES = ("caller_female", "caller_male", "speech_female", "speech_male")


@dataclass(frozen=True)
class CorpusTrack:
    scene: str
    split: str
    track_id: int
    cls: str  # the followed source's class, or "phantom"
    role: str  # caller | competing | distractor | phantom
    others: tuple[str, ...]  # classes of the scene's other sources
    level_db: float | None  # the followed source's level (dBFS of the direct sound at 1 m)
    duplicate: bool  # an earlier track already follows this source
    onset_t: float  # when the followed source starts to sound (birth for a phantom)
    hop_t: np.ndarray  # (n_hops,) stream time of the end of each hop the track holds a slot
    audio: np.ndarray  # (n_hops * 128,) int16

    @property
    def speech(self) -> bool:
        return self.cls in SPEECH_CLASSES

    @property
    def birth_t(self) -> float:
        return float(self.hop_t[0]) - HOP / SAMPLE_RATE

    @property
    def distractor(self) -> str:
        """The competing class of the scene for a per-distractor table: the first other source's
        class that is not speech, else the first other class, else ``none``."""
        non = [c for c in self.others if c not in SPEECH_CLASSES]
        return (non or list(self.others) or ["none"])[0]


def _read_audio(path: Path) -> np.ndarray:
    import soundfile as sf

    audio, rate = sf.read(str(path), dtype="int16", always_2d=True)
    if rate != SAMPLE_RATE:
        raise ValueError(f"{path}: sample rate {rate}, expected {SAMPLE_RATE}")
    return audio


def track_hops(sst_timestamps: np.ndarray, sst_ids: np.ndarray, n_hops: int, track_id: int) -> tuple[np.ndarray, np.ndarray]:
    """The separated-audio hops (of the first ``n_hops``) in which SST gives ``track_id`` a slot, and
    that slot at each: SST message with timeStamp h + 1 pairs with hop h."""
    row = {int(t): i for i, t in enumerate(sst_timestamps)}
    hops, slots = [], []
    for h in range(n_hops):
        i = row.get(h + 1)
        if i is None:
            continue
        hit = np.flatnonzero(sst_ids[i] == track_id)
        if hit.size:
            hops.append(h)
            slots.append(int(hit[0]))
    return np.asarray(hops, dtype=np.int64), np.asarray(slots, dtype=np.int64)


def scene_tracks(folder: str | Path, min_hops: int = 32) -> list[CorpusTrack]:
    """The labelled tracks of one corpus scene folder that hold a slot for at least ``min_hops``."""
    folder = Path(folder)
    truth = json.loads((folder / "truth.json").read_text())
    sst = parse_stream(lzma.decompress((folder / "sst.json.xz").read_bytes()), "sst").messages
    audio = _read_audio(folder / "separated.flac")
    n = min(audio.shape[0] // HOP, len(sst))
    ts = np.asarray(sst.timestamp)
    ids = np.asarray(sst.id)
    sources = {s["name"]: s for s in truth["sources"]}
    seen: set[str] = set()
    out: list[CorpusTrack] = []
    for key in sorted(truth["tracks"], key=lambda k: int(k)):
        tid = int(key)
        info = truth["tracks"][key]
        hop_idx, slots = track_hops(ts, ids, n, tid)
        if hop_idx.size < min_hops:
            continue
        src = info.get("source")
        s = sources.get(src) if src else None
        cls = s["cls"] if s else "phantom"
        role = s["role"] if s else "phantom"
        dup = bool(src) and src in seen
        if src:
            seen.add(src)
        chunks = audio[: n * HOP].reshape(n, HOP, audio.shape[1])[hop_idx, :, slots]
        others = tuple(o["cls"] for o in truth["sources"] if o["name"] != src)
        out.append(CorpusTrack(
            scene=folder.name, split=str(truth.get("split", "")), track_id=tid, cls=cls, role=role,
            others=others, level_db=float(s["level_db"]) if s else None, duplicate=dup,
            onset_t=float(s["start_s"]) if s else (hop_idx[0] * HOP) / SAMPLE_RATE,
            hop_t=(hop_idx + 1) * HOP / SAMPLE_RATE, audio=chunks.reshape(-1).astype(np.int16)))
    return out


def corpus_tracks(root: str | Path, split: str | None = None, min_hops: int = 32) -> list[CorpusTrack]:
    """Every labelled track of a corpus (``root/manifest.json``), optionally of one split."""
    root = Path(root)
    man = json.loads((root / "manifest.json").read_text())
    out: list[CorpusTrack] = []
    for e in man["scenes"]:
        if split is None or e["split"] == split:
            out += scene_tracks(root / "scenes" / e["id"], min_hops)
    return out
