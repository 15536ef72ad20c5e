"""The node pipeline started by launch.sh: real processes over DDS."""

import json
import os
import signal
import subprocess
import time

import pytest
from processes import node_processes, processes_in
from waiting import wait_for, wait_until

from humps_msgs.msg import RunRequest
from humps_sim.core import runner
from humps_sim.core.params import HumpDesign, VehicleParams
from humps_sim.ros import conversions
from humps_sim.ros.reliable_calls import call_service


@pytest.fixture(scope="module")
def pipeline(launch_pipeline):
    return launch_pipeline()


@pytest.fixture(scope="module")
def client(pipeline, ros_client):
    with ros_client.pipeline_client(pipeline[1], "pipeline_client") as pipeline_client:
        yield pipeline_client


def request(design: HumpDesign, speed_mps: float, **fields) -> RunRequest:
    return RunRequest(design=conversions.design_to_msg(design), speed_mps=speed_mps, **fields)


def run_all(client, requests, timeout=120):
    pending = [client.submit(r) for r in requests]
    wait_until(lambda: all(p.done.is_set() for p in pending), timeout, "all metrics")
    return pending


def test_metrics_equal_the_core_exactly(client):
    cases = [(HumpDesign("circular", 3.5), 10 / 3.6), (HumpDesign("half_sine", 4.5), 22 / 3.6),
             (HumpDesign("trapezoidal", 3.0, ramp_ratio=0.3), 60 / 3.6),
             (HumpDesign("sinusoidal", 4.0, height_m=0.075), 35 / 3.6)]
    pending = run_all(client, [request(d, v) for d, v in cases])
    for (design, speed), p in zip(cases, pending):
        got = p.result
        assert got.success, got.error_msg
        expected = runner.run(design, speed).metrics
        assert got.rms_az_head_mps2 == expected.head_vertical_rms_mps2
        assert got.rms_ax_head_mps2 == expected.head_horizontal_rms_mps2
        assert got.peak_az_head_mps2 == expected.head_vertical_peak_mps2
        assert got.rms_az_body_mps2 == expected.body_vertical_rms_mps2
        assert got.min_tyre_force_n == expected.min_tyre_force_n
        assert got.lift_off == expected.lift_off
        assert (got.window_start_s, got.window_end_s, got.samples) == (0.0, 8.0, 16001)
        assert conversions.design_from_msg(got.design) == design
        assert got.speed_mps == speed


def test_a_client_sends_only_once_both_ends_have_settled(pipeline, ros_client):
    """connected() holds off for ANSWER_LINK_SETTLE_S after both ends first show as matched
    (the comfort node may not have matched our subscription yet, and answers it sent
    before that would be lost); once an answer has arrived it no longer waits."""
    from rclpy.node import Node

    from humps_sim.ros.pipeline_client import (
        ANSWER_LINK_SETTLE_S,
        PipelineClient,
        answers_matched,
    )

    node = Node(f"settle_{os.getpid()}", namespace=pipeline[1])
    ros_client.executor.add_node(node)
    try:
        client = PipelineClient(node)

        def both_ends():
            return (client.publisher.get_subscription_count() > 0
                    and answers_matched(node, client.subscription))

        assert wait_for(both_ends, 30), "the pipeline to match the client"
        matched_at = time.monotonic()
        assert not client.connected(), "not at once"
        assert wait_for(client.connected, 30)
        assert time.monotonic() - matched_at >= ANSWER_LINK_SETTLE_S
        (answered,) = run_all(client, [request(HumpDesign("half_sine", 3.5), 30 / 3.6)])
        assert answered.result.success
        client._matched_since = None     # as after a pipeline that went and came back
        assert client.connected(), "an answer proved the link"
    finally:
        ros_client.executor.remove_node(node)
        node.destroy_node()


def test_request_options_travel_end_to_end(client):
    design = HumpDesign("half_sine", 3.5)
    got = run_all(client, [request(design, 50 / 3.6, duration_s=4.0, sample_rate_hz=1000.0,
                                   unilateral_tyre=True, seat_dof=True, window_end_s=3.0)])[0]
    from humps_sim.core.params import RunOptions

    options = RunOptions(duration_s=4.0, sample_rate_hz=1000.0, unilateral_tyre=True,
                         seat_dof=True, window_end_s=3.0)
    expected = runner.run(design, 50 / 3.6, options=options).metrics
    assert got.result.success, got.result.error_msg
    assert got.result.rms_az_head_mps2 == expected.head_vertical_rms_mps2
    assert got.result.rms_az_seat_mps2 == expected.seat_vertical_rms_mps2
    assert got.result.window_end_s == 3.0 and got.result.samples == 3001
    assert got.result.min_tyre_force_n >= 0.0


