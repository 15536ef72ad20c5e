#!/usr/bin/env python3
"""How well the survey finds humps (not a test): the survey tests' route over many seeds.

Each seed is one drive of the survey tests' route (``tests/survey/test_survey.py``'s
``route_dict``: 20 humps of the five presets at 10-50 km/h, potholes, joints and hard
brakings between them, the device rotated, ``bmw_e90``), simulated at each ``--rates`` and
surveyed without identification.  Printed per road class and rate, one row of the survey
doc's tables: recall and precision per seed, potholes reported as humps (in all and per
seed), and the crossing speed's error against the truth (median and largest), from GNSS, or
with ``--no-gnss`` from the axle delay (then also how many within 3 %).  Drives run on
``--jobs`` processes (2 by default: this machine's two cores).

    source ros_ws/env.sh; python tests/bench/survey_detection.py --road C --seeds 3-5
        [--rates 100,50,10] [--no-gnss] [--hump-surface on_road|laid] [--jobs 2]
"""

from __future__ import annotations

import argparse
import concurrent.futures
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(REPO / "tests" / "survey"), str(REPO / "tests")]

from bench_args import rate_list, road_class, seed_list  # noqa: E402
from test_survey import VEHICLE, recording_of, route_dict, score  # noqa: E402

from humps_sim.cli.common import positive_int  # noqa: E402
from humps_sim.core import drive_sim as ds  # noqa: E402
from humps_sim.core import survey as sv  # noqa: E402


def percent(fraction: float, decimals: int = 0) -> str:
    """0.953 -> '95 %' (the docs' style: a space before the sign)."""
    return f"{100.0 * fraction:.{decimals}f} %"


def one_drive(job: tuple) -> tuple:
    seed, rate, road, gnss, surface = job
    route = dict(route_dict(rate_hz=rate, seed=seed, road_class=road, gnss=gnss),
                 hump_surface=surface)
    drive = ds.simulate_drive(ds.route_from_dict(route), VEHICLE, True)
    result = sv.survey(recording_of(drive), VEHICLE)
    recall, precision, matched, potholes = score(result, drive.truth)
    errors = [c["speed_mps"] / h["speed_mps"] - 1.0 for h, c in matched.values()
              if c["speed_mps"] is not None]
    missing_speed = sum(1 for _, c in matched.values() if c["speed_mps"] is None)
    return seed, rate, recall, precision, potholes, errors, missing_speed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--road", default="B", type=road_class,
                        help="ISO 8608 road class (A-H), default B")
    parser.add_argument("--seeds", default="3-5", type=seed_list,
                        help="seeds, e.g. 3-5 or 6-9,16 (default 3-5)")
    parser.add_argument("--rates", default="100,50,10", type=rate_list,
                        help="IMU rates [Hz] (default 100,50,10)")
    parser.add_argument("--no-gnss", action="store_true", help="drives without GNSS")
    parser.add_argument("--hump-surface", default="on_road", choices=ds.HUMP_SURFACES)
    parser.add_argument("--jobs", type=positive_int, default=2)
    args = parser.parse_args()
    seeds, rates = args.seeds, args.rates
    jobs = [(s, r, args.road, not args.no_gnss, args.hump_surface) for r in rates for s in seeds]
    with concurrent.futures.ProcessPoolExecutor(args.jobs) as pool:
        results = list(pool.map(one_drive, jobs))
    print(f"road class {args.road}, seeds {','.join(map(str, seeds))}, hump surface {args.hump_surface}, "
          f"{'no GNSS (speed from the axle delay)' if args.no_gnss else '1 Hz GNSS'}")
    print("| road | IMU rate | recall | precision | potholes as humps | speed error |")
    print("| --- | --- | --- | --- | --- | --- |")
    for rate in rates:
        rows = [r for r in results if r[1] == rate]
        errors = np.abs(np.concatenate([np.asarray(r[5], float) for r in rows]))
        potholes = [r[4] for r in rows]
        speed = (f"median {percent(np.median(errors), 1)}, largest "
                 f"{percent(errors.max(), 1)}" if errors.size else "none")
        if args.no_gnss:
            speed += (f", {int(np.sum(errors <= 0.03))} of {errors.size} within 3 %"
                      + (f", {sum(r[6] for r in rows)} without a speed"
                         if any(r[6] for r in rows) else ""))
        road = f"class {args.road}" + (", humps laid" if args.hump_surface == "laid" else "")
        print(f"| {road} | {rate:g} Hz | "
              + ", ".join(percent(r[2]) for r in rows) + " | "
              + ", ".join(percent(r[3]) for r in rows) + " | "
              + (f"{sum(potholes)} ({', '.join(map(str, potholes))})" if sum(potholes)
                 else "0") + f" | {speed} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
