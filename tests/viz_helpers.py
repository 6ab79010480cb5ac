"""Test helpers for the Foxglove view and MCAP logs: a short run log, the first 3.5 s of a real ODAS capture
(``caller_vs_speaker``, with its recognitions) through the runtime core, with a hold from 2.0 s to
2.4 s, written the way the live service writes it; decoding
the protobuf messages of an MCAP file with the schema it carries."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from acousticdiffusion.odas.captures import default_captures_dir
from acousticdiffusion.runtime.build import build_core, load_stage
from acousticdiffusion.runtime.config import RuntimeConfig
from acousticdiffusion.runtime.core import Health, Input
from acousticdiffusion.runtime.replay import capture_inputs
from acousticdiffusion.runtime.runlog import RunLog
from acousticdiffusion.runtime.viz.pace import input_time

CAPTURES = default_captures_dir()
HOLD = "test: odometry stale"


@dataclasses.dataclass(frozen=True)
class ShortRun:
    folder: Path
    ticks: int  # ticks the core applied
    hop_s: float
    inputs: tuple[Input, ...]


def short_inputs(cfg: RuntimeConfig, seconds: float = 3.5) -> list[Input]:
    stage = load_stage(cfg)
    hop_s = cfg.odas.hop_size / cfg.odas.sample_rate
    out: list[Input] = []
    held = resumed = False
    for obs in capture_inputs(CAPTURES / "caller_vs_speaker", cfg.odas, stage):
        t = input_time(obs, hop_s)
        if t is not None and t > seconds:
            break
        if t is not None and t >= 2.0 and not held:
            out.append(Health(False, HOLD))
            held = True
        if t is not None and t >= 2.4 and not resumed:
            out.append(Health(True))
            resumed = True
        out.append(obs)
    return out


def make_short_run(folder: Path) -> ShortRun:
    cfg = RuntimeConfig()
    inputs = short_inputs(cfg)
    core = build_core(cfg, load_stage(cfg))
    meta = {"format": "acousticdiffusion-runlog/1", "started": "test",
            "config": {f.name: dataclasses.asdict(getattr(cfg, f.name)) for f in dataclasses.fields(cfg)}}
    runlog = RunLog(folder, meta, record_audio=False)
    for obs in inputs:
        runlog.input(obs)
        for plan in core.push(obs):
            runlog.plan(plan.to_json())
    runlog.close()
    return ShortRun(folder, core.ticks_applied, cfg.odas.hop_size / cfg.odas.sample_rate, tuple(inputs))


def decoder(schema_name: str, schema_data: bytes):  # type: ignore[no-untyped-def]
    """The protobuf message class of a channel, built from the FileDescriptorSet its MCAP schema holds."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    pool = descriptor_pool.DescriptorPool()
    for fd in descriptor_pb2.FileDescriptorSet.FromString(schema_data).file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))
