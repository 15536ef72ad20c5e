"""The Foxglove layout names only topics and fields that a study log holds.

The log is written as the recorder writes one (its LogWriter and schema text),
with the five topics of a few runs, an IMU sample on /imu/data, one of the
comfort node's IMU windows, a GNSS fix on /gnss/fix and one hump crossing
(hump_crossings and its position on hump_crossing_fixes); every message path
in the layout is then looked up in the log's own ros2msg schemas, filters
(``{source==0}``) included.
"""

import json
import re
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "recording"))
from rec_helpers import write_small_log  # noqa: E402

LAYOUT = Path(__file__).resolve().parents[2] / "ros_ws" / "config" / "foxglove" / "humps.json"
PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
              "int32", "uint32", "int64", "uint64", "string", "wstring"}


def study_log(path):
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu

    from humps_msgs.msg import ComfortMetrics
    from humps_sim.io.mcap_writer import LogWriter

    write_small_log(path)  # the pipeline's five topics, three runs
    # The recorder also records /imu/data and the comfort node's IMU windows when an IMU
    # publishes; append them as it would (a second file of the same session).
    imu_path = path.with_name("imu.mcap")
    writer = LogWriter(imu_path)
    t = 1_700_000_100_000_000_000
    imu = writer.add_topic("/imu/data", "sensor_msgs/msg/Imu")
    writer.write(imu, serialize_message(Imu()), t, t)
    metrics = writer.add_topic("/humps/comfort_metrics", "humps_msgs/msg/ComfortMetrics")
    writer.write(metrics, serialize_message(ComfortMetrics(source=ComfortMetrics.SOURCE_IMU)),
                 t + 1, t + 1)
    # A drive's GNSS and the comfort node's crossings with their positions (imu.hump_crossings,
    # imu.navsatfix_topic:=/gnss/fix).
    from sensor_msgs.msg import NavSatFix

    from humps_msgs.msg import HumpCrossing

    fix = writer.add_topic("/gnss/fix", "sensor_msgs/msg/NavSatFix")
    writer.write(fix, serialize_message(NavSatFix(latitude=48.1, longitude=11.5)), t + 2, t + 2)
    crossing = writer.add_topic("/humps/hump_crossings", "humps_msgs/msg/HumpCrossing")
    writer.write(crossing, serialize_message(HumpCrossing(latitude_deg=48.1,
                                                          longitude_deg=11.5)), t + 3, t + 3)
    crossing_fix = writer.add_topic("/humps/hump_crossing_fixes", "sensor_msgs/msg/NavSatFix")
    writer.write(crossing_fix, serialize_message(NavSatFix(latitude=48.1, longitude=11.5)),
                 t + 3, t + 3)
    writer.finish()
    # And a scene of one run, as `humps scene` writes it.
    from humps_sim.apps.scene_log import LoggedRun, SceneOfRun, write_scene
    from humps_sim.core import scene
    from humps_sim.core.params import DriverParams, HumpDesign, RunOptions, VehicleParams

    crossing = scene.crossing_of_run(HumpDesign("circular", 3.5), 20 / 3.6, VehicleParams(),
                                     DriverParams(), RunOptions(duration_s=1.0,
                                                                sample_rate_hz=1000.0))
    scene_path = path.with_name("scene.mcap")
    write_scene(scene_path, SceneOfRun(LoggedRun("/humps", 1), crossing,
                                       "recomputed from the request", "paper"))
    return [path, imu_path, scene_path]


def schemas_of(paths):
    """topic -> {type name -> {field -> field type}} from the logs' schema text alone."""
    from mcap.reader import make_reader

    topics = {}
    for path in paths:
        with open(path, "rb") as handle:
            summary = make_reader(handle).get_summary()
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            assert schema.encoding == "ros2msg"
            topics[channel.topic] = (schema.name, parse_ros2msg(schema.name,
                                                                schema.data.decode()))
    return topics


def parse_ros2msg(name, text):
    """{'pkg/Type': {field: type}} of a schema text with its MSG: sections."""
    types = {}
    sections = re.split(r"\n={80}\nMSG: (\S+)\n", "\n" + text)
    current = name.replace("/msg/", "/")
    bodies = [(current, sections[0])] + list(zip(sections[1::2], sections[2::2]))
    for type_name, body in bodies:
        fields = {}
        pkg = type_name.split("/")[0]
        for line in body.splitlines():
            line = line.split("#")[0].strip()
            if not line or "=" in line.split()[-1] or len(line.split()) < 2:
                continue
            kind, field = line.split()[:2]
            if "=" in field:
                continue  # a constant
            base = re.sub(r"\[.*\]$", "", kind)
            if base not in PRIMITIVES and "/" not in base:
                base = "std_msgs/Header" if base == "Header" else f"{pkg}/{base}"
            fields[field] = base
        types[type_name] = fields
    return types


