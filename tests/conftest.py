"""Suite-wide: the runs the tests fly write their decision logs to a temporary folder, not
to the checkout's ``runs/`` (mission.flight_log.default_log_dir reads $PFCBG_LOG_DIR)."""

import os
from collections.abc import Iterator
from pathlib import Path

import pytest

from mission.flight_log import LOG_DIR_ENV


@pytest.fixture(autouse=True, scope="session")
def _flight_logs_in_a_tmp_dir(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    folder = tmp_path_factory.mktemp("runs")
    before = os.environ.get(LOG_DIR_ENV)
    os.environ[LOG_DIR_ENV] = str(folder)
    yield folder
    if before is None:
        os.environ.pop(LOG_DIR_ENV, None)
    else:
        os.environ[LOG_DIR_ENV] = before
