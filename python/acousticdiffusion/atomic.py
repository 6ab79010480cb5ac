"""Atomic writes: a crash never leaves a half-written report, dataset shard, checkpoint or scene.

Each writer writes a temporary file (or folder) in the destination's folder, flushes it to disk and
renames it over the destination (``os.replace`` is atomic on POSIX and Windows).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path``, on error it is removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    os.chmod(tmp_path, 0o644)  # mkstemp makes 0600; results are meant to be shared and read
    try:
        yield tmp_path
        with open(tmp_path, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp_path, path)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def folder(final: str | Path) -> Iterator[Path]:
    """Yield an empty hidden folder beside ``final``; on success it becomes ``final``, on error it is removed.

    For a corpus scene or any other folder of files that must appear whole or not at all. ``final``
    must not exist yet (a FileExistsError naming it, before anything is written): resumable writers
    skip what is already there instead of overwriting it.
    """
    final = Path(final)
    if final.exists():
        raise FileExistsError(f"{final}: already exists; an atomic folder is only ever created, never replaced")
    final.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{final.name}-", suffix=".tmp", dir=final.parent))
    os.chmod(work, 0o755)  # mkdtemp makes 0700; results are meant to be shared and read
    try:
        yield work
        os.replace(work, final)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def write_with(path: str | Path, mode: str, writer: Callable[[IO[Any]], None]) -> Path:
    """Open a temporary file in ``mode``, let ``writer`` fill it, then move it into place."""
    with atomic_path(path) as tmp:
        with open(tmp, mode) as fh:
            writer(fh)
    return Path(path)


def write_text(path: str | Path, text: str) -> Path:
    return write_with(path, "w", lambda fh: fh.write(text))


def write_bytes(path: str | Path, data: bytes) -> Path:
    return write_with(path, "wb", lambda fh: fh.write(data))


def write_json(path: str | Path, obj: Any) -> Path:
    return write_text(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")


def save_figure(fig: Any, path: str | Path, **kwargs: Any) -> Path:
    """``fig.savefig`` through a temporary file (format taken from ``path``'s suffix)."""
    fmt = Path(path).suffix.lstrip(".") or "png"
    return write_with(path, "wb", lambda fh: fig.savefig(fh, format=fmt, **kwargs))