def message_paths(layout):
    for panel, config in layout["configById"].items():
        for entry in config.get("paths", []):
            yield panel, entry["value"]
        if "xAxisPath" in config:
            yield panel, config["xAxisPath"]["value"]
        if "topicPath" in config:
            yield panel, config["topicPath"]
        for topic in config.get("topics", {}):      # a 3D panel's topics
            yield panel, topic
        if "followTopic" in config:                 # a map panel's
            yield panel, config["followTopic"]
        for topic in config.get("topicColors", {}):
            yield panel, topic


def resolve(topics, path):
    """Check one message path against the schemas; returns the topic or fails."""
    match = re.fullmatch(r"(/[A-Za-z0-9_/]+?)((?:\{[^}]*\})*)((?:\.[A-Za-z0-9_\[\]:]+)*)", path)
    assert match, f"{path!r} is not a message path"
    topic, filters, rest = match.groups()
    assert topic in topics, f"{path}: topic {topic} is not in the study log"
    root, types = topics[topic]
    root = root.replace("/msg/", "/")

    def walk(fields_path):
        kind = root
        for part in fields_path:
            part = re.sub(r"\[.*\]$", "", part)
            assert kind in types, f"{path}: {kind} is primitive, has no field {part}"
            assert part in types[kind], f"{path}: {kind} has no field {part!r}"
            kind = types[kind][part]
        return kind

    for flt in re.findall(r"\{([^}]*)\}", filters):
        field = re.split(r"==|!=|<=|>=|<|>", flt)[0].strip()
        walk(field.split("."))
    walk([p for p in rest.split(".") if p])
    return topic


def test_every_topic_and_field_of_the_layout_is_in_a_study_log(tmp_path):
    layout = json.loads(LAYOUT.read_text())
    topics = schemas_of(study_log(tmp_path / "study.mcap"))
    seen = {resolve(topics, path) for _, path in message_paths(layout)}
    # The panels the README promises.
    assert {"/humps/driver_response", "/humps/vehicle_response", "/humps/comfort_metrics",
            "/imu/data", "/humps/scene", "/humps/scene_head_accelerations", "/gnss/fix",
            "/humps/hump_crossings", "/humps/hump_crossing_fixes"} <= seen
    # The map draws NavSatFix topics only: the drive's fixes and the crossings' positions.
    route_map = layout["configById"]["Map!crossings"]
    assert {topics[t][0] for t in [route_map["followTopic"], *route_map["topicColors"]]} == \
        {"sensor_msgs/msg/NavSatFix"}
    assert set(route_map["topicColors"]) == {"/gnss/fix", "/humps/hump_crossing_fixes"}
    assert layout["configById"]["Table!crossings"]["topicPath"] == "/humps/hump_crossings"
    # The 3D panel draws the scene in its own frame; the head's plot is on the timeline.
    assert layout["configById"]["3D!scene"]["followTf"] == "crossing"
    assert all(p["timestampMethod"] == "headerStamp"
               for p in layout["configById"]["Plot!scenehead"]["paths"])
    # Every panel of the mosaic is configured and every configured panel is shown.
    shown = set(re.findall(r'"([A-Za-z0-9]+![A-Za-z0-9]+)"', json.dumps(layout["layout"])))
    assert shown == set(layout["configById"])


def test_the_check_catches_a_wrong_field(tmp_path):
    topics = schemas_of(study_log(tmp_path / "study.mcap"))
    with pytest.raises(AssertionError, match="has no field 'rms_az_head'"):
        resolve(topics, "/humps/comfort_metrics.rms_az_head")
    with pytest.raises(AssertionError, match="not in the study log"):
        resolve(topics, "/humps/nothing.x")
    with pytest.raises(AssertionError, match="has no field 'sorce'"):
        resolve(topics, "/humps/comfort_metrics{sorce==0}.speed_mps")
    assert resolve(topics, "/humps/comfort_metrics{source==1}.design.length_m")
