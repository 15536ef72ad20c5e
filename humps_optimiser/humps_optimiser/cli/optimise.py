"""``humps optimise`` and ``humps evaluate-remote``: clients of the optimiser node."""

from __future__ import annotations

import json
import sys

from humps_optimiser.core.search import (
    ALGORITHMS,
    COUNT_LIMITS,
    DEFAULT_ALGORITHM,
    DEFAULT_GENERATIONS,
    DEFAULT_HEIGHT_M,
    DEFAULT_LENGTH_BOUNDS_M,
    DEFAULT_POPULATION,
    DEFAULT_RAMP_RATIO,
    DEFAULT_SWEEP_POINTS,
)
from humps_optimiser.ros.clients import (
    OptimisationInterrupted,
    cluster_setting,
    print_fleet,
    result_to_dict,
    run_optimise,
    set_cluster,
)
from humps_sim.cli.common import (
    EXIT_FAILED,
    EXIT_OK,
    CommandError,
    add_design_arguments,
    add_namespace_argument,
    add_road_arguments,
    add_vehicle_arguments,
    design_from_args,
    int_in,
    parse_speed_list,
    positive_number,
    road_from_args,
    vehicle_name_from_args,
)
from humps_sim.core.params import SHAPES, kmh_to_mps, tyre_name, vehicle_unilateral_tyre
from humps_sim.ros.session import EXIT_NO_SERVER, RosSession


def goal_from_args(args):
    from humps_msgs.action import OptimiseHump
    from humps_sim.ros import conversions

    goal = OptimiseHump.Goal()
    shape, height, ramp, baseline = args.shape, args.height, args.ramp_ratio, args.baseline_length
    if args.preset is not None:
        from humps_sim.core.presets import preset

        design = preset(args.preset).design
        shape = shape or design.shape
        height = design.height_m if height is None else height
        ramp = design.ramp_ratio if ramp is None else ramp
        baseline = design.length_m if baseline is None else baseline
    if shape is None:
        raise CommandError("give --shape or --preset", 2)
    args.shape = shape
    goal.shape = conversions.SHAPE_CONSTANTS[shape]
    goal.length_min_m, goal.length_max_m = args.length_min, args.length_max
    goal.height_m = DEFAULT_HEIGHT_M if height is None else height
    goal.ramp_ratio = DEFAULT_RAMP_RATIO if ramp is None else ramp
    if args.height_range:
        goal.optimise_height = True
        goal.height_min_m, goal.height_max_m = args.height_range
    if args.ramp_ratio_range:
        goal.optimise_ramp_ratio = True
        goal.ramp_ratio_min, goal.ramp_ratio_max = args.ramp_ratio_range
    goal.speeds_mps = [kmh_to_mps(v) for v in (args.speeds_kmh or [])]
    goal.algorithm = args.algorithm
    goal.population = args.population
    goal.generations = args.generations
    goal.sweep_points = args.sweep_points
    goal.seed = args.seed
    goal.objective = args.objective
    goal.metric = args.metric
    goal.speed_limit_mps = kmh_to_mps(args.speed_limit_kmh)
    goal.tolerance_band_mps = kmh_to_mps(args.band_kmh) if args.band_kmh > 0 else -1.0
    goal.comfort_threshold = args.comfort_threshold or 0.0
    goal.discomfort_threshold = args.discomfort_threshold or 0.0
    goal.comfort_weight = args.comfort_weight
    goal.discomfort_weight = args.discomfort_weight
    goal.baseline_length_m = 3.5 if baseline is None else baseline
    goal.vehicle_name = vehicle_name_from_args(args)
    surface = road_from_args(args)
    if surface is not None:
        goal.road_class, goal.road_seed = surface.road_class, surface.seed
    if args.fleet:
        from humps_optimiser.core.objectives import parse_fleet

        members = parse_fleet(args.fleet)
        if args.objective == "paper":
            raise CommandError("--fleet needs --objective limit or goal", 2)
        goal.fleet_vehicles = [m.vehicle for m in members]
        goal.fleet_roles = [m.role for m in members]
        goal.fleet_comfort_thresholds = [m.comfort_threshold for m in members]
    return goal


def print_progress(feedback, stream=None):
    stream = sys.stderr if stream is None else stream  # now, not at import
    print(f"  generation {feedback.generation}/{feedback.generations_total}: "
          f"{feedback.evaluations} designs, best length {feedback.best_length_m:.4f} m, "
          f"objective {feedback.best_objective_mps2:.5f} m/s^2"
          + (f", {feedback.runs_in_flight} runs in flight" if feedback.runs_in_flight else "")
          + (f", {feedback.retries} runs retried" if feedback.retries else ""),
          file=stream, flush=True)


