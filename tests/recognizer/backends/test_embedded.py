"""The embedded offline backend: shipped checkpoint, real ODAS captures, held-out synthesized set."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from acousticdiffusion.recognizer import (
    CheckpointError,
    RecognizerCheckpoint,
    Role,
    WindowScheduler,
    load_recognizer,
)
from acousticdiffusion.audiosynth.labelled import SynthSpec, synthesize
from acousticdiffusion.audiosynth.sounds import telephone
from acousticdiffusion.audiosynth.speech import espeak_available
from acousticdiffusion.odas.captures import default_captures_dir
from recognizer_helpers import SHIPPED_CHECKPOINT, load_capture

needs_espeak = pytest.mark.skipif(not espeak_available(), reason="espeak-ng not installed")
needs_captures = pytest.mark.skipif(not default_captures_dir().is_dir(), reason="ODAS captures not found")


@pytest.fixture(scope="module")
def rec():
    return load_recognizer(SHIPPED_CHECKPOINT, backend="embedded")


def run_capture(rec, name: str) -> dict[int, list[tuple[float, object, object]]]:
    """Stream a capture through the scheduler: track id -> [(time, recognition, role)]."""
    cap = load_capture(name)
    sch = WindowScheduler(rec.spec.window_samples, rec.spec.sample_rate, hop_s=0.5)
    latest: dict[int, object] = {}
    out: dict[int, list] = {}
    for ids, frames in cap.hops():
        due = sch.feed(ids, frames)
        if not due:
            continue
        latest = {t: r for t, r in latest.items() if t in set(int(i) for i in ids)}
        latest.update(rec.process(due))
        roles = rec.assign(latest)
        for d in due:
            out.setdefault(d.track_id, []).append((d.time_s, latest[d.track_id], roles[d.track_id]))
    return out


def test_shipped_checkpoint_metadata() -> None:
    ck = RecognizerCheckpoint.load(SHIPPED_CHECKPOINT)
    assert ck.backend == "embedded" and ck.beta == pytest.approx(0.6)
    assert ck.window.window_samples == 163840 and ck.window.sample_rate == 16000
    assert 0.0 < ck.thresholds.speech < 1.0 and 0.0 < ck.thresholds.distress < 1.0


def test_mismatched_backend_or_version_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError, match="backend is 'embedded' but backend 'ast'"):
        load_recognizer(SHIPPED_CHECKPOINT, backend="ast")
    d = tmp_path / "ck"
    shutil.copytree(SHIPPED_CHECKPOINT, d)
    meta = (d / "meta.json").read_text().replace('"version": 1', '"version": 99')
    (d / "meta.json").write_text(meta)
    with pytest.raises(CheckpointError, match="version 99"):
        RecognizerCheckpoint.load(d)
    with pytest.raises(CheckpointError, match="missing meta.json"):
        RecognizerCheckpoint.load(tmp_path / "nowhere")


def test_checkpoint_roundtrip_is_atomic_and_exact(tmp_path: Path) -> None:
    ck = RecognizerCheckpoint.load(SHIPPED_CHECKPOINT)
    old = os.umask(0o022)
    try:
        ck.save(tmp_path / "copy")
    finally:
        os.umask(old)
    assert all((p.stat().st_mode & 0o777) == 0o644 for p in (tmp_path / "copy").iterdir())
    assert sorted(p.name for p in (tmp_path / "copy").iterdir()) == ["meta.json", "weights.safetensors"]
    back = RecognizerCheckpoint.load(tmp_path / "copy", backend="embedded")
    assert back.thresholds == ck.thresholds and back.window == ck.window
    for k, v in ck.tensors.items():
        assert np.array_equal(back.tensors[k], v)


def test_outputs_shapes_and_ranges(rec) -> None:
    rng = np.random.default_rng(3)
    clips = [np.zeros(16000), rng.standard_normal(48000) * 0.1, rng.standard_normal((20000, 2)) * 0.1]
    out = rec.recognize_audio(clips, 16000)
    assert len(out) == 3
    for r in out:
        assert r.latent.shape == (128,) and np.all(np.isfinite(r.latent))
        assert 0.0 <= r.speech_prob <= 1.0 and 0.0 <= r.distress_prob <= 1.0
        assert r.speech_prob == pytest.approx(1 / (1 + np.exp(-r.speech_logit)))
    assert not out[0].is_speech and not out[1].is_speech  # silence and noise are not speech


@needs_captures
def test_real_odas_caller_and_neutral_speaker_attract(rec) -> None:
    tracks = run_capture(rec, "caller_vs_speaker")
    truth = load_capture("caller_vs_speaker")
    # slot 0 = track 6 (neutral speaker), slot 1 = track 7 (caller), per the capture's README table
    speaker_id, caller_id = int(truth.slot_ids[200, 0]), int(truth.slot_ids[400, 1])
    assert (speaker_id, caller_id) == (6, 7)
    for tid in (speaker_id, caller_id):
        late = [row for row in tracks[tid] if row[0] >= 6.0]
        assert late and all(role.role is Role.ATTRACT for _, _, role in late), tid
    # the caller is preferred over the calm speaker whenever both have at least 4 s of audio
    cal = {round(t, 1): role.preference for t, _, role in tracks[caller_id] if t >= 6.0}
    spk = {round(t, 1): role.preference for t, _, role in tracks[speaker_id] if t >= 6.0}
    assert np.mean(list(cal.values())) > np.mean(list(spk.values()))
    final_c, final_s = tracks[caller_id][-1][2], tracks[speaker_id][-1][2]
    assert final_c.preference > final_s.preference >= rec.checkpoint.beta
    assert final_c.rank < final_s.rank


@needs_captures
@pytest.mark.parametrize("scene", ["caller_only", "caller_vs_phone", "caller_vs_speaker", "rotating_caller"])
def test_real_odas_tracks_get_the_role_of_their_source(rec, scene: str) -> None:
    """Every track with 4 s of audio: ATTRACT if its nearest true source speaks, NEUTRAL if it is a
    telephone (or music, domestic noise)."""
    cap = load_capture(scene)
    tracks = run_capture(rec, scene)
    assert tracks, f"no track in {scene}"
    checked = 0
    for tid, rows in tracks.items():
        src = cap.nearest_source(tid)
        speech_source = src["class"] in ("caller_distress", "speech_neutral")
        late = [role for t, _, role in rows if len(rows) >= 8 and t - rows[0][0] >= 3.5]
        for role in late:
            assert role.role is (Role.ATTRACT if speech_source else Role.NEUTRAL), (scene, tid, src["name"])
        checked += bool(late)
    assert checked >= 1
    # caller_vs_phone: ODAS never tracked the ring (see its README); its audio alone must be NEUTRAL
    for src in cap.truth["sources"]:
        if src["class"] == "telephone":
            ring = telephone(np.random.default_rng(0), 163840, 16000)
            assert not rec.recognize_audio([ring], 16000)[0].is_speech


def test_synthesized_telephones_are_neutral(rec) -> None:
    rng = np.random.default_rng(11)
    rings = [telephone(rng, int(rng.uniform(4, 10.24) * 16000), 16000) for _ in range(8)]
    out = rec.recognize_audio(rings, 16000)
    roles = rec.assign({i + 1: r for i, r in enumerate(out)})
    assert all(r.role is Role.NEUTRAL and r.preference == 0.0 for r in roles.values())


@needs_espeak
def test_heldout_synthesized_accuracy(rec) -> None:
    clips = synthesize(SynthSpec(distress=30, calm=30, per_nonspeech=8, seed=20261213, split="heldout"))
    out = rec.recognize_audio([c.audio for c in clips], 16000)
    speech = np.array([c.speech for c in clips])
    speech_acc = float((np.array([r.is_speech for r in out]) == speech).mean())
    dis = np.array([c.distress for c in clips])[speech]
    dis_pred = np.array([r.is_distress for r in out])[speech]
    distress_acc = float((dis == dis_pred).mean())
    print(f"held-out: speech accuracy {speech_acc:.3f} ({speech.size}), distress accuracy {distress_acc:.3f} ({dis.size})")
    assert speech_acc >= 0.95
    assert distress_acc >= 0.85


def test_runtime_does_not_import_torch_or_transformers() -> None:
    code = (
        "import sys, numpy as np\n"
        "import acousticdiffusion.recognizer as r\n"
        f"rec = r.load_recognizer({str(SHIPPED_CHECKPOINT)!r})\n"
        "out = rec.recognize_audio([np.random.default_rng(0).standard_normal(32000) * 0.1], 16000)\n"
        "assert out[0].latent.shape == (128,)\n"
        "bad = [m for m in ('torch', 'transformers') if m in sys.modules]\n"
        "print('HEAVY', bad)\n"
        "sys.exit(1 if bad else 0)\n"
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "HEAVY []" in res.stdout
