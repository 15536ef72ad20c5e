"""The optimiser node over the real pipeline (separate processes, DDS)."""

import os
import signal
import subprocess
import time

import numpy as np
import pytest
from waiting import wait_for, wait_until

from humps_msgs.action import OptimiseHump
from humps_msgs.srv import EvaluateDesign
from humps_sim.core import runner
from humps_sim.core.params import HumpDesign
from humps_sim.ros import conversions
from humps_sim.ros.reliable_calls import call_service, send_goal

SPEEDS_KMH = (10, 25, 40, 60)



@pytest.fixture(scope="module")
def pipeline(launch_pipeline):
    return launch_pipeline()


class ActionCaller:
    def __init__(self, node, namespace):
        from rclpy.action import ActionClient

        self.client = ActionClient(node, OptimiseHump, f"{namespace}/optimise_hump")
        assert self.client.wait_for_server(timeout_sec=60)

    def accept(self, goal, feedback):
        """The accepted goal's handle (sent again if a reply is lost, see reliable_calls)."""
        return send_goal(self.client, goal, wait_for, wait_s=60,
                         feedback_callback=lambda m: feedback.append(m.feedback))

    def send(self, goal, timeout=300, cancel_after_feedback=None):
        feedback = []
        handle = self.accept(goal, feedback)
        result = handle.get_result_async()
        if cancel_after_feedback is not None:
            wait_until(lambda: len(feedback) >= cancel_after_feedback or result.done(), timeout,
                       "feedback before cancel")
            handle.cancel_goal_async()
        wait_until(result.done, timeout, "the action result")
        return result.result().result, feedback


@pytest.fixture(scope="module")
def action(pipeline, ros_client):
    return ActionCaller(ros_client.node, pipeline[1])


def goal(shape="half_sine", **fields):
    shape = conversions.SHAPE_CONSTANTS[shape] if isinstance(shape, str) else shape
    base = dict(shape=shape, speeds_mps=[v / 3.6 for v in SPEEDS_KMH],
                algorithm="ga", population=10, generations=6, seed=3)
    base.update(fields)
    return OptimiseHump.Goal(**base)


def test_evaluate_design_service_equals_core(pipeline, ros_client):
    client = ros_client.node.create_client(EvaluateDesign, f"{pipeline[1]}/evaluate_design")
    assert client.wait_for_service(timeout_sec=20)
    design = HumpDesign("trapezoidal", 4.2)
    response = call_service(client, EvaluateDesign.Request(
        design=conversions.design_to_msg(design), speeds_mps=[v / 3.6 for v in SPEEDS_KMH]),
        wait_for, 60, resend_after_s=20)
    assert response is not None, "no answer from the service in 60 s"
    assert response.success, response.error_msg
    core = runner.simulate(design, [v / 3.6 for v in SPEEDS_KMH])
    assert response.objective_mps2 == pytest.approx(core.objective, rel=1e-15)
    for row, run in zip(response.per_speed, core.runs):
        assert row.rms_az_head_mps2 == run.metrics.head_vertical_rms_mps2
        assert row.rms_ax_head_mps2 == run.metrics.head_horizontal_rms_mps2
    bad = call_service(client, EvaluateDesign.Request(
        design=conversions.design_to_msg(design), speeds_mps=[5.0, -1.0]), wait_for, 20)
    assert not bad.success and "speeds_mps[1]" in bad.error_msg
    ros_client.node.destroy_client(client)


def test_runs_go_through_a_node_of_their_own(pipeline, ros_client):
    """The runs' requests and answers belong to ``optimiser_runs`` (its own
    single-threaded executor), not to the node with the action server: on the
    multi-threaded executor each answer cost the optimiser 4 ms of CPU
    (pipeline.md, "Speed").  Its name is not launch.sh's ``-r __node:=optimiser``."""
    node, namespace = ros_client.node, pipeline[1]

    def names(infos):
        return {(info.node_name, info.node_namespace) for info in infos}

    wait_until(lambda: ("optimiser_runs", namespace) in names(
        node.get_subscriptions_info_by_topic(f"{namespace}/comfort_metrics")), 20,
        "optimiser_runs subscribing comfort_metrics")
    answers = names(node.get_subscriptions_info_by_topic(f"{namespace}/comfort_metrics"))
    requests = names(node.get_publishers_info_by_topic(f"{namespace}/run_requests"))
    assert ("optimiser", namespace) not in answers, answers
    assert ("optimiser_runs", namespace) in requests, requests
    assert ("optimiser", namespace) not in requests, requests
    nodes = node.get_node_names_and_namespaces()
    assert nodes.count(("optimiser", namespace)) == 1, nodes
    assert nodes.count(("optimiser_runs", namespace)) == 1, nodes


