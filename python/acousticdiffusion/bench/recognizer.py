"""Recognizer throughput: windows per second per backend, and tracks sustained at 2 windows/s/track.

Embedded backend: the shipped checkpoint. AST: a random-weight model from ``ASTConfig`` defaults
(full size, 86.6 M parameters; ``--ast-size tiny`` for a smoke run) with random heads, in eager
torch, in ONNX (onnxruntime) and in ONNX with dynamic int8 weight quantization; each ONNX variant
reports its largest output difference from torch. AST times per window include the numpy fbank
features (``ast_features_s_per_window``); ``*_tracks_sustained`` = floor(windows per s / 2).
"""

from __future__ import annotations

import argparse
import logging
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

FAST_DECISION_MODEL = "recognizer/embedded-odas"
"""The shipped checkpoint that carries the fast per-track speech decision (fitted with ``--corpus``)."""

log = logging.getLogger(__name__)
WINDOWS_PER_TRACK_S = 2.0  # one window per track every 0.5 s


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--threads", type=int, default=2, help="CPU threads per backend")
    parser.add_argument("--reps", type=int, default=3, help="timed repetitions per measurement")
    parser.add_argument("--batch", type=int, default=4, help="windows per call in the batched embedded run")
    parser.add_argument("--ast-size", choices=("full", "tiny", "none"), default="full")
    parser.add_argument("--checkpoint", type=Path, help="embedded checkpoint (default: the shipped one)")


def _time(fn: Callable[[], Any], reps: int) -> float:
    fn()  # warm-up
    best = float("inf")
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def _test_windows(n: int, spec: Any) -> list:
    from acousticdiffusion.recognizer.canonicalize import canonicalize
    from acousticdiffusion.audiosynth.sounds import music, noise

    rng = np.random.default_rng(0)
    gens = (music, noise)
    return [canonicalize(gens[i % 2](rng, spec.window_samples, 16000) * 0.1, 16000, spec) for i in range(n)]


