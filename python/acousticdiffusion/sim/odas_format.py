"""Byte-exact ODAS serialization (DESIGN.md section 4; the capture READMEs).

SSL and SST are concatenated pretty-printed JSON objects (4-space indent, one entry per line,
``%.3f`` numbers, each object ending ``}\\n``), one per hop. Separated audio is headerless interleaved
s16le, channel k = SST slot k, one hop (128 frames) per write.
"""

from __future__ import annotations

import numpy as np

from acousticdiffusion.sim.doa import SimStream


def ssl_message(timestamp: int, pots: np.ndarray) -> str:
    rows = ",\n".join(
        f'        {{ "x": {x:.3f}, "y": {y:.3f}, "z": {z:.3f}, "E": {e:.3f} }}' for x, y, z, e in pots.tolist()
    )
    return f'{{\n    "timeStamp": {timestamp},\n    "src": [\n{rows}\n    ]\n}}\n'


def sst_message(timestamp: int, ids: np.ndarray, xyz: np.ndarray, activity: np.ndarray) -> str:
    rows = []
    for tid, (x, y, z), a in zip(ids.tolist(), xyz.tolist(), activity.tolist()):
        tag = "dynamic" if tid else ""
        rows.append(f'        {{ "id": {tid}, "tag": "{tag}", "x": {x:.3f}, "y": {y:.3f}, "z": {z:.3f}, "activity": {a:.3f} }}')
    body = ",\n".join(rows)
    return f'{{\n    "timeStamp": {timestamp},\n    "src": [\n{body}\n    ]\n}}\n'


def ssl_messages(stream: SimStream) -> list[bytes]:
    return [ssl_message(int(t), stream.ssl[i]).encode() for i, t in enumerate(stream.timestamp)]


def sst_messages(stream: SimStream) -> list[bytes]:
    return [
        sst_message(int(t), stream.sst_id[i], stream.sst_xyz[i], stream.sst_activity[i]).encode()
        for i, t in enumerate(stream.timestamp)
    ]


def separated_hops(stream: SimStream) -> list[bytes]:
    """One write per hop: (slots x hop) interleaved s16le."""
    if stream.separated is None:
        raise ValueError("this stream was simulated without source audio; no separated audio")
    sep = stream.separated  # (N, S, hop)
    return [np.ascontiguousarray(sep[i].T).astype("<i2").tobytes() for i in range(sep.shape[0])]
