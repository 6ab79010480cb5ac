"""The Foxglove layout of a run (``layout.json`` beside this module, committed): how it is made.

The file is in the layout format of Foxglove's "Import from file" (``configById`` + a split tree in
``layout``); each panel's configuration is built with the SDK's typed panel models
(``foxglove.layouts``), so its keys are the ones the SDK declares. Panels: a 3D view following
``base_link`` (the attract belief grid, ODAS tracks, SSL potentials, the published and driven paths,
candidates and the truth; the agnostic and neutral grids are listed, hidden), a plot of the tracks'
distress and the published heading, a plot of the per-stage latency, the log (holds with their
reasons) and the raw tick numbers. It was generated here, not opened in the app (the app cannot be
reached from the machines this project is built on). ``python -m acousticdiffusion.runtime.viz.layout``
rewrites it; tests/runtime/viz/test_layout.py checks the committed file is what this module makes.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from acousticdiffusion.runtime.viz import topics as T

LAYOUT_PATH = Path(__file__).with_name("layout.json")


def _config(model: Any) -> dict[str, Any]:
    out: dict[str, Any] = json.loads(model.to_json())
    return out


def build_layout() -> dict[str, Any]:
    import foxglove.layouts as fl

    grid = {name: fl.BaseRendererGridTopicSettings(visible=name == "attract", color_mode="colormap", color_map="turbo",
                                                   color_field="belief", min_value=0.0, max_value=255.0, frame_locked=True)
            for name in T.BELIEF_CHANNELS}
    three_d = fl.ThreeDeeConfig(
        follow_tf=T.BASE_FRAME, fixed_frame=T.ODOM_FRAME, follow_mode="follow-position",
        topics={
            **{T.BELIEF[name]: settings for name, settings in grid.items()},
            T.TRACKS: fl.BaseRendererSceneUpdateTopicSettings(visible=True),
            T.SSL: fl.BaseRendererSceneUpdateTopicSettings(visible=True),
            T.CANDIDATES: fl.BaseRendererSceneUpdateTopicSettings(visible=True),
            T.TRUTH: fl.BaseRendererSceneUpdateTopicSettings(visible=True),
            T.PATH: fl.BaseRendererPosesTopicSettings(visible=True, type="line", line_width=0.08,
                                                      gradient=("#00ffffff", "#00ffffff")),
            T.DRIVEN: fl.BaseRendererPosesTopicSettings(visible=True, type="line", line_width=0.05,
                                                        gradient=("#3060ffff", "#3060ffff")),
        },
    )
    heading = fl.PlotConfig(paths=[
        fl.PlotSeries(value=f"{T.TICK}.tracks[:].distress", label="track distress (p)", enabled=True),
        fl.PlotSeries(value=f"{T.TICK}.tracks[:].speech", label="track speech (p)", enabled=True),
        fl.PlotSeries(value=f"{T.PLAN}.heading_deg", label="published heading (deg)", enabled=True, use_right_y_axis=True),
    ], show_legend=True)
    latency = fl.PlotConfig(paths=[
        fl.PlotSeries(value=f"{T.PLAN}.stages_ms.{stage}", label=f"{stage} ms", enabled=True)
        for stage in ("apply", "window", "encoder", "denoiser", "align", "plan")
    ], show_legend=True, y_axis_label="ms")
    config_by_id = {
        "3D!belief": _config(three_d),
        "Plot!recognition": _config(heading),
        "Plot!latency": _config(latency),
        "Log!runtime": _config(fl.LogConfig(topic_to_render=T.LOG, min_log_level=1)),
        "RawMessages!tick": _config(fl.RawMessagesConfig(topic_path=T.TICK)),
    }
    right = {"direction": "column", "splitPercentage": 40, "first": "Plot!recognition",
             "second": {"direction": "column", "splitPercentage": 50, "first": "Plot!latency",
                        "second": {"direction": "row", "splitPercentage": 50, "first": "Log!runtime",
                                   "second": "RawMessages!tick"}}}
    return {"configById": config_by_id, "globalVariables": {}, "userNodes": {}, "playbackConfig": {"speed": 1.0},
            "layout": {"direction": "row", "splitPercentage": 60, "first": "3D!belief", "second": right}}


def layout_text() -> str:
    return json.dumps(build_layout(), indent=1, sort_keys=True) + "\n"


if __name__ == "__main__":
    LAYOUT_PATH.write_text(layout_text())
    sys.stdout.write(f"wrote {LAYOUT_PATH}\n")
