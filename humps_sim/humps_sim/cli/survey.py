"""``humps simulate-drive`` and ``humps survey``: drives along routes of humps.

    humps simulate-drive ROUTE.yaml --vehicle NAME|--vehicle-file F --out DRIVE.mcap|DRIVE.csv
        [--truth TRUTH.json]
    humps survey DRIVE... [--vehicle NAME|--vehicle-file F] [--out CSV] [--json]
        [--geojson FILE] [--location FILE] [CSV options as imu-import]
    humps survey --windows WINDOW... [--json] [CSV options]

``simulate-drive`` writes the recording a device in the car would make on
the route (``core.drive_sim``): sensor_msgs/Imu with NavSatFix and the GNSS
speed in an MCAP log, or the IMU CSV layout imu-import reads with a
``<stem>_location.csv`` beside it; and the truth (each hump's time,
position, speed and design) as JSON.  ``survey`` finds, times, rates and
types every crossing (``core.survey``).  Bad input is one line naming the
file or option; no crossing found is one line saying what the data look
like, exit 1.  See humps_sim/doc/survey.md.
"""

from __future__ import annotations

import csv
import json
import math
import sys
import time
from pathlib import Path

from humps_sim.cli.common import (
    EXIT_FAILED,
    EXIT_OK,
    EXIT_USAGE,
    CommandError,
    one_line_errors,
    output_path,
)
from humps_sim.cli.imu import _add_csv_arguments, _csv_options
from humps_sim.core.params import unrounded_kmh

RELATIVE_START_NS = 1_000_000_000 * 1_000_000_000
"""Stamps of a simulated drive start at 1e9 s, as imu-import puts relative times (a zero
stamp means "no stamp" in ROS)."""


_guard = one_line_errors("the input files and the command line")


def _vehicle(args):
    """(VehicleParams, name, unilateral tyre) of --vehicle / --vehicle-file, or None."""
    from humps_sim.core.params import vehicle_unilateral_tyre
    from humps_sim.core.vehicles import get_vehicle
    from humps_sim.io.config_files import load_vehicle_file

    if getattr(args, "vehicle", None) and getattr(args, "vehicle_file", None):
        raise CommandError("--vehicle and --vehicle-file exclude each other", EXIT_USAGE)
    if getattr(args, "vehicle_file", None):
        return load_vehicle_file(args.vehicle_file), str(args.vehicle_file), True
    if getattr(args, "vehicle", None):
        return get_vehicle(args.vehicle).params, args.vehicle, vehicle_unilateral_tyre(
            args.vehicle)
    return None


# --------------------------------------------------------------------------- simulate-drive

def cmd_simulate_drive(args) -> int:
    import numpy as np
    import yaml

    from humps_sim.core.drive_sim import RouteError, route_from_dict, simulate_drive
    from humps_sim.io.gnss import GnssTrack

    started = time.perf_counter()
    chosen = _vehicle(args)
    if chosen is None:
        raise CommandError("give --vehicle NAME or --vehicle-file F", EXIT_USAGE)
    vehicle, name, unilateral = chosen
    try:
        data = yaml.safe_load(Path(args.route).read_text())
    except OSError as exc:
        raise CommandError(f"{args.route}: {exc.strerror or exc}", EXIT_USAGE) from None
    except yaml.YAMLError as exc:
        raise RouteError(f"{args.route}: not YAML ({str(exc).splitlines()[0]})") from None
    try:
        route = route_from_dict(data)
    except RouteError as exc:
        raise RouteError(f"{args.route}: {exc}") from None
    drive = simulate_drive(route, vehicle, unilateral)
    out = Path(args.out)
    stamps = RELATIVE_START_NS + np.round(drive.imu_time_s * 1e9).astype(np.int64)
    track = GnssTrack(RELATIVE_START_NS + np.round(drive.gnss_time_s * 1e9).astype(np.int64),
                      drive.latitude_deg, drive.longitude_deg, drive.altitude_m,
                      drive.speed_mps)
    suffix = out.suffix.lower()
    written = [str(out)]
    if suffix == ".mcap":
        write_drive_mcap(out, stamps, drive, track, route.gnss.position_noise_m)
    elif suffix == ".csv" and args.format:
        location = _write_phone(out, drive, args.format)
        if location:
            written.append(str(location))
    elif suffix == ".csv":
        location = _write_csv(out, drive, track)
        if location:
            written.append(str(location))
    else:
        raise CommandError(f"--out {out}: allowed a .mcap or .csv file", EXIT_USAGE)
    truth_path = Path(args.truth) if args.truth else out.with_name(out.stem + "_truth.json")
    truth = dict(drive.truth)
    truth.update(vehicle=name, route=str(args.route), time_base="seconds from the first IMU "
                 "sample (stamps start at 1e9 s)", recording=[str(p) for p in written])
    truth_path.write_text(json.dumps(truth, indent=2))
    print(f"simulated {truth['duration_s']:.1f} s over {route.total_length_m:.0f} m with "
          f"{name}: {len(truth['humps'])} humps, {len(truth['events'])} other events, IMU "
          f"{route.imu.rate_hz:g} Hz" + (", GNSS " + f"{route.gnss.rate_hz:g} Hz"
                                          if route.gnss.enabled else ", no GNSS"))
    print(f"wrote {', '.join(written)}; truth {truth_path} "
          f"({time.perf_counter() - started:.1f} s)")
    return EXIT_OK


