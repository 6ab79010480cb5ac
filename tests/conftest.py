"""Suite-wide settings.

Some tests skip where a machine lacks espeak-ng or the real ODAS captures (a laptop without
../shared). CI has both (scripts/env.sh installs espeak-ng, shared/ sits beside the clone), so
under ``CI`` (or ``AD_NO_SKIPS``) a skip is turned into a failure: a missing install step must
not pass silently. Expected failures (``xfail``, strict: a known, documented miss) are left alone.
"""

from __future__ import annotations

import os

import pytest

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
