"""AcousticDiffusion: audio-guided diffusion policy for search-and-rescue navigation.

The geometric engine (BEV belief field, ODAS parser, planners) is compiled Rust exposed as
``acousticdiffusion._core``; this package adds configuration, the CLI, training and the runtime.
Importing the package never imports torch or transformers.
"""

from __future__ import annotations

from acousticdiffusion._core import __version__

__all__ = ["__version__"]
