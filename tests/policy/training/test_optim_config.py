"""The optimizer/schedule/checkpoint fields shared by ``[train]`` and ``[distill]``."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import pytest

from acousticdiffusion.pipeline.run_args import add_run_arguments
from acousticdiffusion.policy.training.distill import DistillConfig
from acousticdiffusion.policy.training.optim_config import OptimConfig
from acousticdiffusion.policy.training.train import TrainConfig
from acousticdiffusion.tomlconfig import ConfigError

SHARED = {f.name for f in dataclasses.fields(OptimConfig)}


def test_both_training_configs_carry_every_shared_field_once() -> None:
    for cls in (TrainConfig, DistillConfig):
        names = [f.name for f in dataclasses.fields(cls)]
        assert SHARED <= set(names) and len(names) == len(set(names))
    # each keeps its own defaults where they differ
    assert (TrainConfig().steps, TrainConfig().batch_size, TrainConfig().lr) == (3000, 64, 3e-4)
    assert (DistillConfig().steps, DistillConfig().batch_size, DistillConfig().lr) == (8000, 256, 1e-3)


@pytest.mark.parametrize("cls,table", [(TrainConfig, "train"), (DistillConfig, "distill")])
@pytest.mark.parametrize("field,value,message", [
    ("steps", 0, "`steps` = 0"),
    ("batch_size", -3, "`batch_size` = -3"),
    ("lr", 0.0, "`lr` = 0.0"),
    ("lr", float("nan"), "`lr` = nan"),
    ("weight_decay", -1e-3, "`weight_decay` = -0.001"),
    ("warmup_steps", -1, "`warmup_steps` = -1"),
    ("ema_power", 0.0, "`ema_power` = 0.0"),
    ("threads", 0, "`threads` = 0"),
    ("device", "tpu", "`device` = 'tpu'"),
])
def test_bad_shared_values_name_the_table_and_field(cls: type, table: str, field: str, value: object,
                                                    message: str) -> None:
    with pytest.raises(ConfigError, match=rf"\[{table}\] {message}"):
        cls(**{field: value})


def test_round_trip_and_toml_tables(tmp_path: Path) -> None:
    for cfg in (TrainConfig(steps=7, device="cuda:1"), DistillConfig(hidden=(8, 4), warmup_steps=0)):
        d = cfg.to_dict()
        assert all(not isinstance(v, tuple) for v in d.values())
        assert type(cfg).from_dict(d) == cfg
    toml = tmp_path / "both.toml"
    toml.write_text("[train]\nsteps = 11\n\n[distill]\nsteps = 13\nhidden = [16]\n")
    assert TrainConfig.from_toml(toml).steps == 11
    got = DistillConfig.from_toml(toml)
    assert got.steps == 13 and got.hidden == (16,) and got.batch_size == DistillConfig().batch_size
    with pytest.raises(ConfigError, match=r"\[train\]"):
        TrainConfig.from_dict({"steps": 5, "no_such_key": 1})


def test_run_arguments_parse_and_require_data_and_out() -> None:
    p = argparse.ArgumentParser()
    add_run_arguments(p, table="train", config_help="c", val_help="v", out_help="o")
    a = p.parse_args(["--data", "d", "--out", "o", "--steps", "5", "--no-progress"])
    assert (a.data, a.out, a.val, a.config, a.steps, a.no_progress) == (Path("d"), Path("o"), None, None, 5, True)
    with pytest.raises(SystemExit):
        p.parse_args(["--out", "o"])
