"""A Foxglove WebSocket client for ``bench runtime --foxglove``, run as its own process (as the app is):
``python -m acousticdiffusion.bench.foxglove_client PORT`` subscribes to every channel the server
advertises, reads until the server closes and prints ``messages N`` (binary message frames received).
Needs the ``websockets`` package (the dev extra)."""

from __future__ import annotations

import json
import sys


def count_messages(port: int) -> int:
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    n, next_id = 0, 1
    with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:  # type: ignore[list-item]
        sys.stdout.write("connected\n")
        sys.stdout.flush()
        try:
            for msg in ws:
                if isinstance(msg, bytes):
                    n += 1
                    continue
                d = json.loads(msg)
                if d.get("op") == "advertise":
                    subs = [{"id": next_id + i, "channelId": c["id"]} for i, c in enumerate(d["channels"])]
                    next_id += len(subs)
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        except ConnectionClosed:
            pass
    return n


if __name__ == "__main__":
    sys.stdout.write(f"messages {count_messages(int(sys.argv[1]))}\n")
