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
from humps_sim.ros import conversions, qos, topics
from humps_sim.ros.pipeline_client import ANSWER_LINK_SETTLE_S, answers_matched

DESIGN = conversions.design_to_msg(HumpDesign("half_sine", 3.5))
REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


class Burst:
    """A raw publisher of run_requests and a listener of comfort_metrics in ``namespace``."""

    def __init__(self, ros_client, namespace, stall=None):
        from rclpy.node import Node

        self.node = Node(f"burst_{os.getpid()}_{time.monotonic_ns()}", namespace=namespace)
        self.answers: list[ComfortMetrics] = []
        self.lock = threading.Lock()
        # Called once, in the first answer's callback: a client whose executor stalls.
        self.stall = stall
        self.publisher = self.node.create_publisher(RunRequest, topics.RUN_REQUESTS,
                                                    qos.RUN_REQUESTS_QOS)
        self.subscription = self.node.create_subscription(
            ComfortMetrics, topics.COMFORT_METRICS, self._on_answer, qos.ANSWERS_QOS)
        self.ros_client = ros_client
        ros_client.executor.add_node(self.node)
        # The comfort node's writer matched, not just any (the road node's refusals
        # come on comfort_metrics too): else its first answers go to no one.
        wait_until(lambda: self.publisher.get_subscription_count() > 0
                   and answers_matched(self.node, self.subscription), 60,
                   "the pipeline to match")
        # Then as long as PipelineClient.connected() waits: we see only our side of each
        # match, and a burst sent before the road node matched our writer (or the comfort
        # node our subscription) lost its first requests or answers (a clean-clone run
        # timed out at 300 s waiting for 1500 answers; the exact-count check allows no
        # resend).
        time.sleep(ANSWER_LINK_SETTLE_S)

    def _on_answer(self, msg):
        if self.stall is not None:
            stall, self.stall = self.stall, None
            stall()
        with self.lock:
            self.answers.append(msg)

    def send(self, count, first_id, duration_s=0.5, sample_rate_hz=200.0):
        for i in range(count):
            self.publisher.publish(RunRequest(run_id=first_id + i, design=DESIGN,
                                              speed_mps=5.0 + (i % 10), duration_s=duration_s,
                                              sample_rate_hz=sample_rate_hz))
        return list(range(first_id, first_id + count))

    def wait_for_answers(self, ids, total_s, quiet_s):
        """Wait for an answer to each of ``ids``, bounded twice: ``total_s`` in all and
        ``quiet_s`` without a new answer (a lost answer shows then, not at the end); then
        the count and the first missing ids are the failure."""
        deadline, seen, progress = time.monotonic() + total_s, 0, time.monotonic()
        while len(self.answers) < len(ids) and time.monotonic() < deadline:
            wait_for(lambda s=seen: len(self.answers) > s, 5)
            if len(self.answers) > seen:
                seen, progress = len(self.answers), time.monotonic()
            elif time.monotonic() - progress > quiet_s:
                break
        time.sleep(1.0)   # anything more would be a duplicate
        got = [m.run_id for m in self.answers]
        missing = sorted(set(ids) - set(got))
        assert len(got) == len(ids), (
            f"{len(got)} answers to {len(ids)} requests; no new answer for "
            f"{time.monotonic() - progress:.0f} s; {len(missing)} missing, the first "
            f"{missing[:5]}")
        return got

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
        got = burst.wait_for_answers(ids, total_s=900, quiet_s=120)
        assert got == ids, "answers in the order the requests arrived"
        failed = [m.error_msg for m in burst.answers if not m.success]
        assert not failed, failed[:3]
    finally:
        burst.close()


