"""The comfort node's IMU input: sensor_msgs/Imu in, ComfortMetrics (SOURCE_IMU) out.

A thin wrapper.  The subscription belongs to a helper node that the executor
does not spin: a timer on the comfort node drains it every
``imu.process_period_s`` (raw CDR, no deserialization per sample), decodes
the batch at once and hands it to the ROS-free
``humps_sim.core.imu_stream.ImuStreamProcessor``.  An executor callback per
message costs several times the CPU of draining at 1 kHz and still drops
samples; draining drops none (the best-effort queue is 1000 deep, 100 ms of
1 kHz data waits in it between drains).  ``tests/bench/bench_imu.py``
measures both; the figures are in ``doc/performance.md``.  Its results
are published on ``comfort_metrics``: one message per sliding window
(``header.frame_id = "imu_window"``) and one summary when the stream ends
(``header.frame_id = "imu_summary"``).  The stream ends on an end marker (an
Imu message whose ``header.frame_id`` is ``humps/end_of_stream``; ``humps
imu-play`` sends it) or when no sample came for ``imu.end_timeout_s``.

Nothing here computes: no physics in a node.  Any exception in a batch is
logged and that stream is dropped; the node keeps serving.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
from rcl_interfaces.msg import (
    FloatingPointRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.node import Node
from sensor_msgs.msg import Imu

from humps_sim.core.imu_stream import (
    END_OF_STREAM_FRAME_ID,
    ImuStreamProcessor,
    StreamConfig,
    describe_bad,
)
from humps_sim.core.params import DriverParams, ParameterError, VehicleParams
from humps_sim.core.survey_stream import CrossingStream
from humps_sim.io.imu_mcap import ImuLogError, decode_imu
from humps_sim.nodes.parameters import DataclassParameters
from humps_sim.ros import conversions, qos, topics

_END = END_OF_STREAM_FRAME_ID.encode()
_END_LENGTH = (len(_END) + 1).to_bytes(4, "little")

HUMP_CROSSINGS = "hump_crossings"
HUMP_CROSSING_FIXES = "hump_crossing_fixes"
MAX_PENDING_FIXES = 2000
MAX_GNSS_SPEED_MPS = 100.0
"""A receiver's speed above this (360 km/h) is no car's: left out, as a NaN one is [m/s]."""
DEFAULT_END_TIMEOUT_S = 2.0
# Each batch has a fixed cost, so a shorter period costs more CPU for the same stream
# (tests/bench/bench_imu.py; the figures per period in doc/performance.md).
DEFAULT_PROCESS_PERIOD_S = 0.1

# parameter name -> (StreamConfig field, description with unit, range or None)
_STREAM_PARAMETERS = {
    "imu.sample_rate_hz": ("sample_rate_hz", "rate of the uniform grid the samples are "
                           "resampled onto; 0: the mean of the first 200 regular intervals [Hz]",
                           (0.0, 1e6)),
    "imu.window_s": ("window_s", "length of the sliding window; 0: summary only [s]",
                     (0.0, 3600.0)),
    "imu.hop_s": ("hop_s", "time between the ends of successive windows [s]", (0.001, 3600.0)),
    "imu.max_gap_s": ("max_gap_s", "a longer jump between samples splits the stream "
                      "(counted as a gap, never bridged) [s]", (0.0, 3600.0)),
    "imu.gravity": ("gravity", "gravity in the readings: static (+g along the seat's z, "
                    "REP 145), orientation (the message's quaternion), none [-]", None),
    "imu.gravity_mps2": ("gravity_mps2", "local gravity [m/s^2]", (1.0, 100.0)),
    "imu.axis_map": ("axis_map", "seat axes (x forward, y left, z up) from sensor axes, e.g. "
                     "'x,y,z' or '-y,x,z' [-]", None),
    "imu.rotation_rpy_deg": ("rotation_rpy_deg", "then rotated by roll, pitch, yaw [deg]", None),
    "imu.head_estimate": ("head_estimate", "estimate the driver's head with the 10-DOF model "
                          "[-]", None),
    "imu.position_behind_cg_m": ("imu_behind_cg_m", "IMU position behind the car's centre of "
                                 "gravity (negative: ahead) [m]", (-10.0, 10.0)),
    "imu.highpass_hz": ("highpass_hz", "corner of the high-pass after each integration of the "
                        "head estimate (drift removal) [Hz]", (0.001, 5.0)),
}


class ImuInput:
    """IMU subscription, parameters and publishing for the comfort node."""

    def __init__(self, node, publisher):
        self.node = node
        self.publisher = publisher
        self.log = node.get_logger()
        node.declare_parameter("imu_topic", topics.IMU_TOPIC, ParameterDescriptor(
            type=ParameterType.PARAMETER_STRING, read_only=True,
            description="sensor_msgs/Imu topic to measure (absolute, outside the pipeline's "
                        "namespace) [-]"))
        node.declare_parameter("imu.end_timeout_s", DEFAULT_END_TIMEOUT_S, ParameterDescriptor(
            type=ParameterType.PARAMETER_DOUBLE,
            description="a stream ends when no sample came for this long [s]",
            floating_point_range=[FloatingPointRange(from_value=0.1, to_value=3600.0)]))
        node.declare_parameter("imu.process_period_s", DEFAULT_PROCESS_PERIOD_S,
                               ParameterDescriptor(
                                   type=ParameterType.PARAMETER_DOUBLE, read_only=True,
                                   description="how often the received samples are processed "
                                               "as one batch [s]",
                                   floating_point_range=[FloatingPointRange(from_value=0.005,
                                                                            to_value=10.0)]))
        defaults = StreamConfig()
        for name, (field, text, bounds) in _STREAM_PARAMETERS.items():
            value = getattr(defaults, field)
            descriptor = ParameterDescriptor(description=text)
            if isinstance(value, bool):
                descriptor.type = ParameterType.PARAMETER_BOOL
            elif isinstance(value, str):
                descriptor.type = ParameterType.PARAMETER_STRING
            elif isinstance(value, tuple):
                descriptor.type = ParameterType.PARAMETER_DOUBLE_ARRAY
                value = [float(v) for v in value]
            else:
                descriptor.type = ParameterType.PARAMETER_DOUBLE
                if bounds:
                    descriptor.floating_point_range = [FloatingPointRange(
                        from_value=bounds[0], to_value=bounds[1])]
            node.declare_parameter(name, value, descriptor)
        self.vehicle = DataclassParameters(node, "vehicle", VehicleParams)
        self.driver = DataclassParameters(node, "driver", DriverParams)
        self.config = self._build({})
        node.add_on_set_parameters_callback(self._on_set)
        # Resolved through the comfort node, so that the process's remaps apply to it.
        self.topic = node.resolve_topic_name(node.get_parameter("imu_topic").value)
        self._warm_up()
        self.processor = None
        self._last_arrival = None
        self._logged = set()
        self._streams = 0
        # Not spun: _tick takes its messages (see the module docstring).  Without the
        # process's arguments: a launcher's __node:=comfort would otherwise rename this
        # node too, and the graph would hold two nodes called comfort.
        self.side_node = Node(f"{node.get_name()}_imu_input", namespace=node.get_namespace(),
                              context=node.context, start_parameter_services=False,
                              use_global_arguments=False)
        self.subscription = self.side_node.create_subscription(
            Imu, self.topic, self._unused_callback, qos.IMU_INPUT, raw=True)
        node.declare_parameter("imu.hump_crossings", False, ParameterDescriptor(
            type=ParameterType.PARAMETER_BOOL, read_only=True,
            description="survey the stream and publish each crossing on hump_crossings "
                        "(humps_msgs/HumpCrossing; the speed from the axle delay with the "
                        "vehicle.* parameters' wheelbase) [-]"))
        node.declare_parameter("imu.navsatfix_topic", "", ParameterDescriptor(
            type=ParameterType.PARAMETER_STRING, read_only=True,
            description="sensor_msgs/NavSatFix topic whose fixes give each crossing on "
                        "hump_crossings its position, and publish it on "
                        "hump_crossing_fixes ('': none, nothing subscribed) [-]"))
        node.declare_parameter("imu.gnss_speed_topic", "", ParameterDescriptor(
            type=ParameterType.PARAMETER_STRING, read_only=True,
            description="geometry_msgs/TwistStamped topic of the receiver's speed (the norm "
                        "of twist.linear, as nmea_navsat_driver's vel): with the fixes, each "
                        "crossing's speed from GNSS rather than the axle delay ('': none) "
                        "[-]"))
        self.crossing_publisher = None
        self.crossings = None
        self.fix_subscription = None
        self.speed_subscription = None
        self.fix_publisher = None
        self._pending_fixes = []
        self._pending_speeds = []
        if node.get_parameter("imu.hump_crossings").value:
            from humps_msgs.msg import HumpCrossing

            self.crossing_publisher = node.create_publisher(HumpCrossing, HUMP_CROSSINGS,
                                                            qos.PIPELINE)
            fix_topic = node.get_parameter("imu.navsatfix_topic").value
            speed_topic = node.get_parameter("imu.gnss_speed_topic").value
            _check_distinct_topics({"imu_topic": self.topic, "imu.navsatfix_topic": (
                node.resolve_topic_name(fix_topic) if fix_topic else ""),
                "imu.gnss_speed_topic": (node.resolve_topic_name(speed_topic)
                                         if speed_topic else "")})
            if fix_topic:
                from sensor_msgs.msg import NavSatFix

                self.fix_topic = node.resolve_topic_name(fix_topic)
                # Fixes come at 1-10 Hz: an executor callback each costs nothing.
                self.fix_subscription = node.create_subscription(
                    NavSatFix, self.fix_topic, self._on_fix, qos.IMU_INPUT)
                self.fix_publisher = node.create_publisher(NavSatFix, HUMP_CROSSING_FIXES,
                                                           qos.PIPELINE)
            if speed_topic:
                from geometry_msgs.msg import TwistStamped

                self.speed_topic = node.resolve_topic_name(speed_topic)
                self.speed_subscription = node.create_subscription(
                    TwistStamped, self.speed_topic, self._on_speed, qos.IMU_INPUT)
        period = node.get_parameter("imu.process_period_s").value
        self.timer = node.create_timer(period, self._tick)
        self.log.info(f"IMU input: {self.topic} (best effort, depth {qos.IMU_INPUT.depth}) -> "
                      f"{node.resolve_topic_name(topics.COMFORT_METRICS)}, windows of "
                      f"{self.config.window_s:g} s every {self.config.hop_s:g} s")

    def _warm_up(self) -> None:
        """Run a short synthetic stream once, before subscribing.

        The first batch would otherwise load numba's compiled kernels and
        build the filters, long enough for a 2-4 kHz stream to overflow the
        subscription's queue and lose samples (doc/performance.md, "The IMU
        path").
        """
        started = time.perf_counter()
        n = 300
        stamps = np.int64(10**18) + np.arange(n, dtype=np.int64) * 1_000_000
        acc = np.zeros((n, 3))
        acc[:, 2] = self.config.gravity_mps2
        proc = ImuStreamProcessor(replace(self.config, sample_rate_hz=0.0, window_s=0.2,
                                          hop_s=0.1), self.vehicle.snapshot(),
                                  self.driver.snapshot())
        proc.feed(stamps, acc, np.zeros((n, 3)))
        proc.finish()
        self.log.debug(f"IMU warm-up: {time.perf_counter() - started:.3f} s")

    # -- parameters -------------------------------------------------------------------------
    def _build(self, overrides: dict) -> StreamConfig:
        values = {}
        for name, (field, _, _) in _STREAM_PARAMETERS.items():
            value = overrides.get(name, self.node.get_parameter(name).value)
            values[field] = tuple(value) if field == "rotation_rpy_deg" else value
        return StreamConfig(**values)

    def _on_set(self, parameters) -> SetParametersResult:
        mine = {p.name: p.value for p in parameters if p.name in _STREAM_PARAMETERS}
        if not mine:
            return SetParametersResult(successful=True)
        try:
            candidate = self._build(mine)
        except (ParameterError, TypeError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=f"imu.{exc}")
        self.config = candidate
        self.log.info(f"IMU parameters changed ({', '.join(sorted(mine))}); they apply from "
                      "the next stream")
        return SetParametersResult(successful=True)

    # -- input ------------------------------------------------------------------------------
    def _on_fix(self, msg) -> None:
        # STATUS_NO_FIX (-1): the receiver has no position.
        if msg.status.status < 0:
            return
        if not (abs(msg.latitude) <= 90.0 and abs(msg.longitude) <= 180.0):   # NaN too
            self._once("fix", f"{self.fix_topic}: a fix at latitude {msg.latitude:g}, "
                              f"longitude {msg.longitude:g} deg was left out (allowed -90 to "
                              "90 and -180 to 180 deg); further ones are left out silently")
            return
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self._pending_fixes.append((stamp, msg.latitude, msg.longitude))
        if len(self._pending_fixes) > MAX_PENDING_FIXES:   # no IMU stream to take them
            del self._pending_fixes[:len(self._pending_fixes) // 2]

    def _on_speed(self, msg) -> None:
        v = msg.twist.linear
        speed = math.sqrt(v.x * v.x + v.y * v.y + v.z * v.z)
        if not speed <= MAX_GNSS_SPEED_MPS:     # NaN too: a receiver without a solution
            self._once("speed", f"{self.speed_topic}: a speed of {speed:g} m/s (twist.linear) "
                                f"was left out (allowed 0 to {MAX_GNSS_SPEED_MPS:g} m/s); "
                                "further ones are left out silently")
            return
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self._pending_speeds.append((stamp, speed))
        if len(self._pending_speeds) > MAX_PENDING_FIXES:   # no IMU stream to take them
            del self._pending_speeds[:len(self._pending_speeds) // 2]

    def _take_fixes(self) -> None:
        pending, self._pending_fixes = self._pending_fixes, []
        speeds, self._pending_speeds = self._pending_speeds, []
        if self.crossings is not None and pending:
            self.crossings.add_fixes(np.array([f[0] for f in pending], dtype=np.int64),
                                     [f[1] for f in pending], [f[2] for f in pending])
        if self.crossings is not None and speeds:
            self.crossings.add_speeds(np.array([f[0] for f in speeds], dtype=np.int64),
                                      [f[1] for f in speeds])

    @staticmethod
    def _unused_callback(_data) -> None:
        """Never called: the helper node is not spun; _drain takes the messages."""

    def _drain(self) -> list:
        """Every message waiting in the subscription's queue, as raw CDR, in arrival order."""
        batch = []
        handle = self.subscription.handle
        with handle:
            while True:
                taken = handle.take_message(Imu, True)
                if taken is None:
                    break
                batch.append(taken[0])
        if batch:
            self._last_arrival = time.monotonic()
        return batch

    def destroy(self) -> None:
        self.side_node.destroy_node()

    def _tick(self) -> None:
        try:
            batch = self._drain()
            start = 0
            for i, data in enumerate(batch):
                if data[12:16] == _END_LENGTH and data[16:16 + len(_END)] == _END:
                    self._feed(batch[start:i])
                    self._end("end marker")
                    start = i + 1
            self._feed(batch[start:])
            timeout = self.node.get_parameter("imu.end_timeout_s").value
            if (self.processor is not None and self.processor.active
                    and self._last_arrival is not None
                    and time.monotonic() - self._last_arrival > timeout):
                self._end(f"no sample for {timeout:g} s")
        except Exception as exc:  # noqa: BLE001 - the node must keep serving
            self.log.error(f"IMU stream dropped after an error: {type(exc).__name__}: {exc}")
            self.processor = None

    def _feed(self, messages) -> None:
        if not messages:
            return
        try:
            data = decode_imu(messages)
        except ImuLogError:
            good = []
            for m in messages:
                try:
                    decode_imu([m])
                    good.append(m)
                except ImuLogError as exc:
                    self._once("undecodable", f"IMU: an undecodable message was skipped ({exc}); "
                                              "further ones are skipped silently")
            if not good:
                return
            data = decode_imu(good)
        if self.processor is None:
            self.processor = ImuStreamProcessor(self.config, self.vehicle.snapshot(),
                                                self.driver.snapshot(), self._next_stream_id())
            if self.crossing_publisher is not None:
                self.crossings = CrossingStream(self.vehicle.snapshot())
            self.log.info(f"IMU stream {self.processor.stream_id} started on {self.topic} "
                          f"(frame {data.frame_id!r})")
        orientation = data.orientation if self.config.gravity == "orientation" else None
        proc = self.processor
        results = proc.feed(data.stamps_ns, data.acceleration, data.angular_velocity,
                            orientation)
        # A clock restart inside the batch starts a new stream id in the processor.
        self._streams = max(self._streams, proc.stream_id)
        self._publish(proc, results)
        if self.crossings is not None:
            self._take_fixes()
            self._publish_crossings(proc.stream_id, data.frame_id,
                                    self.crossings.feed(data.stamps_ns, data.acceleration,
                                                        data.angular_velocity))

    def _next_stream_id(self) -> int:
        self._streams += 1
        return self._streams

    def _end(self, reason: str) -> None:
        if self.processor is None:
            return
        proc, self.processor = self.processor, None
        if proc.active:
            self._publish(proc, proc.finish(reason))
        if self.crossings is not None:
            self._take_fixes()
            crossings, self.crossings = self.crossings, None
            self._publish_crossings(proc.stream_id, "", crossings.finish())

    # -- output -----------------------------------------------------------------------------
    def _once(self, key, text) -> None:
        if key not in self._logged:
            self._logged.add(key)
            self.log.warning(text)

    def _publish(self, proc, results) -> None:
        if proc is not None:
            for kind, example in proc.new_bad:
                self.log.warning(f"IMU stream {proc.stream_id}: bad sample ({describe_bad(kind)}, "
                                 f"first at {example}); further ones are counted, not logged")
            proc.new_bad.clear()
            for note in proc.notes:
                self.log.warning(f"IMU stream {proc.stream_id}: {note}")
            proc.notes.clear()
        for result in results:
            sid = result.get("stream_id")
            for text in result.get("warnings", []):
                self._once((sid, text.split(":")[0]), f"IMU stream {sid}: {text}")
            msg = conversions.imu_result_to_msg(result)
            msg.header.stamp = self.node.get_clock().now().to_msg()
            self.publisher.publish(msg)
            if result["kind"] == "summary":
                if result.get("success"):
                    self.log.info(
                        f"IMU stream {sid} ended ({result['reason']}): {result['samples']} "
                        f"samples, {result['duration_s']:.2f} s at {result['sample_rate_hz']:g} "
                        f"Hz, awz {_f(result.get('awz_wk'))} m/s^2 (Wk), av "
                        f"{_f(result.get('av'))} m/s^2, VDV z {_f(result.get('vdv_z'))} "
                        f"m/s^1.75; bad {result['bad']}")
                else:
                    self.log.warning(f"IMU stream {sid} ended ({result['reason']}): "
                                     f"{result.get('message')}")


    def _publish_crossings(self, stream_id: int, frame_id: str, crossings) -> None:
        for c in crossings:
            self.crossing_publisher.publish(crossing_msg(c, stream_id, frame_id,
                                                         self.node.get_clock().now().to_msg()))
            if self.fix_publisher is not None and c["latitude_deg"] is not None:
                self.fix_publisher.publish(crossing_fix_msg(c, frame_id))
            self.log.info(f"IMU stream {stream_id}: crossing {c['index']} ({c['kind']}) at "
                          f"{c['start_ns'] / 1e9:.2f} s, peak {c['peak_mps2']:.2f} m/s^2")


