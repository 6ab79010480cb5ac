"""onnxruntime sessions configured the same way everywhere in the runtime (CPU provider)."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def cpu_session(path: str | Path, threads: int = 1) -> Any:
    """An ``onnxruntime.InferenceSession`` on the CPU with ``threads`` intra-op threads.

    Threads do not spin-wait between ops: on a robot the CPU is shared (ODAS, the recognizer, the
    controller), and spinning threads that lose their core cost far more than they save (measured
    on the shared 2-core development machine: a policy replan took 235 ms with spinning, 44 ms p50
    without; docs/benchmarks.md).
    """
    import onnxruntime as ort

    if threads < 1:
        raise ValueError(f"`threads` = {threads} must be >= 1")
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    opts.add_session_config_entry("session.intra_op.allow_spinning", "0")
    return ort.InferenceSession(str(path), sess_options=opts, providers=["CPUExecutionProvider"])