@pytest.mark.slow
def test_a_client_that_stops_reading_while_1500_answers_go_by_loses_none(launch_pipeline,
                                                                         ros_client):
    """The gate bounds the runs inside the pipeline, not the answers a client has yet to read.

    One client's callback blocks on its first answer until a second listener (its own
    node, so the executor's other thread serves it) has seen 1500 answers go by, three
    times the run topics' depth: a 500-deep answer history lost the oldest 1000 of them.
    """
    from rclpy.node import Node

    _, namespace = launch_pipeline("--no-record", "--without", "optimiser")
    seen = []
    pace = Node(f"pace_{os.getpid()}_{time.monotonic_ns()}", namespace=namespace)
    listener = pace.create_subscription(ComfortMetrics, topics.COMFORT_METRICS,
                                        lambda m: seen.append(m.run_id), qos.ANSWERS_QOS)
    ros_client.executor.add_node(pace)
    stalled_for = []

    def stall():
        start = time.monotonic()
        wait_for(lambda: len(seen) >= 1500, 240)
        stalled_for.append((time.monotonic() - start, len(seen)))

    burst = Burst(ros_client, namespace, stall=stall)
    try:
        wait_until(lambda: answers_matched(pace, listener), 60, "the listener to match")
        count = 2000
        ids = burst.send(count, 3_000_000)
        # The listener sees every answer go by; the stalled client then has a minute
        # to read its backlog (seconds), so a lost answer fails in a minute, not at 400 s.
        wait_until(lambda: len(seen) >= count, 400, f"{count} answers to the listener")
        wait_for(lambda: len(burst.answers) >= count, 60)
        time.sleep(1.0)
        duration, went_by = stalled_for[0]
        assert went_by >= 1500, f"the stall ended after {duration:.0f} s with {went_by} answers"
        got = [m.run_id for m in burst.answers]
        assert got == ids, f"{len(set(ids) - set(got))} of {count} answers lost"
    finally:
        burst.close()
        ros_client.executor.remove_node(pace)
        pace.destroy_node()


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


@pytest.mark.slow  # 1500 requests at a pipeline of its own: 8 s on a quiet machine
def test_requests_beyond_the_queue_limit_are_refused_as_busy_one_answer_each(
        launch_pipeline, ros_client, small_gate_config):
    _, namespace = launch_pipeline("--no-record", "--without", "optimiser",
                                   "--config", str(small_gate_config))
    burst = Burst(ros_client, namespace)
    try:
        # 1500: more refusals at once than a run topic holds (500), had they gone down
        # the pipeline; they are answered straight on comfort_metrics.  Runs of 8001
        # samples, so that the pipeline is slower than the requests come in and the
        # queue fills (with 101-sample runs a fast pipeline kept up with the road
        # node's intake, and nothing was refused).
        ids = burst.send(1500, 2_000_000, duration_s=4.0, sample_rate_hz=2000.0)
        got = burst.wait_for_answers(ids, total_s=300, quiet_s=60)
        assert sorted(got) == ids, "exactly one answer each"
        busy = [m for m in burst.answers if not m.success]
        done = [m for m in burst.answers if m.success]
        assert busy and done
        assert all("busy:" in m.error_msg and "limit 40 (max_queued_runs)" in m.error_msg
                   for m in busy), busy[0].error_msg
        # The gate held at most its queue plus what was in the pipeline.
        assert len(done) >= 40
    finally:
        burst.close()


@pytest.mark.slow
def test_a_stopped_subscriber_of_the_series_holds_nothing_back(launch_pipeline, ros_client,
                                                                ros_env):
    """vehicle_series is published only while something subscribes; a subscriber that stops
    reading (a `humps topics echo` the user suspended with Ctrl-Z) must not slow the
    pipeline or lose an answer: 1200 runs, more than twice the topic's depth, go by it."""
    import signal
    import subprocess

    _, namespace = launch_pipeline("--no-record", "--without", "optimiser")
    echo = subprocess.Popen(["humps", "topics", "echo", "vehicle_series", "--namespace",
                             namespace, "--max-array", "1", "--timeout", "600"], env=ros_env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    burst = Burst(ros_client, namespace)
    try:
        # The half-car sees the subscriber (graph) before the burst starts.
        assert wait_for(lambda: any(
            info.node_name.startswith("humps_topics")
            for info in ros_client.node.get_subscriptions_info_by_topic(
                f"{namespace}/vehicle_series")), 30), "the echo never subscribed"
        os.kill(echo.pid, signal.SIGSTOP)
        count = 1200
        ids = burst.send(count, 7_000_000)
        got = burst.wait_for_answers(ids, total_s=300, quiet_s=60)
        assert got == ids, "answers in the order the requests arrived"
        assert all(m.success for m in burst.answers)
    finally:
        os.kill(echo.pid, signal.SIGCONT)
        echo.kill()
        echo.wait(10)
        burst.close()
