"""Bad options to the shell scripts: one line, exit 2, nothing started, no folder left."""

import os
import subprocess

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def script(name, *args, env=None):
    return subprocess.run([os.path.join(REPO, "ros_ws", name), *args], env=env,
                          capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("args, needle", [
    (["--namespace", "bad name!"], "not a valid ROS namespace"),
    (["--namespace", "humps"], "not a valid ROS namespace"),
    (["--namespace", "/humps/"], "not a valid ROS namespace"),
    (["--foxglove-port", "99999"], "--foxglove-port"),
    (["--foxglove-port", "abc"], "--foxglove-port"),
])
def test_launch_sh_refuses_bad_options_before_starting(ros_env, args, needle):
    proc = script("launch.sh", *args, env=ros_env)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert needle in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "pipeline ready" not in proc.stdout


@pytest.mark.parametrize("args, needle", [
    (["--population", "0"], "--population"),
    (["--speeds-kmh", "10,-5"], "speed -5 km/h"),
    (["--config", "/nonexistent_config"], "no vehicle.yaml"),
    (["--fleet-population"], "needs a value"),
])
def test_run_sh_checks_options_and_leaves_no_results_folder(ros_env, tmp_path, args, needle):
    out = tmp_path / "results"
    proc = script("run.sh", "--out", str(out), *args, env=ros_env)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert needle in proc.stderr and "Traceback" not in proc.stderr
    assert not out.exists(), "a bad invocation leaves no results folder"
    assert "starting the pipeline" not in proc.stdout


# Each case starts the nodes until one refuses: the quick suite (-m "not slow") keeps one
# value out of range and one of the wrong type, the whole suite all four.
@pytest.mark.parametrize("name, value, allowed", [
    ("max_run_memory_mb", 0, "an integer in [1, 1000000]"),
    pytest.param("max_run_memory_mb", 2.5, "an integer in [1, 1000000]", marks=pytest.mark.slow),
    ("max_queued_runs", "many", "an integer in [1, 10000000]"),
    pytest.param("max_runs_in_flight", 501, "an integer in [1, 500]", marks=pytest.mark.slow),
])
def test_a_bad_gate_or_budget_value_in_the_config_is_one_line(ros_env, tmp_path, name, value,
                                                              allowed):
    """run.yaml's integer limits: a node that refuses one says so in one line, naming the
    parameter, the value and the range, and launch.sh stops everything with exit 1."""
    import shutil

    import yaml

    for file in ("vehicle.yaml", "driver.yaml", "run.yaml", "imu.yaml"):
        shutil.copy(os.path.join(REPO, "ros_ws", "config", file), tmp_path / file)
    run = yaml.safe_load((tmp_path / "run.yaml").read_text())
    run["/**"]["ros__parameters"][name] = value
    (tmp_path / "run.yaml").write_text(yaml.safe_dump(run))
    proc = script("launch.sh", "--no-record", "--without", "optimiser", "--config",
                  str(tmp_path), "--namespace", f"/bad_config_{os.getpid()}", env=ros_env)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert f"error: {name} = {value!r} is invalid: allowed {allowed}" in proc.stderr
    assert "pipeline ready" not in proc.stdout


@pytest.mark.parametrize("variable, value, needle", [
    ("HUMPS_KERNELS", "bogus", "HUMPS_KERNELS = 'bogus' is invalid: allowed one of auto, aot, jit"),
    ("HUMPS_KERNELS", "AOT", "HUMPS_KERNELS = 'AOT' is invalid: allowed one of auto, aot, jit"),
    ("NUMBA_SLP_VECTORIZE", "yes",
     "NUMBA_SLP_VECTORIZE = 'yes' is invalid: allowed 0 or 1 (unset: 1)"),
])
def test_a_node_refuses_a_bad_kernels_variable_at_start_in_one_line(ros_env, variable, value,
                                                                    needle):
    """Refused before the node exists (not at its first run, inside a callback)."""
    env = dict(ros_env, **{variable: value})
    proc = subprocess.run(["road_node"], env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert proc.stderr.strip().splitlines() == [f"road_node: error: {needle}"], proc.stderr
