"""hump_crossings from a running comfort node while `humps imu-play` streams a drive and its
NavSatFix fixes, each crossing with its position, and the recorder recording them (real
processes over DDS)."""

import os
import shutil
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from positions import metres_apart
from waiting import wait_until

from humps_sim.cli.survey import write_drive_mcap
from humps_sim.core import drive_sim as ds
from humps_sim.core import survey as sv
from humps_sim.core.vehicles import get_vehicle
from humps_sim.io.config_files import vehicle_to_yaml
from humps_sim.io.gnss import GnssTrack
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
    from sensor_msgs.msg import Imu, NavSatFix

    from humps_msgs.msg import HumpCrossing

    namespace = f"/live_survey_{os.getpid()}"
    imu_topic = f"{namespace}/imu"
    fix_topic = f"{namespace}/fix"
    speed_topic = f"{namespace}/vel"
    d = drive()
    track = GnssTrack(T0 + np.round(d.gnss_time_s * 1e9).astype(np.int64), d.latitude_deg,
                      d.longitude_deg, d.altitude_m, d.speed_mps)
    log = tmp_path / "drive.mcap"
    write_drive_mcap(log, T0 + np.round(d.imu_time_s * 1e9).astype(np.int64), d, track, 1.5)
    offline = sv.survey(sv.Recording(d.imu_time_s, d.acceleration), VEHICLE)
    expected = offline.by_kind("raised_crossing")
    assert len(expected) == 2

    params = tmp_path / "vehicle.yaml"
    params.write_text(vehicle_to_yaml(VEHICLE, "bmw_e90"))
    output = tmp_path / "session.mcap"
    recorder = ros_process("recorder_node", "--ros-args", "-r", f"__ns:={namespace}",
                           "-p", f"output:={output}", "-p", f"extra_topics:=['{imu_topic}']",
                           name="recorder_node")
    comfort = ros_process("comfort_node", "--ros-args", "-r", f"__ns:={namespace}",
                "-p", f"imu_topic:={imu_topic}", "-p", "imu.hump_crossings:=true",
                "-p", f"imu.navsatfix_topic:={fix_topic}",
                "-p", f"imu.gnss_speed_topic:={speed_topic}",
                "-p", "imu.head_estimate:=false", "-p", "imu.end_timeout_s:=3.0",
                "--params-file", str(params), name="comfort_node")
    received, first_sample, fixes = [], [], []
    lock = threading.Lock()

    def on_crossing(msg):
        with lock:
            received.append((msg, time.monotonic()))

    def on_fix(msg):
        with lock:
            fixes.append(msg)

    def on_imu(_msg):
        if not first_sample:
            first_sample.append(time.monotonic())

    sub = ros_client.node.create_subscription(HumpCrossing, f"{namespace}/hump_crossings",
                                              on_crossing, qos.PIPELINE)
    imu_sub = ros_client.node.create_subscription(Imu, imu_topic, on_imu, qos.IMU_INPUT)
    fix_sub = ros_client.node.create_subscription(NavSatFix, f"{namespace}/hump_crossing_fixes",
                                                  on_fix, qos.PIPELINE)
    try:
        wait_until(lambda: sub.get_publisher_count() > 0, 60,
                   "the comfort node's hump_crossings publisher")
        exe = shutil.which("humps", path=ros_env.get("PATH"))
        command = [exe] if exe else [sys.executable, "-m", "humps_sim.cli"]
        play = subprocess.run(command + ["imu-play", str(log), "--topic", imu_topic,
                                         "--fix-topic", fix_topic],
                              env=ros_env, capture_output=True, text=True, timeout=120)
        assert play.returncode == 0, play.stderr
        # Every fix up to the last sample, each when its stamp was due.
        due = int(np.sum(track.stamps_ns <= T0 + round(d.imu_time_s[-1] * 1e9)))
        assert f", {due} sensor_msgs/NavSatFix on {fix_topic}" in play.stdout, play.stdout
        wait_until(lambda: len([m for m, _ in received if m.kind == m.KIND_RAISED_CROSSING])
                   >= 2, 15, "two raised crossings on hump_crossings")
        time.sleep(1.0)
        recorder.proc.send_signal(signal.SIGINT)
        assert recorder.wait(timeout=30) == 0, recorder.output()
    finally:
        ros_client.node.destroy_subscription(sub)
        ros_client.node.destroy_subscription(imu_sub)
        ros_client.node.destroy_subscription(fix_sub)
    raised = [(m, at) for m, at in received if m.kind == m.KIND_RAISED_CROSSING]
    assert len(raised) == 2
    for (msg, at), want, hump in zip(raised, expected, d.truth["humps"]):
        start = (msg.start.sec * 10 ** 9 + msg.start.nanosec - T0) / 1e9
        end = (msg.end.sec * 10 ** 9 + msg.end.nanosec - T0) / 1e9
        assert abs(start - want["start_s"]) < 0.05
        assert msg.vdv_z_mps175 > 0 and msg.mtvv_z_mps2 > 0 and msg.comfort_class
        assert msg.band_high_hz == 45.0
        # Its position from the fixes (1 Hz, 1.5 m noise on each axis) at the front axle's
        # impact: the hump's within 5 m (3.3 times the noise).
        assert metres_apart({"latitude_deg": msg.latitude_deg,
                             "longitude_deg": msg.longitude_deg}, hump) < 5.0
        # No speed played: its speed from the two axles' channels, the Imu messages carrying
        # the gyro: within 3 % of the truth's (offline: 0.5 and 0.2 %; the four impacts' timing, without the
        # gyro: 0.6 and 43 %, the table's four ramp edges taken for other impacts).
        assert msg.speed_source == "axle_delay"
        assert abs(msg.speed_mps / hump["speed_mps"] - 1.0) <= 0.03, msg.speed_mps
        # Within 2 s of the end of the crossing's window (its last activity + POST_S), in
        # the stream's time as the node received it (imu-play plays in real time).
        latency = at - (first_sample[0] + end + sv.POST_S)
        assert latency <= 2.0, latency
    # Each positioned crossing also as a NavSatFix (the map's), stamped at its start.
    positioned = [m for m, _ in received if np.isfinite(m.latitude_deg)]
    assert len(positioned) >= 2
    assert [(f.header.stamp.sec, f.header.stamp.nanosec, f.latitude) for f in fixes] == \
        [(m.start.sec, m.start.nanosec, m.latitude_deg) for m in positioned]
    # The recorder took them with the rest of the namespace.
    log_messages = list(typed_messages(open_log(output)))
    recorded = [m for record, m in log_messages
                if record.topic.name == f"{namespace}/hump_crossings"]
    assert len(recorded) == len(received)
    assert [m.start for m in recorded] == [m.start for m, _ in received]
    assert len([m for record, m in log_messages
                if record.topic.name == f"{namespace}/hump_crossing_fixes"]) == len(fixes)

    # Played again with the receiver's speed (imu-play --speed-topic, the node's
    # imu.gnss_speed_topic), twice as fast: a second stream, the same crossings, their
    # speeds from GNSS within the survey's 5 % (offline on this drive, with the gyro: 0.1 and 0.0 %).
    # Before it, hostile fixes and speeds stamped over the first hump (a position off the
    # globe, NaN, a speed of 1e9 m/s, infinite): left out, each kind logged once, so that the
    # crossings' positions and speeds are the good messages' alone.
    from geometry_msgs.msg import TwistStamped

    second = []
    sub = ros_client.node.create_subscription(HumpCrossing, f"{namespace}/hump_crossings",
                                              second.append, qos.PIPELINE)
    bad_fix = ros_client.node.create_publisher(NavSatFix, fix_topic, qos.IMU_INPUT)
    bad_speed = ros_client.node.create_publisher(TwistStamped, speed_topic, qos.IMU_INPUT)
    try:
        wait_until(lambda: sub.get_publisher_count() > 0 and bad_fix.get_subscription_count()
                   > 0 and bad_speed.get_subscription_count() > 0, 30,
                   "the comfort node's hump_crossings publisher and its GNSS subscriptions")
        at = T0 + int(round(d.truth["humps"][0]["front_axle_s"] * 1e9))

        def publish_bad():
            # Best effort, as a receiver's driver publishes: sent again until the node says
            # it took them (a reader just matched may miss the first ones).
            for i, (latitude, speed) in enumerate([(200.0, 1e9), (float("nan"), float("inf")),
                                                   (float("nan"), float("nan"))]):
                fix, vel = NavSatFix(), TwistStamped()
                for m in (fix, vel):
                    m.header.stamp.sec, m.header.stamp.nanosec = divmod(at + i * 10**8, 10**9)
                fix.status.status = fix.status.STATUS_FIX   # Jazzy's default: unknown
                fix.latitude, fix.longitude = latitude, d.longitude_deg[0]
                vel.twist.linear.x = speed
                bad_fix.publish(fix)
                bad_speed.publish(vel)
            time.sleep(0.2)
            return ("m/s (twist.linear) was left out" in comfort.output()
                    and "deg was left out" in comfort.output())

        wait_until(publish_bad, 15, "the comfort node's warnings of the bad fix and speed")
        play = subprocess.run(command + ["imu-play", str(log), "--topic", imu_topic,
                                         "--fix-topic", fix_topic, "--speed-topic",
                                         speed_topic, "--rate", "2"],
                              env=ros_env, capture_output=True, text=True, timeout=120)
        assert play.returncode == 0, play.stderr
        assert f" geometry_msgs/TwistStamped on {speed_topic}" in play.stdout, play.stdout
        wait_until(lambda: len([m for m in second if m.kind == m.KIND_RAISED_CROSSING]) >= 2,
                   15, "two raised crossings of the second stream")
    finally:
        ros_client.node.destroy_subscription(sub)
        ros_client.node.destroy_publisher(bad_fix)
        ros_client.node.destroy_publisher(bad_speed)
    warnings = [line for line in comfort.output().splitlines() if "was left out" in line]
    assert len(warnings) == 2, comfort.output()      # each kind once
    assert any("a speed of 1e+09 m/s (twist.linear) was left out (allowed 0 to 100 m/s)" in w
               for w in warnings), warnings
    assert any("a fix at latitude 200, longitude" in w and "(allowed -90 to 90" in w
               for w in warnings), warnings
    raised = [m for m in second if m.kind == m.KIND_RAISED_CROSSING]
    assert len(raised) == 2 and raised[0].stream_id == received[0][0].stream_id + 1
    for msg, hump in zip(raised, d.truth["humps"]):
        assert msg.speed_source == "gnss"
        assert abs(msg.speed_mps / hump["speed_mps"] - 1.0) <= 0.05, msg.speed_mps
        assert metres_apart({"latitude_deg": msg.latitude_deg,
                             "longitude_deg": msg.longitude_deg}, hump) < 5.0
