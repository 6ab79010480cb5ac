"""Type stubs for the compiled core ``acousticdiffusion._core`` (checked by tests/test_stubs.py)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__version__: str

class AcousticDiffusionError(Exception): ...
class FieldError(ValueError): ...

# --- bev_field ---------------------------------------------------------------------------------

# --- odas --------------------------------------------------------------------------------------
