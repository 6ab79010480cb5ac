"""Assemble the runtime's parts from a ``RuntimeConfig``: recognizer stage, policy planner, core."""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

from acousticdiffusion.policy.onnx_runtime import OnnxPolicy
from acousticdiffusion.recognizer.config import RecognizerConfig
from acousticdiffusion.recognizer.interface import default_checkpoint_dir
from acousticdiffusion.resources import resolve_model
from acousticdiffusion.runtime.candidates import CandidatePlanner
from acousticdiffusion.runtime.config import RuntimeConfig
from acousticdiffusion.runtime.core import RuntimeCore
from acousticdiffusion.runtime.observer import TickObserver
from acousticdiffusion.runtime.planner import Planner, PolicyPlanner
from acousticdiffusion.runtime.recognition import RecognitionStage
from acousticdiffusion.windows.layout import LAYOUT_VERSION

log = logging.getLogger(__name__)


def recognizer_dir(cfg: RuntimeConfig) -> Path:
    """The recognizer checkpoint folder the runtime loads: ``[runtime] recognizer`` (a folder or shipped
    model name), else ``$AD_RECOGNIZER_CHECKPOINT``, else the shipped default."""
    return resolve_model(cfg.runtime.recognizer, "[runtime] recognizer") if cfg.runtime.recognizer else default_checkpoint_dir()


def load_stage(cfg: RuntimeConfig) -> RecognitionStage:
    rc = RecognizerConfig(checkpoint=str(recognizer_dir(cfg)),
                          threads=cfg.runtime.recognizer_threads, hop_s=cfg.runtime.recognizer_hop_s)
    rec, _ = rc.build()
    return RecognitionStage(rec, cfg.runtime.recognizer_hop_s, cfg.runtime.recognizer_first_s or None)


def load_policy_planner(cfg: RuntimeConfig, recognizer_backend: str) -> Planner:
    folder = resolve_model(cfg.runtime.policy, "[runtime] policy")
    policy = OnnxPolicy(folder, threads=cfg.runtime.policy_threads,
                        expect={"recognizer_backend": recognizer_backend, "layout_version": LAYOUT_VERSION},
                        sampler=cfg.runtime.sampler)
    log.info("policy %s (step %s, %s prediction, sampler %s)", folder, policy.meta.get("step"), policy.cfg.prediction,
             policy.sampler.name)
    if not cfg.candidates.enabled:
        return PolicyPlanner(policy, align=cfg.runtime.align)
    return CandidatePlanner(policy, dataclasses.replace(cfg.candidates, align=cfg.runtime.align),
                            robot_radius_m=cfg.obstacles.robot_radius_m)


def build_core(cfg: RuntimeConfig, stage: RecognitionStage, planner: Planner | None = None,
               observer: TickObserver | None = None) -> RuntimeCore:
    planner = planner or load_policy_planner(cfg, stage.recognizer.backend.name)
    return RuntimeCore(planner, loop=cfg.runtime, windows=cfg.windows, odas=cfg.odas,
                       speech_threshold=stage.speech_threshold, beta=stage.beta,
                       max_age_s=cfg.obstacles.max_age_s, obstacles_required=cfg.obstacles.required, observer=observer)
