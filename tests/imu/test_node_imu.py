"""The comfort node fed with sensor_msgs/Imu over DDS (a real process)."""

import os
import shutil
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from humps_sim.core import chain, imu_head, runner
from humps_sim.core import iso2631 as iso
from humps_sim.core.imu_stream import END_OF_STREAM_FRAME_ID
from humps_sim.core.params import HumpDesign
from humps_sim.io import imu_mcap as mcap_io

G = iso.STANDARD_GRAVITY_MPS2
T0 = 1_000_000_000 * 1_000_000_000
LEVER = 0.3      # the IMU at the pelvis point, 0.3 m behind the CG


@pytest.fixture(scope="module")
def names():
    base = f"/imu_test_{os.getpid()}"
    return {"ns": base, "imu": f"{base}/imu", "metrics": f"{base}/comfort_metrics"}


class NodeProcess:
    """The comfort node as a child process, its output (stdout and stderr) kept in a file."""

    def __init__(self, ros_env, names, log_path):
        exe = shutil.which("comfort_node", path=ros_env.get("PATH"))
        args = [exe, "--ros-args", "-r", f"__ns:={names['ns']}",
                "-p", f"imu_topic:={names['imu']}", "-p", f"imu.position_behind_cg_m:={LEVER}",
                "-p", "imu.window_s:=5.0", "-p", "imu.hop_s:=1.0",
                "-p", "imu.end_timeout_s:=3.0"]
        self.log_path = log_path
        self._log = open(log_path, "w")
        self.proc = subprocess.Popen(args, env=ros_env, stdout=self._log,
                                     stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)

    def output(self) -> str:
        self._log.flush()
        return self.log_path.read_text()

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self._log.close()


class Collector:
    """ComfortMetrics of SOURCE_IMU as they arrive; wait for a summary."""

    def __init__(self, ros_client, topic):
        from humps_msgs.msg import ComfortMetrics
        from humps_sim.ros import qos

        self.messages = []
        self.cond = threading.Condition()
        self.sub = ros_client.node.create_subscription(ComfortMetrics, topic, self._on,
                                                       qos.PIPELINE)

    def _on(self, msg):
        with self.cond:
            self.messages.append(msg)
            self.cond.notify_all()

    def summaries(self):
        return [m for m in self.messages if m.header.frame_id == "imu_summary"]

    def wait_summary(self, count, timeout):
        deadline = time.monotonic() + timeout
        with self.cond:
            while len(self.summaries()) < count:
                left = deadline - time.monotonic()
                if left <= 0:
                    pytest.fail(f"no IMU summary within {timeout} s "
                                f"({len(self.messages)} messages)", pytrace=False)
                self.cond.wait(min(left, 0.5))
        return self.summaries()[count - 1]


@pytest.fixture(scope="module")
def comfort(ros_env, names, ros_client, tmp_path_factory):
    proc = NodeProcess(ros_env, names, tmp_path_factory.mktemp("comfort") / "node.log")
    collector = Collector(ros_client, names["metrics"])
    deadline = time.monotonic() + 30
    while collector.sub.get_publisher_count() == 0:
        if proc.proc.poll() is not None or time.monotonic() > deadline:
            pytest.fail(f"the comfort node did not come up\n{proc.output()}", pytrace=False)
        time.sleep(0.05)
    yield proc, collector
    ros_client.node.destroy_subscription(collector.sub)
    proc.stop()


def simulated_imu():
    """The half-car's motion as the IMU at LEVER reads it: (data, run, seat arrays)."""
    run = runner.run(HumpDesign("circular", 3.5), 30 / 3.6)
    m = run.vehicle
    th, om, al = m.body_pitch_rad, m.body_pitch_rate_radps, m.body_pitch_acceleration_radps2
    az = chain.body_vertical_acceleration(LEVER, m)
    ax = LEVER * (al * np.sin(th) + om * om * np.cos(th))    # d^2/dt^2 of l (1 - cos theta)
    n = az.size
    stamps = T0 + np.arange(n, dtype=np.int64) * 500_000
    acc = np.column_stack([ax, np.zeros(n), az + G])         # REP 145: +g up at rest
    gyro = np.column_stack([np.zeros(n), om, np.zeros(n)])
    return mcap_io.ImuData(stamps, acc, gyro, None, "imu_link"), run, (ax, az)