def test_burst_of_50_all_answered_once_and_matched(client):
    designs = [HumpDesign(("circular", "sinusoidal", "half_sine", "trapezoidal")[i % 4],
                          3.0 + 0.03 * i) for i in range(50)]
    speeds = [(10 + i) / 3.6 for i in range(50)]
    unknown_before = client.unknown
    pending = run_all(client, [request(d, v) for d, v in zip(designs, speeds)])
    ids = [p.request.run_id for p in pending]
    assert len(set(ids)) == 50
    for design, speed, p in zip(designs, speeds, pending):
        assert p.result.run_id == p.request.run_id
        assert p.result.success, p.result.error_msg
        assert conversions.design_from_msg(p.result.design) == design
        assert p.result.speed_mps == speed
    # Nothing extra arrived: no duplicate and no stray answer.
    time.sleep(0.5)
    assert client.duplicates == 0
    assert client.unknown == unknown_before


@pytest.mark.parametrize("fields,needle", [
    ({"design": conversions.HumpDesignMsg(shape=0, length_m=-1.0, height_m=0.1)},
     "design.length_m = -1.0"),
    ({"design": conversions.HumpDesignMsg(shape=9, length_m=3.5, height_m=0.1)}, "design.shape"),
    ({"speed_mps": 0.0}, "request.speed_mps"),
    ({"speed_mps": float("nan")}, "request.speed_mps"),
    ({"sample_rate_hz": 10.0}, "request.sample_rate_hz"),
    ({"window_start_s": 5.0, "window_end_s": 2.0}, "request.window_end_s"),
])
def test_invalid_request_answered_with_reason_then_valid_works(client, fields, needle):
    base = {"design": conversions.design_to_msg(HumpDesign("circular", 3.5)), "speed_mps": 5.0}
    base.update(fields)
    bad = run_all(client, [RunRequest(**base)], timeout=30)[0]
    assert not bad.result.success
    assert bad.result.run_id == bad.request.run_id
    assert needle in bad.result.error_msg
    good = run_all(client, [request(HumpDesign("circular", 3.5), 5.0)], timeout=30)[0]
    assert good.result.success


def test_parameter_change_applies_to_next_run_and_bad_value_refused(pipeline, ros_client, client):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    _, namespace = pipeline
    service = ros_client.node.create_client(SetParameters, f"{namespace}/halfcar/set_parameters")
    assert service.wait_for_service(timeout_sec=10)

    def set_mass(value):
        req = SetParameters.Request(parameters=[Parameter(
            name="vehicle.body_mass_kg",
            value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))])
        response = call_service(service, req, wait_for, 30)
        assert response is not None, "set_parameters did not answer in 30 s"
        return response.results[0]

    refused = set_mass(-5.0)
    assert not refused.successful and "body_mass_kg" in refused.reason
    assert set_mass(1400.0).successful
    try:
        design = HumpDesign("half_sine", 3.5)
        got = run_all(client, [request(design, 20 / 3.6)])[0].result
        heavier = runner.run(design, 20 / 3.6, vehicle=VehicleParams(body_mass_kg=1400.0)).metrics
        assert got.rms_az_head_mps2 == heavier.head_vertical_rms_mps2
    finally:
        assert set_mass(1180.0).successful
    ros_client.node.destroy_client(service)


