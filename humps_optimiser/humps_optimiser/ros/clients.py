"""Clients of the optimiser node: the OptimiseHump action and its ``cluster`` parameter.

Used by ``humps optimise`` and by the study; they raise
:class:`humps_sim.ros.session.ClientError` (one line, with the exit code a
command should give); the only thing they print is the notice, on stderr,
that an interrupted optimisation is being cancelled.
"""

from __future__ import annotations

import sys
import time

from humps_sim.core.params import tyre_name, unrounded_kmh, vehicle_unilateral_tyre
from humps_sim.ros.session import EXIT_NO_SERVER, ClientError, RosSession

CANCEL_WAIT_S = 10.0
RESULT_AFTER_CANCEL_WAIT_S = 30.0


class OptimisationInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM ended an optimisation; ``result`` is the cancelled goal's result."""

    def __init__(self, result, exit_code: int):
        super().__init__()
        self.result = result
        self.exit_code = exit_code


def result_to_dict(result, shape: str) -> dict:
    """The JSON object of an OptimiseHump result (``humps optimise --json``, the study)."""
    from humps_sim.core.comfort import paper_objective
    from humps_sim.ros import conversions

    def per_speed(rows):
        return [conversions.speed_row_from_msg(r).to_json() for r in rows]

    def means(rows):
        # The paper's means over the rows (the result carries the rows, not their means).
        if not rows:
            return None, None
        y = paper_objective([r["rms_az_head"] for r in rows], [r["rms_ax_head"] for r in rows])
        return y.mean_head_vertical_rms_mps2, y.mean_head_horizontal_rms_mps2

    best_rows = per_speed(result.best_per_speed)
    base_rows = per_speed(result.baseline_per_speed)
    best_az, best_ax = means(best_rows)
    base_az, base_ax = means(base_rows)
    design = conversions.design_from_msg(result.best_design) if result.best_per_speed else None
    return {
        "shape": shape,
        "success": result.success,
        "feasible": result.feasible,
        "constraint_violation": result.constraint_violation,
        "objective_note": result.objective_note,
        "error_code": result.error_code,
        "error_msg": result.error_msg,
        "best_length_m": result.best_design.length_m if design else None,
        "best_height_m": result.best_design.height_m if design else None,
        "best_ramp_ratio": result.best_design.ramp_ratio if design else None,
        "best_objective": result.best_objective_mps2 if design else None,
        "baseline_length_m": result.baseline_design.length_m if base_rows else None,
        "baseline_objective": result.baseline_objective_mps2 if base_rows else None,
        "best_mean_rms_az": best_az,
        "best_mean_rms_ax": best_ax,
        "baseline_mean_rms_az": base_az,
        "baseline_mean_rms_ax": base_ax,
        "on_bound": result.on_bound,
        "bound_note": result.bound_note,
        "evaluations": result.evaluations,
        "runs": result.runs,
        "retries": result.retries,
        "best_per_speed": best_rows,
        "baseline_per_speed": base_rows,
        "evaluated": [{"length_m": a, "height_m": b, "ramp_ratio": c, "objective": d,
                       "mean_rms_az": e, "mean_rms_ax": f}
                      for a, b, c, d, e, f in zip(
                          result.evaluated_lengths_m, result.evaluated_heights_m,
                          result.evaluated_ramp_ratios, result.evaluated_objectives_mps2,
                          result.evaluated_mean_az_mps2, result.evaluated_mean_ax_mps2)],
        "pareto": [{"length_m": a, "height_m": b, "mean_rms_az": c, "mean_rms_ax": d,
                    "objective1": e, "objective2": f}
                   for a, b, c, d, e, f in zip(result.pareto_lengths_m, result.pareto_heights_m,
                                               result.pareto_az_mps2, result.pareto_ax_mps2,
                                               result.pareto_objective1,
                                               result.pareto_objective2)],
        "goals_met": result.goals_met,
        "binding_constraint": result.binding_constraint,
        "vehicle_name": result.vehicle_name,
        # The optimiser runs each vehicle with its own tyre (params.vehicle_unilateral_tyre).
        "tyre": tyre_name(vehicle_unilateral_tyre(result.vehicle_name)),
        "road_class": result.road_class,
        "fleet": fleet_to_list(result),
        "units": {"length": "m", "acceleration": "m/s^2", "objective": "m/s^2",
                  "speed_kmh": "km/h"},
    }


def fleet_to_list(result) -> list[dict]:
    """Per fleet vehicle of an OptimiseHump result: role, ranges (km/h), binding, per speed."""
    import math

    from humps_sim.ros import conversions

    out = []
    for i, name in enumerate(result.fleet_vehicles):
        ranges = [[unrounded_kmh(lo), unrounded_kmh(hi)] for k, lo, hi in zip(
            result.fleet_comfortable_vehicle, result.fleet_comfortable_from_mps,
            result.fleet_comfortable_to_mps) if k == i]
        frm = result.fleet_uncomfortable_from_mps[i]
        out.append({
            "vehicle": name, "role": result.fleet_roles[i],
            "evaluated_by": result.fleet_evaluated_by[i],
            "comfort_threshold": result.fleet_comfort_thresholds[i],
            "comfortable_kmh": ranges,
            "uncomfortable_from_kmh": None if math.isnan(frm) else unrounded_kmh(frm),
            "goal_met": result.fleet_goal_met[i], "margin": result.fleet_margin[i],
            "binding": result.fleet_binding[i],
            "per_speed": [conversions.speed_row_from_msg(r).to_json()
                          for r in result.fleet_per_speed if r.vehicle_name == name],
        })
    return out


