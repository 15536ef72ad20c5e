#!/usr/bin/env python3
"""How well the survey identifies humps (not a test): simulated drives with their truth.

Each drive crosses the five presets at each of four speeds (20 humps), ``bmw_e90`` with its
unilateral tyre, the device rotated, 100 Hz IMU, 1 Hz GNSS, on the ISO 8608 road class
``--road``, the humps' surface ``--hump-surface``: ``on_road`` (the default: the roughness
continues under each hump's profile) or ``laid`` (new asphalt laid to its template: its
profile on the chord between the road at its two edges).  ``--drives tuning`` (the default)
are the two drives the identification's settings were chosen on; ``--drives held-out`` two
others (other seeds, speeds and device rotation), to check those settings on drives they
were not chosen on.  Each raised crossing found at a
hump is identified with the vehicle known (``core.survey.survey(..., identify=True)``), and
the fitted length and height are compared with the hump's design.  Printed per drive: the
humps within 10 % in both, the ones that are not, and over all drives how often the design
lies within two standard errors of the fit (about 95 % if the standard errors are honest).

    source ros_ws/env.sh; python tests/bench/survey_identification.py [--road B]
        [--drives tuning|held-out|all] [--hump-surface on_road|laid] [--each]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from bench_args import road_class

from humps_sim.core import drive_sim as ds
from humps_sim.core import survey as sv
from humps_sim.core.vehicles import get_vehicle

PRESETS = ("uk_round_top", "us_12ft", "us_14ft", "us_22ft_table", "uk_flat_top")
DRIVES = {"tuning": ((7, (14.0, 20.0, 28.0, 36.0), (10, -5, 100), 45.0),
                     (8, (12.0, 17.0, 24.0, 45.0), (10, -5, 100), 45.0)),
          "held-out": ((11, (10.0, 16.0, 26.0, 40.0), (-25, 8, 200), 45.0),
                       (12, (15.0, 22.0, 32.0, 50.0), (-25, 8, 200), 55.0))}
"""Per drive: seed, the hump speeds [km/h], the device's rotation (roll, pitch, yaw) [deg] and
the cruise speed between the humps [km/h]."""
DRIVES["all"] = DRIVES["tuning"] + DRIVES["held-out"]


def drive_of(seed: int, speeds_kmh, road_class: str, vehicle, rotation_rpy_deg=(10, -5, 100),
             cruise_kmh: float = 45.0, hump_surface: str = "on_road"):
    humps, at = [], 100.0
    for speed in speeds_kmh:
        for name in PRESETS:
            humps.append({"at_m": at, "preset": name, "speed_kmh": speed})
            at += 150.0
    route = ds.route_from_dict({"humps": humps, "road_class": road_class,
                                "cruise_speed_kmh": cruise_kmh, "seed": seed,
                                "hump_surface": hump_surface,
                                "device": {"rotation_rpy_deg": list(rotation_rpy_deg)}})
    return ds.simulate_drive(route, vehicle, True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--road", default="B", type=road_class,
                        help="ISO 8608 road class (A-H), default B")
    parser.add_argument("--drives", default="tuning", choices=sorted(DRIVES),
                        help="the tuning drives (default), the held-out ones, or all four")
    parser.add_argument("--hump-surface", default="on_road", choices=ds.HUMP_SURFACES,
                        help="on_road (default): the roughness under the humps too; laid: "
                             "each hump's own profile on the chord between its edges")
    parser.add_argument("--each", action="store_true",
                        help="print every crossing's errors and standard errors too")
    args = parser.parse_args()
    vehicle = get_vehicle("bmw_e90").params
    within, total, covered = 0, 0, []
    for seed, speeds, rotation, cruise in DRIVES[args.drives]:
        drive = drive_of(seed, speeds, args.road, vehicle, rotation, cruise, args.hump_surface)
        recording = sv.Recording(drive.imu_time_s, drive.acceleration, drive.angular_velocity,
                                 drive.gnss_time_s, drive.latitude_deg, drive.longitude_deg,
                                 drive.speed_mps)
        started = time.process_time()
        result = sv.survey(recording, vehicle, identify=True)
        cpu = time.process_time() - started
        off = []
        for hump in drive.truth["humps"]:
            crossing = next((c for c in result.crossings if c["kind"] == "raised_crossing"
                             and hump["front_axle_s"] - 0.6 <= c["start_s"]
                             <= hump["end_s"] + 0.3), None)
            name = f"{hump['preset']} at {hump['speed_mps'] * 3.6:.0f} km/h"
            if crossing is None or not crossing.get("identification"):
                off.append(f"{name}: not found")
                total += 1
                continue
            ident, design = crossing["identification"], hump["design"]
            dl = ident["length_m"] / design["length_m"] - 1.0
            dh = ident["height_m"] / design["height_m"] - 1.0
            total += 1
            if abs(dl) <= 0.10 and abs(dh) <= 0.10:
                within += 1
            else:
                off.append(f"{name}: length {dl:+.0%}, height {dh:+.0%}, "
                           f"{ident['family_best']}")
            if args.each:
                print(f"    {name}: length {dl:+.1%} (standard error "
                      f"{ident['length_standard_error_m'] / ident['length_m']:.1%}), height "
                      f"{dh:+.1%} ({ident['height_standard_error_m'] / ident['height_m']:.1%}), "
                      f"{ident['family_best']}, the next family's cost "
                      f"{ident['family_cost_ratio'] or float('nan'):.2f} x, identifiable "
                      f"{'yes' if ident['identified'] else 'no'}")
            covered.append((abs(design["length_m"] - ident["length_m"])
                            <= 2 * ident["length_standard_error_m"],
                            abs(design["height_m"] - ident["height_m"])
                            <= 2 * ident["height_standard_error_m"]))
        found = sum(1 for c in result.crossings if c.get("identification"))
        print(f"drive seed {seed}, {len(drive.truth['humps'])} humps, road {args.road}: "
              f"hump surface {args.hump_surface}: survey with identification {cpu:.1f} s of "
              f"CPU ({cpu / max(found, 1):.2f} s per identified crossing)")
        for line in off:
            print(f"  off: {line}")
    cover = np.array(covered)
    print(f"within 10 % in length and height: {within} of {total}")
    print(f"the design within two standard errors: length {cover[:, 0].mean():.1%}, "
          f"height {cover[:, 1].mean():.1%} of {len(cover)} crossings")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
