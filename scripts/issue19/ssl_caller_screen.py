"""Screen (issue 19): does ODAS's SSL see the caller while another source sounds, and how strongly?

For each odas-loop trial folder given, reads the recorded SSL potentials (odas-run0/ssl.json), the
robot's poses (odas-run0/truth.json) and the sources (trial.json), and prints per time bin the share
of frames whose strongest potential points within 12 deg of the caller (and of the first other
source), and the mean energy of every potential within 12 deg of the caller. Directions are taken
from the array's true pose at each frame (the runtime's default extrinsic, as the loop renders it).

    python scripts/issue19/ssl_caller_screen.py runs/loop-side20/caller_calm_talker/seed0/runtime ...
"""

from __future__ import annotations

import bisect
import json
import math
import re
import sys
from pathlib import Path

from acousticdiffusion.angles import wrap
from acousticdiffusion.odas.link_config import OdasConfig
from acousticdiffusion.odasloop.array import array_pose

HOP_S = 0.008
BINS = ((1.0, 3.0), (3.0, 5.0), (5.0, 8.0))


def screen(folder: Path) -> None:
    trial = json.loads((folder / "trial.json").read_text())
    caller = next(s for s in trial["sources"] if s["role"] == "caller")["position_m"]
    other = next(s for s in trial["sources"] if s["role"] != "caller")["position_m"]
    odo = json.loads((folder / "odas-run0" / "truth.json").read_text())["odometry"]
    times = [o[0] for o in odo]
    text = (folder / "odas-run0" / "ssl.json").read_text()
    frames = [json.loads(m) for m in re.findall(r'\{\s*"timeStamp".*?\]\s*\}', text, re.S)]
    ext = OdasConfig()
    for lo, hi in BINS:
        n = on_caller = on_other = 0
        energies: list[float] = []
        for fr in frames:
            t = fr["timeStamp"] * HOP_S
            if not lo <= t < hi:
                continue
            _, x, y, yaw = odo[max(0, bisect.bisect_right(times, t) - 1)]
            centre, ayaw = array_pose((x, y, yaw), trial["base_height_m"], ext)

            def az(p: list[float], centre=centre, ayaw=ayaw) -> float:  # type: ignore[no-untyped-def]
                return math.atan2(p[1] - centre[1], p[0] - centre[0]) - ayaw

            pots = [(math.atan2(s["y"], s["x"]), s["E"]) for s in fr["src"]]
            near = [abs(wrap(a - az(caller))) < math.radians(12) for a, _ in pots]
            n += 1
            on_caller += near[0]
            on_other += abs(wrap(pots[0][0] - az(other))) < math.radians(12)
            energies += [e for (_, e), k in zip(pots, near) if k]
        print(f"{folder}: {lo:.0f}-{hi:.0f} s: strongest on the caller {100 * on_caller / max(n, 1):.0f} %, on "
              f"the other source {100 * on_other / max(n, 1):.0f} %, energy near the caller "
              f"{sum(energies) / max(len(energies), 1):.3f} ({len(energies)} potentials)")


if __name__ == "__main__":
    for arg in sys.argv[1:]:
        screen(Path(arg))
