"""The ``humps`` command: the core from a shell, and clients of the nodes.

Each subcommand registers itself in ``SUBCOMMANDS`` with a function that
adds its arguments and a function that runs it; later features (pipeline
requests, optimisation, MCAP tools) add their own modules to the list.
Errors in the input print one line naming the field and exit with status 2;
a run that fails (diverged integration, no pipeline) exits with status 1.
"""

from __future__ import annotations

import argparse
import csv
import functools
import importlib
import json
import math
import os
import sys
from pathlib import Path

from humps_sim.core.params import (PAPER_SPEEDS_KMH, SHAPES, HumpDesign, ParameterError,
                                   RunOptions, load_config_dir)

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2

# (module, function adding the subparser).  Modules are imported lazily so
# that `humps simulate` never pays for rclpy.
SUBCOMMANDS = [
    ("humps_sim.cli", "add_simulate_commands"),
]
OPTIONAL_SUBCOMMANDS = [
    "humps_sim.cli_ros",
    "humps_sim.cli_mcap",
    "humps_sim.cli_imu",
    "humps_sim.cli_report",
    "humps_optimiser.cli",
    "humps_optimiser.study",
]


class CommandError(Exception):
    """A failure to report as one line (not a traceback)."""

    def __init__(self, message: str, code: int = EXIT_FAILED):
        super().__init__(message)
        self.code = code


def one_line_errors(known_errors, subject: str):
    """Decorator for a command: whatever goes wrong is one line, never a traceback.

    ``known_errors()`` returns {exception type: exit code} (a function, so the
    command's modules are imported only when it runs); OS errors exit 1 with
    the file's name; a closed stdout (``humps info LOG | head``) ends quietly,
    as cat does; anything else is reported as a bug, naming ``subject`` (what
    to send with the report).
    """
    def wrap(function):
        @functools.wraps(function)
        def run(args):
            try:
                return function(args)
            except (KeyboardInterrupt, CommandError, ParameterError):
                raise
            except BrokenPipeError:
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
                return EXIT_FAILED
            except Exception as exc:  # noqa: BLE001 - the promise is one line, whatever happens
                for kind, code in known_errors().items():
                    if isinstance(exc, kind):
                        raise CommandError(str(exc), code) from None
                if isinstance(exc, OSError):
                    raise CommandError(
                        f"{exc.filename or ''}: {exc.strerror or exc}".lstrip(": "),
                        EXIT_FAILED) from None
                raise CommandError(f"unexpected {type(exc).__name__}: {exc} (a bug; please "
                                   f"report it with {subject})", EXIT_FAILED) from None
        return run
    return wrap


def default_config_dir() -> Path | None:
    """``ros_ws/config`` of the checkout this package was built from, if any."""
    here = Path(__file__).resolve()
    for parent in here.parents:
        candidate = parent / "ros_ws" / "config"
        if (candidate / "vehicle.yaml").is_file():
            return candidate
    return None


def parse_speed_list(text: str) -> list[float]:
    """'10,15,20' or '10:60:5' (start:stop:step, inclusive) in km/h."""
    text = text.strip()
    try:
        if ":" in text:
            start, stop, step = (float(x) for x in text.split(":"))
            if step <= 0:
                raise ValueError
            count = int(math.floor((stop - start) / step + 1e-9)) + 1
            return [start + i * step for i in range(count)]
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"speeds must be 'V1,V2,...' or 'START:STOP:STEP' in km/h, got {text!r}") from None


def add_design_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--preset", metavar="NAME", default=None,
                        help="a real design (see `humps presets`); --shape, --length, --height "
                             "and --ramp-ratio then override its values")
    parser.add_argument("--shape", choices=SHAPES, default=None,
                        help="hump profile (required without --preset)")
    parser.add_argument("--length", type=float, default=None, metavar="M",
                        help="hump length along the road [m] (paper: 3 to 4.5; required "
                             "without --preset)")
    parser.add_argument("--height", type=float, default=None, metavar="M",
                        help="hump height [m] (default 0.1, the paper's)")
    parser.add_argument("--ramp-ratio", type=float, default=None, metavar="A",
                        help="trapezoid only: ramp length / hump length, in (0, 0.5) "
                             "(default 0.2, the paper's)")


