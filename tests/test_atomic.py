"""acousticdiffusion.atomic: a destination appears whole or not at all."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from acousticdiffusion import atomic


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_write_json_replaces_the_destination_and_leaves_no_temporary(tmp_path: Path) -> None:
    dest = tmp_path / "sub" / "report.json"
    atomic.write_json(dest, {"b": 1, "a": [1, 2]})
    atomic.write_json(dest, {"a": 3})
    assert json.loads(dest.read_text()) == {"a": 3}
    assert _leftovers(dest.parent) == []
    assert dest.stat().st_mode & 0o044 == 0o044  # readable by others, not mkstemp's 0600


def test_a_failing_writer_keeps_the_old_file(tmp_path: Path) -> None:
    dest = atomic.write_text(tmp_path / "a.txt", "old")

    def boom(fh) -> None:  # type: ignore[no-untyped-def]
        fh.write("half")
        raise RuntimeError("killed mid-write")

    with pytest.raises(RuntimeError, match="killed"):
        atomic.write_with(dest, "w", boom)
    assert dest.read_text() == "old"
    assert _leftovers(tmp_path) == []


def test_folder_appears_whole_on_success(tmp_path: Path) -> None:
    final = tmp_path / "scenes" / "0003"
    with atomic.folder(final) as work:
        assert work.parent == final.parent and work.name.startswith(".0003-")
        assert not final.exists()  # nothing visible under the final name while it is written
        (work / "a.bin").write_bytes(b"x" * 10)
        (work / "truth.json").write_text("{}")
    assert sorted(p.name for p in final.iterdir()) == ["a.bin", "truth.json"]
    assert _leftovers(final.parent) == []
    assert final.stat().st_mode & 0o055 == 0o055


def test_folder_leaves_nothing_when_the_writer_fails(tmp_path: Path) -> None:
    final = tmp_path / "0001"
    with pytest.raises(RuntimeError, match="odaslive crashed"):
        with atomic.folder(final) as work:
            (work / "ssl.json.xz").write_bytes(b"partial")
            raise RuntimeError("odaslive crashed")
    assert not final.exists()
    assert list(tmp_path.iterdir()) == []


def test_folder_refuses_an_existing_destination_before_writing(tmp_path: Path) -> None:
    final = tmp_path / "0002"
    final.mkdir()
    (final / "truth.json").write_text("kept")
    with pytest.raises(FileExistsError, match="0002"):
        with atomic.folder(final):
            raise AssertionError("the body must not run")
    assert (final / "truth.json").read_text() == "kept"
    assert _leftovers(tmp_path) == []
