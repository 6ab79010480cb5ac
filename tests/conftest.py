"""Suite-wide settings.

Some tests skip where a machine lacks espeak-ng or the real ODAS captures (a laptop without
../shared). CI has both (scripts/env.sh installs espeak-ng, shared/ sits beside the clone), so
under ``CI`` (or ``AD_NO_SKIPS``) a skip is turned into a failure: a missing install step must
not pass silently. Expected failures (``xfail``, strict: a known, documented miss) are left alone.

No test may fail by chance: every test starts from seeded global generators (``random``, numpy's
legacy global state, torch when a test uses it), and hypothesis runs derandomized (the same examples
on every run and machine) without deadlines, which a loaded CI machine would miss. For a randomized
hypothesis search, run ``pytest --hypothesis-profile explore``.
"""

from __future__ import annotations

import os
import random
import sys

import numpy as np
import pytest
from hypothesis import settings

settings.register_profile("deterministic", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", deadline=None, print_blob=True)
settings.load_profile("deterministic")

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")

NO_SKIPS = bool(os.environ.get("CI") or os.environ.get("AD_NO_SKIPS"))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):  # type: ignore[no-untyped-def]
    outcome = yield
    report = outcome.get_result()
    if NO_SKIPS and report.skipped and not hasattr(report, "wasxfail"):  # an expected failure is not a skip
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
        report.outcome = "failed"
        report.longrepr = f"skipped under CI, which must run every test: {reason}"


@pytest.fixture(autouse=True)
def _seeded_globals() -> None:
    """Seed the global generators a test might touch (torch only where it is already imported)."""
    random.seed(0)
    np.random.seed(0)
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.manual_seed(0)