def write_drive_mcap(out: Path, stamps, drive, track, sigma_m: float) -> None:
    """A simulated drive as a log: sensor_msgs/Imu on /imu/data and, where the track has
    fixes, NavSatFix and the speed (``io.gnss``); ``stamps`` [ns] of the IMU samples."""
    from humps_sim.io.gnss import add_gnss_topics
    from humps_sim.io.imu_mcap import IMU_TYPE, ImuData, encode_imu
    from humps_sim.io.mcap_writer import SENSOR_DATA_QOS, LogWriter, qos_yaml

    data = ImuData(stamps, drive.acceleration, drive.angular_velocity, None, "imu_link", "xyz",
                   {"source": "humps simulate-drive"})
    writer = LogWriter(out)
    try:
        record = writer.add_topic("/imu/data", IMU_TYPE, qos_yaml([SENSOR_DATA_QOS]))
        for seq, (stamp, payload) in enumerate(zip(stamps.tolist(), encode_imu(data))):
            writer.write(record, payload, stamp, stamp, seq)
        if len(track):
            add_gnss_topics(writer, track, sigma_m)
        writer.add_metadata("humps_imu", {"axes_present": "xyz", "frame_id": "imu_link",
                                          "source": "humps simulate-drive"})
    finally:
        writer.finish()


PHONE_EPOCH_NS = 1_700_000_000 * 1_000_000_000
"""Where a simulated Sensor Logger export's epoch-nanosecond clock starts (2023-11-14)."""


def _write_phone(out: Path, drive, fmt: str):
    """A phone app's export: the accelerometer file ``out`` and ``Location.csv`` beside it."""
    a = drive.acceleration
    t = drive.imu_time_s
    location = out.with_name("Location.csv")
    with open(out, "w", newline="") as handle:
        w = csv.writer(handle)
        if fmt == "sensor-logger":
            w.writerow(["time", "seconds_elapsed", "z", "y", "x"])
            for i in range(t.size):
                w.writerow([PHONE_EPOCH_NS + int(round(t[i] * 1e9)), f"{t[i]:.6f}",
                            f"{a[i, 2]:.6f}", f"{a[i, 1]:.6f}", f"{a[i, 0]:.6f}"])
        else:
            w.writerow(["Time (s)", "Acceleration x (m/s^2)", "Acceleration y (m/s^2)",
                        "Acceleration z (m/s^2)"])
            for i in range(t.size):
                w.writerow([f"{t[i]:.6f}"] + [f"{v:.6f}" for v in a[i]])
    if not drive.gnss_time_s.size:
        return None
    tg = drive.gnss_time_s
    with open(location, "w", newline="", encoding="utf-8") as handle:
        w = csv.writer(handle)
        if fmt == "sensor-logger":
            w.writerow(["time", "seconds_elapsed", "bearingAccuracy", "speedAccuracy",
                        "verticalAccuracy", "horizontalAccuracy", "speed", "bearing",
                        "altitude", "longitude", "latitude"])
            for i in range(tg.size):
                w.writerow([PHONE_EPOCH_NS + int(round(tg[i] * 1e9)), f"{tg[i]:.6f}", 0, 0.1,
                            3, 1.5, f"{drive.speed_mps[i]:.4f}", 0,
                            f"{drive.altitude_m[i]:.3f}", f"{drive.longitude_deg[i]:.8f}",
                            f"{drive.latitude_deg[i]:.8f}"])
        else:
            w.writerow(["Time (s)", "Latitude (°)", "Longitude (°)", "Height (m)",
                        "Velocity (m/s)", "Direction (°)", "Horizontal Accuracy (m)",
                        "Vertical Accuracy (m)"])
            for i in range(tg.size):
                w.writerow([f"{tg[i]:.6f}", f"{drive.latitude_deg[i]:.8f}",
                            f"{drive.longitude_deg[i]:.8f}", f"{drive.altitude_m[i]:.3f}",
                            f"{drive.speed_mps[i]:.4f}", "0", "1.5", "3"])
    return location


