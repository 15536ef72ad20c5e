"""``humps simulate``, ``evaluate`` and ``presets``: the core from a shell, no ROS."""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

from humps_sim.cli.common import (
    EXIT_FAILED,
    EXIT_OK,
    add_design_arguments,
    add_run_arguments,
    design_from_args,
    models_from_args,
    output_path,
    parse_speed_list,
    road_from_args,
    speed_kmh,
)
from humps_sim.core.params import PAPER_SPEEDS_KMH, kmh_to_mps, mps_to_kmh


def cmd_presets(args) -> int:
    from humps_sim.core.presets import PRESETS

    if args.json:
        print(json.dumps({name: {"shape": p.design.shape, "length_m": p.design.length_m,
                                 "height_m": p.design.height_m,
                                 "ramp_ratio": p.design.ramp_ratio, "geometry": p.geometry,
                                 "source": p.source, "note": p.note}
                          for name, p in PRESETS.items()}, indent=2))
        return EXIT_OK
    for name, p in PRESETS.items():
        d = p.design
        ramp = f", ramp ratio {d.ramp_ratio:.3f}" if d.shape == "trapezoidal" else ""
        print(f"{name:<14} {d.shape:<11} L = {d.length_m:.3f} m, H = {d.height_m * 1000:.0f} mm"
              f"{ramp}")
        print(f"{'':14} {p.geometry}")
        print(f"{'':14} source: {p.source}" + (f"; {p.note}" if p.note else ""))
    return EXIT_OK


def result_to_json(result, vehicle, options, vehicle_name: str = "paper", surface=None) -> dict:
    """The JSON object of ``humps simulate/evaluate --json``."""
    from humps_sim.core.comfort import paper_objective
    from humps_sim.core.params import as_dict, tyre_name

    per_speed = [run.json_row() for run in result.runs]
    # Over every speed or none, as the objective: a failed run has no metrics to average.
    means = (paper_objective([r.metrics.head_vertical_rms_mps2 for r in result.runs],
                             [r.metrics.head_horizontal_rms_mps2 for r in result.runs])
             if result.success and result.runs else None)
    start, end = options.window()
    return {
        "design": as_dict(result.design),
        "vehicle_name": vehicle_name,
        "vehicle": as_dict(vehicle),
        "road": ({"class": surface.road_class, "seed": surface.seed, "standard": "ISO 8608"}
                 if surface is not None else None),
        "per_speed": per_speed,
        "objective": result.objective,
        "mean_rms_az_head": means.mean_head_vertical_rms_mps2 if means else None,
        "mean_rms_ax_head": means.mean_head_horizontal_rms_mps2 if means else None,
        "window": {"start_s": start, "end_s": end, "samples": options.samples},
        "options": as_dict(options),
        "tyre": tyre_name(options.unilateral_tyre),
        "units": {"acceleration": "m/s^2", "force": "N", "speed_kmh": "km/h", "speed_mps": "m/s"},
        "success": result.success,
        "message": result.message,
    }


def print_table(result, options, stream=None, vehicle_name: str = "paper",
                surface=None) -> None:
    stream = sys.stdout if stream is None else stream  # now, not at import
    from humps_sim.core.params import tyre_name

    start, end = options.window()
    print(f"design: {result.design.describe()}   window: {start:g}-{end:g} s "
          f"({options.samples} samples at {options.sample_rate_hz:g} Hz)", file=stream)
    print(f"vehicle: {vehicle_name}   tyre: {tyre_name(options.unilateral_tyre)}   road: "
          + (surface.describe() if surface is not None else "smooth"), file=stream)
    from humps_sim.core.iso2631_limits import comfort_reaction

    print(f"{'speed':>7} {'RMS az':>8} {'RMS ax':>8} {'peak az':>8} {'RMS az':>8} "
          f"{'min tyre':>9} {'lift':>5} {'ISO a_wz':>9}  ISO 2631-1 comfort", file=stream)
    print(f"{'km/h':>7} {'head':>8} {'head':>8} {'head':>8} {'body':>8} {'force N':>9} "
          f"{'off':>5} {'Wk head':>9}  (Annex C, of a_wz)   (accelerations in m/s^2)",
          file=stream)
    for run in result.runs:
        m = run.metrics
        if run.success:
            awz = m.iso.head_vertical_wk_rms_mps2
            print(f"{mps_to_kmh(m.speed_mps):7.1f} {m.head_vertical_rms_mps2:8.4f} "
                  f"{m.head_horizontal_rms_mps2:8.5f} {m.head_vertical_peak_mps2:8.3f} "
                  f"{m.body_vertical_rms_mps2:8.4f} {m.min_tyre_force_n:9.0f} "
                  f"{'yes' if m.lift_off else 'no':>5} {awz:9.4f}  {comfort_reaction(awz)}",
                  file=stream)
        else:
            print(f"{mps_to_kmh(run.speed_mps):7.1f}  FAILED: {run.message}", file=stream)
    if result.objective is not None:
        print(f"objective (Eq. 45, 0.5 mean RMS az + 0.5 mean RMS ax): "
              f"{result.objective:.5f} m/s^2", file=stream)
    if any(r.lift_off for r in result.runs):
        if options.unilateral_tyre:
            print("note: a wheel left the road (lift-off; the unilateral tyre's force is then "
                  "0)", file=stream)
        else:
            print("note: a tyre force went through zero (lift-off); with the bilateral tyre the "
                  "wheel was pulled onto the road. Try --unilateral-tyre.", file=stream)