def add_run_arguments(parser: argparse.ArgumentParser, pipeline_defaults: bool = False) -> None:
    """The run options; with ``pipeline_defaults`` a run sent to the nodes.

    The pipeline's nodes hold the configuration and the model options of
    their own (their parameter files), so a request has no --config and no
    --head-gravity, and an option left out takes the nodes' value.
    """
    def default(local: str, pipeline: str) -> str:
        return f"(default: the pipeline's {pipeline})" if pipeline_defaults else local

    if not pipeline_defaults:
        parser.add_argument("--config", metavar="DIR", default=None,
                            help="directory with vehicle.yaml, driver.yaml and run.yaml "
                                 "(default: ros_ws/config of this checkout, else the paper's "
                                 "values)")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="simulated time [s] "
                             + default("(default 8, the paper's)", "run.duration_s"))
    parser.add_argument("--sample-rate", type=float, default=None, metavar="HZ",
                        help="output sample rate [Hz] "
                             + default("(default 2000: the paper's 0.5 ms)", "run.sample_rate_hz"))
    parser.add_argument("--window-start", type=float, default=None, metavar="S",
                        help="start of the metrics window [s] (default 0)")
    parser.add_argument("--window-end", type=float, default=None, metavar="S",
                        help="end of the metrics window [s] (default: end of the run)")
    parser.add_argument("--unilateral-tyre", action="store_true", default=None,
                        help="tyres cannot pull on the road (default: bilateral, as the paper)")
    parser.add_argument("--seat-dof", action="store_true", default=None,
                        help="add the seat mass between body and driver (assumed k_s, c_s)")
    if not pipeline_defaults:
        parser.add_argument("--head-gravity", action="store_true", default=None,
                            help="add the head's pendulum term m5 g lh (Eq. 41)")


def design_from_args(args) -> HumpDesign:
    """The design of --preset and/or --shape/--length/--height/--ramp-ratio."""
    if args.preset is not None:
        from humps_sim.core.presets import preset

        base = preset(args.preset).design
    else:
        if args.shape is None:
            raise ParameterError("shape", None, "one of " + ", ".join(SHAPES)
                                 + " (give --shape or --preset)")
        if args.length is None:
            raise ParameterError("length_m", None, "in (0, 100] (give --length or --preset)")
        base = HumpDesign(args.shape, args.length)
    return HumpDesign(args.shape or base.shape,
                      base.length_m if args.length is None else args.length,
                      base.height_m if args.height is None else args.height,
                      base.ramp_ratio if args.ramp_ratio is None else args.ramp_ratio)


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


def models_from_args(args):
    """Vehicle, driver and run options from --config and the run flags."""
    from humps_sim.core.params import DriverParams, VehicleParams, replace

    config = args.config or default_config_dir()
    if config is not None:
        vehicle, driver, options = load_config_dir(config)
    else:
        vehicle, driver, options = VehicleParams(), DriverParams(), RunOptions()
    changes = {}
    for flag, name in (("duration", "duration_s"), ("sample_rate", "sample_rate_hz"),
                       ("window_start", "window_start_s"), ("window_end", "window_end_s"),
                       ("unilateral_tyre", "unilateral_tyre"), ("seat_dof", "seat_dof"),
                       ("head_gravity", "head_gravity")):
        value = getattr(args, flag, None)
        if value is not None:
            changes[name] = value
    if changes:
        options = replace(options, **changes)
    return vehicle, driver, options


PER_SPEED_KEYS = ("speed_kmh", "rms_az_head", "rms_ax_head", "peak_az_head", "peak_ax_head",
                  "rms_ax_head_absolute", "rms_az_seat", "rms_az_body", "min_tyre_force_n",
                  "lift_off",
                  # ISO 2631-1 beside the paper's plain RMS (chain.iso_metrics, doc/iso2631.md)
                  "iso_awz_wk_head", "iso_awx_wd_head", "iso_av_head", "iso_vdv_z_head",
                  "iso_crest_factor_z_head", "iso_mtvv_z_head", "iso_comfort_reaction_head",
                  "iso_awz_wk_seat", "iso_vdv_z_seat", "iso_crest_factor_z_seat",
                  "iso_mtvv_z_seat", "iso_comfort_reaction_seat", "iso_band_high_hz")


def result_to_json(result, vehicle, options) -> dict:
    """The JSON object of ``humps simulate/evaluate --json``."""
    from humps_sim.core.params import as_dict

    per_speed = []
    for run in result.runs:
        row = {key: run.metrics.get(key) for key in PER_SPEED_KEYS}
        row["speed_mps"] = run.speed_mps
        row["success"] = run.success
        if not run.success:
            row["message"] = run.message
        per_speed.append(row)
    start, end = options.window()
    return {
        "design": as_dict(result.design),
        "per_speed": per_speed,
        "objective": result.objective,
        "mean_rms_az_head": _mean([r["rms_az_head"] for r in per_speed]),
        "mean_rms_ax_head": _mean([r["rms_ax_head"] for r in per_speed]),
        "window": {"start_s": start, "end_s": end, "samples": options.samples},
        "options": as_dict(options),
        "units": {"acceleration": "m/s^2", "force": "N", "speed_kmh": "km/h", "speed_mps": "m/s"},
        "success": result.success,
        "message": result.message,
    }


def _mean(values):
    values = [v for v in values if v is not None]
    return sum(values) / len(values) if values else None


