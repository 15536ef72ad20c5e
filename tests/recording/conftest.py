"""Fixtures of the recording tests."""

import pytest
from rec_helpers import write_small_log


@pytest.fixture
def small_log(tmp_path):
    """A finished log of three short runs, written with the recorder's writer (no DDS)."""
    return write_small_log(tmp_path / "small.mcap")