def test_ga_finds_the_sweeps_optimum_with_feedback_every_generation(action):
    # At 22 km/h alone the half-sine's objective has an interior minimum near
    # L = 4.8 m (the paper's 10-60 km/h objective falls all the way to the
    # 4.5 m bound, which would not test the search).  A 61-point sweep over
    # [4.3, 5.2] m has 0.015 m spacing, finer than the 0.02 m asked of the GA.
    bounds = dict(length_min_m=4.3, length_max_m=5.2, speeds_mps=[22 / 3.6])
    sweep, _ = action.send(goal(algorithm="sweep", sweep_points=61, **bounds))
    assert sweep.success, sweep.error_msg
    assert not sweep.on_bound, "the reference optimum must be interior"
    ga, feedback = action.send(goal(algorithm="ga", population=10, generations=8, **bounds))
    assert ga.success, ga.error_msg
    assert [f.generation for f in feedback] == list(range(1, 9))
    assert all(f.generations_total == 8 for f in feedback)
    assert feedback[-1].evaluations <= ga.evaluations
    assert ga.best_design.length_m == pytest.approx(sweep.best_design.length_m, abs=0.02)
    assert ga.best_objective_mps2 == pytest.approx(sweep.best_objective_mps2, rel=1e-3)
    assert ga.baseline_design.length_m == 3.5
    assert not ga.on_bound
    # Every design was simulated once: runs = designs x speeds, none retried.
    assert ga.runs == ga.evaluations and ga.retries == 0
    assert len(set(np.round(ga.evaluated_lengths_m, 9))) == ga.evaluations


def test_optimum_on_the_paper_range_bound_is_reported(action):
    result, _ = action.send(goal(algorithm="sweep", sweep_points=4))
    assert result.success, result.error_msg
    assert result.best_design.length_m == 4.5
    assert result.on_bound and "upper bound 4.5" in result.bound_note
    assert result.best_objective_mps2 < result.baseline_objective_mps2


def test_cancel_stops_within_one_generation(action):
    result, feedback = action.send(goal(generations=40, population=6), cancel_after_feedback=1)
    assert not result.success
    assert result.error_code == OptimiseHump.Result.CANCELLED
    assert len(feedback) <= 3
    assert result.best_per_speed, "the best design so far is reported"


@pytest.mark.parametrize("fields,code,needle", [
    ({"length_min_m": 4.5, "length_max_m": 3.0}, OptimiseHump.Result.INVALID_DESIGN,
     "length_min_m < length_max_m"),
    ({"shape": 9}, OptimiseHump.Result.INVALID_DESIGN, "shape = 9"),
    ({"speeds_mps": [5.0, 0.0]}, OptimiseHump.Result.INVALID_SPEEDS, "speeds_mps[1]"),
    ({"algorithm": "simplex"}, OptimiseHump.Result.INVALID_SETTINGS, "algorithm"),
    ({"population": 2}, OptimiseHump.Result.INVALID_SETTINGS, "population"),
])
def test_invalid_goal_rejected_with_reason_and_server_keeps_serving(action, fields, code, needle):
    result, _ = action.send(goal(**fields), timeout=30)
    assert not result.success and result.error_code == code
    assert needle in result.error_msg
    ok, _ = action.send(goal(algorithm="sweep", sweep_points=2, speeds_mps=[20 / 3.6]))
    assert ok.success, ok.error_msg


@pytest.mark.slow  # a pipeline of its own, killed mid-search: 7 s on a quiet machine
def test_killed_pipeline_node_fails_the_optimisation_clearly(launch_pipeline, ros_client,
                                                            ros_env):
    process, namespace = launch_pipeline("--without", "optimiser")
    # The stall time (15 s + 0.1 s per outstanding run: the pipeline may answer
    # nothing for that long) must outlast a first generation on a loaded 2-core
    # machine, runs are never sent twice, and it stays inside the 30 s the user is
    # promised; the disconnect check normally ends the goal well before.
    optimiser = subprocess.Popen(
        ["optimiser_node", "--ros-args", "-r", f"__ns:={namespace}", "-p", "run_timeout_s:=15.0",
         "-p", "per_run_timeout_s:=0.1"], env=ros_env, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)
    try:
        caller = ActionCaller(ros_client.node, namespace)
        feedback = []
        result = caller.accept(goal(generations=50, population=8), feedback).get_result_async()
        wait_until(lambda: feedback or result.done(), 120, "a first generation")
        if not feedback:
            outcome = result.result().result
            pytest.fail(f"the goal ended before its first generation: {outcome.error_msg}",
                        pytrace=False)
        out = subprocess.run(["pgrep", "-f", f"halfcar_node.*__ns:={namespace}( |$)"],
                             capture_output=True, text=True).stdout.split()
        os.kill(int(out[0]), signal.SIGKILL)
        started = time.monotonic()
        wait_until(result.done, 60, "the optimiser to give up")
        elapsed = time.monotonic() - started
        outcome = result.result().result
        assert not outcome.success
        assert outcome.error_code == OptimiseHump.Result.PIPELINE_TIMEOUT
        assert "pipeline" in outcome.error_msg
        assert elapsed < 30
        assert process.wait(timeout=30) == 1
    finally:
        optimiser.send_signal(signal.SIGINT)
        optimiser.wait(timeout=15)


