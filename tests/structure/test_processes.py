"""The tests' own helper for commands run side by side (tests/processes.py)."""

import os
import subprocess
import sys
import time

import pytest
from processes import run_together


def test_commands_run_at_the_same_time_with_their_output_and_codes():
    started = time.monotonic()
    done = run_together([[sys.executable, "-c", "import time; time.sleep(1); print('a')"],
                         [sys.executable, "-c", "import sys, time; time.sleep(1); "
                          "sys.exit('b')"]], dict(os.environ), timeout_s=30)
    assert [(d.returncode, d.stdout, d.stderr) for d in done] == [(0, "a\n", ""),
                                                                  (1, "", "b\n")]
    assert time.monotonic() - started < 1.9    # side by side, not 2 s one after the other


def test_past_the_timeout_none_is_left_running(tmp_path):
    marker = tmp_path / "late"
    late = [sys.executable, "-c", f"import time; time.sleep(1.5); open({str(marker)!r}, 'w')"]
    started = time.monotonic()
    with pytest.raises(subprocess.TimeoutExpired):
        run_together([[sys.executable, "-c", "import time; time.sleep(30)"], late],
                     dict(os.environ), timeout_s=0.5)
    assert time.monotonic() - started < 10
    time.sleep(1.5)
    assert not marker.exists()     # the second was killed too, not left to finish
