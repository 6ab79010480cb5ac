"""Package data and model references (acousticdiffusion.resources)."""

from __future__ import annotations

from pathlib import Path

import pytest

from acousticdiffusion import resources
from acousticdiffusion.resources import (
    ModelNotFoundError,
    check_models,
    models_dir,
    resolve_model,
    shipped_config,
    shipped_models,
)


def test_shipped_models_and_configs_live_inside_the_package() -> None:
    pkg = resources.package_dir()
    assert models_dir() == pkg / "models"
    assert shipped_models() == ["policy", "policy-eps", "policy-occ", "recognizer/embedded", "recognizer/embedded-odas", "recognizer/embedded-odas2",
                               "recognizer/embedded-odas3"]
    assert shipped_config("robot") == pkg / "configs" / "robot.toml" == shipped_config("robot.toml")
    with pytest.raises(FileNotFoundError, match="shipped: distill, field, policy, policy-occ, robot, synth"):
        shipped_config("nope")


def test_a_model_reference_is_a_folder_or_a_shipped_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert resolve_model("policy") == models_dir() / "policy"
    assert resolve_model("models/policy-eps") == models_dir() / "policy-eps"  # older configs wrote this
    mine = tmp_path / "policy"
    mine.mkdir()
    monkeypatch.chdir(tmp_path)
    assert resolve_model("policy") == Path("policy")  # a folder that exists wins over the shipped name
    assert resolve_model(str(mine)) == mine
    with pytest.raises(ModelNotFoundError, match=r"`\[runtime\] policy` = 'nothing-here'.*shipped: policy, policy-eps, policy-occ"):
        resolve_model("nothing-here", "[runtime] policy")
    with pytest.raises(ModelNotFoundError, match="is empty"):
        resolve_model("", "--model")
    with pytest.raises(ModelNotFoundError):
        resolve_model(tmp_path / "absent")  # an absolute path is never looked up among shipped models


def test_check_models_resolves_the_given_ones_and_names_the_failing_option() -> None:
    got = check_models("demo", {"--policy": "policy", "--recognizer": None})
    assert got == {"--policy": models_dir() / "policy"}  # None is the command's default: not looked up
    with pytest.raises(ModelNotFoundError, match=r"odas-loop --recognizer` = 'recognizer/nope'"):
        check_models("odas-loop", {"--policy": "policy", "--recognizer": "recognizer/nope"})


def test_models_dir_can_be_replaced_as_a_whole(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "policy.json").write_text("{}")
    monkeypatch.setenv(resources.MODELS_ENV, str(tmp_path))
    assert models_dir() == tmp_path and shipped_models() == ["mine"]
    assert resolve_model("mine") == tmp_path / "mine"
    with pytest.raises(ModelNotFoundError, match="shipped: mine"):
        resolve_model("policy")


def test_source_checkout_is_found_from_a_checkout() -> None:
    root = resources.source_checkout()
    assert root is not None and (root / "crates").is_dir() and (root / "README.md").is_file()


def test_silero_vad_ships_in_the_package_and_can_be_pointed_elsewhere(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from acousticdiffusion.recognizer.backends.embedded.silero import VAD_ENV, silero_model_path

    shipped = silero_model_path()
    assert shipped == models_dir() / "recognizer" / "silero-vad" / "silero_vad.onnx"
    assert (shipped.parent / "LICENSE").read_text().startswith("MIT License")
    copy = tmp_path / "vad.onnx"
    copy.write_bytes(shipped.read_bytes())
    monkeypatch.setenv(VAD_ENV, str(copy))
    assert silero_model_path() == copy
    monkeypatch.setenv(VAD_ENV, str(tmp_path / "missing.onnx"))
    with pytest.raises(FileNotFoundError, match="AD_SILERO_VAD"):
        silero_model_path()
    monkeypatch.delenv(VAD_ENV)
    monkeypatch.setenv(resources.MODELS_ENV, str(tmp_path))  # a models folder without a VAD: the package's own
    assert silero_model_path() == shipped
