"""The optimiser's runs on a Dask cluster across emulated hosts, with faults.

The pipeline and the optimiser run in the root namespace (the client host);
the scheduler and two workers run in network namespaces of their own
(``conftest.py``).  The same goal goes through the pipeline and through the
cluster; then a worker host is killed, a worker's link is cut, and the
scheduler host is killed, each in the middle of an optimisation.
"""

import json
import subprocess
import sys
import threading
import time

import pytest
from waiting import wait_for, wait_until

from humps_msgs.action import OptimiseHump
from humps_msgs.msg import ComfortMetrics, RunRequest
from humps_sim.ros import conversions
from humps_sim.ros.reliable_calls import call_service, send_goal

SPEEDS_KMH = (10, 25, 40, 60)
PER_SPEED_FIELDS = ("speed_mps", "rms_az_head_mps2", "rms_ax_head_mps2", "peak_az_head_mps2",
                    "rms_az_body_mps2", "min_tyre_force_n", "lift_off", "iso_awz_wk_mps2",
                    "iso_vdv_z_mps175")


TIMES = {}   # wall times, printed for the record (-s)



def goal(**fields):
    base = dict(shape=conversions.SHAPE_CONSTANTS["half_sine"],
                speeds_mps=[v / 3.6 for v in SPEEDS_KMH], algorithm="ga", population=16,
                generations=3, seed=5)
    base.update(fields)
    return OptimiseHump.Goal(**base)


class Optimiser:
    """The test's handle on one optimiser node: its action, its parameter, its topics."""

    def __init__(self, node, namespace):
        from rcl_interfaces.srv import SetParameters
        from rclpy.action import ActionClient

        from humps_sim.ros import qos

        self.node = node
        self.namespace = namespace
        self.action = ActionClient(node, OptimiseHump, f"{namespace}/optimise_hump")
        assert self.action.wait_for_server(timeout_sec=20)
        self.params = node.create_client(SetParameters, f"{namespace}/optimiser/set_parameters")
        assert self.params.wait_for_service(timeout_sec=20)
        self.lock = threading.Lock()
        self.cluster_requests, self.cluster_metrics, self.pipeline_metrics = [], [], []
        for topic, kind, sink in ((f"{namespace}/cluster/run_requests", RunRequest,
                                   self.cluster_requests),
                                  (f"{namespace}/cluster/comfort_metrics", ComfortMetrics,
                                   self.cluster_metrics),
                                  (f"{namespace}/comfort_metrics", ComfortMetrics,
                                   self.pipeline_metrics)):
            node.create_subscription(kind, topic, lambda m, sink=sink: self._keep(sink, m),
                                     qos.PIPELINE)

    def _keep(self, sink, msg):
        with self.lock:
            sink.append(msg)

    def clear(self):
        with self.lock:
            for sink in (self.cluster_requests, self.cluster_metrics, self.pipeline_metrics):
                sink.clear()

    def set_param(self, name, value):
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        if isinstance(value, str):
            typed = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
        else:
            typed = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
        response = call_service(self.params, SetParameters.Request(parameters=[Parameter(
            name=name, value=typed)]), wait_for, 30)
        assert response is not None, "the parameter service did not answer in 30 s"
        return response.results[0]

    def set_cluster(self, value):
        return self.set_param("cluster", value)

    def send(self, g, timeout=300, during=None):
        """Send a goal; ``during(feedback)`` runs in a thread while it works."""
        feedback = []
        handle = send_goal(self.action, g, wait_for, wait_s=60,
                           feedback_callback=lambda m: feedback.append(m.feedback))
        result = handle.get_result_async()
        worker = None
        if during is not None:
            worker = threading.Thread(target=during, args=(feedback, result), daemon=True)
            worker.start()
        wait_until(result.done, timeout, "the action result")
        if worker is not None:
            worker.join(30)
        return result.result().result, feedback


@pytest.fixture(scope="module")
def optimiser(launch_pipeline, ros_client, hosts):
    process, namespace = launch_pipeline()
    handle = Optimiser(ros_client.node, namespace)
    handle.process = process
    yield handle
    handle.set_cluster("")