def print_fleet(data: dict, stream=None) -> None:
    """The per-vehicle table of a fleet result (humps optimise, the study)."""
    stream = stream or sys.stdout
    if not data.get("fleet"):
        return
    print(f"{'vehicle':<15} {'role':<10} {'comfort<=':>9} {'uncomf. from':>12} {'met':>4}  "
          "comfortable km/h; binding", file=stream)
    for f in data["fleet"]:
        frm = f["uncomfortable_from_kmh"]
        ranges = ", ".join(f"{a:.1f}-{b:.1f}" for a, b in f["comfortable_kmh"]) or "none"
        print(f"{f['vehicle']:<15} {f['role']:<10} {f['comfort_threshold']:9.3g} "
              f"{(f'{frm:.1f}' if frm is not None else 'never'):>12} "
              f"{'yes' if f['goal_met'] else 'NO':>4}  {ranges}; {f['binding']}", file=stream)


def run_optimise(session: RosSession, goal, wait_s: float, progress=None, timeout_s=None):
    """Send a goal and wait for its result; Ctrl-C cancels the goal."""
    from rclpy.action import ActionClient

    from humps_msgs.action import OptimiseHump
    from humps_sim.ros.reliable_calls import GoalNotAccepted, send_goal

    client = ActionClient(session.node, OptimiseHump, "optimise_hump")
    if not session.spin_until(client.server_is_ready, wait_s):
        topic = session.node.resolve_topic_name('optimise_hump')
        raise ClientError(f"no optimiser answered on {topic} within {wait_s:g} s"
                          + (session.elsewhere("optimise_hump/_action/send_goal", service=True)
                             or " (is ros_ws/launch.sh running with the same ROS_DOMAIN_ID and "
                                "namespace?)"), EXIT_NO_SERVER)
    try:
        handle = send_goal(client, goal, session.spin_until,
                           feedback_callback=(lambda m: progress(m.feedback)) if progress else None,
                           wait_s=max(wait_s, 10.0))
    except GoalNotAccepted as exc:
        raise ClientError(f"optimise_hump: {exc}") from None
    result_future = handle.get_result_async()
    deadline = time.monotonic() + (timeout_s or 1e9)
    gone_since = [None]

    def finished_or_server_gone():
        # A server that vanishes (its process died) never answers: notice it
        # instead of waiting forever.
        if result_future.done():
            return True
        if client.server_is_ready():
            gone_since[0] = None
        elif gone_since[0] is None:
            gone_since[0] = time.monotonic()
        elif time.monotonic() - gone_since[0] > 5.0:
            raise ClientError("the optimiser went away while optimising (its node died?)")
        return time.monotonic() > deadline

    try:
        session.spin_until(finished_or_server_gone, 1e9)
        if not result_future.done():
            handle.cancel_goal_async()
            raise ClientError(f"no result within {timeout_s:g} s; cancelled the goal")
    except KeyboardInterrupt as interrupt:
        # Ctrl-C or SIGTERM: cancel the goal and wait, for a bounded time, for its
        # result (the optimiser reports the best design so far); a second Ctrl-C
        # stops waiting at once.
        print("cancelling the optimisation...", file=sys.stderr, flush=True)
        cancel = handle.cancel_goal_async()
        session.spin_until(cancel.done, CANCEL_WAIT_S)
        session.spin_until(result_future.done, RESULT_AFTER_CANCEL_WAIT_S)
        if not result_future.done():
            raise
        raise OptimisationInterrupted(result_future.result().result,
                                      getattr(interrupt, "exit_code", 130)) from None
    client.destroy()
    return result_future.result().result


def cluster_setting(address: str) -> str:
    """``--cluster``'s value as the optimiser's ``cluster`` parameter, checked.

    "pipeline" (or "") sends the runs back to the pipeline.  Called before
    the command joins DDS, so a mistyped address is one line and exit 2
    without a participant's start-up (or its log lines) in between.
    """
    from humps_optimiser.ros.cluster_evaluator import check_address
    from humps_sim.core.params import ParameterError

    value = "" if address in ("pipeline", "") else address
    try:
        return check_address(value)
    except ParameterError as exc:
        raise ClientError(f"--cluster {address!r} is invalid: allowed {exc.allowed}", 2) \
            from None


def set_cluster(session: RosSession, value: str, wait_s: float) -> None:
    """Point the optimiser node's ``cluster`` parameter at ``value`` (parameter service).

    ``value`` comes from ``cluster_setting``.  The setting stays on the node
    for later goals, as any ROS parameter does.
    """
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    from humps_sim.ros.reliable_calls import call_service

    client = session.node.create_client(SetParameters, "optimiser/set_parameters")
    name = session.node.resolve_service_name("optimiser/set_parameters")
    if not session.spin_until(client.service_is_ready, wait_s):
        raise ClientError(f"no optimiser answered on {name} within {wait_s:g} s"
                          + (session.elsewhere("optimiser/set_parameters", service=True)
                             or " (is ros_ws/launch.sh running with the same ROS_DOMAIN_ID "
                                "and namespace?)"), EXIT_NO_SERVER)
    request = SetParameters.Request(parameters=[Parameter(
        name="cluster", value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                             string_value=value))])
    response = call_service(client, request, session.spin_until, max(wait_s, 10.0))
    if response is None:
        raise ClientError(f"the optimiser did not answer on {name} within {wait_s:g} s",
                           EXIT_NO_SERVER)
    outcome = response.results[0]
    session.node.destroy_client(client)
    if not outcome.successful:
        raise ClientError(f"--cluster: the optimiser refused it: {outcome.reason}", 2)