def test_humps_request_cli(pipeline, ros_env):
    _, namespace = pipeline
    proc = subprocess.run(["humps", "request", "--shape", "trapezoidal", "--length", "4",
                           "--speed-kmh", "30", "--namespace", namespace, "--json"],
                          env=ros_env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    expected = runner.run(HumpDesign("trapezoidal", 4.0), 30 / 3.6).json_row()
    for key in ("rms_az_head", "rms_ax_head", "peak_az_head", "rms_az_body",
                "min_tyre_force_n", "lift_off"):
        assert data[key] == expected[key]
    assert data["speed_kmh"] == pytest.approx(30.0)


def test_humps_request_without_pipeline_fails_clearly(ros_env):
    started = time.monotonic()
    proc = subprocess.run(["humps", "request", "--shape", "circular", "--length", "3.5",
                           "--speed-kmh", "20", "--namespace", "/nobody_here", "--timeout", "2"],
                          env=ros_env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 3
    assert "no pipeline answered" in proc.stderr and "Traceback" not in proc.stderr
    assert time.monotonic() - started < 20


def _node_count(process):
    import re

    line = next(line for line in process.lines if "humps pipeline ready" in line)
    return int(re.search(r"(\d+) nodes", line).group(1))


def test_a_crashed_node_stops_the_pipeline_in_the_launchers_words(launch_pipeline):
    """A node killed by a signal (SIGSEGV: a native crash) ends the pipeline; the user reads
    the launcher's one line naming the node and the signal, not bash's job notice (that goes
    to the launcher's log)."""
    process, namespace = launch_pipeline()
    pids = processes_in(namespace)
    assert len(pids) == _node_count(process) >= 4
    victim = [p for p in pids if "halfcar_node" in open(f"/proc/{p}/cmdline").read()][0]
    os.kill(victim, signal.SIGSEGV)
    rc = process.wait(timeout=30)
    assert rc == 1
    assert process.stderr.strip().splitlines()[0] == (
        f"launch.sh: node 'halfcar' exited (killed by SIGSEGV); stopping the pipeline. "
        f"See {process.log_dir}/halfcar.log")
    assert "Segmentation fault" not in process.stderr
    assert "Segmentation fault" in (process.log_dir / "launcher.log").read_text()
    wait_until(lambda: not processes_in(namespace), 5, "every node to be gone")


# SIGTERM takes launch.sh's same trap as SIGINT: the quick suite (-m "not slow") starts one
# pipeline for it, the whole suite both.
@pytest.mark.parametrize("sig", [signal.SIGINT,
                                 pytest.param(signal.SIGTERM, marks=pytest.mark.slow)])
def test_signal_stops_everything(launch_pipeline, sig):
    process, namespace = launch_pipeline()
    assert len(processes_in(namespace)) == _node_count(process) >= 4
    process.proc.send_signal(sig)
    assert process.wait(timeout=30) == 0
    assert not processes_in(namespace)


def test_sigint_stops_a_launcher_started_with_it_ignored(repo_root, ros_env, tmp_path):
    """A launcher started as another script's background job (bash starts those with SIGINT
    ignored, which a shell cannot trap) still stops on SIGINT: it starts again with SIGINT
    at its default.  Before, it ignored SIGINT until a SIGTERM came."""
    signals = signal
    namespace = f"/humps_sigign_{os.getpid()}"
    proc = subprocess.Popen(
        [str(repo_root / "ros_ws" / "launch.sh"), "--namespace", namespace, "--no-record",
         "--without", "optimiser", "--log-dir", str(tmp_path)],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signals.signal(signals.SIGINT, signals.SIG_IGN))
    try:
        ready = proc.stdout.readline()
        assert "humps pipeline ready" in ready, ready + proc.stderr.read()
        status = open(f"/proc/{proc.pid}/status").read()
        ignored = int(next(line.split()[1] for line in status.splitlines()
                           if line.startswith("SigIgn:")), 16)
        assert not ignored & (1 << (signals.SIGINT - 1))
        proc.send_signal(signals.SIGINT)
        assert proc.wait(timeout=30) == 0, proc.stderr.read()
        assert "humps pipeline stopping (signal)" in proc.stderr.read()
        wait_until(lambda: not processes_in(namespace), 10, "every node to be gone")
    finally:
        # A failure above leaves nothing running: the launcher stopped as it stops (SIGTERM),
        # then whatever of the namespace is left.
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for pid in processes_in(namespace):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass        # ended meanwhile


def test_the_nodes_compute_with_the_kernels_build_and_never_load_numba(pipeline, client):
    """With setup's ahead-of-time build, a node starts and computes without numba (no
    compiling, no 1 s first call); each of the four stages has the build mapped."""
    run_all(client, [request(HumpDesign("half_sine", 3.5), 30 / 3.6)])
    nodes = node_processes(pipeline[1])
    assert {"road_node", "halfcar_node", "driver_node", "comfort_node"} <= set(nodes), nodes
    for name in ("road_node", "halfcar_node", "driver_node", "comfort_node"):
        maps = open(f"/proc/{nodes[name]}/maps").read()
        assert "_kernels_aot_" in maps, f"{name} does not use the kernels' build"
        assert "/numba/" not in maps, f"{name} loaded numba"
