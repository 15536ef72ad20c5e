"""Bad logs: every command says what is wrong in one line and exits non-zero.

The logs are made here without DDS: a good one with the recorder's writer,
then broken in each way a user meets (missing, truncated, random bytes,
corrupted, an MCAP that is not a ROS 2 log, a log of types this workspace
lacks).
"""

import os
import subprocess

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

from humps_sim.io.mcap_reader import LogError, open_log
from humps_sim.ros.log_messages import typed_messages

COMMANDS = {
    "info": lambda log, tmp: ["humps", "info", str(log)],
    "analyze": lambda log, tmp: ["humps", "analyze", str(log)],
    "replay": lambda log, tmp: ["humps", "replay", str(log), "--wait", "0", "--quiet"],
    "mcap-recover": lambda log, tmp: ["humps", "mcap-recover", str(log), str(tmp / "out.mcap")],
}


def run(args, env):
    return subprocess.run(args, env=env, capture_output=True, text=True, timeout=120)


def assert_one_line_error(proc, *needles):
    assert proc.returncode != 0, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


def last_chunk_of(path, topic_suffix):
    """(offset, length) of the last chunk holding a message of the topic."""
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    ids = {c.id for c in summary.channels.values() if c.topic.endswith(topic_suffix)}
    found = [(i.chunk_start_offset, i.chunk_length) for i in summary.chunk_indexes
             if ids & set(i.message_index_offsets)]
    assert found, f"no chunk holds {topic_suffix}"
    return found[-1]


