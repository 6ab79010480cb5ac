"""Source-audio library: 10.24 s clips per class, with recognizer outputs computed once and cached.

Classes: ``caller_female``/``caller_male`` (calls for help, the HELP-designated caller),
``speech_female``/``speech_male`` (calm speech, competing speakers), the paper's distractors
``domestic``, ``laughter``, ``music``, ``instrument``, ``telephone``, and ``noise`` (what a phantom
track carries). By default every clip is synthesized locally with the recognizer's generators
(espeak-ng speech, numpy sounds); local corpora replace classes when pointed at (RAVDESS fearful ->
callers, LibriSpeech -> competing speakers, ESC-50 / FSD50K -> distractors).

Running the recognizer per window per track is far too slow for thousands of windows on 2 cores,
so each clip is one canonical 10.24 s window recognized once; a scene's roles and preferences then
come from these cached outputs through the recognizer's own role logic (``assign_roles``).
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import logging
import os
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from acousticdiffusion import atomic
from acousticdiffusion.tomlconfig import load
from acousticdiffusion.windows import layout

log = logging.getLogger(__name__)

SAMPLE_RATE = 16000
HOP = 128
CALLER_CLASSES = ("caller_female", "caller_male")
SPEAKER_CLASSES = ("speech_female", "speech_male")
DISTRACTOR_CLASSES = layout.DISTRACTOR_CLASSES
CLASSES = CALLER_CLASSES + SPEAKER_CLASSES + DISTRACTOR_CLASSES + ("noise",)
FEMALE_VOICES = ("en-us+f3", "en+f2", "en+f4")
MALE_VOICES = ("en-us+m3", "en+m1", "en+m3")
LIBRARY_FORMAT = 1

# ESC-50 category -> distractor class (categories not listed are not used)
ESC50_MAP = {
    "laughing": "laughter", "church_bells": "instrument", "clock_alarm": "telephone",
    "door_wood_knock": "domestic", "mouse_click": "domestic", "keyboard_typing": "domestic",
    "door_wood_creaks": "domestic", "can_opening": "domestic", "washing_machine": "domestic",
    "vacuum_cleaner": "domestic", "clock_tick": "domestic", "glass_breaking": "domestic",
    "toilet_flush": "domestic", "pouring_water": "domestic", "water_drops": "domestic",
}
# FSD50K label (ground_truth/*.csv "labels" column) -> distractor class, first match wins
FSD50K_MAP = (
    ("Speech", None), ("Laughter", "laughter"), ("Telephone", "telephone"), ("Ringtone", "telephone"),
    ("Musical_instrument", "instrument"), ("Music", "music"), ("Domestic_sounds_and_home_sounds", "domestic"),
)


@dataclasses.dataclass(frozen=True)
class LibraryConfig:
    """TOML table ``[library]``."""

    clips_per_class: int = 12
    seed: int = 7
    cache_dir: str = ""
    """Where built libraries are cached; empty: $AD_SYNTH_CACHE, else ~/.cache/acousticdiffusion/library."""
    librispeech: str = ""
    ravdess: str = ""
    esc50: str = ""
    fsd50k: str = ""
    window_s: float = 10.24

    @classmethod
    def from_toml(cls, path: str | Path, section: str = "library") -> LibraryConfig:
        return load(cls, path, section)

    def __post_init__(self) -> None:
        if self.clips_per_class < 1:
            raise ValueError(f"LibraryConfig.clips_per_class = {self.clips_per_class}: must be >= 1")

    def key(self, split: str, recognizer: str = "") -> str:
        """The cache key of this library: its config, split, format and ``recognizer`` (the fingerprint
        of the checkpoint whose recognitions it stores, ``recognizer_fingerprint``)."""
        d = dataclasses.asdict(self)
        d.pop("cache_dir")
        d["split"] = split
        d["format"] = LIBRARY_FORMAT
        d["recognizer"] = recognizer
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]

    def cache_root(self) -> Path:
        if self.cache_dir:
            return Path(self.cache_dir)
        env = os.environ.get("AD_SYNTH_CACHE")
        return Path(env) if env else Path.home() / ".cache" / "acousticdiffusion" / "library"


@dataclasses.dataclass(frozen=True)
class ClipRecognition:
    speech_logit: float
    speech_prob: float
    distress_prob: float
    distress_logit: float
    latent: npt.NDArray[np.float32]


@dataclasses.dataclass
class Library:
    """Clips per class: audio (n, samples) float32, activity (n, hops) bool, cached recognitions."""

    split: str
    audio: dict[str, npt.NDArray[np.float32]]
    activity: dict[str, npt.NDArray[np.bool_]]
    recognition: dict[str, list[ClipRecognition]]
    speech_threshold: float
    beta: float
    recognizer_backend: str
    key: str

    def count(self, cls: str) -> int:
        return int(self.audio[cls].shape[0])


def hop_activity(x: np.ndarray, hop: int = HOP, sr: int = SAMPLE_RATE) -> npt.NDArray[np.bool_]:
    """Per hop: does the clip sound? Hop RMS, smoothed over 0.16 s, above 12 % of its 95th percentile."""
    n = x.size // hop
    rms = np.sqrt(np.mean(x[: n * hop].reshape(n, hop).astype(np.float64) ** 2, axis=1))
    k = max(1, int(0.16 * sr / hop))
    sm = np.convolve(rms, np.ones(k) / k, mode="same")
    ref = np.percentile(sm, 95)
    return sm > 0.12 * ref if ref > 0 else np.zeros(n, dtype=bool)


def _speech_clip(rng: np.random.Generator, n: int, distress: bool, female: bool, split: str) -> np.ndarray:
    from acousticdiffusion.audiosynth.speech import draw_utterance, speak

    phrase_split = "fit" if split == "train" else "heldout"
    voices = FEMALE_VOICES if female else MALE_VOICES
    out = np.zeros(n)
    pos = int(rng.uniform(0.0, 0.6) * SAMPLE_RATE)
    while pos < n:
        u = dataclasses.replace(draw_utterance(rng, distress, phrase_split), voice=str(rng.choice(voices)))
        x = speak(u, SAMPLE_RATE)
        seg = min(x.size, n - pos)
        out[pos : pos + seg] = x[:seg]
        pos += seg + int(rng.uniform(0.3, 1.0 if distress else 0.6) * SAMPLE_RATE)
    return out


def _synth_clip(rng: np.random.Generator, cls: str, n: int, split: str) -> np.ndarray:
    from acousticdiffusion.audiosynth.sounds import GENERATORS

    if cls in CALLER_CLASSES:
        return _speech_clip(rng, n, True, cls == "caller_female", split)
    if cls in SPEAKER_CLASSES:
        return _speech_clip(rng, n, False, cls == "speech_female", split)
    return np.asarray(GENERATORS[cls](rng, n, SAMPLE_RATE), dtype=np.float64)


def _fit_length(x: np.ndarray, n: int) -> np.ndarray:
    """Clips are concatenated (no crossfade, as in the paper) or trimmed to ``n`` samples."""
    if x.size == 0:
        return np.zeros(n)
    reps = -(-n // x.size)
    return np.tile(x, reps)[:n]


def _corpus_clips(cfg: LibraryConfig, split: str) -> dict[str, list[np.ndarray]]:
    """Clips from the local corpora the config points at, by class (resampled to 16 kHz, mono)."""
    from acousticdiffusion.resampling import resample
    from acousticdiffusion.audiosynth.corpora import read_audio

    out: dict[str, list[np.ndarray]] = {}
    files: dict[str, list[Path]] = {}
    if cfg.ravdess:
        for p in sorted(Path(cfg.ravdess).rglob("03-01-06-*.wav")):  # speech, fearful
            actor = int(p.stem.split("-")[-1])
            files.setdefault("caller_male" if actor % 2 else "caller_female", []).append(p)
    if cfg.librispeech:
        root = Path(cfg.librispeech)
        sex: dict[str, str] = {}
        for spk in [root / "SPEAKERS.TXT", root.parent / "SPEAKERS.TXT"]:
            if spk.is_file():
                for line in spk.read_text(errors="replace").splitlines():
                    parts = [q.strip() for q in line.split("|")]
                    if len(parts) >= 2 and not line.startswith(";"):
                        sex[parts[0]] = parts[1]
        for p in sorted(root.rglob("*.flac")):
            s = sex.get(p.name.split("-")[0], "")
            if s in ("F", "M"):
                files.setdefault("speech_female" if s == "F" else "speech_male", []).append(p)
    if cfg.esc50:
        meta = Path(cfg.esc50) / "meta" / "esc50.csv"
        with meta.open(newline="") as fh:
            for row in csv.DictReader(fh):
                c = ESC50_MAP.get(row["category"])
                if c:
                    files.setdefault(c, []).append(Path(cfg.esc50) / "audio" / row["filename"])
    if cfg.fsd50k:
        root = Path(cfg.fsd50k)
        for sub, audio_dir in (("dev", "FSD50K.dev_audio"), ("eval", "FSD50K.eval_audio")):
            gt = root / "FSD50K.ground_truth" / f"{sub}.csv"
            if not gt.is_file():
                continue
            with gt.open(newline="") as fh:
                for row in csv.DictReader(fh):
                    labels = row["labels"].split(",")
                    for lab, c in FSD50K_MAP:
                        if lab in labels:
                            if c:
                                files.setdefault(c, []).append(root / audio_dir / f"{row['fname']}.wav")
                            break
    rng = np.random.default_rng([cfg.seed, 0 if split == "train" else 1])
    for cls, paths in files.items():
        # disjoint halves of each corpus for train and val
        half = paths[0::2] if split == "train" else paths[1::2]
        pick = [half[i] for i in rng.permutation(len(half))[: cfg.clips_per_class * 4]]
        for path in pick:
            x, rate = read_audio(path)
            out.setdefault(cls, []).append(resample(x.mean(axis=1).astype(np.float64), rate, SAMPLE_RATE))
    return out


def _assemble(pieces: list[np.ndarray], n: int, rng: np.random.Generator) -> np.ndarray:
    """Concatenate corpus recordings (in random order, without crossfade) into one ``n``-sample clip."""
    order = rng.permutation(len(pieces))
    out: list[np.ndarray] = []
    total = 0
    for i in order:
        out.append(pieces[i])
        total += pieces[i].size
        if total >= n:
            break
    return _fit_length(np.concatenate(out), n)


def recognizer_fingerprint(checkpoint_dir: Path) -> str:
    """SHA-256 (16 hex digits) over a recognizer checkpoint folder's files, names and bytes: a library
    built with other recognizer weights must not be mistaken for this one's."""
    h = hashlib.sha256()
    files = sorted(p for p in Path(checkpoint_dir).iterdir() if p.is_file())
    if not files:
        raise FileNotFoundError(f"recognizer checkpoint {checkpoint_dir}: no files to fingerprint")
    for p in files:
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def cache_folder(cfg: LibraryConfig, split: str) -> Path:
    """Where ``get_library`` keeps the ``split`` library of ``cfg`` built with the default recognizer
    (``$AD_RECOGNIZER_CHECKPOINT`` or the shipped embedded one)."""
    from acousticdiffusion.recognizer.interface import default_checkpoint_dir

    return cfg.cache_root() / f"{split}-{cfg.key(split, recognizer_fingerprint(default_checkpoint_dir()))}"