def test_nsga2_with_height_returns_a_pareto_front(action):
    result, feedback = action.send(goal(algorithm="nsga2", population=8, generations=3,
                                        optimise_height=True, height_min_m=0.05,
                                        height_max_m=0.1, speeds_mps=[20 / 3.6, 40 / 3.6]))
    assert result.success, result.error_msg
    assert len(feedback) == 3
    assert len(result.pareto_az_mps2) >= 1
    assert len(result.pareto_az_mps2) == len(result.pareto_ax_mps2) == len(result.pareto_heights_m)
    assert all(0.05 <= h <= 0.1 for h in result.evaluated_heights_m)
    assert len(set(result.evaluated_heights_m)) > 1, "the height was searched"
    points = list(zip(result.evaluated_mean_az_mps2, result.evaluated_mean_ax_mps2))
    for az, ax in zip(result.pareto_az_mps2, result.pareto_ax_mps2):
        assert not any(a < az and b < ax for a, b in points), "front points are non-dominated"


def test_humps_optimise_cli_json(pipeline, ros_env):
    import json

    proc = subprocess.run(["humps", "optimise", "--shape", "trapezoidal", "--algorithm", "sweep",
                           "--sweep-points", "3", "--speeds-kmh", "20,40", "--namespace",
                           pipeline[1], "--json"], env=ros_env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    for key in ("best_length_m", "best_objective", "baseline_objective", "on_bound",
                "evaluations"):
        assert key in data
    assert data["evaluations"] == 4  # 3 grid lengths + the 3.5 m baseline
    assert data["best_length_m"] in (3.0, 3.75, 4.5)
    assert "generation 1/1" in proc.stderr
    # The paper's car keeps the paper's bilateral tyre through the optimiser too.
    assert data["vehicle_name"] == "paper" and data["tyre"] == "bilateral"


def test_limit_objective_through_the_pipeline_matches_a_grid(action):
    """'limit' on head RMS: the node's answer equals the one a core grid gives."""
    speeds_kmh = (20, 30, 40, 50)
    lengths = np.linspace(3.0, 4.5, 4)
    threshold = 4.0
    fields = dict(algorithm="sweep", sweep_points=4, objective="limit", metric="head_rms",
                  speed_limit_mps=30 / 3.6, tolerance_band_mps=10 / 3.6,
                  discomfort_threshold=threshold, speeds_mps=[v / 3.6 for v in speeds_kmh])
    result, _ = action.send(goal(**fields))
    grid = []
    for length in lengths:
        runs = runner.simulate(HumpDesign("half_sine", length), [v / 3.6 for v in speeds_kmh]).runs
        d = [r.metrics.head_vertical_rms_mps2 for r in runs]
        violation = sum(max(0.0, threshold - x) for x in d[2:])
        grid.append((violation, max(d[:2]), length))
    violation, worst_below, best_length = min(grid)
    assert result.best_design.length_m == pytest.approx(best_length)
    assert result.feasible == (violation == 0.0)
    assert result.success == result.feasible
    if result.feasible:
        assert result.best_objective_mps2 == pytest.approx(worst_below, rel=1e-12)
    else:
        assert result.error_code == OptimiseHump.Result.INFEASIBLE
        assert result.constraint_violation == pytest.approx(violation, rel=1e-9)
    assert "at or below 30 km/h" in result.objective_note
    infeasible, _ = action.send(goal(**dict(fields, discomfort_threshold=100.0)))
    assert not infeasible.success and not infeasible.feasible
    assert infeasible.error_code == OptimiseHump.Result.INFEASIBLE
    assert "closest" in infeasible.error_msg and infeasible.best_per_speed