def test_simulated_vehicle_through_the_node_equals_the_core(comfort, names, ros_env, tmp_path):
    proc, collector = comfort
    data, run, (ax, az) = simulated_imu()
    log = tmp_path / "sim_imu.mcap"
    mcap_io.write_imu_mcap(log, data)
    exe = shutil.which("humps", path=ros_env.get("PATH"))
    command = [exe] if exe else [sys.executable, "-m", "humps_sim.cli"]
    before = len(collector.messages)
    play = subprocess.run(command + ["imu-play", str(log), "--topic", names["imu"]],
                          env=ros_env, capture_output=True, text=True, timeout=90)
    assert play.returncode == 0, play.stderr
    summary = collector.wait_summary(1, 30)
    assert proc.proc.poll() is None
    assert summary.samples == 16001, "samples were lost on the way (best effort under load?)"
    assert summary.source == summary.SOURCE_IMU and summary.success
    assert (summary.bad_nan, summary.bad_stamp, summary.bad_backwards, summary.bad_gap) == (
        0, 0, 0, 0)
    # The core, in-process, on the very arrays: equal but for the (a + g) - g rounding.
    ref = iso.seat_metrics(ax, np.zeros_like(ax), az, 2000.0)
    assert summary.iso_awz_wk_mps2 == pytest.approx(ref["awz_wk"], rel=1e-12)
    assert summary.iso_awx_wd_mps2 == pytest.approx(ref["awx_wd"], rel=1e-9)
    assert summary.iso_vtv_mps2 == pytest.approx(ref["av"], rel=1e-12)
    assert summary.iso_vdv_z_mps175 == pytest.approx(ref["vdv_z"], rel=1e-12)
    # A peak over an r.m.s.: one sample's rounding on top of the sum's (1.1e-12 seen).
    assert summary.iso_crest_factor_z == pytest.approx(ref["crest_factor_z"], rel=1e-11)
    assert summary.iso_mtvv_z_mps2 == pytest.approx(ref["mtvv_z"], rel=1e-10)
    assert summary.iso_band_high_hz == 80.0
    assert summary.iso_comfort_reaction == ref["comfort_reaction"]
    assert summary.rms_az_seat_mps2 == pytest.approx(ref["rms_z"], rel=1e-12)
    # The seat of the simulation is the body at the pelvis point: the same numbers again.
    assert summary.iso_awz_wk_mps2 == pytest.approx(run.metrics.iso.seat_vertical_wk_rms_mps2, rel=1e-12)
    # Windows: 5 s every 1 s, each the core's on its samples.
    weighting = iso.SeatWeighting(2000.0)
    weighted = np.vstack([weighting.process(ax, np.zeros_like(ax), az), weighting.flush()])
    windows = [m for m in collector.messages[before:] if m.header.frame_id == "imu_window"]
    assert len(windows) >= 4
    for w in windows:
        start = int(round(w.window_start_s * 2000.0))
        end = int(round(w.window_end_s * 2000.0)) + 1
        assert w.samples == end - start == 10000
        stats = iso.SeatStats(2000.0)
        stats.add(weighted[start:end], az[start:end])
        assert w.iso_awz_wk_mps2 == pytest.approx(stats.result()["awz_wk"], rel=1e-12)
    # The head, estimated from the two IMU signals, is the simulator's within the
    # estimator's tolerance (tests/imu/test_head_estimator.py: 1 % vertical, 5 %
    # horizontal), and exactly the core estimator's.
    est = imu_head.estimate_head(az, data.angular_velocity[:, 1], 2000.0,
                                 options=imu_head.HeadEstimatorOptions(imu_behind_cg_m=LEVER))
    assert summary.rms_az_head_mps2 == pytest.approx(
        float(np.sqrt(np.mean(est.head_vertical_acceleration_mps2 ** 2))), rel=1e-9)
    assert summary.rms_az_head_mps2 == pytest.approx(run.metrics.head_vertical_rms_mps2, rel=0.01)
    assert summary.rms_ax_head_mps2 == pytest.approx(run.metrics.head_horizontal_rms_mps2, rel=0.05)


