"""The short run log shared by the observer and Foxglove / MCAP tests (``viz_helpers.make_short_run``)."""

from __future__ import annotations

import pytest
from viz_helpers import CAPTURES, ShortRun, make_short_run


@pytest.fixture(scope="session")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> ShortRun:
    if not CAPTURES.is_dir():
        pytest.skip("ODAS captures not found")
    return make_short_run(tmp_path_factory.mktemp("viz") / "run")
