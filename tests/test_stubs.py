"""``_core.pyi`` matches the compiled module: same public names, classes and methods."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import acousticdiffusion
from acousticdiffusion import _core

STUB = Path(acousticdiffusion.__file__).with_name("_core.pyi")


def stub_names() -> tuple[set[str], dict[str, set[str]]]:
    tree = ast.parse(STUB.read_text())
    names: set[str] = set()
    members: dict[str, set[str]] = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            names.add(node.name)
            members[node.name] = {
                n.name for n in node.body
                if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and not n.name.startswith("_")
            }
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return names, members


def test_every_public_name_is_stubbed_and_exists() -> None:
    names, _ = stub_names()
    runtime = {n for n in dir(_core) if not n.startswith("_")} | {"__version__"}
    aliases = {n for n in names if n not in runtime and n.endswith("1")}  # type aliases like ArrayLike1
    assert names - aliases - runtime == set(), "stubbed but missing at run time"
    assert runtime - names == set(), "exported but not stubbed"


def test_class_members_match() -> None:
    _, members = stub_names()
    for cls_name, stubbed in members.items():
        cls = getattr(_core, cls_name)
        if issubclass(cls, BaseException):
            continue
        public = {n for n, _ in inspect.getmembers(cls) if not n.startswith("_")}
        assert stubbed - public == set(), f"{cls_name}: stubbed but missing"
        assert public - stubbed == set(), f"{cls_name}: present but not stubbed"
