#!/usr/bin/env python3
"""Benchmark of ``humps calibrate`` (not a test): one calibration, 4 parameters, one crossing.

A synthetic crossing (the calibration tests' truth vehicle over the 3.7 m x 0.1 m
round-top hump at 20 km/h, 100 Hz IMU with gravity, bias, 0.03 m/s^2 noise and
0.2 ms jitter, 3 s at rest first) is written as CSV, not timed.  Then the
in-process calibration is timed ``--repeats`` times (reading the CSV, the
crossing, the fit from 3 starting points, the standard errors; numba's compile
is paid by a warm-up run first): model runs used and wall time, median and
range; with ``--estimate-speed`` the speed search is included.  The machine's
load (``os.getloadavg``) is printed beside the figures: on a shared 2-core
machine it moves them.  Then ``--cold`` runs of the command as a user runs it (a
fresh process: Python start-up, imports, numba's cached kernels).  Goal: under 10 s.

    source ros_ws/env.sh; python tests/bench/bench_calibrate.py [--repeats 5] [--estimate-speed]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(REPO / "tests" / "calibration"), str(REPO / "tests")]

from synthetic_imu import START, imu_log, simulate_truth, truth_vehicle, write_csv  # noqa: E402

from humps_sim.cli.main import main as humps  # noqa: E402
from humps_sim.core.params import HumpDesign  # noqa: E402


def calibrate(path: Path, estimate: bool) -> tuple[float, dict]:
    speed = ["--estimate-speed"] if estimate else ["--speed-kmh", "20"]
    out = io.StringIO()
    started = time.perf_counter()
    with contextlib.redirect_stdout(out):
        code = humps(["calibrate", str(path), "--preset", "uk_round_top", *speed,
                      "--start-vehicle", START, "--imu-position-m", "0.3", "--json"])
    elapsed = time.perf_counter() - started
    if code != 0:
        raise SystemExit(f"calibrate failed with exit {code}")
    return elapsed, json.loads(out.getvalue())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--estimate-speed", action="store_true")
    parser.add_argument("--cold", type=int, default=3,
                        help="also time the command as a fresh process this many times")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        series = simulate_truth(work, truth_vehicle(), HumpDesign("circular", 3.7, 0.1), 20.0)
        path = write_csv(work / "crossing.csv", imu_log(series, 0.3, 100.0, seed=1))
        calibrate(path, args.estimate_speed)               # warm-up: numba, imports
        times, evaluations = [], []
        load_before = os.getloadavg()
        for _ in range(args.repeats):
            elapsed, result = calibrate(path, args.estimate_speed)
            times.append(elapsed)
            evaluations.append(result["evaluations"])
        cold = []
        for _ in range(args.cold):
            speed = ["--estimate-speed"] if args.estimate_speed else ["--speed-kmh", "20"]
            started = time.perf_counter()
            subprocess.run(["humps", "calibrate", str(path), "--preset", "uk_round_top",
                            *speed, "--start-vehicle", START, "--imu-position-m", "0.3",
                            "--json"], check=True, capture_output=True)
            cold.append(time.perf_counter() - started)
        load_after = os.getloadavg()
    truth = truth_vehicle()
    errors = ", ".join(f"{k} {100 * (v / getattr(truth, k) - 1):+.2f} %"
                       for k, v in result["fitted"].items())
    print(f"calibrate: 4 parameters, 1 crossing (100 Hz, 20 km/h, speed "
          f"{'estimated' if args.estimate_speed else 'given'}), {args.repeats} runs")
    print(f"  wall time: median {statistics.median(times):.2f} s (min {min(times):.2f}, max "
          f"{max(times):.2f}); goal < 10 s")
    if cold:
        print(f"  as a command from the shell (Python start, imports, numba's cached kernels "
              f"loaded): median {statistics.median(cold):.2f} s (min {min(cold):.2f}, max "
              f"{max(cold):.2f}) over {len(cold)} runs")
    print(f"  model runs (evaluations): {statistics.median(evaluations):.0f} "
          f"({min(evaluations)}-{max(evaluations)})")
    print(f"  fitted vs truth: {errors}")
    print(f"  load average (1/5/15 min) before {load_before[0]:.2f}/{load_before[1]:.2f}/"
          f"{load_before[2]:.2f}, after {load_after[0]:.2f}/{load_after[1]:.2f}/"
          f"{load_after[2]:.2f} on {os.cpu_count()} CPUs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
