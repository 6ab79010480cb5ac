"""Every error class of the package, in one public place (polars style: one class per kind of error,
each a subclass of the builtin kind, so ``except ValueError`` / ``except OSError`` catch them).

Configuration and bad input are ``ValueError`` subclasses, file and socket errors ``OSError``
subclasses. The compiled cores' classes come from ``acousticdiffusion._core``, one per core error enum
and, where the kinds differ, per variant:

* ``FieldError`` (``bev_field::FieldError``) and ``PlannerError`` (``planners::PlannerError``):
  ``ValueError``;
* ``OdasError`` (``odas::OdasError``) with ``OdasConfigError`` (``ValueError``: a config value,
  listener setting or argument), ``OdasParseError`` (``ValueError``: malformed input),
  ``OdasBindError`` (``OSError``: a listener port that cannot be bound) and ``OdasIoError``
  (``OSError``: another file or socket error).

The Python-side classes are defined here; the modules that raise them import them from here.
"""

from __future__ import annotations

from acousticdiffusion._core import (
    FieldError,
    OdasBindError,
    OdasConfigError,
    OdasError,
    OdasIoError,
    OdasParseError,
    PlannerError,
)


class ConfigError(ValueError):
    """A configuration file or value is invalid; the message names the key and the value."""


class LayoutError(ValueError):
    """Data or a model was made with another window layout."""


class CheckpointError(ValueError):
    """A recognizer checkpoint is missing, malformed, or does not match what was asked for."""


class PolicyMismatchError(ValueError):
    """The model was trained with another recognizer backend or window layout than requested."""


class DatasetError(ValueError):
    """A dataset folder is incomplete, inconsistent with its manifest, or made with other settings."""


class ModelNotFoundError(FileNotFoundError):
    """A model reference names neither an existing folder nor a shipped model."""


class OccupancyError(ValueError):
    """An occupancy grid (JSON line, binary message or ROS 2 message) is malformed; the message names
    the field and the value."""


__all__ = [
    "CheckpointError",
    "ConfigError",
    "DatasetError",
    "FieldError",
    "LayoutError",
    "ModelNotFoundError",
    "OccupancyError",
    "OdasBindError",
    "OdasConfigError",
    "OdasError",
    "OdasIoError",
    "OdasParseError",
    "PlannerError",
    "PolicyMismatchError",
]