def test_every_kind_of_bad_sample_counted_node_alive_good_parts_right(comfort, names,
                                                                     ros_client):
    from sensor_msgs.msg import Imu

    from humps_sim.ros import qos

    proc, collector = comfort
    rate = 200.0
    n1, n2 = 1600, 1200                       # 8 s, a 2 s gap, 6 s
    rng = np.random.default_rng(5)
    t = np.arange(n1 + n2) / rate
    seat = np.column_stack([0.2 * np.sin(2 * np.pi * 1.1 * t), 0.1 * rng.standard_normal(n1 + n2),
                            0.5 * np.sin(2 * np.pi * 4.0 * t) + 0.2 * np.sin(2 * np.pi * 9.0 * t)])
    stamps = T0 + np.arange(n1 + n2, dtype=np.int64) * 5_000_000
    stamps[n1:] += 2_000_000_000
    good = mcap_io.encode_imu(mcap_io.ImuData(stamps, seat + [0, 0, G], None, None, "imu_link"))

    def one(stamp, row):
        return mcap_io.encode_imu(mcap_io.ImuData(np.array([stamp], dtype=np.int64),
                                                  np.array([row], dtype=float), None, None,
                                                  "imu_link"))[0]

    stream = []
    for i, m in enumerate(good):
        stream.append(m)
        if i == 100:
            stream.append(one(stamps[i] + 1, [np.nan, 0.0, G]))       # NaN
        elif i == 200:
            stream.append(one(0, [0.0, 0.0, G]))                       # zero stamp
        elif i == 300:
            stream.append(one(stamps[i], [1.0, 1.0, 1.0]))             # repeated stamp
        elif i == 400:
            stream.append(one(stamps[i - 50], [0.0, 0.0, G]))          # backwards
        elif i == n1 + 100:
            stream.append(one(stamps[i] + 1, [0.0, np.inf, G]))        # infinite
    end = mcap_io.encode_imu(mcap_io.ImuData(stamps[-1:] + 1, np.zeros((1, 3)), None, None,
                                             END_OF_STREAM_FRAME_ID))[0]
    # Best effort as a driver, but deep (as humps imu-play): bursts of 50 into a 5-deep
    # history can be overwritten on a loaded machine, and this test counts every sample.
    pub = ros_client.node.create_publisher(Imu, names["imu"], qos.IMU_INPUT)
    try:
        deadline = time.monotonic() + 20
        while pub.get_subscription_count() == 0:
            assert time.monotonic() < deadline, "the node's IMU subscription did not match"
            time.sleep(0.05)
        time.sleep(0.5)
        count = len(collector.summaries())
        for k in range(0, len(stream), 50):            # ~2.5 kHz, in bursts of 50
            for m in stream[k:k + 50]:
                pub.publish(m)
            time.sleep(0.02)
        for _ in range(3):
            time.sleep(0.02)
            pub.publish(end)
        summary = collector.wait_summary(count + 1, 30)
        assert proc.proc.poll() is None, proc.output()
        assert summary.success and summary.samples == n1 + n2
        assert (summary.bad_nan, summary.bad_stamp, summary.bad_backwards, summary.bad_gap) == (
            2, 2, 1, 1)
        # The good parts: the core on each stretch, merged (the gap is not bridged).
        totals = iso.SeatStats(rate)
        for part in (slice(0, n1), slice(n1, None)):
            w = iso.SeatWeighting(rate)
            x, y, z = seat[part].T
            s = iso.SeatStats(rate)
            s.add(np.vstack([w.process(x, y, z), w.flush()]), z)
            totals.merge(s)
        ref = totals.result()
        assert summary.iso_awz_wk_mps2 == pytest.approx(ref["awz_wk"], rel=1e-10)
        assert summary.iso_awx_wd_mps2 == pytest.approx(ref["awx_wd"], rel=1e-10)
        assert summary.iso_vdv_z_mps175 == pytest.approx(ref["vdv_z"], rel=1e-10)
        assert summary.iso_mtvv_z_mps2 == pytest.approx(ref["mtvv_z"], rel=1e-10)
        windows = [m for m in collector.messages if m.header.frame_id == "imu_window"
                   and m.run_id == summary.run_id]
        gap_from, gap_to = (n1 - 1) / rate, (stamps[n1] - stamps[0]) / 1e9
        assert windows and all(w.window_end_s <= gap_from + 1e-9 or w.window_start_s >= gap_to
                               - 1e-9 for w in windows)
        # Each kind was logged once, then only counted.
        text = proc.output()
        for needle in ("a NaN or infinite value", "a zero time stamp", "equal to the previous",
                       "time going backwards", "a gap in time"):
            assert text.count(needle) == 1, (needle, text)
        # Alive and well: a clean stream afterwards is measured on its own.
        clean = mcap_io.encode_imu(mcap_io.ImuData(stamps[:n1] + 100_000_000_000,
                                                   seat[:n1] + [0, 0, G], None, None, "imu_link"))
        for k in range(0, len(clean), 50):
            for m in clean[k:k + 50]:
                pub.publish(m)
            time.sleep(0.02)
        for _ in range(3):
            time.sleep(0.02)
            pub.publish(end)
        second = collector.wait_summary(count + 2, 30)
        assert second.success and second.samples == n1 and second.run_id == summary.run_id + 1
        assert (second.bad_nan, second.bad_stamp, second.bad_backwards, second.bad_gap) == (
            0, 0, 0, 0)
    finally:
        ros_client.node.destroy_publisher(pub)