def _write_csv(out: Path, drive, track):
    from humps_sim.io.gnss import write_gnss_csv

    with open(out, "w", newline="") as handle:
        w = csv.writer(handle)
        gyro = drive.angular_velocity is not None
        w.writerow(["time_s", "ax_mps2", "ay_mps2", "az_mps2"]
                   + (["gx_radps", "gy_radps", "gz_radps"] if gyro else []))
        for i in range(drive.imu_time_s.size):
            row = [f"{drive.imu_time_s[i]:.6f}"] + [f"{v:.6f}" for v in drive.acceleration[i]]
            if gyro:
                row += [f"{v:.6f}" for v in drive.angular_velocity[i]]
            w.writerow(row)
    if not len(track):
        return None
    location = out.with_name(out.stem + "_location.csv")
    write_gnss_csv(location, track, RELATIVE_START_NS)
    return location


# --------------------------------------------------------------------------- survey

TABLE_COLUMNS = ("index", "kind", "start_s", "end_s", "speed_kmh", "speed_source",
                 "latitude_deg", "longitude_deg", "awz_wk_mps2", "vdv_z_mps175", "mtvv_z_mps2",
                 "peak_mps2", "comfort_class", "confidence", "band_wk_hz", "hump_family",
                 "hump_length_m", "hump_length_se_m", "hump_height_m", "hump_height_se_m",
                 "hump_identified")


def _recording(path, args):
    """A core.survey.Recording of one drive, and where its GNSS came from (or None)."""
    import numpy as np

    from humps_sim.apps.imu_offline import is_csv, load_imu
    from humps_sim.core.survey import Recording
    from humps_sim.io.gnss import (
        carries_fixes,
        find_location_file,
        read_gnss_csv,
        read_gnss_mcap,
    )

    data = load_imu(path, args.topic_in, _csv_options(args))
    if len(data) == 0:
        raise CommandError(f"{path}: no samples", EXIT_FAILED)
    t0 = int(data.stamps_ns[0])
    acc = data.acceleration
    if data.axes_present in ("z",):
        acc = acc[:, 2:3]
    track, source = None, None
    if args.location:
        track, source = read_gnss_csv(args.location, RELATIVE_START_NS), str(args.location)
    elif is_csv(path):
        # Physics Toolbox's log carries the fixes in its own rows.
        found = (Path(path) if args.format == "physics-toolbox" and carries_fixes(path)
                 else find_location_file(path))
        if found is not None:
            track, source = read_gnss_csv(found, RELATIVE_START_NS), str(found)
    else:
        track = read_gnss_mcap(path)
        source = f"{path} (NavSatFix)" if track is not None else None
    if track is not None and not len(track):
        track, source = None, None
    rec = Recording((data.stamps_ns - t0) / 1e9, acc, data.angular_velocity, label=str(path))
    rec.retimed_note = data.source.get("retimed")
    if track is not None and len(track):
        rec.gnss_time_s = (track.stamps_ns - t0) / 1e9
        rec.latitude_deg, rec.longitude_deg = track.latitude_deg, track.longitude_deg
        rec.speed_mps = track.speed_mps
        if not np.any(np.isfinite(track.speed_mps)):
            rec.speed_mps = _speed_from_positions(track, rec.gnss_time_s)
    return rec, source


