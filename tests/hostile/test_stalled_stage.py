"""A stage paused mid-optimisation (SIGSTOP, then SIGCONT) never wedges the pipeline.

A machine that swaps, a debugger or a laptop's suspend stops a process for
seconds to minutes.  The promises after the resume: the optimisation ends
with the optimum it finds undisturbed (or with one clear line), launch.sh
and every node live on, and a request sent from the moment of the resume is
answered within 10 s.  Each of the four stages is paused for 20 s in turn,
and the comfort node (whose answers feed both the optimiser and the road
node's gate) for 60 s, longer than the default DDS participant lease of
20 s (the workspace's profile sets 120 s).  The 60 s pause runs on a second
pipeline at the same time as the 20 s ones (a paused pipeline costs no CPU),
so the module takes about as long as the 20 s pauses alone.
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
SHORT_PAUSES = [("road_node", 20), ("halfcar_node", 20), ("driver_node", 20),
                ("comfort_node", 20)]
LONG_PAUSE = ("comfort_node", 60)


def _humps(ros_env, *args, timeout=600):
    return subprocess.run(["humps", *args], env=ros_env, capture_output=True, text=True,
                          timeout=timeout)


def _undisturbed(ros_env, namespace) -> dict:
    done = _humps(ros_env, *OPTIMISE, "--namespace", namespace)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def _timed_request(ros_env, namespace, out: dict) -> None:
    started = time.monotonic()
    done = _humps(ros_env, "request", "--preset", "uk_round_top", "--speed-kmh", "25",
                  "--namespace", namespace, "--timeout", "60", timeout=120)
    out["seconds"] = time.monotonic() - started
    out["result"] = done


def pause_during_optimisation(ros_env, namespace, stage, pause_s) -> dict:
    """Start an optimisation, pause ``stage`` after its second generation for ``pause_s``,
    send a request at the resume; what happened (no assertion here)."""
    nodes = node_processes(namespace)
    seen = {"nodes": nodes}
    optimisation = subprocess.Popen(["humps", *OPTIMISE, "--namespace", namespace],
                                    env=ros_env, stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True)
    err_lines: list[str] = []
    out_parts: list[str] = []
    # Each pipe read by a thread of its own (communicate() would race the stderr reader).
    readers = [threading.Thread(target=lambda: err_lines.extend(optimisation.stderr),
                                daemon=True),  # stdout holds the JSON alone (DDS logs to stderr)
               threading.Thread(target=lambda: out_parts.append(optimisation.stdout.read()),
                                daemon=True)]
    for reader in readers:
        reader.start()
    deadline = time.monotonic() + 120
    while not any("generation 2/" in line for line in list(err_lines)):
        if optimisation.poll() is not None or time.monotonic() > deadline:
            optimisation.kill()
            seen["error"] = "no generation 2 within 120 s: " + "".join(err_lines)
            return seen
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
    optimisation.wait(timeout=600)
    for reader in readers:
        reader.join(10)
    seen["out"] = "".join(out_parts)
    asker.join(130)
    seen.update(returncode=optimisation.returncode, stderr="".join(err_lines),
                answered=answered, nodes_after=node_processes(namespace))
    return seen


@pytest.fixture(scope="module")
def pipelines(launch_pipeline, ros_env):
    """Two pipelines (with the recorder, as users run it) and their undisturbed optimum; the
    long pause starts on the second one at once, in a thread, and is checked last."""
    first, first_ns = launch_pipeline()
    second, second_ns = launch_pipeline()
    undisturbed = _undisturbed(ros_env, first_ns)
    long_pause: dict = {}
    thread = threading.Thread(target=lambda: long_pause.update(
        pause_during_optimisation(ros_env, second_ns, *LONG_PAUSE)))
    thread.start()
    yield {"short": (first, first_ns), "long": (second, second_ns, thread, long_pause),
           "undisturbed": undisturbed}
    thread.join(600)


def check(seen: dict, launcher, undisturbed: dict, stage: str, pause_s: int) -> None:
    assert "error" not in seen, seen["error"]
    stderr = seen["stderr"]
    if seen["returncode"] == 0:
        try:
            json.loads(seen["out"])
        except ValueError:
            pytest.fail(f"exit 0 without a JSON result: stdout {seen['out']!r}, stderr {stderr}")
    request = seen["answered"]["result"]
    print(f"\n{stage} paused {pause_s} s: a request at the resume answered in "
          f"{seen['answered']['seconds']:.2f} s; the optimisation exit {seen['returncode']}: "
          + (f"best length {json.loads(seen['out'])['best_length_m']:.4f} m (undisturbed "
             f"{undisturbed['best_length_m']:.4f} m)" if seen["returncode"] == 0
             else stderr.strip().splitlines()[-1]))
    assert request.returncode == 0, request.stdout + request.stderr
    assert seen["answered"]["seconds"] <= ANSWER_AFTER_RESUME_S, (
        f"a request sent at the resume was answered after {seen['answered']['seconds']:.1f} s")
    if seen["returncode"] == 0:
        result = json.loads(seen["out"])
        best = ("best_length_m", "best_objective")
        assert [result[k] for k in best] == [undisturbed[k] for k in best], (result, undisturbed)
    else:
        # Progress lines, then the one line saying why it ended.
        said = [line for line in stderr.splitlines()
                if line.strip() and not line.strip().startswith(("optimising ", "generation "))]
        assert len(said) == 1 and said[0].startswith("humps optimise: "), stderr
        # Not "the pipeline disconnected": the paused node stays in the graph (the
        # workspace's 120 s DDS lease), it only answers late.
        assert "disconnected" not in said[0], said[0]
    assert launcher.proc.poll() is None, launcher.output
    assert set(seen["nodes_after"]) == set(seen["nodes"]), "a node of the pipeline ended"


@pytest.mark.parametrize("stage, pause_s", SHORT_PAUSES)
def test_a_stage_paused_for_20_s_recovers(pipelines, ros_env, stage, pause_s):
    launcher, namespace = pipelines["short"]
    seen = pause_during_optimisation(ros_env, namespace, stage, pause_s)
    check(seen, launcher, pipelines["undisturbed"], stage, pause_s)


def test_the_comfort_node_paused_for_60_s_recovers(pipelines):
    launcher, _, thread, seen = pipelines["long"]
    thread.join(600)
    assert not thread.is_alive(), "the 60 s pause's scenario did not end within 10 minutes"
    check(seen, launcher, pipelines["undisturbed"], *LONG_PAUSE)
