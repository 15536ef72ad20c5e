"""CSV import, MCAP logs of sensor_msgs/Imu, and the commands that use them."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from humps_sim.io import imu_mcap as mcap_io
from humps_sim.io.imu_csv import CsvError, read_imu_csv

G = 9.80665


def humps(*args, timeout=120):
    exe = shutil.which("humps")
    command = [exe] if exe else [sys.executable, "-m", "humps_sim.cli"]
    return subprocess.run(command + [str(a) for a in args], capture_output=True, text=True,
                          env=dict(os.environ), timeout=timeout)


def write(path, text):
    path.write_text(text)
    return path


def test_default_layout_with_rates(tmp_path):
    csv = write(tmp_path / "d.csv", "time_s,ax_mps2,ay_mps2,az_mps2,gx_radps,gy_radps,gz_radps\n"
                "0.0,0.1,0.2,9.9,0.01,0.02,0.03\n0.01,0.0,0.0,9.81,0,0,0\n")
    d = read_imu_csv(csv)
    # Relative times start at 1e9 s: a zero stamp means "no stamp" in ROS.
    assert d.stamps_ns.tolist() == [10**18, 10**18 + 10_000_000]
    assert d.acceleration[0].tolist() == [0.1, 0.2, 9.9]
    assert d.angular_velocity[0].tolist() == [0.01, 0.02, 0.03]
    assert d.axes_present == "xyz"


def test_columns_units_and_no_header(tmp_path):
    csv = write(tmp_path / "g.csv", "t_ms;acc_z;acc_x\n0;1.0;0.5\n20;1.1;-0.5\n")
    d = read_imu_csv(csv, columns="time_s=t_ms,az_mps2=acc_z,ax_mps2=acc_x", units="g,ms")
    assert d.stamps_ns[1] - d.stamps_ns[0] == 20_000_000
    assert d.acceleration[1].tolist() == pytest.approx([-0.5 * G, 0.0, 1.1 * G])
    assert d.axes_present == "xz" and d.angular_velocity is None
    raw = write(tmp_path / "n.csv", "1700000000.5,0.3\n1700000000.52,0.4\n")
    d = read_imu_csv(raw, columns="time_s=0,az_mps2=1", header=False, units="g")
    assert d.stamps_ns[0] == 1_700_000_000_500_000_000     # absolute times are kept
    assert d.acceleration[:, 2].tolist() == pytest.approx([0.3 * G, 0.4 * G])


def test_no_time_column_uses_the_sample_rate(tmp_path):
    csv = write(tmp_path / "z.csv", "acc_z\n9.8\n9.9\n10.0\n")
    d = read_imu_csv(csv, columns="az_mps2=acc_z", sample_rate_hz=50.0)
    assert np.diff(d.stamps_ns).tolist() == [20_000_000, 20_000_000]


@pytest.mark.parametrize("text,kwargs,needle", [
    ("time_s,ax_mps2,ay_mps2,az_mps2\n0,0,0,9.8\n0.01,0,zero,9.8\n", {},
     ":3: column 'ay_mps2' (ay_mps2) is 'zero', not a number"),
    ("time_s,ax_mps2,ay_mps2,az_mps2\n0,0,0,9.8\n0.01,0,,9.8\n", {}, ":3: column 'ay_mps2'"),
    ("time_s,ax_mps2,ay_mps2,az_mps2\n0,0,0,9.8\n0.01,0\n", {}, ":3: 2 fields"),
    ("acc_z\n9.8\n", {"columns": "az_mps2=acc_z"}, "no time column 'time_s'"),
    ("time_s,az_mps2\n0,9.8\n", {"sample_rate_hz": 50.0}, "use one of them"),
    ("time_s,az\n0,9.8\n", {"columns": "az_mps2=acc"}, "no column 'acc'"),
    ("time_s,az\n0,9.8\n", {"columns": "bz=az"}, "--columns name 'bz'"),
    ("time_s,az_mps2\n0,9.8\n", {"units": "furlong"}, "--units 'furlong'"),
    ("time_s,foo\n0,9.8\n", {}, "no acceleration column"),
    ("time_s,az_mps2\n", {}, "no data rows"),
])
def test_malformed_input_is_one_line_naming_line_and_column(tmp_path, text, kwargs, needle):
    csv = write(tmp_path / "bad.csv", text)
    with pytest.raises(CsvError) as info:
        read_imu_csv(csv, **kwargs)
    assert needle in str(info.value) and "\n" not in str(info.value)


def test_imu_cdr_is_what_rclpy_and_rosbags_read(tmp_path):
    from rclpy.serialization import deserialize_message
    from rosbags.typesys import Stores, get_typestore
    from sensor_msgs.msg import Imu

    d = mcap_io.ImuData(np.array([10**18 + 5, 10**18 + 1_000_000], dtype=np.int64),
                        np.array([[0.1, 0.2, 9.9], [0.3, -0.1, 9.7]]), None, None, "imu_link")
    data = mcap_io.encode_imu(d)
    m = deserialize_message(data[0], Imu)
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == (10**9, 5)
    assert m.header.frame_id == "imu_link" and m.linear_acceleration.z == 9.9
    # REP 145: no gyro and no orientation are marked by -1 in covariance[0].
    assert m.angular_velocity_covariance[0] == -1.0 and m.orientation_covariance[0] == -1.0
    typestore = get_typestore(Stores.ROS2_JAZZY)
    r = typestore.deserialize_cdr(data[1], "sensor_msgs/msg/Imu")
    assert r.linear_acceleration.y == -0.1
    back = mcap_io.decode_imu(data)
    assert np.array_equal(back.stamps_ns, d.stamps_ns) and back.angular_velocity is None


def test_mcap_round_trip_and_the_recording_reader_agrees(tmp_path):
    from humps_sim.io.mcap_reader import open_log

    n = 5000
    rng = np.random.default_rng(0)
    d = mcap_io.ImuData(10**18 + np.arange(n, dtype=np.int64) * 5_000_000,
                        rng.normal(size=(n, 3)) + [0, 0, G], rng.normal(size=(n, 3)), None,
                        "base_imu", "xyz", {"source": "test"})
    path = tmp_path / "log.mcap"
    assert mcap_io.write_imu_mcap(path, d, "/car/imu") == n
    back = mcap_io.read_imu_mcap(path)
    assert np.array_equal(back.stamps_ns, d.stamps_ns)
    assert np.array_equal(back.acceleration, d.acceleration)
    assert np.array_equal(back.angular_velocity, d.angular_velocity)
    assert back.frame_id == "base_imu" and back.source["topic"] == "/car/imu"
    log = open_log(path)
    assert log.topics["/car/imu"].type_name == "sensor_msgs/msg/Imu"
    assert log.topics["/car/imu"].message_count == n
    with pytest.raises(mcap_io.ImuLogError, match="no Imu topic '/imu/data'"):
        mcap_io.read_imu_mcap(path, "/imu/data")


def test_imu_import_and_analyze_commands(tmp_path):
    rate, n = 100.0, 3000
    t = np.arange(n) / rate
    az = 0.6 * np.sin(2 * np.pi * 4.0 * t)
    lines = ["time_s,ax_mps2,ay_mps2,az_mps2"]
    lines += [f"{a!r},0.0,0.0,{z + G!r}" for a, z in zip(t.tolist(), az.tolist())]
    csv = write(tmp_path / "run.csv", "\n".join(lines) + "\n")
    out = tmp_path / "run.mcap"
    proc = humps("imu-import", csv, "--out", out, "--frame-id", "seat_imu")
    assert proc.returncode == 0, proc.stderr
    assert "wrote 3000 sensor_msgs/Imu messages on /imu/data" in proc.stdout
    proc = humps("analyze", out, "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)["imu_summary"]
    for key in ("awx_wd", "awy_wd", "awz_wk", "av", "vdv_z", "crest_factor_z", "mtvv_z",
                "duration_s", "samples", "bad_nan", "bad_stamp", "bad_backwards", "bad_gap"):
        assert key in summary, key
    from humps_sim.core import iso2631 as iso

    ref = iso.seat_metrics(np.zeros(n), np.zeros(n), az, rate)
    assert summary["awz_wk"] == pytest.approx(ref["awz_wk"], rel=1e-9)
    assert summary["vdv_z"] == pytest.approx(ref["vdv_z"], rel=1e-9)
    assert summary["samples"] == n and summary["iso_band_high_hz"] == 45.0
    assert summary["weightings"]["awz_wk"] == "Wk"
    proc = humps("analyze", out)
    assert proc.returncode == 0 and "Wk" in proc.stdout and "Annex C" in proc.stdout
    proc = humps("imu-analyze", csv, "--json", "--window", "10", "--hop", "5")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["imu_summary"]["awz_wk"] == pytest.approx(ref["awz_wk"],
                                                                             rel=1e-9)


@pytest.mark.parametrize("args,needle,code", [
    (["imu-import", "{bad}", "--out", "{out}"], ":3: column 'az_mps2' (az_mps2) is 'x'", 2),
    (["imu-import", "{bad}", "--out", "{out}", "--units", "kg"], "--units 'kg'", 2),
    (["imu-import", "{missing}", "--out", "{out}"], "cannot open", 2),
    (["imu-analyze", "{notmcap}"], "not an MCAP file", 1),
    (["imu-analyze", "{bad}", "--axis-map", "x,x,z"], "axis_map", 2),
])
def test_command_errors_are_one_line(tmp_path, args, needle, code):
    bad = write(tmp_path / "bad.csv", "time_s,ax_mps2,ay_mps2,az_mps2\n0,0,0,9.8\n1,0,0,x\n")
    notmcap = write(tmp_path / "x.mcap", "hello")
    values = {"bad": bad, "out": tmp_path / "o.mcap", "missing": tmp_path / "none.csv",
              "notmcap": notmcap}
    proc = humps(*[a.format(**values) for a in args])
    assert proc.returncode == code, proc.stderr
    assert needle in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_reader_finds_a_topic_declared_mid_chunk_among_others(tmp_path):
    # A recorder declares topics as they appear: the second channel's record sits inside a
    # chunk, after messages of the first, and the two topics' messages interleave.
    from mcap.writer import Writer

    from humps_sim.io import schemas

    rng = np.random.default_rng(1)
    a = mcap_io.ImuData(10**18 + np.arange(300, dtype=np.int64) * 10**7, rng.normal(size=(300, 3)),
                        None, None, "a")
    b = mcap_io.ImuData(10**18 + np.arange(300, dtype=np.int64) * 10**7 + 5,
                        rng.normal(size=(300, 3)), None, None, "bb")
    ma, mb = mcap_io.encode_imu(a), mcap_io.encode_imu(b)
    path = tmp_path / "two.mcap"
    with path.open("wb") as f:
        w = Writer(f)
        w.start("ros2", "test")
        sid = w.register_schema("sensor_msgs/msg/Imu", "ros2msg",
                                schemas.message_definition("sensor_msgs/msg/Imu").encode())
        ca = w.register_channel("/a", "cdr", sid)
        for i in range(100):
            w.add_message(ca, log_time=int(a.stamps_ns[i]), data=ma[i], publish_time=0)
        cb = w.register_channel("/b", "cdr", sid)
        for i in range(100, 300):
            w.add_message(ca, log_time=int(a.stamps_ns[i]), data=ma[i], publish_time=0)
            w.add_message(cb, log_time=int(b.stamps_ns[i]), data=mb[i], publish_time=0)
        w.finish()
    ra, rb = mcap_io.read_imu_mcap(path, "/a"), mcap_io.read_imu_mcap(path, "/b")
    assert np.array_equal(ra.acceleration, a.acceleration)
    assert np.array_equal(rb.acceleration, b.acceleration[100:]) and rb.frame_id == "bb"
    with pytest.raises(mcap_io.ImuLogError, match="several Imu topics"):
        mcap_io.read_imu_mcap(path)


def test_every_missing_column_mapping_is_in_one_line(tmp_path):
    """Two --columns items naming no column, and no time column: all three at once, so a
    user fixes them in one go instead of one per run."""
    csv = write(tmp_path / "phone.csv", "t,acc_x,acc_z\n0,0.1,9.8\n")
    with pytest.raises(CsvError) as info:
        read_imu_csv(csv, columns="ax_mps2=accx,az_mps2=accz,gx_radps=gyro_x")
    message = str(info.value)
    assert "\n" not in message
    for needle in ("--columns ax_mps2=accx: no column 'accx'",
                   "--columns az_mps2=accz: no column 'accz'",
                   "--columns gx_radps=gyro_x: no column 'gyro_x'",
                   "no time column 'time_s'", "no acceleration column",
                   "the header has: t, acc_x, acc_z"):
        assert needle in message, message
    proc = humps("imu-import", csv, "--out", tmp_path / "x.mcap", "--columns",
                 "ax_mps2=accx,az_mps2=accz")
    assert proc.returncode == 2
    [line] = proc.stderr.strip().splitlines()
    assert "no column 'accx'" in line and "no column 'accz'" in line and "time_s" in line


def test_imu_analyze_windows_name_when_the_worst_was(tmp_path):
    """A hump 12 s into a 30 s drive: the worst 4 s window is the one around it."""
    rate = 100.0
    t = np.arange(0, 30, 1 / rate)
    rng = np.random.default_rng(5)
    az = G + 0.05 * rng.standard_normal(t.size)
    bump = (t > 12.0) & (t < 12.6)
    az[bump] += 4.0 * np.sin(np.pi * (t[bump] - 12.0) / 0.6) * np.sin(2 * np.pi * 3 * t[bump])
    rows = "\n".join(f"{a:.4f},0,0,{b:.5f}" for a, b in zip(t, az))
    csv = write(tmp_path / "drive.csv", "time_s,ax_mps2,ay_mps2,az_mps2\n" + rows + "\n")
    proc = humps("imu-analyze", csv, "--window", "4", "--hop", "1")
    assert proc.returncode == 0, proc.stderr
    [line] = [x for x in proc.stdout.splitlines() if "windows of 4 s" in x]
    worst = line.split("the worst at ")[1].split(" s from")[0]
    start, end = (float(x) for x in worst.split("-"))
    assert end - start == pytest.approx(4.0, abs=0.02)
    assert start <= 12.0 and end >= 12.6
    data = json.loads(humps("imu-analyze", csv, "--window", "4", "--hop", "1",
                            "--json").stdout)["imu_summary"]["windows"]
    top = max(data, key=lambda w: w["awz_wk"])
    assert (top["window_start_s"], top["window_end_s"]) == pytest.approx((start, end), abs=0.006)