def cmd_optimise(args) -> int:
    goal = goal_from_args(args)
    cluster = None if args.cluster is None else cluster_setting(args.cluster)
    session = RosSession("humps_optimise", args.namespace)
    try:
        if cluster is not None:
            set_cluster(session, cluster, args.wait)
        via = (f" on the Dask cluster {args.cluster}" if args.cluster not in (None, "pipeline", "")
               else "")
        print(f"optimising {args.shape} ({args.algorithm}) through {args.namespace}{via} ...",
              file=sys.stderr, flush=True)
        interrupted = None
        try:
            result = run_optimise(session, goal, args.wait, print_progress, args.timeout)
        except OptimisationInterrupted as stop:
            result, interrupted = stop.result, stop.exit_code
    finally:
        session.close()
    data = result_to_dict(result, args.shape)
    if args.json:
        print(json.dumps(data, indent=2))
    elif data["best_objective"] is not None:
        print(f"{args.shape}: best length {data['best_length_m']:.4f} m "
              f"(height {data['best_height_m']:g} m), objective {data['best_objective']:.5f} "
              f"m/s^2; baseline {data['baseline_length_m']:g} m: "
              f"{data['baseline_objective']:.5f} m/s^2; {data['evaluations']} designs, "
              f"{data['runs']} runs, {data['retries']} retries")
        print(f"objective: {data['objective_note']}")
        print(f"vehicle (pipeline): {data['vehicle_name']}, {data['tyre']} tyre; road: "
              + (f"ISO 8608 class {data['road_class']}" if data["road_class"] else "smooth"))
        if not data["feasible"]:
            print(f"INFEASIBLE: no design met the constraint; the closest misses it by "
                  f"{data['constraint_violation']:.4g}")
        if args.objective != "paper":
            print(("every goal met" if data["goals_met"]
                   else "GOALS NOT MET: the best design misses at least one goal (it is the "
                        "closest found, not a solution)")
                  + f"; binding: {data['binding_constraint']}")
        print_fleet(data)
        print("optimum on a bound: " + data["bound_note"] if data["on_bound"]
              else "optimum inside the search range")
    if interrupted is not None:
        what = "terminated (SIGTERM)" if interrupted == 143 else "interrupted"
        print(f"humps optimise: {what}: the goal was cancelled"
              + ("; the best design so far is above" if data["best_objective"] is not None
                 else " before any design was evaluated"), file=sys.stderr)
        return interrupted
    if not result.success:
        print(f"humps optimise: {result.error_msg}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def cmd_evaluate_remote(args) -> int:
    from humps_msgs.srv import EvaluateDesign
    from humps_sim.ros import conversions
    from humps_sim.ros.reliable_calls import call_service

    design = design_from_args(args)
    session = RosSession("humps_evaluate_remote", args.namespace)
    try:
        client = session.node.create_client(EvaluateDesign, "evaluate_design")
        if not session.spin_until(client.service_is_ready, args.wait):
            raise CommandError("no optimiser answered on "
                               f"{session.node.resolve_service_name('evaluate_design')} within "
                               f"{args.wait:g} s"
                               + session.elsewhere("evaluate_design", service=True),
                               EXIT_NO_SERVER)
        surface = road_from_args(args)
        request = EvaluateDesign.Request(design=conversions.design_to_msg(design),
                                         speeds_mps=[kmh_to_mps(v)
                                                     for v in (args.speeds_kmh or [])],
                                         timeout_s=args.timeout,
                                         vehicle_name=vehicle_name_from_args(args),
                                         road_class=surface.road_class if surface else "",
                                         road_seed=surface.seed if surface else 0)
        # A lost reply is asked for again (reliable_calls); an evaluation is
        # idempotent, and 30 s is far beyond a normal answer.
        response = call_service(client, request, session.spin_until, args.timeout + 60,
                                resend_after_s=30.0)
        if response is None:
            raise CommandError("the optimiser did not answer in time")
    finally:
        session.close()
    rows = [conversions.speed_row_from_msg(r).to_json() for r in response.per_speed]
    data = {"design": {"shape": design.shape, "length_m": design.length_m,
                       "height_m": design.height_m, "ramp_ratio": design.ramp_ratio},
            "success": response.success, "error_code": response.error_code,
            "error_msg": response.error_msg, "per_speed": rows,
            "objective": response.objective_mps2 if response.success else None,
            "mean_rms_az_head": response.mean_rms_az_mps2 if response.success else None,
            "mean_rms_ax_head": response.mean_rms_ax_mps2 if response.success else None,
            # The optimiser runs each vehicle with its own tyre (params.vehicle_unilateral_tyre).
            "tyre": {name: tyre_name(vehicle_unilateral_tyre(name))
                     for name in sorted({r["vehicle_name"] for r in rows})}}
    if args.json:
        print(json.dumps(data, indent=2))
    elif response.success:
        names = {r.get("vehicle_name") for r in rows}
        print(f"{design.describe()} via the pipeline (vehicle "
              + ", ".join(f"{n}, {tyre_name(vehicle_unilateral_tyre(n))} tyre"
                          for n in sorted(names)) + "):")
        for r in rows:
            print(f"  {r['speed_kmh']:5.1f} km/h  RMS az {r['rms_az_head']:.4f}  RMS ax "
                  f"{r['rms_ax_head']:.5f} m/s^2  lift-off {'yes' if r['lift_off'] else 'no'}")
        print(f"objective (Eq. 45): {response.objective_mps2:.5f} m/s^2")
    if not response.success:
        print(f"humps evaluate-remote: {response.error_msg}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _pair(text):
    try:
        low, high = (float(x) for x in text.split(","))
    except ValueError:
        import argparse
        raise argparse.ArgumentTypeError(f"expected MIN,MAX, got {text!r}") from None
    return low, high


def add_optimise_command(sub) -> None:
    p = sub.add_parser("optimise", help="optimise a hump's geometry through the pipeline",
                       description="Ask the optimiser node (started by ros_ws/launch.sh) to "
                                   "search the hump geometry; progress per generation on "
                                   "stderr, the result on stdout. Ctrl-C cancels the goal.")
    p.add_argument("--shape", choices=SHAPES, default=None,
                   help="hump profile (required without --preset)")
    p.add_argument("--preset", metavar="NAME", default=None,
                   help="start from a real design (`humps presets`): its shape, height and ramp "
                        "ratio, and its length as the baseline")
    p.add_argument("--objective", choices=("paper", "limit", "goal"), default="paper",
                   help="paper: Eq. 45 (default); limit: least discomfort up to the speed limit, "
                        "constrained to be uncomfortable from limit + band; goal: goal "
                        "attainment below/above the limit")
    p.add_argument("--metric", choices=("iso_awz", "head_rms", "vdv", "peak"), default="iso_awz",
                   help="limit/goal: the discomfort measure (default iso_awz: ISO 2631-1 "
                        "Wk-weighted head RMS [m/s^2]; vdv in m/s^1.75)")
    p.add_argument("--speed-limit-kmh", type=float, default=30.0, metavar="V",
                   help="limit/goal: the speed limit [km/h] (default 30)")
    p.add_argument("--band-kmh", type=float, default=10.0, metavar="V",
                   help="limit/goal: discomfort required from limit + band [km/h] (default 10)")
    p.add_argument("--comfort-threshold", type=float, default=None, metavar="X",
                   help="limit/goal: comfortable at most X, in the metric's unit "
                        "(default: the metric's, see the docs)")
    p.add_argument("--discomfort-threshold", type=float, default=None, metavar="X",
                   help="limit/goal: uncomfortable at least X (default: the metric's)")
    p.add_argument("--comfort-weight", type=float, default=1.0, metavar="W",
                   help="goal: weight of the comfort shortfall (default 1)")
    p.add_argument("--discomfort-weight", type=float, default=1.0, metavar="W",
                   help="goal: weight of the discomfort shortfall (default 1)")
    p.add_argument("--algorithm", choices=ALGORITHMS, default=DEFAULT_ALGORITHM,
                   help="ga: pymoo genetic algorithm (default); de: scipy differential "
                        "evolution; sweep: grid; nsga2: two objectives (mean RMS az, ax)")
    # Checked here, before a goal is sent: the action's 0 means "the server's default",
    # so a 0 given here would otherwise be silently replaced.
    p.add_argument("--population", type=int_in(*COUNT_LIMITS["population"]),
                   default=DEFAULT_POPULATION,
                   metavar="N", help=f"population size, 4 to 10000 (default {DEFAULT_POPULATION})")
    p.add_argument("--generations", type=int_in(*COUNT_LIMITS["generations"]),
                   default=DEFAULT_GENERATIONS,
                   metavar="N", help=f"generations, 1 to 10000 (default {DEFAULT_GENERATIONS})")
    p.add_argument("--sweep-points", type=int_in(*COUNT_LIMITS["sweep_points"]),
                   default=DEFAULT_SWEEP_POINTS,
                   metavar="N", help="grid points per variable for --algorithm sweep, 2 to 10000 "
                                     f"(default {DEFAULT_SWEEP_POINTS})")
    p.add_argument("--seed", type=int, default=1, metavar="N", help="random seed (default 1)")
    p.add_argument("--length-min", type=float, default=DEFAULT_LENGTH_BOUNDS_M[0], metavar="M",
                   help=f"lower bound of the length [m] (default {DEFAULT_LENGTH_BOUNDS_M[0]:g})")
    p.add_argument("--length-max", type=float, default=DEFAULT_LENGTH_BOUNDS_M[1], metavar="M",
                   help=f"upper bound of the length [m] (default {DEFAULT_LENGTH_BOUNDS_M[1]:g})")
    p.add_argument("--height", type=float, default=None, metavar="M",
                   help="hump height [m], fixed unless --height-range "
                        f"(default {DEFAULT_HEIGHT_M:g})")
    p.add_argument("--height-range", type=_pair, default=None, metavar="MIN,MAX",
                   help="also search the height within MIN,MAX [m]")
    p.add_argument("--ramp-ratio", type=float, default=None, metavar="A",
                   help="trapezoid ramp ratio, fixed unless --ramp-ratio-range "
                        f"(default {DEFAULT_RAMP_RATIO:g})")
    p.add_argument("--ramp-ratio-range", type=_pair, default=None, metavar="MIN,MAX",
                   help="trapezoid only: also search the ramp ratio within MIN,MAX")
    p.add_argument("--baseline-length", type=float, default=None, metavar="M",
                   help="length of the baseline design compared against [m] (default 3.5, or "
                        "the preset's)")
    p.add_argument("--speeds-kmh", type=parse_speed_list, default=None, metavar="LIST",
                   help="speeds [km/h], '10,20' or '10:60:5' (default 10:60:5)")
    p.add_argument("--fleet", metavar="NAME[:ROLE[:X]],...", default=None,
                   help="limit/goal over a fleet, e.g. bmw_e90:car,city_bus:bus,"
                        "uaz_ambulance:emergency: cars/vans comfortable at or below the limit "
                        "and uncomfortable from limit + band, buses and emergency vehicles "
                        "comfortable at or below the limit at their own threshold X (default: "
                        "the role's). The pipeline's vehicle runs in the pipeline, the others "
                        "in the optimiser's process (humps_optimiser/doc/objectives.md)")
    add_vehicle_arguments(p, pipeline=True)
    add_road_arguments(p)
    add_namespace_argument(p)
    p.add_argument("--cluster", default=None, metavar="ADDR",
                   help="run on a Dask cluster: a scheduler address tcp://HOST:8786 (or "
                        "tls://), or 'local' (a LocalCluster the optimiser starts); 'pipeline' "
                        "goes back to the pipeline. Sets the optimiser node's `cluster` "
                        "parameter, which stays set for later goals (default: leave it)")
    p.add_argument("--wait", type=positive_number, default=30.0, metavar="S",
                   help="wait this long for the optimiser to appear [s] (default 30)")
    p.add_argument("--timeout", type=positive_number, default=None, metavar="S",
                   help="cancel if no result within this time [s] (default: none)")
    p.add_argument("--json", action="store_true",
                   help="print the result as JSON (best_length_m, best_objective, "
                        "baseline_objective, on_bound, evaluations, ...)")
    p.set_defaults(func=cmd_optimise)


def add_evaluate_remote_command(sub) -> None:
    p = sub.add_parser("evaluate-remote", help="evaluate one design through the pipeline",
                       description="Call the optimiser node's EvaluateDesign service: one "
                                   "design over many speeds, run by the pipeline.")
    add_design_arguments(p)
    p.add_argument("--speeds-kmh", type=parse_speed_list, default=None, metavar="LIST",
                   help="speeds [km/h], '10,20' or '10:60:5' (default 10:60:5)")
    add_namespace_argument(p)
    p.add_argument("--wait", type=positive_number, default=30.0, metavar="S",
                   help="wait this long for the optimiser to appear [s] (default 30)")
    p.add_argument("--timeout", type=positive_number, default=60.0, metavar="S",
                   help="time the pipeline has for the runs [s] (default 60)")
    add_vehicle_arguments(p, pipeline=True)
    add_road_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_evaluate_remote)
