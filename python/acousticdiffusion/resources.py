"""What the package ships and where a user's own files are found.

The shipped models (the embedded recognizer, the policies) and the default configs are package data
inside ``acousticdiffusion/models`` and ``acousticdiffusion/configs``, found through
``importlib.resources``: an installed wheel runs from any directory with no checkout.

- ``$AD_MODELS_DIR`` replaces the shipped models folder as a whole (a robot with its own models);
  a config key that names a folder (``[runtime] policy``, ``recognizer``) points at one model.
- A model reference is a folder path (absolute, or relative to the current directory) or the name of
  a shipped model (``policy``, ``policy-eps``, ``recognizer/embedded``, ``recognizer/embedded-odas``; a leading ``models/`` is
  accepted, as older configs wrote it). A path that exists wins over a shipped name.
- Nothing is ever written inside the package: what a user creates (run logs, datasets, reports)
  goes under the current directory or an explicit ``--out``.
"""

from __future__ import annotations

import importlib.resources
import os
from pathlib import Path

from acousticdiffusion.errors import ModelNotFoundError

MODELS_ENV = "AD_MODELS_DIR"


def package_dir() -> Path:
    """The installed ``acousticdiffusion`` package folder (a real directory: the extension needs one)."""
    root = importlib.resources.files("acousticdiffusion")
    if not isinstance(root, Path):  # a zip import: the compiled extension could not have loaded either
        raise RuntimeError(f"acousticdiffusion must be installed as a directory, not {root!r}")
    return root


def source_checkout() -> Path | None:
    """The repository root when the package is imported from a source checkout (``python/``), else None."""
    pkg = package_dir()
    root = pkg.parents[1]
    if pkg.parent.name == "python" and (root / "pyproject.toml").is_file() and (root / "crates").is_dir():
        return root
    return None


def models_dir() -> Path:
    """``$AD_MODELS_DIR`` if set, else the models shipped inside the package."""
    env = os.environ.get(MODELS_ENV)
    return Path(env).expanduser() if env else package_dir() / "models"


def shipped_models() -> list[str]:
    """Names of the models under ``models_dir()`` (folders holding a ``policy.json`` or ``meta.json``)."""
    root = models_dir()
    if not root.is_dir():
        return []
    names = [p.parent.relative_to(root) for pattern in ("*/policy.json", "*/*/meta.json") for p in root.glob(pattern)]
    return sorted(str(n) for n in names)


def resolve_model(ref: str | os.PathLike[str], key: str = "model") -> Path:
    """The folder a model reference names; ModelNotFoundError naming ``key`` and the value otherwise."""
    text = os.fspath(ref)
    if not text:
        raise ModelNotFoundError(f"`{key}` is empty: give a model folder or one of {shipped_models()}")
    path = Path(text).expanduser()
    if path.exists():
        return path
    if not path.is_absolute():
        name = text[len("models/"):] if text.startswith("models/") else text
        shipped = models_dir() / name
        if shipped.is_dir():
            return shipped
    raise ModelNotFoundError(
        f"`{key}` = {text!r}: no such folder (relative to {Path.cwd()}) and no model of that name in "
        f"{models_dir()} (shipped: {', '.join(shipped_models()) or 'none'}; ${MODELS_ENV} replaces that folder)"
    )


def check_models(command: str, refs: dict[str, str | os.PathLike[str] | None]) -> dict[str, Path]:
    """Resolve every given model reference of ``command`` (``{"--policy": ref, ...}``; None = the default).

    For commands that start processes which would each load them: a wrong name fails before anything
    starts, with a ModelNotFoundError naming the command, the option and the value.
    """
    return {key: resolve_model(ref, f"{command} {key}") for key, ref in refs.items() if ref is not None}


def configs_dir() -> Path:
    """The default configs shipped inside the package (each holds every built-in default)."""
    return package_dir() / "configs"


def shipped_configs() -> list[str]:
    return sorted(p.stem for p in configs_dir().glob("*.toml"))


def shipped_config(name: str) -> Path:
    """The shipped config ``name`` (``robot``, ``synth``, ``field``, ``policy``; ``.toml`` optional)."""
    stem = name[:-5] if name.endswith(".toml") else name
    path = configs_dir() / f"{stem}.toml"
    if not path.is_file():
        raise FileNotFoundError(f"no shipped config {name!r}; shipped: {', '.join(shipped_configs())}")
    return path
