"""hump_crossings from a running comfort node while `humps imu-play` streams a drive, and the
recorder recording them (real processes over DDS)."""

import os
import shutil
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from waiting import wait_until

from humps_sim.core import drive_sim as ds
from humps_sim.core import survey as sv
from humps_sim.core.vehicles import get_vehicle, vehicle_to_yaml
from humps_sim.io import imu_mcap as mcap_io
from humps_sim.io.mcap_reader import open_log
from humps_sim.ros import qos
from humps_sim.ros.log_messages import typed_messages

VEHICLE = get_vehicle("bmw_e90").params
T0 = 1_000_000_000 * 1_000_000_000


def drive():
    route = ds.route_from_dict({
        "humps": [{"at_m": 60, "preset": "uk_round_top", "speed_kmh": 20},
                  {"at_m": 170, "preset": "us_22ft_table", "speed_kmh": 30}],
        "road_class": "B", "length_m": 240, "cruise_speed_kmh": 40, "seed": 4,
        "device": {"rotation_rpy_deg": [8, -4, 60]}})
    return ds.simulate_drive(route, VEHICLE, True)


@pytest.mark.slow
def test_crossings_published_within_2_s_and_recorded(ros_process, ros_client, ros_env,
                                                     tmp_path):
    from sensor_msgs.msg import Imu

    from humps_msgs.msg import HumpCrossing

    namespace = f"/live_survey_{os.getpid()}"
    imu_topic = f"{namespace}/imu"
    d = drive()
    data = mcap_io.ImuData(T0 + np.round(d.imu_time_s * 1e9).astype(np.int64), d.acceleration,
                           d.angular_velocity, None, "imu_link")
    log = tmp_path / "drive.mcap"
    mcap_io.write_imu_mcap(log, data)
    offline = sv.survey(sv.Recording(d.imu_time_s, d.acceleration), VEHICLE)
    expected = offline.by_kind("raised_crossing")
    assert len(expected) == 2

    params = tmp_path / "vehicle.yaml"
    params.write_text(vehicle_to_yaml(VEHICLE, "bmw_e90"))
    output = tmp_path / "session.mcap"
    recorder = ros_process("recorder_node", "--ros-args", "-r", f"__ns:={namespace}",
                           "-p", f"output:={output}", "-p", f"extra_topics:=['{imu_topic}']",
                           name="recorder_node")
    ros_process("comfort_node", "--ros-args", "-r", f"__ns:={namespace}",
                "-p", f"imu_topic:={imu_topic}", "-p", "imu.hump_crossings:=true",
                "-p", "imu.head_estimate:=false", "-p", "imu.end_timeout_s:=3.0",
                "--params-file", str(params), name="comfort_node")
    received, first_sample = [], []
    lock = threading.Lock()

    def on_crossing(msg):
        with lock:
            received.append((msg, time.monotonic()))

    def on_imu(_msg):
        if not first_sample:
            first_sample.append(time.monotonic())

    sub = ros_client.node.create_subscription(HumpCrossing, f"{namespace}/hump_crossings",
                                              on_crossing, qos.PIPELINE)
    imu_sub = ros_client.node.create_subscription(Imu, imu_topic, on_imu, qos.IMU_INPUT)
    try:
        wait_until(lambda: sub.get_publisher_count() > 0, 60,
                   "the comfort node's hump_crossings publisher")
        exe = shutil.which("humps", path=ros_env.get("PATH"))
        command = [exe] if exe else [sys.executable, "-m", "humps_sim.cli"]
        play = subprocess.run(command + ["imu-play", str(log), "--topic", imu_topic],
                              env=ros_env, capture_output=True, text=True, timeout=120)
        assert play.returncode == 0, play.stderr
        wait_until(lambda: len([m for m, _ in received if m.kind == m.KIND_RAISED_CROSSING])
                   >= 2, 15, "two raised crossings on hump_crossings")
        time.sleep(1.0)
        recorder.proc.send_signal(signal.SIGINT)
        assert recorder.wait(timeout=30) == 0, recorder.output()
    finally:
        ros_client.node.destroy_subscription(sub)
        ros_client.node.destroy_subscription(imu_sub)
    raised = [(m, at) for m, at in received if m.kind == m.KIND_RAISED_CROSSING]
    assert len(raised) == 2
    for (msg, at), want in zip(raised, expected):
        start = (msg.start.sec * 10 ** 9 + msg.start.nanosec - T0) / 1e9
        end = (msg.end.sec * 10 ** 9 + msg.end.nanosec - T0) / 1e9
        assert abs(start - want["start_s"]) < 0.05
        assert msg.vdv_z_mps175 > 0 and msg.mtvv_z_mps2 > 0 and msg.comfort_class
        assert msg.band_high_hz == 45.0 and np.isnan(msg.latitude_deg)
        # Within 2 s of the end of the crossing's window (its last activity + POST_S), in
        # the stream's time as the node received it (imu-play plays in real time).
        latency = at - (first_sample[0] + end + sv.POST_S)
        assert latency <= 2.0, latency
    # The recorder took them with the rest of the namespace.
    recorded = [m for record, m in typed_messages(open_log(output))
                if record.topic.name == f"{namespace}/hump_crossings"]
    assert len(recorded) == len(received)
    assert [m.start for m in recorded] == [m.start for m, _ in received]