def bench_embedded(args: argparse.Namespace) -> dict[str, Any]:
    from acousticdiffusion.recognizer.interface import load_recognizer

    rec = load_recognizer(args.checkpoint, backend="embedded", threads=args.threads)
    wins = _test_windows(args.batch, rec.spec)
    t1 = _time(lambda: rec.recognize(wins[:1]), args.reps)
    tb = _time(lambda: rec.recognize(wins), args.reps)
    wps = args.batch / tb
    return {
        "embedded_s_per_window_batch1": t1,
        "embedded_windows_per_s_batch1": 1.0 / t1,
        f"embedded_windows_per_s_batch{args.batch}": wps,
        "embedded_tracks_sustained": int(max(wps, 1.0 / t1) // WINDOWS_PER_TRACK_S),
    }


def bench_speech_decision(args: argparse.Namespace, tracks: int = 4, audio_s: float = 20.0) -> dict[str, Any]:
    """The fast speech decision's cost at the runtime's schedule: ``tracks`` tracks, each delivering
    0.5 s of audio per decision; Silero streamed (one thread), statistics and the track head. CPU
    seconds (process time) per second of audio = the share of one core it takes."""
    from acousticdiffusion.recognizer.backends.embedded.silero import SileroVad
    from acousticdiffusion.recognizer.checkpoint import RecognizerCheckpoint
    from acousticdiffusion.recognizer.interface import track_head
    from acousticdiffusion.recognizer.track_speech import TrackVad
    from acousticdiffusion.resources import resolve_model

    # the fast decision lives in the corpus-fitted checkpoint (the default one has no track head yet)
    folder = Path(args.checkpoint) if args.checkpoint else resolve_model(FAST_DECISION_MODEL, "bench recognizer --checkpoint")
    ck = RecognizerCheckpoint.load(folder)
    got = track_head(ck)
    if got is None:
        raise SystemExit(f"{folder}: no track speech head (refit with --corpus)")
    head, spec, _ = got
    from acousticdiffusion.audiosynth.sounds import music

    rng = np.random.default_rng(0)
    n = int(audio_s * 16000)
    audio = [(music(rng, n, 16000) * 0.1).astype(np.float32) for _ in range(tracks)]
    latent = np.zeros((tracks, head.latent_dim))
    tv = TrackVad(SileroVad(threads=1), spec)
    step = 8000
    c0, w0 = time.process_time(), time.perf_counter()
    for s in range(0, n, step):
        for i in range(tracks):
            tv.push(i + 1, audio[i][s : s + step])
        tv.run()
        head.logits(np.stack([tv.features(i + 1) for i in range(tracks)]), latent)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    ratio = cpu / audio_s
    print(f"speech decision, {tracks} tracks: {cpu:.2f} CPU s for {audio_s:.0f} s of audio = {100 * ratio:.1f} % "
          f"of one core (bar: <= 10 %; wall {wall:.2f} s)")
    return {"speech_decision_tracks": tracks, "speech_decision_cpu_s_per_audio_s": ratio,
            "speech_decision_core_share": ratio, "speech_decision_wall_s_per_audio_s": wall / audio_s}


def bench_ast(args: argparse.Namespace) -> dict[str, Any]:
    import onnxruntime as ort
    import torch
    from transformers import ASTConfig, ASTForAudioClassification

    from acousticdiffusion.recognizer.backends.ast.features import AstFeatureSpec, window_features
    from acousticdiffusion.recognizer.backends.ast.torch_backend import build_heads, build_module
    from acousticdiffusion.recognizer.canonicalize import WindowSpec
    from acousticdiffusion.recognizer.backends.ast.export import export_module_onnx, quantize_dynamic_int8

    torch.manual_seed(0)
    torch.set_num_threads(args.threads)
    if args.ast_size == "full":
        cfg = ASTConfig(num_labels=527, attn_implementation="eager")
    else:
        cfg = ASTConfig(hidden_size=32, num_hidden_layers=2, num_attention_heads=2, intermediate_size=64,
                        num_labels=527, attn_implementation="eager")
    net = ASTForAudioClassification(cfg).eval()
    for p in net.parameters():
        p.requires_grad_(False)
    module = build_module(net, build_heads(cfg.hidden_size).eval())
    params = sum(p.numel() for p in net.parameters())
    feats = window_features(_test_windows(1, WindowSpec()), AstFeatureSpec())
    x = torch.from_numpy(feats)
    wins = _test_windows(1, WindowSpec())
    t_feat = _time(lambda: window_features(wins, AstFeatureSpec()), args.reps)
    with torch.inference_mode():
        ref = [o.numpy() for o in module(x)]
    with torch.inference_mode():
        t_torch = _time(lambda: module(x), args.reps)
    # per-window cost = numpy fbank features + the network (torch or onnxruntime)
    out: dict[str, Any] = {"ast_size": args.ast_size, "ast_params": params, "ast_features_s_per_window": t_feat,
                           "ast_torch_s_per_window": t_torch + t_feat,
                           "ast_torch_windows_per_s": 1.0 / (t_torch + t_feat),
                           "ast_torch_tracks_sustained": int((1.0 / (t_torch + t_feat)) // WINDOWS_PER_TRACK_S)}
    with tempfile.TemporaryDirectory() as tmp:
        fp32 = export_module_onnx(module, Path(tmp) / "ast.onnx", cfg.max_length, cfg.num_mel_bins)
        int8 = quantize_dynamic_int8(fp32, Path(tmp) / "ast.int8.onnx")
        for tag, path in (("onnx", fp32), ("onnx_int8", int8)):
            opts = ort.SessionOptions()
            opts.intra_op_num_threads = args.threads
            sess = ort.InferenceSession(str(path), sess_options=opts, providers=["CPUExecutionProvider"])
            got = sess.run(None, {"input_values": feats})
            t = _time(lambda s=sess: s.run(None, {"input_values": feats}), args.reps) + t_feat
            names = ("speech_logit", "distress_logit", "latent", "audioset_logits")
            out[f"ast_{tag}_s_per_window"] = t
            out[f"ast_{tag}_windows_per_s"] = 1.0 / t
            out[f"ast_{tag}_tracks_sustained"] = int((1.0 / t) // WINDOWS_PER_TRACK_S)
            out[f"ast_{tag}_file_mb"] = round(path.stat().st_size / 2**20, 1)
            for n, a, b in zip(names, ref, got):
                out[f"ast_{tag}_max_abs_diff_{n}"] = float(np.abs(a - b).max())
    return out


def run(args: argparse.Namespace) -> dict[str, Any]:
    result: dict[str, Any] = {"threads": args.threads, "window_s": 10.24, "hop_s": 0.5,
                              "required_windows_per_s_per_track": WINDOWS_PER_TRACK_S}
    result.update(bench_embedded(args))
    result.update(bench_speech_decision(args))
    if args.ast_size != "none":
        result.update(bench_ast(args))
    return result