def _speed_from_positions(track, t):
    """Speed from the positions where the receiver gave none: a local line through 5 fixes."""
    import numpy as np

    from humps_sim.core.drive_sim import EARTH_RADIUS_M

    lat0 = math.radians(float(np.nanmean(track.latitude_deg)))
    north = np.radians(track.latitude_deg) * EARTH_RADIUS_M
    east = np.radians(track.longitude_deg) * EARTH_RADIUS_M * math.cos(lat0)
    speed = np.full(t.size, np.nan)
    for i in range(t.size):
        s = slice(max(i - 2, 0), min(i + 3, t.size))
        if t[s].size >= 3:
            ve = np.polyfit(t[s], east[s], 1)[0]
            vn = np.polyfit(t[s], north[s], 1)[0]
            speed[i] = math.hypot(ve, vn)
    return speed


def _row(c: dict) -> dict:
    def num(v, digits):
        return "" if v is None else f"{v:.{digits}f}"

    return {"index": c["index"], "kind": c["kind"], "start_s": num(c["start_s"], 3),
            "end_s": num(c["end_s"], 3),
            "speed_kmh": num(None if c["speed_mps"] is None else unrounded_kmh(c["speed_mps"]), 2),
            "speed_source": c["speed_source"] or "", "latitude_deg": num(c["latitude_deg"], 7),
            "longitude_deg": num(c["longitude_deg"], 7), "awz_wk_mps2": num(c["awz_wk_mps2"], 3),
            "vdv_z_mps175": num(c["vdv_z_mps175"], 3), "mtvv_z_mps2": num(c["mtvv_z_mps2"], 3),
            "peak_mps2": num(c["peak_mps2"], 3), "comfort_class": c["comfort_class"] or "",
            "confidence": num(c["confidence"], 2),
            "band_wk_hz": "{:g}-{:g}".format(*c["band"]["wk_covered_hz"]),
            **_identification_columns(c.get("identification"))}


def _identification_columns(ident) -> dict:
    if not ident or "length_m" not in ident:
        return {"hump_family": "", "hump_length_m": "", "hump_length_se_m": "",
                "hump_height_m": "", "hump_height_se_m": "",
                "hump_identified": "" if not ident else "not identifiable"}
    return {"hump_family": ident["family"] or "not identifiable",
            "hump_length_m": f"{ident['length_m']:.2f}",
            "hump_length_se_m": f"{ident['length_standard_error_m']:.2f}",
            "hump_height_m": f"{ident['height_m']:.3f}",
            "hump_height_se_m": f"{ident['height_standard_error_m']:.3f}",
            "hump_identified": "yes" if ident["identified"] else "not identifiable"}


def _geojson(drives) -> dict:
    features = []
    for d in drives:
        for c in d["crossings"]:
            if c["latitude_deg"] is None:
                continue
            props = {k: v for k, v in _row(c).items() if k not in ("latitude_deg",
                                                                   "longitude_deg")}
            props["drive"] = d["path"]
            features.append({"type": "Feature", "geometry": {
                "type": "Point", "coordinates": [c["longitude_deg"], c["latitude_deg"]]},
                "properties": props})
    return {"type": "FeatureCollection", "features": features}