def build_library(cfg: LibraryConfig, split: str, recognizer: Any | None = None, key: str | None = None) -> Library:
    """Synthesize (or load from local corpora) and recognize every clip; no caching here. ``key``: the
    cache key it is stored under (default: the config's with no recognizer fingerprint)."""
    from acousticdiffusion.recognizer import load_recognizer

    if split not in ("train", "val"):
        raise ValueError(f"split must be 'train' or 'val', got {split!r}")
    rec = recognizer or load_recognizer()
    n = int(round(cfg.window_s * SAMPLE_RATE))
    corpus = _corpus_clips(cfg, split) if any((cfg.librispeech, cfg.ravdess, cfg.esc50, cfg.fsd50k)) else {}
    audio: dict[str, np.ndarray] = {}
    activity: dict[str, np.ndarray] = {}
    recognition: dict[str, list[ClipRecognition]] = {}
    for ci, cls in enumerate(CLASSES):
        clips = []
        for k in range(cfg.clips_per_class):
            rng = np.random.default_rng([cfg.seed, 0 if split == "train" else 1, ci, k])
            if corpus.get(cls):
                x = _assemble(corpus[cls], n, rng)
            else:
                x = _fit_length(_synth_clip(rng, cls, n, split), n)
            rms = float(np.sqrt(np.mean(x * x)))
            clips.append((x * (0.05 / rms) if rms > 1e-9 else x).astype(np.float32))
        arr = np.stack(clips)
        audio[cls] = arr
        activity[cls] = np.stack([hop_activity(x) for x in arr])
        recs = rec.recognize_audio(list(arr), SAMPLE_RATE)
        recognition[cls] = [ClipRecognition(r.speech_logit, r.speech_prob, r.distress_prob, r.distress_logit,
                                            np.asarray(r.latent, dtype=np.float32)) for r in recs]
        log.info("library %s: %d %s clips (%s)", split, len(clips), cls, "corpus" if corpus.get(cls) else "synth")
    ck = rec.checkpoint
    return Library(split, audio, activity, recognition, float(ck.thresholds.speech), float(ck.beta), ck.backend,
                   cfg.key(split) if key is None else key)