def print_table(result, options, stream=sys.stdout) -> None:
    start, end = options.window()
    print(f"design: {result.design.describe()}   window: {start:g}-{end:g} s "
          f"({options.samples} samples at {options.sample_rate_hz:g} Hz)", file=stream)
    print(f"{'speed':>7} {'RMS az':>8} {'RMS ax':>8} {'peak az':>8} {'RMS az':>8} "
          f"{'min tyre':>9} {'lift':>5}", file=stream)
    print(f"{'km/h':>7} {'head':>8} {'head':>8} {'head':>8} {'body':>8} {'force N':>9} "
          f"{'off':>5}   (accelerations in m/s^2)", file=stream)
    for run in result.runs:
        m = run.metrics
        if run.success:
            print(f"{m['speed_kmh']:7.1f} {m['rms_az_head']:8.4f} {m['rms_ax_head']:8.5f} "
                  f"{m['peak_az_head']:8.3f} {m['rms_az_body']:8.4f} {m['min_tyre_force_n']:9.0f} "
                  f"{'yes' if m['lift_off'] else 'no':>5}", file=stream)
        else:
            print(f"{m['speed_kmh']:7.1f}  FAILED: {run.message}", file=stream)
    if result.objective is not None:
        print(f"objective (Eq. 45, 0.5 mean RMS az + 0.5 mean RMS ax): "
              f"{result.objective:.5f} m/s^2", file=stream)
    if any(r.metrics.get("lift_off") for r in result.runs):
        print("note: a tyre force went through zero (lift-off); with the default bilateral "
              "tyre the wheel was pulled onto the road. Try --unilateral-tyre.", file=stream)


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
        "body_vertical_acceleration_at_seat_mps2": dr.body_vertical,
        "seat_vertical_acceleration_mps2": dr.seat_vertical,
        "head_vertical_acceleration_mps2": dr.head_vertical,
        "head_horizontal_acceleration_mps2": dr.head_horizontal,
        "head_absolute_horizontal_acceleration_mps2": dr.head_absolute_horizontal,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row in zip(*columns.values()):
            writer.writerow([f"{x:.10g}" for x in row])


def cmd_simulate(args) -> int:
    from humps_sim.core.chain import simulate

    design = design_from_args(args)
    vehicle, driver, options = models_from_args(args)
    result = simulate(design, [args.speed_kmh / 3.6], vehicle, driver, options,
                      keep_series=args.out is not None)
    if args.out is not None and result.runs[0].success:
        write_series_csv(Path(args.out), result.runs[0])
    if args.json:
        print(json.dumps(result_to_json(result, vehicle, options), indent=2))
    else:
        print_table(result, options)
        if args.out is not None:
            print(f"time series written to {args.out}")
    return EXIT_OK if result.success else EXIT_FAILED


def cmd_evaluate(args) -> int:
    from humps_sim.core.chain import simulate_batch

    design = design_from_args(args)
    vehicle, driver, options = models_from_args(args)
    speeds = [v / 3.6 for v in (args.speeds_kmh or PAPER_SPEEDS_KMH)]
    result = simulate_batch([design], speeds, vehicle, driver, options)[0]
    if args.json:
        print(json.dumps(result_to_json(result, vehicle, options), indent=2))
    else:
        print_table(result, options)
    return EXIT_OK if result.success else EXIT_FAILED


def add_simulate_commands(sub) -> None:
    p = sub.add_parser("simulate", help="one design at one speed, in-process",
                       description="Simulate one hump design at one speed with the core "
                                   "(no ROS): metrics on the terminal, time series to CSV.")
    add_design_arguments(p)
    p.add_argument("--speed-kmh", type=float, required=True, metavar="V",
                   help="vehicle speed [km/h]")
    add_run_arguments(p)
    p.add_argument("--out", metavar="FILE.csv", help="write the run's time series (SI units)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("evaluate", help="one design over many speeds, in-process",
                       description="Evaluate one hump design over many speeds with the core "
                                   "(no ROS) and print the paper's objective (Eq. 45).")
    add_design_arguments(p)
    p.add_argument("--speeds-kmh", type=parse_speed_list, default=None, metavar="LIST",
                   help="speeds [km/h], '10,15,20' or '10:60:5' (default 10:60:5, the paper's)")
    add_run_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("presets", help="list the real hump designs usable with --preset",
                       description="Hump designs from UK and US guidance, with their geometry "
                                   "and source, as the model's shapes approximate them.")
    p.add_argument("--json", action="store_true", help="print them as JSON")
    p.set_defaults(func=cmd_presets)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="humps",
        description="Speed-hump driver comfort: simulate designs, talk to the ROS 2 pipeline, "
                    "optimise hump geometry. SI units unless an option says otherwise.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for module_name, function_name in SUBCOMMANDS:
        getattr(importlib.import_module(module_name), function_name)(sub)
    for module_name in OPTIONAL_SUBCOMMANDS:
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            if exc.name and module_name.startswith(exc.name):
                continue  # that part of the product is not installed
            raise
        module.add_commands(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ParameterError as exc:
        print(f"humps {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except CommandError as exc:
        print(f"humps {args.command}: error: {exc}", file=sys.stderr)
        return exc.code
    except KeyboardInterrupt:
        print(f"humps {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
