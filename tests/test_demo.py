"""The README's demo command: runtime and simulated robot as two processes over loopback."""

from __future__ import annotations

import json
from pathlib import Path

from acousticdiffusion import cli
from acousticdiffusion.runtime.runlog import read_plans
from synth_helpers import needs_espeak


@needs_espeak
def test_demo_closes_the_loop_and_writes_the_report(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    assert cli.main(["demo", "--out", str(tmp_path), "--duration", "10", "--foxglove", "0", "--foxglove-wait", "0"]) == 0
    assert "replay identical: True" in capsys.readouterr().out
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["plans"] >= 10 and m["duration_s"] >= 9.9
    assert m["replay"]["identical"] and m["replay"]["plans"] == m["plans"] + m["holds"]
    assert m["distance_driven_m"] > 0.2  # the simulated robot followed the published paths
    # What the robot received over UDP: the published plans (paths, stays) in order, none altered. The emulator stops
    # listening when its scene ends, so a plan still being computed then (replans take ~0.4 s on a
    # loaded 2-core machine) is published to nobody: the received paths are a prefix of the published.
    truth = json.loads((tmp_path / "truth.json").read_text())
    # (paths and explicit stays: in the first seconds the caller's track is young and the robot stays)
    published = [p for p in read_plans(tmp_path / "run") if p["type"] != "hold"]
    received = [p for p in truth["plans"] if p["type"] != "hold"]
    assert len(received) >= 10 and sum(p["type"] == "path" for p in received) >= 3
    assert [(p["seq"], p["t"]) for p in received] == [(p["seq"], p["t"]) for p in published[: len(received)]]
    assert {"tick", "plan", "denoiser", "encoder"} <= set(m["latency"]["stages"])
    # the simulated robot's lidar fed the runtime's [obstacles] over UDP (about every 0.1 s of scene);
    # the replay above reproduced every plan from those grids
    grids = sum('"type": "grid"' in line for line in (tmp_path / "run" / "inputs.jsonl").read_text().splitlines())
    assert grids >= 50, grids
    assert "[obstacles]" in (tmp_path / "robot.toml").read_text()
    png = (tmp_path / "demo.png").read_bytes()
    assert png[:4] == b"\x89PNG" and len(png) > 20_000
    report = (tmp_path / "report.md").read_text()
    assert "demo.png" in report and "| tick |" in report and "run.mcap" in report
    # the report names the models the runtime loaded (its run log's meta.json): the shipped defaults
    from acousticdiffusion.resources import shipped_config
    from acousticdiffusion.runtime.build import recognizer_dir
    from acousticdiffusion.runtime.config import RuntimeConfig

    assert m["recognizer"] == str(recognizer_dir(RuntimeConfig.from_toml(shipped_config("robot"))))
    assert f"recognizer `{Path(m['recognizer']).parent.name}/{Path(m['recognizer']).name}`" in report
    # --foxglove: the runtime served the live view; the replay was recorded as MCAP, with the truth
    assert "Foxglove: open a Foxglove WebSocket connection to ws://127.0.0.1:" in (tmp_path / "runtime.log").read_text()
    from mcap.reader import make_reader

    with (tmp_path / "run.mcap").open("rb") as fh:
        summary = make_reader(fh).get_summary()
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    assert m["mcap"] == str(tmp_path / "run.mcap") and counts["/plan/path"] == m["plans"] + m["holds"]
    assert counts["/truth"] > 50 and counts["/belief/attract"] == counts["/tf"] > 90


def test_demo_config_takes_the_chosen_recognizer(tmp_path: Path) -> None:
    from acousticdiffusion.demo import runtime_config
    from acousticdiffusion.runtime.build import recognizer_dir
    from acousticdiffusion.runtime.config import RuntimeConfig

    path = runtime_config(tmp_path, [1, 2, 3, 4], [5, 6], "policy/default", 7, recognizer="recognizer/embedded-odas2")
    cfg = RuntimeConfig.from_toml(path)
    assert cfg.runtime.recognizer == "recognizer/embedded-odas2" and cfg.obstacles.port == 7
    assert recognizer_dir(cfg).name == "embedded-odas2" and recognizer_dir(cfg).is_dir()
    plain = RuntimeConfig.from_toml(runtime_config(tmp_path, [1, 2, 3, 4], [5, 6], "policy/default"))
    assert plain.runtime.recognizer == RuntimeConfig().runtime.recognizer


def test_demo_refuses_a_model_that_does_not_exist_before_starting(tmp_path: Path, caplog) -> None:  # type: ignore[no-untyped-def]
    assert cli.main(["demo", "--out", str(tmp_path), "--recognizer", "recognizer/nope"]) == 2
    assert "`demo --recognizer` = 'recognizer/nope'" in caplog.text and not (tmp_path / "robot.toml").exists()