def _save(lib: Library, folder: Path) -> None:
    from safetensors.numpy import save

    tensors: dict[str, np.ndarray] = {}
    for cls in CLASSES:
        tensors[f"audio.{cls}"] = np.clip(np.round(lib.audio[cls] * 32767.0), -32768, 32767).astype(np.int16)
        tensors[f"activity.{cls}"] = lib.activity[cls].astype(np.uint8)
        r = lib.recognition[cls]
        tensors[f"rec.{cls}"] = np.array([[q.speech_logit, q.speech_prob, q.distress_prob, q.distress_logit] for q in r])
        tensors[f"latent.{cls}"] = np.stack([q.latent for q in r]).astype(np.float32)
    atomic.write_bytes(folder / "library.safetensors", save(tensors))
    atomic.write_json(folder / "library.json", {
        "format": LIBRARY_FORMAT, "split": lib.split, "key": lib.key, "speech_threshold": lib.speech_threshold,
        "beta": lib.beta, "recognizer_backend": lib.recognizer_backend,
        "counts": {c: lib.count(c) for c in CLASSES},
    })


def _load(folder: Path) -> Library:
    from safetensors.numpy import load_file

    meta = json.loads((folder / "library.json").read_text())
    t = load_file(str(folder / "library.safetensors"))
    audio, activity, recognition = {}, {}, {}
    for cls in CLASSES:
        audio[cls] = t[f"audio.{cls}"].astype(np.float32) / 32767.0
        activity[cls] = t[f"activity.{cls}"].astype(bool)
        rec, lat = t[f"rec.{cls}"], t[f"latent.{cls}"]
        recognition[cls] = [ClipRecognition(float(a), float(b), float(c), float(d), lat[i]) for i, (a, b, c, d) in enumerate(rec)]
    return Library(meta["split"], audio, activity, recognition, float(meta["speech_threshold"]), float(meta["beta"]),
                   meta["recognizer_backend"], meta["key"])


def get_library(cfg: LibraryConfig, split: str) -> Library:
    """The cached library for ``(cfg, split)`` and the default recognizer, built once (atomic files,
    safe to race); another recognizer checkpoint gets its own cache folder (``cache_folder``)."""
    folder = cache_folder(cfg, split)
    if (folder / "library.json").is_file() and (folder / "library.safetensors").is_file():
        try:
            return _load(folder)
        except Exception as exc:  # a corrupt cache is rebuilt, never trusted
            log.warning("library cache %s unreadable (%s); rebuilding", folder, exc)
    log.info("building the %s source-audio library in %s", split, folder)
    lib = build_library(cfg, split, key=folder.name.split("-", 1)[1])
    _save(lib, folder)
    return _load(folder)  # the same quantized audio whether built now or loaded later