def cmd_survey(args) -> int:
    from humps_sim.apps.imu_offline import json_ready
    from humps_sim.core import survey as sv

    started = time.perf_counter()
    if args.windows:
        return _survey_windows(args, started)
    chosen = _vehicle(args)
    vehicle, unilateral = (None, True) if chosen is None else (chosen[0], chosen[2])
    drives = []
    for path in args.inputs:
        rec, gnss_source = _recording(path, args)
        try:
            result = sv.survey(rec, vehicle, identify=vehicle is not None,
                               imu_behind_cg_m=args.imu_position_m, unilateral_tyre=unilateral)
        except sv.SurveyError as exc:
            raise sv.SurveyError(f"{path}: {exc}") from None
        if rec.retimed_note:
            # The reader re-timed the batched stamps; the survey saw even ones.
            result.notes.insert(0, rec.retimed_note)
        if not result.crossings:
            raise sv.SurveyError(f"{path}: {sv.no_crossings_message(result)}")
        track = None
        if rec.has_gnss:
            track = {"latitude_deg": [float(v) for v in rec.latitude_deg],
                     "longitude_deg": [float(v) for v in rec.longitude_deg]}
        drives.append({"path": str(path), "gnss": gnss_source, "track": track,
                       "mounting": result.mounting.to_dict(),
                       "sample_rate_hz": result.sample_rate_hz, "duration_s": result.duration_s,
                       "band": result.band, "notes": result.notes,
                       "crossings": result.crossings})
    elapsed = time.perf_counter() - started
    if args.out:
        with open(args.out, "w", newline="") as handle:
            w = csv.DictWriter(handle, fieldnames=("drive",) + TABLE_COLUMNS)
            w.writeheader()
            for d in drives:
                for c in d["crossings"]:
                    w.writerow({"drive": d["path"], **_row(c)})
    if args.geojson:
        Path(args.geojson).write_text(json.dumps(_geojson(drives), indent=1))
    for d in drives:
        for note in d["notes"]:
            print(f"humps survey: note: {d['path']}: {note}", file=sys.stderr)
    if args.json:
        print(json.dumps(json_ready({"kind": "humps survey", "drives": drives,
                                     "vehicle": None if chosen is None else chosen[1],
                                     "survey_time_s": elapsed}), indent=2))
        return EXIT_OK
    for d in drives:
        kinds = [c["kind"] for c in d["crossings"]]
        m = d["mounting"]
        print(f"{d['path']}: {d['duration_s']:.1f} s at {d['sample_rate_hz']:g} Hz; "
              f"{kinds.count('raised_crossing')} raised crossings, {kinds.count('pothole')} "
              f"potholes, {kinds.count('other')} other events; GNSS "
              f"{d['gnss'] or 'none'}; forward axis from {m['forward_source']}"
              + (f" (device rotation {m['rotation_rpy_deg']} deg)" if m["rotation_rpy_deg"]
                 else ""))
        print("  " + " ".join(f"{h:>10}" for h in ("#", "kind", "start s", "km/h", "from",
                                                    "awz Wk", "VDV", "MTVV", "peak", "conf")))
        for c in d["crossings"]:
            r = _row(c)
            print("  " + " ".join(f"{v:>10}" for v in (
                r["index"], r["kind"][:10], r["start_s"], r["speed_kmh"] or "-",
                (r["speed_source"] or "-")[:10], r["awz_wk_mps2"] or "-",
                r["vdv_z_mps175"] or "-", r["mtvv_z_mps2"] or "-", r["peak_mps2"],
                r["confidence"])) + (f"  {c['comfort_class']}" if c["comfort_class"] else ""))
            ident = c.get("identification")
            if ident and "length_m" in ident:
                print(f"  {'':>10} hump: {r['hump_family']}, length {r['hump_length_m']} +- "
                      f"{r['hump_length_se_m']} m, height {r['hump_height_m']} +- "
                      f"{r['hump_height_se_m']} m ({r['hump_identified']})")
            elif ident:
                print(f"  {'':>10} hump: not identifiable ({ident['reason']})")
    print(f"surveyed in {elapsed:.2f} s")
    return EXIT_OK


def _survey_windows(args, started: float) -> int:
    """--windows: each input one hand-cut window around one event, one kind per input."""
    from humps_sim.apps.imu_offline import json_ready
    from humps_sim.core import survey as sv

    windows = []
    for path in args.inputs:
        rec, _ = _recording(path, args)
        try:
            found = sv.classify_window(rec)
        except sv.SurveyError as exc:
            raise sv.SurveyError(f"{path}: {exc}") from None
        windows.append({"path": str(path), **found})
    if args.json:
        print(json.dumps(json_ready({"kind": "humps survey --windows", "windows": windows,
                                     "survey_time_s": time.perf_counter() - started}),
                         indent=2))
        return EXIT_OK
    for w in windows:
        impacts = (f"axle impacts {w['impact_delay_s']:.2f} s apart, first "
                   f"{'/'.join(w['impact_first_excursions'])}" if w["impact_pair"]
                   else "no axle impact pair")
        print(f"{w['path']}: {w['kind']} (strongest event at {w['peak_s']:.2f} s: envelope "
              f"{w['peak_envelope_mps2']:.3g} m/s^2, {w['peak_to_floor']:.1f} times the "
              f"window's floor; body's velocity {w['velocity_peak_mps']:.3f} m/s, first "
              f"{w['first_excursion']}; {impacts})")
    counts = {k: sum(w["kind"] == k for w in windows) for k in sv.KINDS + ("none",)}
    print(", ".join(f"{n} {k}" for k, n in counts.items()) + f"; surveyed in "
          f"{time.perf_counter() - started:.2f} s")
    return EXIT_OK


