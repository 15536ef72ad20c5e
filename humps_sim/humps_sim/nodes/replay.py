"""``humps replay``: a log's recorded bytes back onto the topics, on time.

Each message is published as the exact CDR bytes that were recorded, at
its recorded log time relative to the first one played (divided by
``rate``), so a node listening computes what it computed live.  QoS: what
matters for delivery is taken from the recorded offers (reliability and
durability, as rosbag2's player does: if every recorded publisher of a
topic offered the same, that, else reliable and volatile); the history is
keep-last ``REPLAY_DEPTH``, deep enough for a burst of runs.  Before the
first message it waits (``wait_s``) until every publisher has matched a
subscriber, and at the end until reliable messages are acknowledged, so
that neither the first nor the last message is lost to discovery.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field

import yaml

from humps_sim.io.mcap_reader import LogError

REPLAY_DEPTH = 500
ACK_TIMEOUT_S = 10.0
PROGRESS_PERIOD_S = 1.0


@dataclass
class ReplayStats:
    messages: int = 0
    loops: int = 0
    topics: dict = field(default_factory=dict)
    wall_s: float = 0.0
    log_s: float = 0.0
    unmatched: list = field(default_factory=list)


def recorded_qos(offered_yaml: str):
    """The QoS to offer again from a topic's recorded ``offered_qos_profiles``."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    reliability, durability = ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE
    try:
        offers = yaml.safe_load(offered_yaml) if offered_yaml else []
    except yaml.YAMLError:
        offers = []
    if isinstance(offers, list) and offers and all(isinstance(o, dict) for o in offers):
        rel = {str(o.get("reliability")) for o in offers}
        dur = {str(o.get("durability")) for o in offers}
        if len(rel) == 1 and len(dur) == 1:
            reliability = {"best_effort": ReliabilityPolicy.BEST_EFFORT,
                           "2": ReliabilityPolicy.BEST_EFFORT}.get(rel.pop(), reliability)
            durability = {"transient_local": DurabilityPolicy.TRANSIENT_LOCAL,
                          "1": DurabilityPolicy.TRANSIENT_LOCAL}.get(dur.pop(), durability)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=REPLAY_DEPTH,
                      reliability=reliability, durability=durability)


def parse_remaps(remaps) -> list[tuple[str, str]]:
    out = []
    for text in remaps or []:
        if ":=" not in text:
            raise LogError(f"--remap {text!r}: expected FROM:=TO (a topic or a namespace)")
        old, new = text.split(":=", 1)
        if not old.startswith("/") or not new.startswith("/"):
            raise LogError(f"--remap {text!r}: both names must be absolute (start with '/')")
        out.append((old.rstrip("/") or "/", new.rstrip("/") or "/"))
    return out


def remap(topic: str, remaps) -> str:
    for old, new in remaps:
        if topic == old:
            return new
        if old == "/" or topic.startswith(old + "/"):
            rest = topic[len(old):] if old != "/" else topic
            return (new.rstrip("/") + rest) if new != "/" else rest
    return topic


def select_topics(logs, topics) -> list[str]:
    present = sorted({name for log in logs for name in log.topics})
    if not topics:
        return present
    unknown = [t for t in topics if t not in present]
    if unknown:
        raise LogError(f"topic(s) not in the log: {', '.join(unknown)} (it has: "
                       f"{', '.join(present) or 'no topic'})")
    return list(dict.fromkeys(topics))