_KINDS = {"raised_crossing": 0, "pothole": 1, "other": 2}


def _nan(value) -> float:
    return float("nan") if value is None else float(value)


def crossing_msg(c: dict, stream_id: int, frame_id: str, stamp):
    """A ``core.survey_stream`` crossing as humps_msgs/HumpCrossing."""
    from builtin_interfaces.msg import Time

    from humps_msgs.msg import HumpCrossing

    msg = HumpCrossing()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.stream_id = int(stream_id)
    msg.index = int(c["index"])
    msg.kind = _KINDS[c["kind"]]
    msg.start = Time(sec=int(c["start_ns"] // 1_000_000_000),
                     nanosec=int(c["start_ns"] % 1_000_000_000))
    msg.end = Time(sec=int(c["end_ns"] // 1_000_000_000),
                   nanosec=int(c["end_ns"] % 1_000_000_000))
    msg.speed_mps = _nan(c["speed_mps"])
    msg.speed_source = c["speed_source"] or ""
    msg.latitude_deg = _nan(c["latitude_deg"])
    msg.longitude_deg = _nan(c["longitude_deg"])
    msg.awz_wk_mps2 = _nan(c["awz_wk_mps2"])
    msg.vdv_z_mps175 = _nan(c["vdv_z_mps175"])
    msg.mtvv_z_mps2 = _nan(c["mtvv_z_mps2"])
    msg.peak_mps2 = _nan(c["peak_mps2"])
    msg.comfort_class = c["comfort_class"] or ""
    msg.band_high_hz = float(c["band"]["wk_covered_hz"][1])
    msg.window_start_s, msg.window_end_s = (float(v) for v in c["window_s"])
    msg.confidence = float(c["confidence"])
    return msg


def _check_distinct_topics(topics: dict) -> None:
    """Each input on a topic of its own (a topic carries one message type): else
    ParameterError naming the later parameter, before rcl refuses the subscription."""
    seen = {}
    for name, topic in topics.items():
        if topic and topic in seen:
            raise ParameterError(name, topic, f"a topic other than {seen[topic]}'s (a topic "
                                              "carries one message type)")
        seen.setdefault(topic, name)


def crossing_fix_msg(c: dict, frame_id: str):
    """A crossing's position as sensor_msgs/NavSatFix, stamped at its front axle's impact
    (what a map panel draws)."""
    from sensor_msgs.msg import NavSatFix, NavSatStatus

    msg = NavSatFix()
    msg.header.stamp.sec = int(c["start_ns"] // 1_000_000_000)
    msg.header.stamp.nanosec = int(c["start_ns"] % 1_000_000_000)
    msg.header.frame_id = frame_id
    msg.status.status = NavSatStatus.STATUS_FIX
    msg.latitude = float(c["latitude_deg"])
    msg.longitude = float(c["longitude_deg"])
    msg.altitude = float("nan")
    msg.position_covariance_type = NavSatFix.COVARIANCE_TYPE_UNKNOWN
    return msg


def _f(value) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.3f}"