def write_series_csv(path: Path, run) -> None:
    exc = run.excitation.inputs[:, ::2]
    vm, dr = run.vehicle, run.driver
    columns = {
        "time_s": run.time_s,
        "front_road_z_m": exc[0], "front_road_zdot_mps": exc[1],
        "rear_road_z_m": exc[2], "rear_road_zdot_mps": exc[3],
        "body_heave_m": vm.body_heave_m, "body_pitch_rad": vm.body_pitch_rad,
        "body_heave_acceleration_mps2": vm.body_heave_acceleration_mps2,
        "body_pitch_acceleration_radps2": vm.body_pitch_acceleration_radps2,
        "front_tyre_force_n": vm.front_tyre_force_n, "rear_tyre_force_n": vm.rear_tyre_force_n,
        "body_vertical_acceleration_at_seat_mps2": dr.body_vertical_acceleration_mps2,
        "seat_vertical_acceleration_mps2": dr.seat_vertical_acceleration_mps2,
        "head_vertical_acceleration_mps2": dr.head_vertical_acceleration_mps2,
        "head_horizontal_acceleration_mps2": dr.head_horizontal_acceleration_mps2,
        "head_absolute_horizontal_acceleration_mps2": dr.head_absolute_horizontal_acceleration_mps2,
    }
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row in zip(*columns.values()):
            writer.writerow([f"{x:.10g}" for x in row])


def cmd_simulate(args) -> int:
    from humps_sim.core.runner import simulate

    design = design_from_args(args)
    vehicle, driver, options, name = models_from_args(args, with_vehicle_name=True)
    surface = road_from_args(args)
    result = simulate(design, [kmh_to_mps(args.speed_kmh)], vehicle, driver, options,
                      keep_series=args.out is not None, surface=surface)
    if args.out is not None and result.runs[0].success:
        write_series_csv(Path(args.out), result.runs[0])
    if args.json:
        print(json.dumps(result_to_json(result, vehicle, options, name, surface), indent=2))
    else:
        print_table(result, options, vehicle_name=name, surface=surface)
        if args.out is not None:
            print(f"time series written to {args.out}")
    return EXIT_OK if result.success else EXIT_FAILED


def cmd_evaluate(args) -> int:
    from humps_sim.core.runner import simulate_batch

    design = design_from_args(args)
    vehicle, driver, options, name = models_from_args(args, with_vehicle_name=True)
    surface = road_from_args(args)
    speeds = [kmh_to_mps(v) for v in (args.speeds_kmh or PAPER_SPEEDS_KMH)]
    result = simulate_batch([design], speeds, vehicle, driver, options, surface=surface)[0]
    if args.json:
        print(json.dumps(result_to_json(result, vehicle, options, name, surface), indent=2))
    else:
        print_table(result, options, vehicle_name=name, surface=surface)
    return EXIT_OK if result.success else EXIT_FAILED


def add_simulate_command(sub) -> None:
    p = sub.add_parser("simulate", help="one design at one speed, in-process",
                       description="Simulate one hump design at one speed with the core "
                                   "(no ROS): metrics on the terminal, time series to CSV.")
    add_design_arguments(p)
    p.add_argument("--speed-kmh", type=speed_kmh, required=True, metavar="V",
                   help="vehicle speed [km/h]")
    add_run_arguments(p)
    p.add_argument("--out", type=output_path, metavar="FILE.csv",
                   help="write the run's time series (SI units; its folder must exist)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.set_defaults(func=cmd_simulate)


def add_evaluate_command(sub) -> None:
    p = sub.add_parser("evaluate", help="one design over many speeds, in-process",
                       description="Evaluate one hump design over many speeds with the core "
                                   "(no ROS) and print the paper's objective (Eq. 45).")
    add_design_arguments(p)
    p.add_argument("--speeds-kmh", type=parse_speed_list, default=None, metavar="LIST",
                   help="speeds [km/h], '10,15,20' or '10:60:5' (default 10:60:5, the paper's)")
    add_run_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.set_defaults(func=cmd_evaluate)


def add_presets_command(sub) -> None:
    p = sub.add_parser("presets", help="list the real hump designs usable with --preset",
                       description="Hump designs from UK and US guidance, with their geometry "
                                   "and source, as the model's shapes approximate them.")
    p.add_argument("--json", action="store_true", help="print them as JSON")
    p.set_defaults(func=cmd_presets)
