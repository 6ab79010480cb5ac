"""Finding and running a real ``odaslive`` (never shipped with us: built from the ODAS project).

``find_odaslive()`` takes ``$ODASLIVE`` (a path to the binary) or the first ``odaslive`` on ``PATH``
and raises ``OdasliveMissing`` saying how to get one. ``OdasProcess`` starts it on a profile file,
keeps its output in a log, and says clearly when it died (exit status and the log's last lines).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

HOW_TO_GET = (
    "odaslive is not part of AcousticDiffusion: build it from the public introlab/odas repository "
    "following that project's own instructions (Debian packages: cmake, libfftw3-dev, libconfig-dev, "
    "libasound2-dev, libpulse-dev), then set ODASLIVE=/path/to/odaslive or put its folder on PATH "
    "(docs/odas.md, 'A real odaslive in the loop')"
)


class OdasliveMissing(RuntimeError):
    """No usable odaslive binary."""


class OdasDied(RuntimeError):
    """odaslive exited (or never connected) while the loop needed it."""


def find_odaslive(env: dict[str, str] | None = None) -> Path:
    env = dict(os.environ) if env is None else env
    given = env.get("ODASLIVE", "")
    if given:
        p = Path(given)
        if not p.is_file():
            raise OdasliveMissing(f"ODASLIVE={given}: no such file. {HOW_TO_GET}")
        if not os.access(p, os.X_OK):
            raise OdasliveMissing(f"ODASLIVE={given}: not executable. {HOW_TO_GET}")
        return p
    found = shutil.which("odaslive", path=env.get("PATH", os.defpath))
    if found is None:
        raise OdasliveMissing(f"odaslive not found (ODASLIVE is unset and no odaslive on PATH). {HOW_TO_GET}")
    return Path(found)


class OdasProcess:
    """One odaslive run on ``profile``; ``log`` collects its stdout and stderr (appended across runs)."""

    def __init__(self, binary: Path, profile: Path, log: Path) -> None:
        self.binary = binary
        self.profile = profile
        self.log = log
        self._fh = log.open("ab")
        self._fh.write(f"--- odaslive -c {profile} at {time.strftime('%H:%M:%S')}\n".encode())
        self._fh.flush()
        self.proc = subprocess.Popen([str(binary), "-c", str(profile)], stdout=self._fh, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL)

    def alive(self) -> bool:
        return self.proc.poll() is None

    def returncode(self) -> int | None:
        return self.proc.poll()

    def tail(self, lines: int = 12) -> str:
        self._fh.flush()
        try:
            text = self.log.read_text(errors="replace").splitlines()
        except OSError:
            return ""
        return "\n".join(text[-lines:])

    def died(self, what: str) -> OdasDied:
        rc = self.proc.poll()
        status = f"exited with status {rc}" if rc is not None else "is running but not answering"
        return OdasDied(f"odaslive ({self.binary}) {status} {what}; its output ({self.log}):\n{self.tail()}")

    def wait(self, timeout: float) -> int | None:
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, timeout: float = 5.0) -> int | None:
        """Terminate (then kill) if still running; returns the exit status."""
        if self.proc.poll() is None:
            self.proc.terminate()
            if self.wait(timeout) is None:
                self.proc.kill()
                self.proc.wait(timeout=timeout)
        self._fh.close()
        return self.proc.returncode
