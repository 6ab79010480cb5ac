"""The sink's worker thread: the same MCAP as logging inline, and a full queue drops (counted) instead
of waiting."""

from __future__ import annotations

import threading
from pathlib import Path

from acousticdiffusion.runtime.core import Health
from acousticdiffusion.runtime.replay_cli import replay_run_log
from acousticdiffusion.runtime.viz.sink import FoxgloveSink
from mcap.reader import make_reader
from viz_helpers import ShortRun


def messages(path: Path) -> list[tuple[str, int, bytes]]:
    with path.open("rb") as fh:
        return [(ch.topic, msg.log_time, msg.data) for _, ch, msg in make_reader(fh).iter_messages(log_time_order=False)]


def test_the_worker_thread_writes_what_inline_logging_writes(short_run: ShortRun, tmp_path: Path) -> None:
    got = {}
    for threaded in (True, False):
        sink = FoxgloveSink(threaded=threaded)
        path = tmp_path / f"{threaded}.mcap"
        sink.record(path)
        replay_run_log(short_run.folder, tmp_path / str(threaded), observer=sink)
        sink.close()
        got[threaded] = [m for m in messages(path) if m[0] != "/runtime/plan"]  # its stages_ms: each replay's timing
    assert got[True] == got[False] and len(got[True]) > 100


def test_a_full_queue_drops_and_counts_instead_of_waiting(tmp_path: Path) -> None:
    sink = FoxgloveSink(queue_size=1)
    release = threading.Event()
    handled: list[object] = []
    sink._handle = lambda obs, plans, tick, belief: (release.wait(10), handled.append(obs))  # type: ignore[method-assign]
    for i in range(4):  # the worker holds the first, the queue the second, the rest are dropped
        sink.on_push(Health(False, str(i)), [], None)
    assert sink.dropped >= 1
    release.set()
    sink.close()
    assert len(handled) + sink.dropped == 4
