"""A stop signal at any moment of a node's start-up: it stops, promptly, without a traceback.

Two moments were lost before: a node still importing when launch.sh stopped the
pipeline (bash starts background commands with SIGINT ignored, so a SIGINT
before rclpy.init was never heard: the node started up and was killed after
the 10 s grace; a clean-clone CI run failed on it), and a signal landing while
rcl started or the node was built (rclpy's handler shut the context down under
it: RCLError tracebacks).
"""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from processes import processes_in

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BAD = ("Traceback", "RCLError", "Exception ignored")
CONFIG = os.path.join(REPO, "ros_ws", "config")
STAGE_PARAMS = ["--params-file", f"{CONFIG}/vehicle.yaml", "--params-file",
                f"{CONFIG}/driver.yaml", "--params-file", f"{CONFIG}/run.yaml"]


# The SIGTERM twins run in the whole suite; the quick one (-m "not slow") keeps SIGINT's,
# the signal bash's background jobs ignore (the harder case).
@pytest.mark.parametrize("sig", [signal.SIGINT,
                                 pytest.param(signal.SIGTERM, marks=pytest.mark.slow)],
                         ids=["SIGINT", "SIGTERM"])
def test_a_pipeline_stopped_while_its_nodes_import_stops_at_once(ros_env, tmp_path, sig):
    """Every node takes 6 s longer to import (a sitecustomize that sleeps in *_node
    processes); launch.sh is signalled once all four have started, while they import.
    It stops them within 5 s (the grace is 10 s; a node that missed the signal would
    start up after its sleep and be killed then), with its one line and no "did not stop"."""
    (tmp_path / "sitecustomize.py").write_text(textwrap.dedent("""\
        import os, sys, time
        if len(sys.orig_argv) > 1 and os.path.basename(sys.orig_argv[1]).endswith("_node"):
            time.sleep(6.0)
        """))
    env = dict(ros_env, PYTHONPATH=f"{tmp_path}{os.pathsep}{ros_env.get('PYTHONPATH', '')}")
    namespace = f"/importing_{os.getpid()}_{sig.name.lower()}"
    launcher = subprocess.Popen(
        [os.path.join(REPO, "ros_ws", "launch.sh"), "--no-record", "--without", "optimiser",
         "--namespace", namespace, "--log-dir", str(tmp_path / "logs")],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 5.0
    while len(processes_in(namespace)) < 4 and time.monotonic() < deadline:
        assert launcher.poll() is None, launcher.communicate()
        time.sleep(0.05)
    assert len(processes_in(namespace)) == 4, "the four nodes are starting"
    launcher.send_signal(sig)
    sent = time.monotonic()
    out, err = launcher.communicate(timeout=60)
    took = time.monotonic() - sent
    assert launcher.returncode == 0, out + err
    assert took < 5.0, f"{took:.1f} s to stop; {err}"
    assert err.strip().splitlines() == ["humps pipeline stopping (signal)"], err
    assert "pipeline ready" not in out
    assert processes_in(namespace) == []


# Each node class signals its own process while it is being built: before rcl
# creates the node (the base class's constructor), or after the node exists.
SELF_SIGNALLING = """\
import importlib, os, signal, sys
module_name, class_name, moment, sig = sys.argv[1:5]
node_class = getattr(importlib.import_module(module_name), class_name)
build = node_class.__init__
def __init__(self, *args, **kwargs):
    if moment == "before":
        os.kill(os.getpid(), getattr(signal, sig))
    build(self, *args, **kwargs)
    if moment == "after":
        os.kill(os.getpid(), getattr(signal, sig))
    print("built", flush=True)
# In place: main() may hold the class itself (main_for), not look its name up.
node_class.__init__ = __init__
sys.argv[0] = module_name.rsplit(".", 1)[-1]
sys.argv[1:] = ["--ros-args", "-r", "__ns:=" + sys.argv[5]] + sys.argv[6:]
importlib.import_module(module_name).main()
"""

NODES = [
    ("humps_sim.nodes.road_node", "RoadNode", STAGE_PARAMS),
    ("humps_sim.nodes.driver_node", "DriverNode", STAGE_PARAMS),
    ("humps_optimiser.nodes.optimiser_node", "OptimiserNode", STAGE_PARAMS),
    ("humps_sim.nodes.recorder_node", "RecorderNode", None),
    ("humps_sim.nodes.foxglove_bridge", "FoxgloveBridge", ["-p", "port:=0"]),
]


@pytest.mark.parametrize("module_name, class_name, params", NODES,
                         ids=[node[1] for node in NODES])
@pytest.mark.parametrize("moment", ["before", "after"])
@pytest.mark.parametrize("sig", ["SIGINT", pytest.param("SIGTERM", marks=pytest.mark.slow)])
def test_a_signal_while_the_node_is_built_stops_it_cleanly(ros_env, tmp_path, module_name,
                                                          class_name, params, moment, sig):
    """The signal is held until the node exists, then stops it: exit 0, no traceback,
    within 10 s (a node that missed it would spin until the timeout)."""
    if params is None:
        params = ["-p", f"output:={tmp_path / 'session.mcap'}"]
    namespace = f"/built_{os.getpid()}_{class_name.lower()}_{moment}_{sig.lower()}"
    try:
        done = subprocess.run([sys.executable, "-c", SELF_SIGNALLING, module_name, class_name,
                               moment, sig, namespace, *params],
                              env=ros_env, capture_output=True, text=True, timeout=10)
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"still running 10 s after {sig} {moment} it was built: {exc.stderr}")
    output = done.stdout + done.stderr
    assert done.stdout.startswith("built"), output
    assert done.returncode == 0, output
    for bad in BAD:
        assert bad not in output, output