class Progress:
    def __init__(self, stream, total_s: float, rate: float):
        self.stream, self.total_s, self.rate = stream, total_s, rate
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self.last = 0.0

    def update(self, log_s: float, messages: int, loop: int, force: bool = False):
        now = time.monotonic()
        period = 0.2 if self.tty else PROGRESS_PERIOD_S
        if not force and now - self.last < period:
            return
        self.last = now
        pct = 100.0 * log_s / self.total_s if self.total_s > 0 else 100.0
        text = (f"replay: {log_s:7.2f} / {self.total_s:.2f} s ({pct:5.1f} %), {messages} "
                f"messages, rate x{self.rate:g}" + (f", loop {loop + 1}" if loop else ""))
        if self.tty:
            self.stream.write("\r" + text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def done(self):
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def check_decodes(logs, names, first_ns: int = 0) -> int:
    """Decode every message that would be played; LogError naming the first that does not.

    A message that does not decode as its type would reach subscribers as
    garbage (or crash them), so nothing is published unless all of them do.
    Returns the number of messages checked.
    """
    from humps_sim.ros.log_messages import typed_messages

    checked = 0
    for log in logs:
        for record, _ in typed_messages(log, names):
            if record.log_time >= first_ns:
                checked += 1
    return checked


def replay(logs, rate: float = 1.0, loop: bool = False, topics=None,
           start_offset_s: float = 0.0, clock_hz: float | None = None, remaps=(),
           wait_s: float = 2.0, progress_stream=sys.stderr, should_stop=None) -> ReplayStats:
    """Publish the logs' messages on their topics; returns what was played."""
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from humps_sim.io import schemas
    from humps_sim.ros.session import RosSession

    if not rate > 0:
        raise LogError(f"--rate = {rate} is invalid: allowed > 0")
    if not start_offset_s >= 0:
        raise LogError(f"--start-offset = {start_offset_s} is invalid: allowed >= 0")
    if clock_hz is not None and not clock_hz > 0:
        raise LogError(f"--clock = {clock_hz} is invalid: allowed > 0 (Hz)")
    logs = sorted(logs, key=lambda log: log.start_ns)
    names = select_topics(logs, topics)
    missing = sorted({t for log in logs for t in log.missing_types(names)})
    if missing:
        raise LogError("cannot replay: this workspace lacks the type(s) " + ", ".join(missing)
                       + " (build or install the packages that define them)")
    for log in logs:
        for topic in log.earlier_layouts(names):
            raise LogError(
                f"cannot replay {log.path}: {topic.name} was recorded with an earlier layout of "
                f"{topic.type_name} (type hash {topic.type_hash}; this workspace's is "
                f"{schemas.type_hash(topic.type_name)}), which a node would misread; leave it "
                "out with --topics (humps info lists the log's topics)")
    remaps = parse_remaps(remaps)
    start_ns = min(log.start_ns for log in logs if log.message_count) if any(
        log.message_count for log in logs) else 0
    end_ns = max((log.end_ns for log in logs), default=0)
    first_ns = start_ns + int(start_offset_s * 1e9)
    if first_ns > end_ns:
        raise LogError(f"--start-offset {start_offset_s:g} s is past the end of the log "
                       f"({(end_ns - start_ns) / 1e9:.3f} s long)")

    check_decodes(logs, names, first_ns)

    session = RosSession(f"humps_replay_{os.getpid()}")
    node = session.node
    stats = ReplayStats()
    try:
        publishers = {}
        for name in names:
            topic = next(log.topics[name] for log in logs if name in log.topics)
            msg_type = schemas.import_type(topic.type_name)
            publishers[name] = node.create_publisher(msg_type, remap(name, remaps),
                                                     recorded_qos(topic.offered_qos_profiles))
            stats.topics[remap(name, remaps)] = 0
        clock = None
        if clock_hz is not None:
            from rosgraph_msgs.msg import Clock

            clock = node.create_publisher(Clock, "/clock", QoSProfile(
                depth=1, reliability=ReliabilityPolicy.RELIABLE))

        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline and not all(
                p.get_subscription_count() > 0 for p in publishers.values()):
            time.sleep(0.02)
        stats.unmatched = [p.topic_name for p in publishers.values()
                           if p.get_subscription_count() == 0]

        total_s = (end_ns - first_ns) / 1e9
        bar = Progress(progress_stream, total_s, rate) if progress_stream else None
        started = time.monotonic()
        stop = should_stop or (lambda: False)

        def publish_clock(log_ns: int):
            from builtin_interfaces.msg import Time
            from rosgraph_msgs.msg import Clock

            clock.publish(Clock(clock=Time(sec=log_ns // 1_000_000_000,
                                           nanosec=log_ns % 1_000_000_000)))

        while True:
            t0 = time.monotonic()
            next_clock = t0
            for log in logs:
                for record in log.records(names):
                    if record.log_time < first_ns:
                        continue
                    due = t0 + (record.log_time - first_ns) / 1e9 / rate
                    while True:
                        now = time.monotonic()
                        if clock is not None and now >= next_clock:
                            publish_clock(first_ns + int((now - t0) * rate * 1e9))
                            next_clock += 1.0 / clock_hz
                        if now >= due or stop():
                            break
                        wake = min(due, next_clock) if clock is not None else due
                        time.sleep(min(max(wake - now, 0.0), 0.05))
                        if bar:
                            bar.update((time.monotonic() - t0) * rate, stats.messages,
                                       stats.loops)
                    if stop():
                        break
                    publishers[record.topic.name].publish(record.data)
                    stats.messages += 1
                    stats.topics[remap(record.topic.name, remaps)] += 1
                    stats.log_s = (record.log_time - first_ns) / 1e9
                    if bar:
                        bar.update(stats.log_s, stats.messages, stats.loops)
                if stop():
                    break
            if not loop or stop():
                break
            stats.loops += 1
        if bar:
            # One final line; while looping the lines stay rate-limited (a short
            # log loops many times a second).
            bar.update(stats.log_s, stats.messages, stats.loops, force=True)
            bar.done()
        for p in publishers.values():
            if p.get_subscription_count() > 0:
                p.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
        stats.wall_s = time.monotonic() - started
        return stats
    finally:
        session.close()
