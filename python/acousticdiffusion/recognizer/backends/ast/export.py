"""Export the AST recognizer (frozen backbone + heads) to one self-contained ONNX file."""

from __future__ import annotations

import logging
import os
import tempfile
from pathlib import Path

from acousticdiffusion.recognizer.backends.ast.onnx_backend import OUTPUTS
from acousticdiffusion.recognizer.checkpoint import RecognizerCheckpoint

log = logging.getLogger(__name__)


def export_module_onnx(module: object, path: Path, max_length: int, num_mel_bins: int, opset: int = 17) -> Path:
    import torch

    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    dummy = torch.zeros(1, max_length, num_mel_bins)
    try:
        with torch.no_grad():
            torch.onnx.export(
                module, (dummy,), tmp, input_names=["input_values"], output_names=list(OUTPUTS),
                dynamic_axes={"input_values": {0: "batch"}, **{o: {0: "batch"} for o in OUTPUTS}},
                opset_version=opset, dynamo=False,
            )
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    log.info("exported AST recognizer to %s", path)
    return path


def export_ast_onnx(checkpoint_dir: str | Path, out: str | Path, model: str | Path | None = None) -> Path:
    """Export the AST recognizer of a checkpoint (its AST weights from ``model`` or options.model)."""
    from acousticdiffusion.recognizer.backends.ast.torch_backend import AstTorchBackend

    ckpt = RecognizerCheckpoint.load(checkpoint_dir, backend="ast")
    be = AstTorchBackend(ckpt, model)
    return export_module_onnx(be.module, Path(out), be.spec.max_length, be.spec.num_mel_bins)


def quantize_dynamic_int8(src: str | Path, dst: str | Path) -> Path:
    """Dynamic int8 weight quantization (onnxruntime.quantization), for the benchmark."""
    from onnxruntime.quantization import QuantType, quantize_dynamic

    quantize_dynamic(str(src), str(dst), weight_type=QuantType.QInt8)
    return Path(dst)