# A node spun by run_node, with nothing of its own to wait for, whose context is shut down
# without its executor being woken (rcl's shutdown alone, not rclpy's, which would wake it):
# what a signal's wake-up consumed before the shutdown leaves.  Only the stop check
# (process.STOP_CHECK_PERIOD_S) ends the wait.
UNWOKEN_SHUTDOWN = """\
import threading, time
import rclpy
from rclpy.node import Node
from humps_sim.nodes import process

class Idle(Node):
    def __init__(self):
        super().__init__("idle_" + str(id(self)))

def shut_down_without_waking():
    time.sleep(1.5)
    print("shutting down", flush=True)
    rclpy.get_default_context().handle.shutdown()

threading.Thread(target=shut_down_without_waking, daemon=True).start()
started = time.monotonic()
code = process.run_node(Idle, [])
print(f"stopped {code} after {time.monotonic() - started:.1f} s", flush=True)
"""


def test_a_shutdown_that_never_woke_the_executor_still_stops_the_node(ros_env):
    try:
        done = subprocess.run([sys.executable, "-c", UNWOKEN_SHUTDOWN], env=ros_env,
                              capture_output=True, text=True, timeout=15)
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"the node still spins 15 s after its context was shut down: {exc.stdout}")
    output = done.stdout + done.stderr
    assert done.returncode == 0, output
    assert "shutting down" in done.stdout and "stopped 0 after" in done.stdout, output
    # 1.5 s to the shutdown, then at most one stop-check period (1 s) and the stop.
    seconds = float(done.stdout.split("stopped 0 after ")[1].split()[0])
    assert seconds < 1.5 + 1.0 + 1.0, output
    for bad in BAD:
        assert bad not in output, output


def test_a_signal_held_while_starting_stops_there_and_an_ignored_one_does_not(ros_env):
    """The hold itself: a SIGTERM that came while the node started ends the start-up with
    StoppedWhileStarting (a KeyboardInterrupt: exit 0), the signal kept held, not left to
    rclpy's handler; a SIGINT the process ignores (a bash background job's) is no stop; and
    a start-up without a signal leaves nothing blocked."""
    import subprocess
    import sys

    code = """
import os, signal
from humps_sim.nodes.process import StoppedWhileStarting, start_up_signals_held
with start_up_signals_held():
    pass
print("unblocked", signal.SIGTERM not in signal.pthread_sigmask(signal.SIG_BLOCK, []))
signal.signal(signal.SIGINT, signal.SIG_IGN)
with start_up_signals_held():
    os.kill(os.getpid(), signal.SIGINT)
print("ignored SIGINT: started")
try:
    with start_up_signals_held():
        os.kill(os.getpid(), signal.SIGTERM)
    print("not stopped")
except StoppedWhileStarting:
    print("stopped, held", signal.SIGTERM in signal.sigpending())
"""
    done = subprocess.run([sys.executable, "-c", code], env=ros_env, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == ["unblocked True", "ignored SIGINT: started",
                                        "stopped, held True"], done.stdout + done.stderr