@pytest.fixture(scope="module")
def reference(optimiser):
    """The goal through the pipeline: what every cluster run must equal."""
    assert optimiser.set_cluster("").successful
    started = time.monotonic()
    result, _ = optimiser.send(goal())
    assert result.success, result.error_msg
    TIMES["pipeline"] = time.monotonic() - started
    return result


def per_speed(rows):
    return [tuple(getattr(r, f) for f in PER_SPEED_FIELDS) for r in rows]


def assert_same_optimisation(result, reference):
    assert result.success, result.error_msg
    assert conversions.design_from_msg(result.best_design) == \
        conversions.design_from_msg(reference.best_design)
    assert result.best_objective_mps2 == reference.best_objective_mps2
    assert result.baseline_objective_mps2 == reference.baseline_objective_mps2
    assert per_speed(result.best_per_speed) == per_speed(reference.best_per_speed)
    assert per_speed(result.baseline_per_speed) == per_speed(reference.baseline_per_speed)
    assert list(result.evaluated_lengths_m) == list(reference.evaluated_lengths_m)
    assert list(result.evaluated_objectives_mps2) == list(reference.evaluated_objectives_mps2)
    assert result.evaluations == reference.evaluations and result.runs == reference.runs


def test_worker_task_is_ros_free():
    """A worker host needs no ROS: the task module imports and runs with rclpy blocked."""
    code = ("import sys; sys.modules['rclpy'] = None; sys.modules['humps_msgs'] = None\n"
            "from humps_optimiser.core.cluster_task import RunSpec, run_chunk\n"
            "from humps_sim.core.params import DriverParams, HumpDesign, RunOptions, "
            "VehicleParams\n"
            "from humps_sim.core import runner\n"
            "d = HumpDesign('half_sine', 3.5)\n"
            "r = run_chunk([RunSpec(7, d, 5.0), RunSpec(8, d, -1.0)], VehicleParams(), "
            "DriverParams(), RunOptions())\n"
            "ok, bad = r.outcomes\n"
            "assert ok.success and ok.run_id == 7, ok\n"
            "assert ok.metrics == runner.run(d, 5.0).metrics\n"
            "assert not bad.success and 'speed_mps' in bad.message, bad\n"
            "left = [m for m in sys.modules if m.startswith(('rclpy', 'humps_msgs', 'rosidl'))"
            " and sys.modules[m] is not None]\n"
            "assert not left, left\n")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


@pytest.mark.slow  # multi-host: the quick suite keeps test_local_cluster.py's cluster run
def test_workers_keep_the_environments_malloc_settings(hosts):
    """env.sh's DASK_CONFIG keeps the nanny's MALLOC_TRIM_THRESHOLD_=65536 (1.5x slower runs)
    out: a worker has the environment's own value (env.sh's, or none)."""
    import os

    from distributed import Client

    hosts.ensure_running()
    with Client(hosts.address, timeout=10) as client:
        seen = client.run(lambda: os.environ.get("MALLOC_TRIM_THRESHOLD_"))
    assert len(seen) == 2, seen
    assert set(seen.values()) == {os.environ.get("MALLOC_TRIM_THRESHOLD_")}, seen
    assert "65536" not in seen.values()


@pytest.mark.slow  # multi-host: the quick suite keeps test_local_cluster.py's cluster run
def test_cluster_equals_pipeline(optimiser, reference, hosts):
    assert optimiser.set_cluster(hosts.address).successful
    optimiser.clear()
    started = time.monotonic()
    result, feedback = optimiser.send(goal())
    elapsed = time.monotonic() - started
    assert_same_optimisation(result, reference)
    assert result.retries == 0
    pipeline_s = TIMES.get("pipeline", float("nan"))
    print(f"GA of {result.evaluations} designs x {len(SPEEDS_KMH)} speeds: pipeline "
          f"{pipeline_s:.1f} s, cluster of 2 workers {elapsed:.1f} s; same optimum "
          f"L = {result.best_design.length_m:.4f} m")
    assert [f.generation for f in feedback] == [1, 2, 3]
    # Every run is on the optimiser's cluster topics (so a recorder logs it),
    # none went through the pipeline, and the published metrics are the result's.
    wait_until(lambda: len(optimiser.cluster_metrics) >= result.runs, 10, "the cluster metrics")
    with optimiser.lock:
        requests = list(optimiser.cluster_requests)
        metrics = list(optimiser.cluster_metrics)
        through_pipeline = len(optimiser.pipeline_metrics)
    assert len(requests) == len(metrics) == result.runs
    assert through_pipeline == 0
    assert {r.run_id for r in requests} == {m.run_id for m in metrics}
    by_id = {m.run_id: m for m in metrics}
    for row in result.best_per_speed:
        assert by_id[row.run_id].rms_az_head_mps2 == row.rms_az_head_mps2
    assert all(r.duration_s > 0 and r.sample_rate_hz > 0 for r in requests), \
        "the published requests carry the defaults the workers ran with"


