"""Errors per variant, public in ``acousticdiffusion.errors``: config errors are ``ValueError``s, I/O
errors ``OSError``s, and every class has one home."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest
from acousticdiffusion import _core, errors
from acousticdiffusion.dataset.shards import DatasetError
from acousticdiffusion.odas import ListenerSettings, OdasConfig, OdasLink, parse_stream, read_capture
from acousticdiffusion.recognizer import CheckpointError
from acousticdiffusion.tomlconfig import ConfigError


def test_every_class_is_public_once_with_its_builtin_kind() -> None:
    e = errors
    assert e.FieldError is _core.FieldError and e.OdasError is _core.OdasError and e.PlannerError is _core.PlannerError
    for cls in (e.OdasConfigError, e.OdasParseError, e.OdasBindError, e.OdasIoError):
        assert issubclass(cls, e.OdasError) and cls is getattr(_core, cls.__name__)
    assert issubclass(e.OdasConfigError, ValueError) and issubclass(e.OdasParseError, ValueError)
    assert issubclass(e.OdasIoError, OSError) and not issubclass(e.OdasIoError, ValueError)
    assert issubclass(e.OdasBindError, OSError) and not issubclass(e.OdasBindError, ValueError)
    for cls in (e.ConfigError, e.LayoutError, e.CheckpointError, e.PolicyMismatchError, e.DatasetError, e.FieldError,
                e.PlannerError):
        assert issubclass(cls, ValueError)
    assert issubclass(e.ModelNotFoundError, FileNotFoundError)
    # the modules that raise them use the same class, not a copy
    assert ConfigError is e.ConfigError and CheckpointError is e.CheckpointError and DatasetError is e.DatasetError


def test_odas_config_errors_are_value_errors() -> None:
    with pytest.raises(errors.OdasConfigError, match="sample_rate = -1"):
        _core.parse_odas(b"", "ssl", config={"sample_rate": -1.0})
    with pytest.raises(ValueError, match="sample_rate = -1"):  # the Python config says it first, as a ConfigError
        OdasConfig(sample_rate=-1.0)
    with pytest.raises(ValueError, match="unknown config key `hop`"):
        _core.parse_odas(b"", "ssl", config={"hop": 1})
    with pytest.raises(errors.OdasConfigError, match='kind = "x"'):
        parse_stream(b"", "x")


def test_odas_io_errors_are_os_errors(tmp_path: Path) -> None:
    with pytest.raises(OSError) as got:
        read_capture(tmp_path / "missing")
    assert isinstance(got.value, errors.OdasError)
    with socket.socket() as s:  # a port already taken: bind fails with an OSError subclass
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        settings = ListenerSettings(ssl_port=port, sst_port=0, separated_port=0, postfiltered_port=-1)
        with pytest.raises(errors.OdasBindError, match=str(port)) as bound:
            _core.OdasListener(settings.core(OdasConfig()))
        assert isinstance(bound.value, OSError)
        with pytest.raises(ConfigError, match=str(port)):  # the link reports it as the setting it is
            OdasLink(settings)
