"""The shared config checks: dataclass loading from TOML and the range checks every config table uses."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from acousticdiffusion.errors import ConfigError
from acousticdiffusion.recognizer.fit.corpus_fit import CorpusFitConfig
from acousticdiffusion.runtime.candidates import CandidateConfig
from acousticdiffusion.tomlconfig import check_int, check_numbers, load, to_toml


@dataclasses.dataclass(frozen=True)
class _Cfg:
    rate: float = 1.0
    floor: float = 0.0
    count: int = 4


@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf, True, "1"])
def test_check_numbers_strict_rejects_and_names_table_key_and_value(value: object) -> None:
    with pytest.raises(ConfigError) as err:
        check_numbers("tbl", _Cfg(rate=value), "rate")  # type: ignore[arg-type]
    assert str(err.value) == f"[tbl] `rate` = {value!r}: must be a finite number > 0"


def test_check_numbers_non_strict_accepts_zero_rejects_negative() -> None:
    check_numbers("tbl", _Cfg(floor=0.0), "floor", strict=False)
    check_numbers("tbl", _Cfg(rate=1e-9, floor=3), "rate", "floor", strict=False)
    with pytest.raises(ConfigError, match=r"\[tbl\] `floor` = -0.5: must be a finite number >= 0"):
        check_numbers("tbl", _Cfg(floor=-0.5), "floor", strict=False)


def test_check_numbers_checks_every_name_in_order() -> None:
    with pytest.raises(ConfigError, match="`floor`"):
        check_numbers("t", _Cfg(rate=2.0, floor=-1.0), "rate", "floor")


@pytest.mark.parametrize("value, ok", [(1, True), (64, True), (0, False), (65, False), (True, False), (2.0, False)])
def test_check_int_bounds_inclusive(value: object, ok: bool) -> None:
    cfg = _Cfg(count=value)  # type: ignore[arg-type]
    if ok:
        check_int("t", cfg, "count", 1, 64)
    else:
        with pytest.raises(ConfigError, match=rf"\[t\] `count` = {value!r}: must be an integer in 1\.\.64 \(why\)"):
            check_int("t", cfg, "count", 1, 64, "why")


def test_check_int_without_upper_bound() -> None:
    check_int("t", _Cfg(count=10**9), "count", 1)
    with pytest.raises(ConfigError, match=r"must be an integer >= 1$"):
        check_int("t", _Cfg(count=0), "count", 1)


def test_configs_use_the_shared_checks() -> None:
    with pytest.raises(ConfigError, match=r"\[candidates\] `k` = 0: must be an integer in 1\.\.64"):
        CandidateConfig(k=0)
    with pytest.raises(ConfigError, match=r"\[candidates\] `mass_weight` = -1.0: must be a finite number >= 0"):
        CandidateConfig(mass_weight=-1.0)
    with pytest.raises(ConfigError, match=r"\[fit\] `leak` = 1.0: must be in \[0, 1\)"):
        CorpusFitConfig(leak=1.0)
    with pytest.raises(ConfigError, match=r"\[fit\] `hop_s` = 0.0: must be a finite number > 0"):
        CorpusFitConfig(hop_s=0.0)
    with pytest.raises(ConfigError, match=r"\[fit\] `threads` = 0: must be an integer >= 1"):
        CorpusFitConfig(threads=0)


def test_load_round_trips_to_toml(tmp_path: Path) -> None:
    cfg = _Cfg(rate=0.1, floor=2.5, count=7)
    path = tmp_path / "c.toml"
    path.write_text(to_toml(cfg, "c"))
    assert load(_Cfg, path, "c") == cfg
