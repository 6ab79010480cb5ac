"""``acousticdiffusion fit-recognizer``: fit the heads and thresholds, write a recognizer checkpoint.

Labelled clips come from local corpora when given (``--ravdess``, ``--librispeech``, ``--esc50``)
and otherwise (or in addition, with ``--synth``) from the locally synthesized set.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from acousticdiffusion.recognizer.canonicalize import WindowSpec

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--backend", choices=("embedded", "ast"), default="embedded")
    parser.add_argument("--out", type=Path, required=True, help="checkpoint directory to write")
    parser.add_argument("--ast-model", help="AST: local model directory (or a hub id, with a network)")
    parser.add_argument("--ravdess", type=Path, help="RAVDESS root (fearful = distress)")
    parser.add_argument("--librispeech", type=Path, help="LibriSpeech root (calm speech)")
    parser.add_argument("--esc50", type=Path, help="ESC-50 root (non-speech)")
    parser.add_argument("--corpus", type=Path, action="append",
                        help="real-ODAS corpus (docs/corpus.md; repeatable): also fit on the fit split's "
                        "separated tracks of each, with the fast per-track speech head (embedded only)")
    parser.add_argument("--distress-from-corpus", action="store_true",
                        help="with --corpus: also fit the distress probe on the corpus's callers vs calm speakers")
    parser.add_argument("--limit", type=int, help="at most this many files per corpus")
    parser.add_argument("--synth", action="store_true", help="add the synthesized set even with corpora")
    parser.add_argument("--distress", type=int, default=150, help="synthesized distress clips")
    parser.add_argument("--calm", type=int, default=150, help="synthesized calm-speech clips")
    parser.add_argument("--per-nonspeech", type=int, default=50, help="synthesized clips per non-speech class")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--window-s", type=float, default=10.24)
    parser.add_argument("--beta", type=float, default=0.6)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--epochs", type=int, default=30, help="AST: attention-pooling head epochs")
    parser.add_argument("--export-onnx", action="store_true", help="AST: also export ast_recognizer.onnx")


def collect_clips(args: argparse.Namespace) -> list:
    from acousticdiffusion.audiosynth import corpora
    from acousticdiffusion.audiosynth.labelled import SynthSpec, synthesize

    clips = []
    if args.ravdess:
        clips += corpora.load_ravdess(args.ravdess, args.limit)
    if args.librispeech:
        clips += corpora.load_librispeech(args.librispeech, args.limit)
    if args.esc50:
        clips += corpora.load_esc50(args.esc50, args.limit)
    if not clips or args.synth:
        spec = SynthSpec(distress=args.distress, calm=args.calm, per_nonspeech=args.per_nonspeech,
                         seed=args.seed, split="fit", window_s=args.window_s)
        clips += synthesize(spec, progress=True)
    if not any(c.speech for c in clips) or all(c.speech for c in clips):
        raise SystemExit("fit-recognizer needs both speech and non-speech clips (add --synth or --esc50)")
    return clips


def run(args: argparse.Namespace) -> int:
    spec = WindowSpec(window_samples=int(round(args.window_s * 16000)))
    clips = collect_clips(args)
    provenance = {"seed": args.seed, "sources": [s for s in ("ravdess", "librispeech", "esc50") if getattr(args, s)]
                  or ["synth"]}
    if args.backend == "embedded" and args.corpus:
        from acousticdiffusion.recognizer.fit.corpus_fit import CorpusFitConfig, fit_with_corpus

        provenance["sources"].append("odas_corpus")
        ckpt = fit_with_corpus(clips, args.corpus, spec, beta=args.beta, cfg=CorpusFitConfig(threads=args.threads, distress_from_corpus=args.distress_from_corpus),
                               progress=True, provenance=provenance)
        ckpt.save(args.out)
    elif args.backend == "embedded":
        from acousticdiffusion.recognizer.fit.embedded import EmbeddedFitConfig, fit_embedded

        ckpt = fit_embedded(clips, spec, beta=args.beta, cfg=EmbeddedFitConfig(threads=args.threads),
                            progress=True, provenance=provenance)
        ckpt.save(args.out)
    else:
        if args.corpus:
            raise SystemExit("--corpus fits the embedded backend only (the AST head has no track speech head yet)")
        if not args.ast_model:
            raise SystemExit("--backend ast needs --ast-model (a local AST directory or hub id)")
        from acousticdiffusion.recognizer.fit.ast import AstFitConfig, fit_ast

        ckpt = fit_ast(clips, args.ast_model, spec, beta=args.beta, cfg=AstFitConfig(epochs=args.epochs),
                       progress=True, provenance=provenance)
        ckpt.save(args.out)
        if args.export_onnx:
            from acousticdiffusion.recognizer.backends.ast.export import export_ast_onnx

            export_ast_onnx(args.out, args.out / "ast_recognizer.onnx")
    log.info("wrote %s checkpoint to %s", args.backend, args.out)
    print(f"wrote {args.backend} recognizer checkpoint to {args.out}: {ckpt.fit_report}")
    return 0
