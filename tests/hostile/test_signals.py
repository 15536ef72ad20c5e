"""Ctrl-C and SIGTERM to every long-running command: one line, the right exit code.

SIGINT gives 130 and SIGTERM 143; never a traceback ("Traceback",
"RCLError", "a bug"); an interrupted optimisation cancels its goal and
prints the best design so far.
"""

import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BAD = ("Traceback", "RCLError", "a bug", "ExternalShutdownException")


def humps(*args):
    exe = shutil.which("humps")
    return [exe] if exe else [sys.executable, "-m", "humps_sim.cli"], args


def start(ros_env, *args):
    command, rest = humps()
    return subprocess.Popen(command + list(rest) + list(args), env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def stop(process, sig, after_s=None, wait_for=None, timeout=60):
    """Send ``sig`` once ``wait_for`` shows on stderr (or after ``after_s``); the outcome."""
    if wait_for is not None:
        lines = []
        deadline = time.monotonic() + timeout
        for line in process.stderr:
            lines.append(line)
            if wait_for in line or time.monotonic() > deadline:
                break
        assert any(wait_for in line for line in lines), "".join(lines)
    else:
        time.sleep(after_s)
    process.send_signal(sig)
    out, err = process.communicate(timeout=timeout)
    return process.returncode, out, err


def assert_clean(err):
    for bad in BAD:
        assert bad not in err, err
    last = [line for line in err.splitlines() if line.strip()][-1]
    assert last.startswith("humps "), err


# The SIGTERM twins run in the whole suite; the quick one (-m "not slow") keeps SIGINT's.
@pytest.mark.parametrize("sig, code, word", [
    (signal.SIGINT, 130, "interrupted"),
    pytest.param(signal.SIGTERM, 143, "terminated", marks=pytest.mark.slow)])
def test_request_waiting_for_a_pipeline(ros_env, sig, code, word):
    process = start(ros_env, "request", "--shape", "half_sine", "--length", "3.5",
                    "--speed-kmh", "20", "--namespace", f"/nobody_{os.getpid()}",
                    "--timeout", "60")
    returncode, _, err = stop(process, sig, after_s=6.0)
    assert returncode == code, err
    assert_clean(err)
    assert word in err


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130),
                                       pytest.param(signal.SIGTERM, 143, marks=pytest.mark.slow)])
def test_imu_play(ros_env, sig, code, tmp_path):
    csv_path = tmp_path / "imu.csv"
    with csv_path.open("w") as handle:
        handle.write("time_s,ax_mps2,ay_mps2,az_mps2\n")
        for i in range(20000):
            handle.write(f"{i / 100:.2f},0.0,0.0,9.81\n")
    process = start(ros_env, "imu-play", str(csv_path),
                    "--wait", "0", "--topic", f"/imu_sig_{os.getpid()}")
    returncode, _, err = stop(process, sig, after_s=4.0)
    assert returncode == code, err
    assert_clean(err)


@pytest.mark.slow
@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_optimise_cancels_and_prints_the_best_so_far(launch_pipeline, ros_env, sig, code):
    _, namespace = launch_pipeline("--no-record")
    process = start(ros_env, "optimise", "--shape", "half_sine", "--population", "6",
                    "--generations", "200", "--speeds-kmh", "20,40", "--namespace", namespace)
    returncode, out, err = stop(process, sig, wait_for="generation 1/", timeout=240)
    assert returncode == code, out + err
    assert_clean(err)
    assert "best length" in out, out
    assert "the goal was cancelled" in err
