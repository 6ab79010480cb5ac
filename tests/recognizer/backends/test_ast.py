"""The AST path on a tiny random-weight AST built from ASTConfig (real transformers code path)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("HF_HUB_OFFLINE", "1")
torch = pytest.importorskip("torch")
transformers = pytest.importorskip("transformers")

from acousticdiffusion.recognizer import CheckpointError, Recognizer, RecognizerCheckpoint, load_recognizer
from acousticdiffusion.recognizer.backends.ast.features import AstFeatureSpec, fbank, window_features
from acousticdiffusion.recognizer.backends.ast.labels import SPEECH_FAMILY
from acousticdiffusion.recognizer.backends.embedded.backend import EmbeddedBackend
from acousticdiffusion.audiosynth.labelled import SynthSpec, synthesize
from acousticdiffusion.audiosynth.speech import espeak_available

pytestmark = pytest.mark.skipif(not espeak_available(), reason="espeak-ng not installed")


def tiny_ast(path: Path) -> Path:
    from transformers import ASTConfig, ASTFeatureExtractor, ASTForAudioClassification

    torch.manual_seed(0)
    cfg = ASTConfig(hidden_size=32, num_hidden_layers=2, num_attention_heads=2, intermediate_size=64,
                    num_labels=527, attn_implementation="eager")
    ASTForAudioClassification(cfg).save_pretrained(path)
    ASTFeatureExtractor().save_pretrained(path)
    return path


@pytest.fixture(scope="module")
def ast_setup(tmp_path_factory):
    from acousticdiffusion.recognizer.fit.ast import AstFitConfig, fit_ast

    root = tmp_path_factory.mktemp("ast")
    model = tiny_ast(root / "tiny-ast")
    clips = synthesize(SynthSpec(distress=4, calm=4, per_nonspeech=1, seed=5))
    ckpt = fit_ast(clips, model, cfg=AstFitConfig(epochs=2, batch=4))
    ckdir = ckpt.save(root / "ckpt")
    return model, ckdir, clips


def _windows(rec: Recognizer, clips) -> list:
    return [rec.canonicalize(c.audio, c.sample_rate) for c in clips]


def test_numpy_features_match_ast_feature_extractor() -> None:
    from transformers import ASTFeatureExtractor

    rng = np.random.default_rng(0)
    for n in (163840, 50000, 400):
        x = (rng.standard_normal(n) * 0.05).astype(np.float32)
        ref = ASTFeatureExtractor()(x, sampling_rate=16000, return_tensors="np")["input_values"][0]
        assert np.abs(fbank(x, AstFeatureSpec()) - ref).max() <= 1e-5


def test_tiny_ast_loads_and_is_identical_after_save_load(ast_setup, tmp_path: Path) -> None:
    from acousticdiffusion.recognizer.backends.ast.torch_backend import AstTorchBackend

    model, ckdir, clips = ast_setup
    ck = RecognizerCheckpoint.load(ckdir, backend="ast")
    assert ck.options["model"] == str(model)
    a = AstTorchBackend(ck, model)
    assert not any(p.requires_grad for p in a.net.parameters())  # frozen
    assert a.net.config._attn_implementation == "eager"
    wins = _windows(Recognizer(a, ck), clips[:3])
    out1 = a.run_features(a.features(wins))
    # save the model and the checkpoint again, reload both: identical outputs
    a.net.save_pretrained(tmp_path / "again")
    ck.save(tmp_path / "ck2")
    ck2 = RecognizerCheckpoint.load(tmp_path / "ck2", backend="ast")
    b = AstTorchBackend(ck2, tmp_path / "again")
    out2 = b.run_features(b.features(wins))
    for x, y in zip(out1, out2):
        assert np.array_equal(x, y)
    speech, distress, latent, audioset = out1
    assert latent.shape == (3, 128) and audioset.shape == (3, 527)
    assert np.allclose(speech, audioset[:, list(SPEECH_FAMILY)].max(axis=1))
    # the backbone's own forward gives the same AudioSet logits
    with torch.no_grad():
        ref = a.net(torch.from_numpy(a.features(wins))).logits.numpy()
    assert np.allclose(ref, audioset, atol=1e-5)


def test_onnx_export_matches_torch(ast_setup, tmp_path: Path) -> None:
    from acousticdiffusion.recognizer.backends.ast.torch_backend import AstTorchBackend
    from acousticdiffusion.recognizer.backends.ast.export import export_ast_onnx

    model, ckdir, clips = ast_setup
    onnx_path = export_ast_onnx(ckdir, tmp_path / "ast_recognizer.onnx", model)
    ck = RecognizerCheckpoint.load(ckdir, backend="ast")
    torch_rec = Recognizer(AstTorchBackend(ck, model), ck)
    onnx_rec = load_recognizer(ckdir, backend="ast", onnx_path=onnx_path)
    wins = _windows(torch_rec, clips[:4])
    t_out = torch_rec.backend.run_features(torch_rec.backend.features(wins))
    o_out = onnx_rec.backend.run_features(window_features(wins, onnx_rec.backend.spec))
    for name, x, y in zip(("speech", "distress", "latent", "audioset"), t_out, o_out):
        assert np.abs(x - y).max() <= 1e-4, name
    r_t, r_o = torch_rec.recognize(wins), onnx_rec.recognize(wins)
    for a, b in zip(r_t, r_o):
        assert abs(a.speech_logit - b.speech_logit) <= 1e-4 and abs(a.distress_prob - b.distress_prob) <= 1e-4
        assert a.is_speech == b.is_speech
    roles = onnx_rec.assign({i + 1: r for i, r in enumerate(r_o)})
    assert len(roles) == 4


def test_ast_checkpoint_refuses_the_wrong_backend(ast_setup) -> None:
    _, ckdir, _ = ast_setup
    ck = RecognizerCheckpoint.load(ckdir)
    with pytest.raises(CheckpointError, match="expected 'embedded'"):
        EmbeddedBackend(ck)
    with pytest.raises(CheckpointError, match="backend is 'ast' but backend 'embedded'"):
        load_recognizer(ckdir, backend="embedded")
    with pytest.raises(CheckpointError, match="ONNX model not found"):
        load_recognizer(ckdir, backend="ast", onnx_path=ckdir / "missing.onnx")


def test_fit_recognizer_cli_ast_with_onnx_export(ast_setup, tmp_path: Path) -> None:
    import argparse

    from acousticdiffusion.recognizer.fit import cli as fit_cli

    model, _, _ = ast_setup
    p = argparse.ArgumentParser()
    fit_cli.add_arguments(p)
    args = p.parse_args(["--backend", "ast", "--ast-model", str(model), "--out", str(tmp_path / "ck"),
                         "--distress", "2", "--calm", "2", "--per-nonspeech", "1", "--epochs", "1", "--export-onnx"])
    assert fit_cli.run(args) == 0
    rec = load_recognizer(tmp_path / "ck")  # the runtime: ONNX next to the checkpoint, no torch needed
    assert rec.backend.name == "ast" and (tmp_path / "ck" / "ast_recognizer.onnx").is_file()
    out = rec.recognize_audio([np.random.default_rng(0).standard_normal(32000) * 0.1], 16000)
    assert out[0].latent.shape == (128,)