@pytest.fixture
def broken(small_log, tmp_path):
    data = small_log.read_bytes()
    made = {}

    made["missing"] = tmp_path / "does_not_exist.mcap"
    made["truncated"] = tmp_path / "truncated.mcap"
    made["truncated"].write_bytes(data[: len(data) * 2 // 3])
    made["random"] = tmp_path / "random.mcap"
    made["random"].write_bytes(os.urandom(4096))
    made["empty"] = tmp_path / "empty.mcap"
    made["empty"].write_bytes(b"")

    # A flipped byte in the summary (its CRC catches it: every command reads it).
    # The footer is the 29 bytes before the closing magic; summary_start follows
    # its opcode and length.
    summary_start = int.from_bytes(data[-37 + 9:-37 + 17], "little")
    corrupt = bytearray(data)
    corrupt[summary_start + 20] ^= 0xFF
    made["corrupt_summary"] = tmp_path / "corrupt_summary.mcap"
    made["corrupt_summary"].write_bytes(bytes(corrupt))

    # A flipped byte inside the last run's chunk, which holds a DriverResponse
    # (what analyze and replay read); the runs before it stay recoverable.
    start, length = last_chunk_of(small_log, "driver_response")
    corrupt = bytearray(data)
    corrupt[start + length // 2] ^= 0xFF
    made["corrupt_chunk"] = tmp_path / "corrupt_chunk.mcap"
    made["corrupt_chunk"].write_bytes(bytes(corrupt))

    # A valid MCAP file that is not a ROS 2 log: no profile, JSON messages.
    made["not_ros"] = tmp_path / "not_ros.mcap"
    with open(made["not_ros"], "wb") as f:
        w = Writer(f)
        w.start(profile="", library="test")
        schema = w.register_schema("Thing", "jsonschema", b'{"type": "object"}')
        channel = w.register_channel("/things", "json", schema)
        w.add_message(channel, log_time=1, data=b'{"x": 1}', publish_time=1)
        w.finish()
    return made


BAD_KINDS = [("missing", "no such file"), ("truncated", "truncated or not finished"),
             ("random", "not an MCAP file"), ("empty", "not an MCAP file"),
             ("corrupt_summary", "corrupted"), ("not_ros", "not a ROS 2 log")]
# Recovering a truncated file or one with a corrupted summary is what
# mcap-recover is for (test_recover_of_truncated_and_corrupted_files).
CASES = [(command, kind, needle) for command in sorted(COMMANDS) for kind, needle in BAD_KINDS
         if not (command == "mcap-recover" and kind in ("truncated", "corrupt_summary"))]


@pytest.mark.parametrize("command,kind,needle", CASES)
def test_bad_file_is_one_clear_line(broken, ros_env, tmp_path, command, kind, needle):
    proc = run(COMMANDS[command](broken[kind], tmp_path), ros_env)
    assert_one_line_error(proc, needle, str(broken[kind]))


@pytest.mark.parametrize("command", ["analyze", "replay"])
def test_corrupted_chunk_is_found_by_what_reads_it(broken, ros_env, tmp_path, command):
    proc = run(COMMANDS[command](broken["corrupt_chunk"], tmp_path), ros_env)
    assert_one_line_error(proc, "corrupted", "CRC")


def test_info_verify_reads_every_chunk(broken, small_log, ros_env):
    proc = run(["humps", "info", "--verify", str(broken["corrupt_chunk"])], ros_env)
    assert_one_line_error(proc, "corrupted", "CRC")
    good = run(["humps", "info", "--verify", str(small_log)], ros_env)
    assert good.returncode == 0, good.stderr
    assert "every chunk passes its CRC (15 messages read)" in good.stdout


def test_recover_of_truncated_and_corrupted_files(broken, small_log, ros_env, tmp_path):
    whole = open_log(small_log)
    for kind in ("truncated", "corrupt_chunk", "corrupt_summary"):
        fixed = tmp_path / f"fixed_{kind}.mcap"
        proc = run(["humps", "mcap-recover", str(broken[kind]), str(fixed)], ros_env)
        assert proc.returncode == 0, proc.stderr
        log = open_log(fixed)
        assert 0 < log.message_count <= whole.message_count
        # Every message recovered is one of the original's, in order.
        original = [(r.topic.name, r.log_time, r.data) for r in whole.records()]
        recovered = [(r.topic.name, r.log_time, r.data) for r in log.records()]
        assert recovered == original[:len(recovered)]
        if kind == "corrupt_summary":
            assert len(recovered) == len(original)  # the data section is intact


def test_replay_names_the_missing_types(tmp_path, ros_env):
    path = tmp_path / "foreign.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        for name in ("fake_msgs/msg/Thing", "other_msgs/msg/Widget"):
            schema = w.register_schema(name, "ros2msg", b"int32 x\n")
            channel = w.register_channel(f"/{name.split('/')[-1].lower()}", "cdr", schema,
                                         {"offered_qos_profiles": ""})
            w.add_message(channel, log_time=1, data=b"\x00\x01\x00\x00\x05\x00\x00\x00",
                          publish_time=1)
        w.finish()
    proc = run(["humps", "replay", str(path), "--wait", "0"], ros_env)
    assert_one_line_error(proc, "lacks", "fake_msgs/msg/Thing", "other_msgs/msg/Widget")
    # analyze has nothing of its own to read there: it says so and succeeds.
    proc = run(["humps", "analyze", str(path)], ros_env)
    assert proc.returncode == 0 and "nothing to analyze" in proc.stdout


def test_reader_raises_log_error_not_library_errors(broken):
    for kind in ("missing", "truncated", "random", "empty", "corrupt_summary", "not_ros"):
        with pytest.raises(LogError):
            open_log(broken[kind])
    log = open_log(broken["corrupt_chunk"])
    with pytest.raises(LogError, match="CRC"):
        list(typed_messages(log, [t.name for t in log.topics.values()]))


@pytest.fixture(scope="module")
def imu_import_log(tmp_path_factory, ros_env):
    """A log written by `humps imu-import` (1000 sensor_msgs/Imu messages), made once."""
    tmp_path, n = tmp_path_factory.mktemp("imu_import"), 1000
    rows = ["time_s,ax_mps2,ay_mps2,az_mps2"] + [
        f"{i / 100:.2f},0.01,0.0,{9.80665 + 0.5 * (i % 7) / 7:.5f}" for i in range(n)]
    csv = tmp_path / "imu.csv"
    csv.write_text("\n".join(rows) + "\n")
    out = tmp_path / "imu.mcap"
    proc = run(["humps", "imu-import", str(csv), "--out", str(out)], ros_env)
    assert proc.returncode == 0 and f"wrote {n} sensor_msgs/Imu" in proc.stdout, proc.stderr
    return out


def _with_first_chunk_size(path, value, out):
    """A copy of the log whose first chunk's uncompressed-size field is ``value``."""
    with open(path, "rb") as f:
        first = min(i.chunk_start_offset for i in make_reader(f).get_summary().chunk_indexes)
    data = bytearray(path.read_bytes())
    assert data[first] == 0x06                  # a chunk opens there
    at = first + 9 + 16                         # opcode, length, message start and end times
    original = int.from_bytes(data[at:at + 8], "little")
    data[at:at + 8] = (value(original) % 2 ** 64).to_bytes(8, "little")
    out.write_bytes(bytes(data))
    return out


@pytest.mark.parametrize("log", ["imu-import", "recorded session"])
@pytest.mark.parametrize("size", ["huge", "one more", "one less", "zero"])
def test_recover_keeps_a_chunk_whose_uncompressed_size_alone_is_corrupted(
        log, size, small_log, imu_import_log, ros_env, tmp_path):
    """The size field is only a hint for the decompressor (a reader verifying CRCs reads
    the chunk): every message the reader still verifies is kept, unaltered and in order."""
    source = imu_import_log if log == "imu-import" else small_log
    change = {"huge": lambda s: s + 2 ** 40, "one more": lambda s: s + 1,
              "one less": lambda s: s - 1, "zero": lambda s: 0}[size]
    damaged = _with_first_chunk_size(source, change, tmp_path / "damaged.mcap")
    original = [(r.topic.name, r.log_time, r.data) for r in open_log(source).records()]
    verify = run(["humps", "info", "--verify", str(damaged)], ros_env)
    assert f"every chunk passes its CRC ({len(original)} messages read)" in verify.stdout, \
        verify.stdout + verify.stderr
    fixed = tmp_path / "fixed.mcap"
    proc = run(["humps", "mcap-recover", str(damaged), str(fixed)], ros_env)
    assert proc.returncode == 0, proc.stderr
    recovered = [(r.topic.name, r.log_time, r.data) for r in open_log(fixed).records()]
    assert recovered == original
    assert f"recovered {len(original)} messages of the {len(original)}" in proc.stdout, proc.stdout
    assert "1 chunk(s) had a corrupted length or uncompressed-size field" in proc.stdout


def _ros2_profile_log(path, encoding, with_schema):
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        schema = (w.register_schema("Point", "jsonschema" if encoding == "json" else "ros2msg",
                                    b"{}" if encoding == "json" else b"float64 x\n")
                  if with_schema else 0)
        channel = w.register_channel("/points", encoding, schema)
        w.add_message(channel, log_time=1, data=b'{"x": 1}', publish_time=1)
        w.finish()
    return path


@pytest.mark.parametrize("encoding,with_schema", [("json", True), ("cdr", False)])
def test_recover_of_an_mcap_that_is_not_a_ros2_log_names_the_file(
        encoding, with_schema, ros_env, tmp_path):
    """Profile ros2, but a JSON channel or a CDR channel without a schema."""
    path = _ros2_profile_log(tmp_path / "points.mcap", encoding, with_schema)
    proc = run(COMMANDS["mcap-recover"](path, tmp_path), ros_env)
    assert_one_line_error(proc, str(path), "not a ROS 2 log", "/points")
    assert not (tmp_path / "out.mcap").exists()
