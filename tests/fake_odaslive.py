"""A stand-in for odaslive in tests that must run where no odaslive is built (CI). It is NOT ODAS: it
reads our profile's ports, connects like odaslive (raw input and the three socket sinks), answers
each 128-frame hop with one SSL and one SST message (one fixed track at the array's +x direction,
activity from the hop's energy) and one hop of separated audio (mic 1 in slot 0), and at the end of
its input sends one extra message and exits 0, as odaslive does. FAKE_ODAS_DIE_AT=N with
FAKE_ODAS_MARK=path exits with status 3 at hop N the first time (when the mark file is absent).
"""

import os
import re
import socket
import struct
import sys


def main() -> int:
    text = open(sys.argv[sys.argv.index("-c") + 1]).read()
    raw = int(re.search(r"raw: \{.*?port = (\d+)", text, re.S).group(1))
    ssl = int(re.search(r"potential: \{.*?port = (\d+)", text, re.S).group(1))
    sst = int(re.search(r"tracked: \{.*?port = (\d+)", text, re.S).group(1))
    sep = int(re.search(r"separated: \{.*?port = (\d+)", text, re.S).group(1))
    sinks = [socket.create_connection(("127.0.0.1", p)) for p in (ssl, sst, sep)]
    src = socket.create_connection(("127.0.0.1", raw))
    die_at = int(os.environ.get("FAKE_ODAS_DIE_AT", "0"))
    mark = os.environ.get("FAKE_ODAS_MARK", "")
    hop = 0
    while True:
        buf = src.recv(1024, socket.MSG_WAITALL)
        last = len(buf) < 1024
        hop += 1
        if die_at and hop == die_at and mark and not os.path.exists(mark):
            open(mark, "w").close()
            os._exit(3)
        samples = struct.unpack(f"<{len(buf) // 2}h", buf) if buf else ()
        mic1 = samples[0::4]
        energy = sum(abs(s) for s in mic1) / max(1, len(mic1)) / 3000.0
        act = min(1.0, energy)
        sinks[0].sendall((f'{{\n    "timeStamp": {hop},\n    "src": [\n        {{ "x": 1.000, "y": 0.000, "z": 0.000, "E": {act:.3f} }}\n    ]\n}}\n').encode())
        sinks[1].sendall((f'{{\n    "timeStamp": {hop},\n    "src": [\n        {{ "id": 1, "tag": "dynamic", "x": 1.000, "y": 0.000, "z": 0.000, "activity": {act:.3f} }},\n'
                          '        { "id": 0, "tag": "", "x": 0.000, "y": 0.000, "z": 0.000, "activity": 0.000 },\n'
                          '        { "id": 0, "tag": "", "x": 0.000, "y": 0.000, "z": 0.000, "activity": 0.000 },\n'
                          '        { "id": 0, "tag": "", "x": 0.000, "y": 0.000, "z": 0.000, "activity": 0.000 }\n    ]\n}\n').encode())
        frames = list(mic1) + [0] * (128 - len(mic1))
        sinks[2].sendall(b"".join(struct.pack("<4h", f, 0, 0, 0) for f in frames))
        if last:
            break
    for s in sinks:
        s.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