def test_bad_cluster_address_is_refused_with_its_field(optimiser):
    outcome = optimiser.set_cluster("http://nowhere")
    assert not outcome.successful and "cluster" in outcome.reason
    assert "tcp://HOST:PORT" in outcome.reason


# A fault test's scenario is a worker lost while it holds our runs.  A run in which the
# worker held none before the optimisation ended (it joined late, after the faults of the
# tests before) did not produce it: such a run is made again, at most this many times.
SCENARIO_ATTEMPTS = 3


def optimise_with_fault(optimiser, hosts, worker, fault, undo=lambda: None):
    """An optimisation in which ``fault()`` strikes ``worker`` past the baseline (4 runs),
    while the scheduler shows it computing our tasks, so that those runs are lost with it;
    ``undo()`` after it.  (result, feedback, {"held": tasks, "at_runs": runs}, seconds)."""
    for attempt in range(1, SCENARIO_ATTEMPTS + 1):
        hosts.ensure_running()
        assert optimiser.set_cluster(hosts.address).successful
        optimiser.clear()
        struck = {}

        def strike(feedback, result, struck=struck):
            wait_until(lambda: len(optimiser.cluster_metrics) >= 4 or result.done(), 120,
                       "the baseline's runs")
            struck["held"] = hosts.wait_holding_tasks(worker, result.done)
            if struck["held"]:
                struck["at_runs"] = len(optimiser.cluster_metrics)
                fault()

        started = time.monotonic()
        try:
            result, feedback = optimiser.send(goal(), during=strike)
        finally:
            if struck.get("held"):
                undo()
        if struck.get("held"):
            return result, feedback, struck, time.monotonic() - started
        print(f"attempt {attempt}: {worker} held none of our tasks before the result; again")
    pytest.fail(f"{worker} never held our tasks in {SCENARIO_ATTEMPTS} optimisations",
                pytrace=False)


@pytest.mark.slow
def test_worker_host_killed_mid_optimisation(optimiser, reference, hosts):
    result, feedback, killed, elapsed = optimise_with_fault(
        optimiser, hosts, "w2", lambda: hosts.net.kill_host("w2"))
    assert killed["at_runs"] < result.runs, "the kill came too late"
    assert_same_optimisation(result, reference)
    assert result.retries > 0, "the runs lost with w2 are reported as retried"
    assert feedback[-1].retries == result.retries
    assert not hosts.net.hosts["w2"].pids(), "w2 is dead"
    print(f"worker host killed after {killed['at_runs']} runs, holding {killed['held']} "
          f"tasks: complete result in {elapsed:.1f} s, {result.retries} runs retried")


@pytest.mark.slow
def test_worker_link_cut_mid_optimisation(optimiser, reference, hosts):
    def reconnect_and_restart():
        hosts.net.cut_link("w1", up=True)
        # A worker the scheduler gave up on is not trusted again: start it afresh.
        hosts.net.kill_host("w1")

    # The scheduler gives up on a silent worker after its worker TTL, plus
    # the connect timeout of its attempt to have the worker's nanny restart
    # it (6 s and 5 s here, conftest.py): allow a batch more than that.
    assert optimiser.set_param("run_timeout_s", 60.0).successful
    try:
        result, _, cut, elapsed = optimise_with_fault(
            optimiser, hosts, "w1", lambda: hosts.net.cut_link("w1"), reconnect_and_restart)
    finally:
        optimiser.set_param("run_timeout_s", 20.0)
    assert cut["at_runs"] < result.runs, "the cut came too late"
    assert_same_optimisation(result, reference)
    assert result.retries > 0
    print(f"worker link cut after {cut['at_runs']} runs: complete result in {elapsed:.1f} s "
          f"(worker TTL 6 s + 5 s connect timeout), {result.retries} runs retried")


