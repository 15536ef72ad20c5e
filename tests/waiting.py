"""Waiting in tests whose ROS client spins on a background executor (tests/conftest.py)."""

import time

import pytest


def wait_for(predicate, timeout_s: float, poll_s: float = 0.02) -> bool:
    """True once ``predicate()``, False after ``timeout_s``: the ``spin_until`` of
    humps_sim.ros.reliable_calls for a node that another thread spins.  ``poll_s``:
    the pause between looks (a timing bench polls finer, so as not to add to its figures)."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(poll_s)
    return True


def wait_until(predicate, timeout: float, what: str) -> None:
    """Wait for ``predicate()``; after ``timeout`` seconds fail the test naming ``what``."""
    if not wait_for(predicate, timeout):
        pytest.fail(f"timed out after {timeout} s waiting for {what}", pytrace=False)
