"""`humps topics` and `humps param` against a running pipeline, as a user types them."""

import os
import re
import subprocess
import time
from pathlib import Path

import pytest
from processes import run_together
from waiting import wait_until

from humps_msgs.msg import RunRequest
from humps_sim.core.params import HumpDesign
from humps_sim.ros import conversions

CHATTER = Path(__file__).resolve().parents[1] / "foundation" / "helpers" / "chatter.py"


def humps(ros_env, *args, timeout=60):
    return subprocess.run(["humps", *args], env=ros_env, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def pipeline(launch_pipeline):
    # No recorder and no optimiser: the tools only need nodes to talk to.
    process, namespace = launch_pipeline("--no-record", "--without", "optimiser")
    return namespace


@pytest.fixture(scope="module")
def client(pipeline, ros_client):
    with ros_client.pipeline_client(pipeline, "tools_client") as client:
        yield client


def test_list_shows_the_pipeline_topics_with_types_and_counts(pipeline, ros_env):
    # Discovery without a daemon, on a loaded machine: a longer listen than the default
    # (a list after a short one can miss a topic, as `ros2 topic list --no-daemon` can).
    # The two listings listen at the same time (each waits its whole --spin-time).
    short, verbose = run_together([["humps", "topics", "list", flag, "--namespace", pipeline,
                                    "--spin-time", "5"] for flag in ("-t", "-v")], ros_env)
    assert short.returncode == 0, short.stderr
    lines = short.stdout.splitlines()
    for topic, kind in (("run_requests", "RunRequest"), ("comfort_metrics", "ComfortMetrics"),
                        ("driver_response", "DriverResponse")):
        assert f"{pipeline}/{topic} [humps_msgs/msg/{kind}]" in lines
    assert all(line.startswith(pipeline + "/") for line in lines), "--namespace narrows it"
    assert verbose.returncode == 0, verbose.stderr
    published, subscribed = verbose.stdout.split("Subscribed topics:")
    # Two: the comfort node, and the road node's gate, which answers a request refused as
    # busy there directly.
    assert (f" * {pipeline}/comfort_metrics [humps_msgs/msg/ComfortMetrics] 2 publishers"
            in published)
    assert f" * {pipeline}/run_requests [humps_msgs/msg/RunRequest] 1 subscriber" in subscribed


def _requests_until_it_prints(echo, client, make_request, timeout_s=60.0) -> dict:
    """Submit a run every second until ``echo --once`` exits 0; run id -> pending run."""
    sent = {}
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        pending = client.submit(make_request())
        sent[pending.request.run_id] = pending
        next_run = time.monotonic() + 1.0
        while echo.proc.poll() is None and time.monotonic() < next_run:
            time.sleep(0.05)
        if echo.proc.poll() is not None:
            assert echo.wait() == 0, echo.output()
            return sent
    pytest.fail(f"echo printed nothing in {timeout_s:.0f} s of runs:\n{echo.output()}")


def test_echo_prints_the_values_a_request_produced(pipeline, client, ros_process):
    echo = ros_process("humps", "topics", "echo", "comfort_metrics", "--namespace", pipeline,
                       "--once", "--timeout", "60", name="humps topics echo")
    # The echo has subscribed once the graph shows its node on comfort_metrics (the
    # client, the road node's gate and the optimiser subscribe there too).
    wait_until(lambda: client.subscription.get_publisher_count() > 0 and any(
        info.node_name == "humps_topics_echo"
        for info in client.node.get_subscriptions_info_by_topic(f"{pipeline}/comfort_metrics")),
        60, "humps topics echo to subscribe")
    # Like ros2 topic echo, it prints what comes once the comfort node's writer has
    # matched it, which the graph does not show: a run every second until it prints.
    sent = _requests_until_it_prints(echo, client, lambda: RunRequest(
        design=conversions.design_to_msg(HumpDesign("half_sine", 4.0)), speed_mps=25 / 3.6,
        duration_s=2.0, sample_rate_hz=1000.0))
    text = "\n".join(echo.lines)
    assert text.rstrip().endswith("---")
    got = dict(re.findall(r"^(\w+): (.+)$", text, re.M))
    pending = sent[int(got["run_id"])]      # integers in full (63-bit run ids)
    wait_until(pending.done.is_set, 30, "the run's metrics")
    result = pending.result
    assert float(got["rms_az_head_mps2"]) == result.rms_az_head_mps2
    assert float(got["iso_vdv_z_mps175"]) == result.iso_vdv_z_mps175
    assert got["success"] == "true"
    assert re.search(r"^design:\n  shape: 2\n  length_m: 4.0\n", text, re.M)


def test_echo_field_and_arrays_summarised(pipeline, client, ros_process):
    echo = ros_process("humps", "topics", "echo", "driver_response", "--namespace", pipeline,
                       "--once", "--max-array", "3", "--field",
                       "head_vertical_acceleration_mps2", "--timeout", "60",
                       name="humps topics echo --field")
    wait_until(lambda: any(info.node_name == "humps_topics_echo" for info in
                           client.node.get_subscriptions_info_by_topic(
                               f"{pipeline}/driver_response")),
               60, "humps topics echo to subscribe")
    _requests_until_it_prints(echo, client, lambda: RunRequest(
        design=conversions.design_to_msg(HumpDesign("circular", 3.5)), speed_mps=20 / 3.6,
        duration_s=1.0, sample_rate_hz=1000.0))
    assert len([line for line in echo.lines if line.startswith("- ") and "..." not in line]) == 3
    assert "- '...'  # 1001 elements, 998 not shown" in echo.lines


def test_echo_gives_up_with_one_line(pipeline, ros_env):
    quiet = humps(ros_env, "topics", "echo", "vehicle_response", "--namespace", pipeline,
                  "--timeout", "2")
    assert quiet.returncode == 1
    assert quiet.stderr.strip().splitlines() == [
        f"humps topics: error: no message on {pipeline}/vehicle_response "
        "(humps_msgs/msg/VehicleResponse) within 2 s"]
    missing = humps(ros_env, "topics", "echo", "/no/such/topic", "--timeout", "1")
    assert missing.returncode == 3
    assert len(missing.stderr.strip().splitlines()) == 1
    assert "has no publisher within 1 s" in missing.stderr


def test_hz_measures_a_known_rate(ros_process, ros_env):
    topic = f"/hz_test_{os.getpid()}"
    chatter = ros_process(CHATTER, "pub", topic, "tick", name="chatter 20 Hz")
    hz = humps(ros_env, "topics", "hz", topic, "--duration", "4", "--timeout", "30")
    chatter.stop()
    assert hz.returncode == 0, hz.stderr
    last = hz.stdout.strip().splitlines()[-1]
    rate = float(re.fullmatch(r"average rate: ([0-9.]+)", last).group(1))
    assert 18.0 <= rate <= 22.0, hz.stdout  # the publisher's 20 Hz within 10 %
    assert "bandwidth:" in hz.stdout and "std dev:" in hz.stdout


def test_param_set_get_and_a_refused_value(pipeline, ros_env):
    def param(*args):
        return ["humps", "param", *args, "--namespace", pipeline]

    # Calls that cannot change the value run at the same time (each waits its discovery).
    listed, before = run_together([param("list", "driver"),
                                   param("get", "driver", "vehicle.body_mass_kg")], ros_env)
    assert listed.returncode == 0, listed.stderr
    assert "  vehicle.body_mass_kg" in listed.stdout.splitlines()
    assert before.returncode == 0, before.stderr
    assert re.fullmatch(r"Double value is: [0-9.]+\n", before.stdout)
    # An integer text to a double parameter: converted, accepted.
    ok = humps(ros_env, *param("set", "driver", "vehicle.body_mass_kg", "1200")[1:])
    assert (ok.returncode, ok.stdout) == (0, "Set parameter successful\n"), ok.stderr
    after, refused, zero, wrong = run_together(
        [param("get", "driver", "vehicle.body_mass_kg")]
        + [param("set", "driver", "vehicle.body_mass_kg", value) for value in ("-5", "0", "heavy")],
        ros_env)
    assert after.stdout == "Double value is: 1200.0\n"
    # Out of range: -5 reaches the node as -5.0 and the node refuses it with its reason.
    assert refused.returncode == 1
    assert refused.stderr.startswith("humps param: error: Setting parameter failed: ")
    assert "out of range" in refused.stderr and "-5.0" in refused.stderr
    # In the descriptor's range but refused by the core's validation: its reason too.
    assert zero.returncode == 1
    assert "body_mass_kg = 0.0 is invalid: allowed > 0" in zero.stderr
    assert wrong.returncode == 2 and "is not a number" in wrong.stderr
    assert humps(ros_env, *param("get", "driver", "vehicle.body_mass_kg")[1:]).stdout == \
        "Double value is: 1200.0\n", "the value is unchanged"


def test_param_no_such_node(ros_env):
    gone = humps(ros_env, "param", "list", "nobody", "--namespace", "/nowhere", "--timeout",
                 "1")
    assert gone.returncode == 3
    assert gone.stderr.strip().splitlines() == [
        "humps param: error: node /nowhere/nobody did not answer within 1 s (is the pipeline "
        "running with the same ROS_DOMAIN_ID and namespace? `humps topics list -v` shows the "
        "graph)"]


def test_ctrl_c_is_one_line_and_130(ros_env):
    import signal
    import time

    proc = subprocess.Popen(["humps", "topics", "echo", "/nothing/here", "--timeout", "60"],
                            env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    time.sleep(4)  # past the imports, waiting for the topic
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=20)
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == ["humps topics: interrupted"]