def test_imu_yaml_holds_the_nodes_defaults(repo_root):
    """ros_ws/config/imu.yaml is what a user edits: it must name every IMU parameter the
    comfort node declares, at the value the node would use without it."""
    import yaml

    from humps_sim.core.imu_stream import StreamConfig
    from humps_sim.nodes import imu_input

    text = (repo_root / "ros_ws" / "config" / "imu.yaml").read_text()
    params = yaml.safe_load(text)["/**/comfort"]["ros__parameters"]
    assert params["imu_topic"] == imu_input.topics.IMU_TOPIC
    imu = params["imu"]
    defaults = StreamConfig()
    expected = {name.split(".", 1)[1]: getattr(defaults, field)
                for name, (field, _, _) in imu_input._STREAM_PARAMETERS.items()}
    expected["rotation_rpy_deg"] = list(expected["rotation_rpy_deg"])
    expected.update(end_timeout_s=imu_input.DEFAULT_END_TIMEOUT_S,
                    process_period_s=imu_input.DEFAULT_PROCESS_PERIOD_S,
                    hump_crossings=False, navsatfix_topic="", gnss_speed_topic="")
    # Equal dicts: also no key the node does not declare (a typo would silently do nothing).
    assert imu == expected



@pytest.mark.parametrize("params, named", [
    (["imu.navsatfix_topic:=/clash/fix", "imu.gnss_speed_topic:=fix"], "imu.gnss_speed_topic"),
    (["imu_topic:=/clash/imu", "imu.navsatfix_topic:=imu"], "imu.navsatfix_topic")])
def test_two_inputs_on_one_topic_are_one_line_and_exit_2(params, named, ros_env):
    """A topic carries one message type: the live survey's fixes or speeds on another input's
    topic is refused at start-up naming the parameter (rcl's own refusal was a traceback)."""
    import subprocess

    argv = ["comfort_node", "--ros-args", "-r", "__ns:=/clash", "-p", "imu.hump_crossings:=true"]
    for p in params:
        argv += ["-p", p]
    done = subprocess.run(argv, env=ros_env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"comfort_node: error: {named} = "), lines
    assert "(a topic carries one message type)" in lines[0]
