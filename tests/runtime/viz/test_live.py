"""The live Foxglove view: a WebSocket client (Foxglove's protocol, subprotocol ``foxglove.sdk.v1``, the one
the SDK's server accepts) connects to the sink's server during a short replay, subscribes and
receives belief grids and paths, decodable with the schemas the server advertised."""

from __future__ import annotations

import base64
import json
import struct
import threading
from pathlib import Path

from acousticdiffusion.runtime.replay_cli import replay_run_log
from acousticdiffusion.runtime.runlog import read_plans
from acousticdiffusion.runtime.viz import topics as T
from acousticdiffusion.runtime.viz.sink import FoxgloveSink
from viz_helpers import ShortRun, decoder
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"
WANTED = (T.BELIEF["attract"], T.PATH, T.TRACKS)


def test_a_websocket_client_receives_grids_and_paths_during_a_replay(short_run: ShortRun, tmp_path: Path) -> None:
    sink = FoxgloveSink(port=0)  # a free port on 127.0.0.1
    received: dict[int, list[tuple[int, bytes]]] = {}
    try:
        with connect(f"ws://127.0.0.1:{sink.port}", subprotocols=[SUBPROTOCOL], open_timeout=10,
                     max_size=None) as ws:
            assert ws.subprotocol == SUBPROTOCOL
            info = json.loads(ws.recv(timeout=10))
            assert info["op"] == "serverInfo"
            channels: dict[str, dict] = {}  # type: ignore[type-arg]
            while not all(t in channels for t in WANTED):
                msg = json.loads(ws.recv(timeout=10))
                if msg["op"] == "advertise":
                    channels.update({c["topic"]: c for c in msg["channels"]})
            assert {t: channels[t]["schemaName"] for t in WANTED} == {t: T.SCHEMAS[t] for t in WANTED}
            subs = {i: channels[t] for i, t in enumerate(WANTED, 1)}
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": i, "channelId": c["id"]} for i, c in subs.items()]}))
            assert sink.wait_for_client(10.0)
            done = threading.Event()

            def replay() -> None:
                try:
                    replay_run_log(short_run.folder, tmp_path, observer=sink, speed=20.0)  # paced: 3.5 s in ~0.2 s
                finally:
                    done.set()

            worker = threading.Thread(target=replay)
            worker.start()
            while not done.is_set() or received.get(2, []) == []:
                try:
                    data = ws.recv(timeout=5)
                except TimeoutError:
                    break
                if isinstance(data, bytes) and data[0] == 0x01:  # messageData: op, subscription id, log time, payload
                    sub, log_time = struct.unpack_from("<IQ", data, 1)
                    received.setdefault(sub, []).append((log_time, data[13:]))
            worker.join(timeout=60)
    finally:
        sink.close()
    assert received.get(1) and received.get(2) and received.get(3), {k: len(v) for k, v in received.items()}
    grid_cls = decoder(T.SCHEMAS[T.BELIEF["attract"]], base64.b64decode(subs[1]["schema"]))
    grid = grid_cls.FromString(received[1][-1][1])
    assert grid.column_count == 64 and len(grid.data) == 64 * 64 and grid.frame_id == T.BASE_FRAME
    path_cls = decoder(T.SCHEMAS[T.PATH], base64.b64decode(subs[2]["schema"]))
    plans = read_plans(short_run.folder)
    stamps = {round(p["t"] * 1e9) for p in plans}
    for log_time, payload in received[2]:
        assert log_time in stamps  # on the ODAS time base
        path = path_cls.FromString(payload)
        assert path.frame_id == T.ODOM_FRAME and len(path.poses) in {len(p["path"]) for p in plans}
