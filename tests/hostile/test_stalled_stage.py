"""A stage paused mid-optimisation (SIGSTOP, then SIGCONT) never wedges the pipeline.

A machine that swaps, a debugger or a laptop's suspend stops a process for
seconds to minutes.  The promises after the resume: the optimisation ends
with the optimum it finds undisturbed (or with one clear line), launch.sh
and every node live on, and a request sent from the moment of the resume is
answered within 10 s.  Each of the four stages is paused for 20 s in turn,
and the comfort node (whose answers feed both the optimiser and the road
node's gate) for 60 s, longer than the default DDS participant lease of
20 s (the workspace's profile sets 120 s).
"""

import json
import os
import signal
import subprocess
import threading
import time

import pytest
from processes import node_processes

pytestmark = pytest.mark.slow

OPTIMISE = ("optimise", "--shape", "half_sine", "--population", "6", "--generations", "40",
            "--speeds-kmh", "20,40", "--seed", "5", "--json")
ANSWER_AFTER_RESUME_S = 10.0


@pytest.fixture(scope="module")
def pipeline(launch_pipeline, ros_env):
    """One pipeline (with the recorder, as users run it) and its undisturbed optimum."""
    process, namespace = launch_pipeline()
    undisturbed = _optimise(ros_env, namespace)
    assert undisturbed.returncode == 0, undisturbed.stderr
    return process, namespace, json.loads(undisturbed.stdout)


def _humps(ros_env, *args, timeout=600):
    return subprocess.run(["humps", *args], env=ros_env, capture_output=True, text=True,
                          timeout=timeout)


def _optimise(ros_env, namespace):
    return _humps(ros_env, *OPTIMISE, "--namespace", namespace)


def _timed_request(ros_env, namespace, out: dict) -> None:
    started = time.monotonic()
    done = _humps(ros_env, "request", "--preset", "uk_round_top", "--speed-kmh", "25",
                  "--namespace", namespace, "--timeout", "60", timeout=120)
    out["seconds"] = time.monotonic() - started
    out["result"] = done


@pytest.mark.parametrize("stage, pause_s", [("road_node", 20), ("halfcar_node", 20),
                                            ("driver_node", 20), ("comfort_node", 20),
                                            ("comfort_node", 60)])
def test_a_paused_stage_recovers(pipeline, ros_env, stage, pause_s):
    launcher, namespace, undisturbed = pipeline
    nodes = node_processes(namespace)
    assert stage in nodes, nodes
    optimisation = subprocess.Popen(["humps", *OPTIMISE, "--namespace", namespace],
                                    env=ros_env, stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True)
    err_lines: list[str] = []

    def read_stderr():
        for line in optimisation.stderr:
            err_lines.append(line)

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    deadline = time.monotonic() + 120
    while not any("generation 2/" in line for line in err_lines):
        assert optimisation.poll() is None, "".join(err_lines)
        assert time.monotonic() < deadline, "no generation 2 within 120 s: " + "".join(err_lines)
        time.sleep(0.05)
    pid = nodes[stage]
    os.kill(pid, signal.SIGSTOP)
    try:
        time.sleep(pause_s)
    finally:
        os.kill(pid, signal.SIGCONT)
    answered: dict = {}
    asker = threading.Thread(target=_timed_request, args=(ros_env, namespace, answered))
    asker.start()
    out, _ = optimisation.communicate(timeout=600)
    reader.join(5)
    asker.join(130)
    stderr = "".join(err_lines)

    request = answered["result"]
    print(f"\n{stage} paused {pause_s} s: a request at the resume answered in "
          f"{answered['seconds']:.2f} s; the optimisation exit {optimisation.returncode}: "
          + (f"best length {json.loads(out)['best_length_m']:.4f} m (undisturbed "
             f"{undisturbed['best_length_m']:.4f} m)" if optimisation.returncode == 0
             else stderr.strip().splitlines()[-1]))
    assert request.returncode == 0, request.stdout + request.stderr
    assert answered["seconds"] <= ANSWER_AFTER_RESUME_S, (
        f"a request sent at the resume was answered after {answered['seconds']:.1f} s")
    if optimisation.returncode == 0:
        result = json.loads(out)
        best = ("best_length_m", "best_objective")
        assert [result[k] for k in best] == [undisturbed[k] for k in best], (result, undisturbed)
    else:
        # Progress lines, then the one line saying why it ended.
        said = [line for line in stderr.splitlines()
                if line.strip() and not line.strip().startswith(("optimising ", "generation "))]
        assert len(said) == 1 and said[0].startswith("humps optimise: "), stderr
    assert launcher.proc.poll() is None, launcher.output
    assert set(node_processes(namespace)) == set(nodes), "a node of the pipeline ended"
