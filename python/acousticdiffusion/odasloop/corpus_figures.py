"""docs/corpus.md's figure: spectrograms of separated tracks, one per source class picked."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from acousticdiffusion import _core, atomic
from acousticdiffusion.odasloop.corpus import read_scene

WANTED = ("caller_female", "caller_male", "speech_male", "music", "telephone", "laughter")


def track_audio(scene, track_id: int) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The separated audio of ``track_id`` (float, [-1, 1]) over its life, slot by slot per hop."""
    ids = _core.parse_odas(scene.sst, "sst")["messages"]["id"]
    hops = scene.separated.shape[0] // 128
    audio = scene.separated[: hops * 128].reshape(hops, 128, -1)
    out = []
    for h in range(min(hops, ids.shape[0])):
        slot = np.nonzero(ids[h] == track_id)[0]  # hop h pairs with timeStamp h + 1 = message h
        if slot.size:
            out.append(audio[h, :, slot[0]])
    return np.concatenate(out).astype(np.float64) / 32768.0 if out else np.zeros(0)


def pick_tracks(root: Path) -> list[tuple[Path, str, int, str]]:
    """(scene folder, class, track id, description) of the longest labelled track per wanted class,
    from scenes where another source plays too when there is one."""
    best: dict[str, tuple[int, Path, int, str]] = {}
    for folder in sorted((root / "scenes").iterdir()):
        if not (folder / "truth.json").is_file():
            continue
        t = json.loads((folder / "truth.json").read_text())
        cls_of = {s["name"]: s["cls"] for s in t["sources"]}
        for tid, tr in (t.get("tracks") or {}).items():
            c = cls_of.get(tr["source"] or "")
            if c in WANTED:
                key = (len(t["sources"]) > 1) * 100000 + tr["live_messages"]
                if c not in best or key > best[c][0]:
                    others = ", ".join(s["cls"] for s in t["sources"] if s["cls"] != c)
                    best[c] = (key, folder, int(tid), f"scene {folder.name}: {c} ({'with ' + others if others else 'alone'}), "
                                                      f"RT60 {t['room']['rt60_s']} s, array {t['motion']['kind']}")
    return [(v[1], c, v[2], v[3]) for c in WANTED if c in best for v in [best[c]]]


def spectrogram_figure(root: Path, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    picks = pick_tracks(root)
    if not picks:
        raise FileNotFoundError(f"{root}: no labelled tracks of {WANTED}")
    fig, axes = plt.subplots(len(picks), 1, figsize=(10, 2.1 * len(picks)), squeeze=False)
    for ax, (folder, cls, tid, desc) in zip(axes[:, 0], picks):
        x = track_audio(read_scene(folder), tid)
        ax.specgram(x + 1e-7, NFFT=512, Fs=16000, noverlap=384, cmap="magma", vmin=-140, vmax=-40)
        ax.set_ylim(0, 8000)
        ax.set_ylabel("Hz")
        ax.set_title(f"separated track {tid}, {desc}", fontsize=9)
    axes[-1, 0].set_xlabel("seconds of the track's life")
    fig.tight_layout()
    out = atomic.save_figure(fig, path, dpi=60)
    plt.close(fig)
    return out
