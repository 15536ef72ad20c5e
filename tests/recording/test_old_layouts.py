"""Logs written before the lean data path still read; replay refuses what a node would misread.

``tests/data/logs/before_lean_messages.mcap`` was recorded with ``launch.sh --record-series``
before the road excitation travelled as spans and the vehicle response lost its tyre forces
and accelerations to the companion topic (two runs: a circular hump at 30 km/h, a
sinusoidal one at 20 km/h with the seat's DOF and a unilateral tyre, 1 and 1.5 s at 200 and
250 Hz).  Its schemas and type hashes are in the file: the readers decode an earlier layout
with the definition recorded there, and replay (which republishes the bytes under the
installed type) refuses those topics in one line.  ROS-free but for the CLI.
"""

import json
import subprocess
from pathlib import Path

import numpy as np

from humps_sim.io.mcap_reader import open_log
from humps_sim.ros.log_messages import typed_messages

OLD_LOG = Path(__file__).resolve().parents[1] / "data" / "logs" / "before_lean_messages.mcap"


def humps(ros_env, *args):
    return subprocess.run(["humps", *args], env=ros_env, capture_output=True, text=True,
                          timeout=120)


def test_info_reads_and_verifies_an_old_log(ros_env):
    done = humps(ros_env, "info", str(OLD_LOG), "--verify", "--json")
    assert done.returncode == 0, done.stderr
    info = json.loads(done.stdout)
    assert info["verified_messages"] == info["messages"] == 10
    assert {t["name"] for t in info["topics"]} == {
        f"/humps/{t}" for t in ("run_requests", "road_excitation", "vehicle_response",
                                "driver_response", "comfort_metrics")}


def test_analyze_recomputes_an_old_logs_runs_exactly(ros_env):
    done = humps(ros_env, "analyze", str(OLD_LOG), "--json")
    assert done.returncode == 0, done.stderr
    runs = json.loads(done.stdout)["runs"]
    assert len(runs) == 2
    assert all(r["agreement"]["status"] == "exact" and r["source"] == "recomputed"
               for r in runs), runs


def test_an_earlier_layout_is_decoded_by_the_definition_in_the_file():
    log = open_log(OLD_LOG)
    assert {t.name for t in log.earlier_layouts()} == {"/humps/road_excitation",
                                                       "/humps/vehicle_response"}
    responses = [m for _, m in typed_messages(log, ["/humps/vehicle_response"])]
    roads = [m for _, m in typed_messages(log, ["/humps/road_excitation"])]
    for vehicle, road, samples in zip(responses, roads, (201, 376)):
        # The old layout: every series whole, tyre forces and accelerations included.
        assert len(vehicle.body_heave_acceleration_mps2) == samples
        assert len(vehicle.front_tyre_force_n) == samples
        assert vehicle.min_tyre_force_n == min(np.min(vehicle.front_tyre_force_n),
                                               np.min(vehicle.rear_tyre_force_n))
        assert len(road.front_displacement_m) == 2 * samples - 1


def test_replay_of_an_old_log_refuses_in_one_line_naming_the_topic(ros_env):
    done = humps(ros_env, "replay", str(OLD_LOG))
    assert done.returncode != 0
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert "/humps/road_excitation was recorded with an earlier layout" in lines[0]
    assert "--topics" in lines[0]


def test_replay_of_an_old_logs_unchanged_topics_plays(ros_env):
    done = humps(ros_env, "replay", str(OLD_LOG), "--topics", "/humps/driver_response",
                 "/humps/comfort_metrics", "--remap", "/humps:=/old_layout_replay",
                 "--rate", "10", "--quiet")
    assert done.returncode == 0, done.stderr
    assert "replayed 4 messages" in done.stdout
