"""Bursts: every request gets exactly one answer, in order of arrival, or a clear refusal.

A burst ten times the DDS queue depth (qos.PIPELINE_DEPTH) is published at
once on run_requests by a raw publisher, as a hostile or careless client
would; the road node's gate (nodes/road_node.py) queues it and lets at most
max_runs_in_flight runs into the pipeline, so no later stage can overflow.
With a small max_queued_runs, the requests beyond it are refused at once as
busy, each with its own answer. Short runs keep the test bounded.
"""

import os
import shutil
import threading
import time

import pytest
import yaml
from waiting import wait_for, wait_until

from humps_msgs.msg import ComfortMetrics, RunRequest
from humps_sim.core.params import HumpDesign
from humps_sim.ros import conversions, qos

DESIGN = conversions.design_to_msg(HumpDesign("half_sine", 3.5))
REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


class Burst:
    """A raw publisher of run_requests and a listener of comfort_metrics in ``namespace``."""

    def __init__(self, ros_client, namespace):
        from rclpy.node import Node

        self.node = Node(f"burst_{os.getpid()}_{time.monotonic_ns()}", namespace=namespace)
        self.answers: list[ComfortMetrics] = []
        self.lock = threading.Lock()
        self.publisher = self.node.create_publisher(RunRequest, qos.RUN_REQUESTS,
                                                    qos.RUN_REQUESTS_QOS)
        self.subscription = self.node.create_subscription(
            ComfortMetrics, qos.COMFORT_METRICS, self._on_answer, qos.PIPELINE)
        self.ros_client = ros_client
        ros_client.executor.add_node(self.node)
        wait_until(lambda: self.publisher.get_subscription_count() > 0
                   and self.subscription.get_publisher_count() > 0, 60, "the pipeline to match")

    def _on_answer(self, msg):
        with self.lock:
            self.answers.append(msg)

    def send(self, count, first_id):
        for i in range(count):
            self.publisher.publish(RunRequest(run_id=first_id + i, design=DESIGN,
                                              speed_mps=5.0 + (i % 10), duration_s=0.5,
                                              sample_rate_hz=200.0))
        return list(range(first_id, first_id + count))

    def close(self):
        self.ros_client.executor.remove_node(self.node)
        self.node.destroy_node()


@pytest.mark.slow
def test_a_burst_ten_times_the_queue_depth_is_answered_once_each_in_order(launch_pipeline,
                                                                         ros_client):
    _, namespace = launch_pipeline("--no-record", "--without", "optimiser")
    burst = Burst(ros_client, namespace)
    try:
        count = 10 * qos.PIPELINE_DEPTH
        ids = burst.send(count, 1_000_000)
        # Bounded twice: 900 s in all, and 120 s without a new answer (a lost
        # answer shows in two minutes, not fifteen), then the count and the
        # first missing ids are the failure.
        deadline, seen, progress = time.monotonic() + 900, 0, time.monotonic()
        while len(burst.answers) < count and time.monotonic() < deadline:
            wait_for(lambda s=seen: len(burst.answers) > s, 5)
            if len(burst.answers) > seen:
                seen, progress = len(burst.answers), time.monotonic()
            elif time.monotonic() - progress > 120:
                break
        time.sleep(1.0)   # anything more would be a duplicate
        got = [m.run_id for m in burst.answers]
        missing = sorted(set(ids) - set(got))
        assert len(got) == count, (f"{len(got)} answers to {count} requests; no new answer "
                                   f"for {time.monotonic() - progress:.0f} s; {len(missing)} "
                                   f"missing, the first {missing[:5]}")
        assert got == ids, "answers in the order the requests arrived"
        failed = [m.error_msg for m in burst.answers if not m.success]
        assert not failed, failed[:3]
    finally:
        burst.close()


@pytest.fixture(scope="module")
def small_gate_config(tmp_path_factory):
    config = tmp_path_factory.mktemp("gate_config")
    for name in ("vehicle.yaml", "driver.yaml", "run.yaml", "imu.yaml"):
        shutil.copy(os.path.join(REPO, "ros_ws", "config", name), config / name)
    run = yaml.safe_load((config / "run.yaml").read_text())
    run["/**"]["ros__parameters"]["max_queued_runs"] = 40
    run["/**"]["ros__parameters"]["max_runs_in_flight"] = 4
    (config / "run.yaml").write_text(yaml.safe_dump(run))
    return config


def test_requests_beyond_the_queue_limit_are_refused_as_busy_one_answer_each(
        launch_pipeline, ros_client, small_gate_config):
    _, namespace = launch_pipeline("--no-record", "--without", "optimiser",
                                   "--config", str(small_gate_config))
    burst = Burst(ros_client, namespace)
    try:
        ids = burst.send(400, 2_000_000)
        wait_until(lambda: len(burst.answers) >= 400, 300, "400 answers")
        time.sleep(1.0)
        assert sorted(m.run_id for m in burst.answers) == ids, "exactly one answer each"
        busy = [m for m in burst.answers if not m.success]
        done = [m for m in burst.answers if m.success]
        assert busy and done
        assert all("busy:" in m.error_msg and "limit 40 (max_queued_runs)" in m.error_msg
                   for m in busy), busy[0].error_msg
        # The gate held at most its queue plus what was in the pipeline.
        assert len(done) >= 40
    finally:
        burst.close()