@pytest.mark.slow
def test_cluster_without_workers_says_so(optimiser, hosts):
    hosts.ensure_running()
    for name in ("w1", "w2"):
        hosts.net.kill_host(name)
    assert optimiser.set_cluster(hosts.address).successful
    started = time.monotonic()
    result, _ = optimiser.send(goal(), timeout=60)
    elapsed = time.monotonic() - started
    assert not result.success and result.error_code == OptimiseHump.Result.PIPELINE_TIMEOUT
    assert "has no workers" in result.error_msg and "dask worker" in result.error_msg
    assert elapsed < 25, f"took {elapsed:.1f} s"


@pytest.mark.slow
def test_scheduler_host_killed_fails_clearly(optimiser, hosts):
    hosts.ensure_running()
    assert optimiser.set_cluster(hosts.address).successful
    optimiser.clear()
    killed = {}

    def kill_scheduler(feedback, result):
        wait_until(lambda: len(optimiser.cluster_metrics) >= 4 + 16 or result.done(), 120,
                   "the first runs")
        killed["t"] = hosts.net.kill_host("sched")

    result, _ = optimiser.send(goal(generations=50), timeout=60, during=kill_scheduler)
    elapsed = time.monotonic() - killed["t"]
    assert not result.success
    assert result.error_code == OptimiseHump.Result.PIPELINE_TIMEOUT
    assert "went away" in result.error_msg and hosts.address in result.error_msg
    assert "\n" not in result.error_msg
    assert elapsed < 15, f"the failure took {elapsed:.1f} s"
    print(f"scheduler host killed: goal failed after {elapsed:.2f} s: {result.error_msg}")

    # No scheduler at all: the next goal fails within the connect timeout.
    started = time.monotonic()
    again, _ = optimiser.send(goal(), timeout=60)
    assert not again.success and again.error_code == OptimiseHump.Result.PIPELINE_TIMEOUT
    assert "no Dask scheduler answered" in again.error_msg
    assert time.monotonic() - started < 30

    # A new scheduler at the same address: the optimiser reconnects by itself.
    hosts.ensure_running()
    ok, _ = optimiser.send(goal(algorithm="sweep", sweep_points=3, speeds_mps=[20 / 3.6]))
    assert ok.success, ok.error_msg


@pytest.mark.slow  # multi-host: the quick suite keeps test_local_cluster.py's cluster run
def test_humps_optimise_cli_cluster(optimiser, hosts, ros_env):
    hosts.ensure_running()
    base = ["humps", "optimise", "--shape", "trapezoidal", "--algorithm", "sweep",
            "--sweep-points", "3", "--speeds-kmh", "20,40", "--namespace", optimiser.namespace]
    on_cluster = subprocess.run(base + ["--cluster", hosts.address, "--json"], env=ros_env,
                                capture_output=True, text=True, timeout=120)
    assert on_cluster.returncode == 0, on_cluster.stderr
    assert f"on the Dask cluster {hosts.address}" in on_cluster.stderr
    piped = subprocess.run(base + ["--cluster", "pipeline", "--json"], env=ros_env,
                           capture_output=True, text=True, timeout=120)
    assert piped.returncode == 0, piped.stderr
    a, b = json.loads(on_cluster.stdout), json.loads(piped.stdout)
    for key in ("best_length_m", "best_objective", "baseline_objective", "evaluations", "runs"):
        assert a[key] == b[key], key
    assert [r["rms_az_head"] for r in a["best_per_speed"]] == \
        [r["rms_az_head"] for r in b["best_per_speed"]]
    bad = subprocess.run(base + ["--cluster", "nowhere:8786"], env=ros_env,
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2
    assert bad.stderr.strip().count("\n") == 0 and "--cluster" in bad.stderr
    assert "Traceback" not in bad.stderr
