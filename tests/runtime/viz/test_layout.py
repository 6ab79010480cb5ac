"""The committed Foxglove layout is the one ``runtime/viz/layout.py`` makes, and it opens the run's channels."""

from __future__ import annotations

import json

from acousticdiffusion.runtime.viz import topics as T
from acousticdiffusion.runtime.viz.layout import LAYOUT_PATH, layout_text


def _panel_ids(node: object) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert isinstance(node, dict) and node["direction"] in ("row", "column")
    return _panel_ids(node["first"]) + _panel_ids(node["second"])


def test_the_committed_layout_is_the_generated_one() -> None:
    assert LAYOUT_PATH.read_text() == layout_text(), "run `python -m acousticdiffusion.runtime.viz.layout` and commit"


def test_the_layout_places_every_panel_and_names_only_our_topics() -> None:
    layout = json.loads(LAYOUT_PATH.read_text())
    assert sorted(_panel_ids(layout["layout"])) == sorted(layout["configById"])
    three_d = layout["configById"]["3D!belief"]
    assert three_d["followTf"] == T.BASE_FRAME and three_d["fixedFrame"] == T.ODOM_FRAME
    assert set(three_d["topics"]) == set(T.SCHEMAS) - {T.TF, T.TICK, T.PLAN, T.LOG}
    assert three_d["topics"][T.BELIEF["attract"]]["visible"] is True
    plotted = [p["value"].split(".")[0] for cfg in layout["configById"].values() for p in cfg.get("paths", [])]
    assert plotted and set(plotted) <= set(T.SCHEMAS)
    assert layout["configById"]["Log!runtime"]["topicToRender"] == T.LOG
