#!/usr/bin/env python3
"""Benchmark of the survey (not a test): a 1 h drive at 100 Hz surveyed in-process.

A drive of ``--humps`` humps (the survey tests' route: five presets at 10-50 km/h, class B,
potholes, joints, brakings, the device rotated, 1 Hz GNSS) is simulated once, not timed,
and its IMU and GNSS repeated end to end until the recording lasts ``--hours`` (the content
repeats; the survey's cost depends on the samples and the crossings, not on what they
are).  Timed, ``--repeats`` times: ``core.survey.survey`` without identification (the
mounting, detection, classification, speeds and ISO 2631-1 figures of every crossing),
then identification alone (``core.hump_identify.identify``, the vertical and the pitch
rate) on ``--identify`` raised crossings.  The machine's load (``os.getloadavg``) is printed
beside the figures.
Goals: at most 10 s for the hour's survey on one core, at most 2 s per identification.

    source ros_ws/env.sh; python tests/bench/bench_survey.py [--hours 1] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(REPO / "tests" / "survey"), str(REPO / "tests")]

from test_survey import VEHICLE, route_dict  # noqa: E402

from humps_sim.cli.common import positive_int, positive_number  # noqa: E402
from humps_sim.core import drive_sim as ds  # noqa: E402
from humps_sim.core import survey as sv  # noqa: E402
from humps_sim.core.hump_identify import identify  # noqa: E402


def tiled_recording(hours: float, humps: int) -> tuple[sv.Recording, int]:
    drive = ds.simulate_drive(ds.route_from_dict(route_dict(rate_hz=100.0, humps=humps)),
                              VEHICLE, True)
    span = float(drive.imu_time_s[-1]) + 1.0 / 100.0
    copies = max(int(np.ceil(hours * 3600.0 / span)), 1)
    t = np.concatenate([drive.imu_time_s + k * span for k in range(copies)])
    acc = np.vstack([drive.acceleration] * copies)
    gyro = np.vstack([drive.angular_velocity] * copies)
    tg = np.concatenate([drive.gnss_time_s + k * span for k in range(copies)])
    def tile(a):
        return np.concatenate([a] * copies)

    rec = sv.Recording(t, acc, gyro, tg, tile(drive.latitude_deg), tile(drive.longitude_deg),
                       tile(drive.speed_mps))
    return rec, copies * len(drive.truth["humps"])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=positive_number, default=1.0,
                        help="the recording's length [h] (default 1)")
    parser.add_argument("--humps", type=positive_int, default=20,
                        help="humps in the drive that is tiled (default 20)")
    parser.add_argument("--repeats", type=positive_int, default=3,
                        help="timed surveys, the median quoted (default 3)")
    parser.add_argument("--identify", type=positive_int, default=10, metavar="N",
                        help="crossings identified and timed (default 10)")
    args = parser.parse_args()
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    started = time.perf_counter()
    rec, humps = tiled_recording(args.hours, args.humps)
    print(f"recording: {rec.time_s[-1] / 3600.0:.2f} h, {rec.time_s.size} IMU samples at 100 "
          f"Hz, {humps} humps ({time.perf_counter() - started:.1f} s to build, not timed)")
    sv.survey(sv.Recording(rec.time_s[:60000], rec.acceleration[:60000]), VEHICLE)  # warm-up
    times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        result = sv.survey(rec, VEHICLE)
        times.append(time.perf_counter() - t0)
    raised = result.by_kind("raised_crossing")
    print(f"survey (detection and figures): median {statistics.median(times):.2f} s, range "
          f"{min(times):.2f}-{max(times):.2f} s over {args.repeats} runs; "
          f"{len(result.crossings)} crossings, {len(raised)} raised; load "
          f"{os.getloadavg()[0]:.2f}")
    grid = np.arange(rec.time_s.size) / 100.0
    vertical = rec.acceleration @ result.mounting.up - result.mounting.gravity_mps2
    mounting = result.mounting
    # The pitch rate in the car's axes, as the survey hands it to the identification.
    pitch_rate = rec.angular_velocity @ np.cross(mounting.up, mounting.forward)
    def identify_one(c):
        t0 = time.perf_counter()
        identify(grid, vertical, c["start_s"], c["end_s"], c["speed_mps"], VEHICLE,
                 c["background_mps2"], 0.3, True, pitch_rate_radps=pitch_rate)
        return time.perf_counter() - t0

    # The process's first identification also loads what every later one reuses (scipy's
    # optimiser and linear algebra, the model's first runs): timed apart, as the survey's
    # warm-up above is not timed at all.
    first = identify_one(raised[-1]) if raised else None
    per = [identify_one(c) for c in raised[:args.identify]]
    if per:
        print(f"identification: median {statistics.median(per):.2f} s per crossing, largest "
              f"{max(per):.2f} s over {len(per)} crossings (the process's first, another "
              f"crossing, {first:.2f} s, not counted); load {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