def _add_vehicle_arguments(p, required_help: str) -> None:
    g = p.add_argument_group("vehicle")
    g.add_argument("--vehicle", default=None, metavar="NAME",
                   help=f"a library vehicle (humps vehicles) {required_help}")
    g.add_argument("--vehicle-file", default=None, metavar="FILE.yaml",
                   help="a vehicle file (the vehicle.yaml layout, or humps calibrate --out)")


def add_simulate_drive_command(sub) -> None:
    p = sub.add_parser(
        "simulate-drive", help="the IMU and GNSS recording of a drive along a route of humps",
        description="Simulate what an IMU and a GNSS receiver in the car record on a route: "
                    "humps at distances, the driver slowing before each, ISO 8608 roughness, "
                    "potholes, joints, brakings, a rotated device, IMU noise and bias; write "
                    "sensor_msgs/Imu + NavSatFix (MCAP) or the CSV imu-import reads, and the "
                    "truth. See humps_sim/doc/survey.md for the route file.")
    p.add_argument("route", metavar="ROUTE.yaml")
    _add_vehicle_arguments(p, "(this or --vehicle-file is required)")
    p.add_argument("--out", required=True, type=output_path, metavar="DRIVE.mcap|DRIVE.csv",
                   help="the recording: .mcap (Imu, NavSatFix, GNSS speed) or .csv (with "
                        "<stem>_location.csv beside it)")
    p.add_argument("--truth", default=None, type=output_path, metavar="TRUTH.json",
                   help="the truth file (default <stem>_truth.json beside --out)")
    p.add_argument("--format", choices=("sensor-logger", "phyphox"), default=None,
                   help="with a .csv --out: a phone app's export instead (Sensor Logger's "
                        "TotalAcceleration.csv layout or phyphox's, with Location.csv beside "
                        "it), as imu-import --format and survey --format read them")
    p.set_defaults(func=_guard(cmd_simulate_drive))


def add_survey_command(sub) -> None:
    p = sub.add_parser(
        "survey", help="find, time, rate and type every hump crossing of IMU drives",
        description="Survey drives: estimate the device's mounting, find every crossing, say "
                    "whether it is a raised crossing (hump, table, bump), a pothole or another "
                    "event, its speed (GNSS, or the axle delay with --vehicle), position and "
                    "ISO 2631-1 figures with the band the rate supports. Reads what imu-import "
                    "reads, with GNSS from NavSatFix in a log or a location file beside a CSV.")
    p.add_argument("inputs", nargs="+", metavar="DRIVE.mcap|DRIVE.csv")
    _add_vehicle_arguments(p, "(the speed from the axle delay, and each raised crossing's "
                              "hump identified: shape family, length, height)")
    p.add_argument("--imu-position-m", type=float, default=0.3, metavar="X",
                   help="the device's position behind the body's CG [m] for the "
                        "identification (default 0.3, near the driver's seat)")
    p.add_argument("--out", default=None, type=output_path, metavar="CROSSINGS.csv",
                   help="write the table as CSV")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--windows", action="store_true",
                   help="each input is one short window cut around one event (the phone data "
                        "sets): one kind per input, measured against the window's own quiet "
                        "part, not a drive's road background")
    p.add_argument("--geojson", default=None, type=output_path, metavar="FILE",
                   help="write the crossings with positions as GeoJSON points")
    p.add_argument("--location", default=None, metavar="LOCATION.csv",
                   help="the GNSS file of a CSV drive (default: <stem>_location.csv or "
                        "Location.csv beside it)")
    p.add_argument("--topic-in", default=None, metavar="T",
                   help="the log's Imu topic (default: its only one)")
    _add_csv_arguments(p, "DRIVE.csv")
    p.set_defaults(func=_guard(cmd_survey))
