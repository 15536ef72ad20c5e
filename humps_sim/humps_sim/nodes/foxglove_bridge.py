"""Foxglove bridge: the pipeline's topics, live, over the Foxglove WebSocket protocol.

The protocol is the Foxglove SDK's (PyPI ``foxglove-sdk``): its Rust server
does the handshake, the advertising, the subscriptions and the sending on
its own threads, with a bounded outbox per client.  It was chosen over
``foxglove-websocket`` because that package is deprecated in favour of the
SDK, and because the SDK is what foxglove_bridge 3.x itself is built on, so
this bridge speaks to exactly the clients that one does.  The node is
thin: it discovers topics as the recorder does (every topic under the
namespace, and ``/imu/data``), advertises each as a channel with encoding
``cdr``, schema encoding ``ros2msg``, the schema name
``humps_msgs/msg/ComfortMetrics`` and the same schema text the recorder
writes into MCAP (:mod:`humps_sim.io.schemas`), and hands the raw CDR bytes
of each message to the SDK without decoding them.

* DDS subscriptions exist only while some client subscribes to the channel
  (created on the first subscriber, destroyed with the last).  Clients'
  subscribe and unsubscribe frames only update who subscribes to what; every
  ``SUBSCRIPTION_APPLY_PERIOD_S`` the node applies the net state per channel,
  so a client that subscribes and unsubscribes thousands of times a second
  costs at most one DDS subscription change per channel and period, not one
  per frame (creating and destroying a DDS reader takes milliseconds).
* A client that changes more than ``FLOOD_CHANGES_PER_S`` subscriptions within
  one second is flooding: the node logs it once, by client id, and from then on
  its subscriptions count for nothing on DDS (the SDK offers no way to close
  one client's connection; the client keeps what other clients' subscriptions
  bring).  No client needs that many: the Foxglove app changes one
  subscription per channel when a layout changes.
* A slow or stalled client cannot slow the pipeline: the SDK's ``log`` never
  blocks; it queues into each client's outbox of ``client_queue_messages``
  messages, dropping the oldest when that is full.  The SDK reports a full
  outbox (at most once every 30 s); the node logs each report as a warning
  and counts them per client, and says so again when the client leaves.
* Large series (about 1 MB a run) go through unchanged unless
  ``large_message_max_rate_hz`` > 0, which then limits each topic whose
  messages exceed ``large_message_bytes`` to that rate (the others
  are never throttled).

Subprotocol: the SDK accepts a client that offers ``foxglove.sdk.v1``
(alone or with ``foxglove.websocket.v1``, as the Foxglove app does); a
client offering only ``foxglove.websocket.v1`` is refused with HTTP 400,
as foxglove_bridge 3.x refuses it.
"""

from __future__ import annotations

import collections
import functools
import logging
import os
import sys
import threading
import time

import rclpy
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor, ParameterType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from humps_sim.core.errors import HumpsError
from humps_sim.io import schemas
from humps_sim.nodes.process import start_up_signals_held, stopped_quietly, try_shutdown
from humps_sim.nodes.readiness import ReadyReporter
from humps_sim.ros.qos import adapted_qos
from humps_sim.ros.topics import is_hidden

DISCOVERY_PERIOD_S = 0.5
# Clients' subscription changes are applied, net per channel, this often.
SUBSCRIPTION_APPLY_PERIOD_S = 0.1
# A client changing more subscriptions than this within one second is flooding.
FLOOD_CHANGES_PER_S = 1000
# DDS history of each of the bridge's subscriptions: a burst of runs waits here while the
# bridge takes them; beyond it DDS drops the oldest (counted from sequence-number gaps).
SUBSCRIPTION_DEPTH = 50


class BridgeError(HumpsError):
    """A configuration problem or a port that cannot be had (one line, exit 1)."""


class _SdkLog(logging.Handler):
    """The SDK's log records into the node's log; full outboxes counted per client."""

    def __init__(self, node: "FoxgloveBridge"):
        super().__init__(logging.INFO)
        self.node = node

    def emit(self, record: logging.LogRecord) -> None:
        text = record.getMessage()
        logger = self.node.get_logger()
        if text.startswith("outbox for client") and text.endswith("full"):
            address = text[len("outbox for client"):-len("full")].strip()
            with self.node.lock:
                self.node.outbox_full[address] += 1
                count = self.node.outbox_full[address]
            logger.warning(f"client {address} is not keeping up: its outbox of "
                           f"{self.node.queue_size} messages is full, the oldest are dropped "
                           f"(report {count} for this client; the SDK reports at most every "
                           "30 s)")
        elif record.levelno >= logging.WARNING:
            logger.warning(f"foxglove: {text}")
        elif "Registered client" in text or "Unregistered client" in text:
            logger.info(f"foxglove: {text}")


class _Listener:
    """The SDK's server listener: called on its threads, so it only queues work."""

    def __init__(self, node: "FoxgloveBridge"):
        self.node = node

    def on_subscribe(self, client, channel) -> None:
        self.node.note_subscription(client.id, channel.id, True)

    def on_unsubscribe(self, client, channel) -> None:
        self.node.note_subscription(client.id, channel.id, False)


class FoxgloveBridge(Node):
    def __init__(self):
        super().__init__("foxglove")
        import foxglove

        self._foxglove = foxglove
        p = self._declare
        self.address = p("address", "127.0.0.1", ParameterType.PARAMETER_STRING,
                         "address to listen on; 0.0.0.0 for every interface [-]")
        self.port = p("port", 8765, ParameterType.PARAMETER_INTEGER,
                      "TCP port to listen on; 0: any free port [1]", integer=(0, 65535))
        prefix = p("namespace_prefix", "", ParameterType.PARAMETER_STRING,
                   "serve every topic under this namespace; empty: the node's own [-]")
        extra = p("extra_topics", ["/imu/data"], ParameterType.PARAMETER_STRING_ARRAY,
                  "topics served as well, wherever they are [-]")
        self.queue_size = p("client_queue_messages", 64, ParameterType.PARAMETER_INTEGER,
                            "outbox of each client: messages held for a slow client before "
                            "the oldest are dropped [1]", integer=(1, 100000))
        self.large_bytes = p("large_message_bytes", 65536, ParameterType.PARAMETER_INTEGER,
                             "a message this large or larger is a large one (the run series) "
                             "[B]", integer=(1, 1 << 31))
        self.large_rate_hz = p("large_message_max_rate_hz", 0.0,
                               ParameterType.PARAMETER_DOUBLE,
                               "send large messages of one topic at most this often; 0: all "
                               "of them [Hz]")
        if self.large_rate_hz < 0:
            raise BridgeError(f"large_message_max_rate_hz = {self.large_rate_hz:g} is invalid: "
                              "allowed >= 0")
        ns = prefix or self.get_namespace()
        self.prefix = "/" + ns.strip("/") if ns.strip("/") else "/"
        self.extra_topics = {self.resolve_topic_name(t) for t in extra if t}

        self.lock = threading.Lock()           # the fields the SDK's threads touch
        self.outbox_full = collections.Counter()
        self._subscribers: dict[int, set[int]] = collections.defaultdict(set)
        self._dirty: set[int] = set()                # channels whose subscribers changed
        self._change_window: dict[int, tuple[float, int]] = {}  # client -> (start, changes)
        self.flooding: set[int] = set()              # clients whose subscriptions are ignored
        self._flood_notes: list[tuple[int, int]] = []  # (client, changes) not yet logged

        self._fox_context = foxglove.Context()
        self._channels: dict[str, object] = {}      # topic -> foxglove Channel
        self._topic_of: dict[int, str] = {}          # channel id -> topic
        self._types: dict[str, str] = {}
        self._skipped: set[str] = set()
        self._subs: dict[str, object] = {}           # topic -> rclpy subscription
        self._last_large: dict[str, float] = {}
        self.received = collections.Counter()        # topic -> messages taken from DDS
        self.sent = collections.Counter()            # topic -> messages handed to the SDK
        self.throttled = collections.Counter()
        self.dds_lost = collections.Counter()        # topic -> messages DDS dropped for us
        self._last_seq: dict[str, int] = {}

        self._sdk_log = _SdkLog(self)
        sdk_logger = logging.getLogger("foxglove")
        sdk_logger.addHandler(self._sdk_log)
        sdk_logger.setLevel(logging.INFO)
        sdk_logger.propagate = False
        try:
            self.server = foxglove.start_server(
                name=f"humps {self.prefix}", host=self.address, port=self.port,
                server_listener=_Listener(self), supported_encodings=["cdr"],
                context=self._fox_context, message_backlog_size=self.queue_size)
        except RuntimeError as exc:
            # Nothing of the SDK may call back into this half-built node from here on.
            sdk_logger.removeHandler(self._sdk_log)
            reason = str(exc).removeprefix("FoxgloveError: ")
            raise BridgeError(f"cannot listen on {self.address}:{self.port}: {reason}"
                              + (" (another bridge or program has it; choose another with "
                                 "--foxglove-port)" if "in use" in reason else "")) from None
        self.url = f"ws://{self.address}:{self.server.port}"
        self.ready = ReadyReporter(self)
        self.create_timer(DISCOVERY_PERIOD_S, self._discover)
        self.create_timer(SUBSCRIPTION_APPLY_PERIOD_S, self._apply_subscriptions)
        self._discover()
        self.get_logger().info(
            f"foxglove bridge: serving every topic under {self.prefix}"
            + (f" and {', '.join(sorted(self.extra_topics))}" if self.extra_topics else "")
            + f" on {self.url} (Foxglove SDK {self._sdk_version()}; outbox "
            f"{self.queue_size} messages per client"
            + (f"; large messages at most {self.large_rate_hz:g} Hz per topic"
               if self.large_rate_hz > 0 else "") + ")")

    @staticmethod
    def _sdk_version() -> str:
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version("foxglove-sdk")
        except PackageNotFoundError:
            return "?"

    def _declare(self, name, default, kind, description, integer=None):
        descriptor = ParameterDescriptor(description=description, type=kind, read_only=True)
        if integer is not None:
            descriptor.integer_range = [IntegerRange(from_value=integer[0], to_value=integer[1],
                                                     step=0)]
        return self.declare_parameter(name, default, descriptor).value

    # -- topics -> channels ------------------------------------------------------------
    def _wanted(self, topic: str) -> bool:
        if topic in self.extra_topics:
            return True
        if is_hidden(topic):
            return False
        return self.prefix == "/" or topic.startswith(self.prefix + "/")

    def _discover(self) -> None:
        present = set()
        for topic, types in self.get_topic_names_and_types():
            if topic in self._skipped or not self._wanted(topic):
                continue
            present.add(topic)
            if topic in self._channels:
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            type_name = publishers[0].topic_type if publishers else types[0]
            try:
                schemas.import_type(type_name)
                definition = schemas.message_definition(type_name)
            except schemas.SchemaError as exc:
                self._skipped.add(topic)
                self.get_logger().warning(f"not serving {topic}: {exc}")
                continue
            channel = self._foxglove.Channel(
                topic, message_encoding="cdr", context=self._fox_context,
                schema=self._foxglove.Schema(name=type_name, encoding="ros2msg",
                                             data=definition.encode()))
            self._channels[topic] = channel
            self._topic_of[channel.id()] = topic
            self._types[topic] = type_name
            self.get_logger().info(f"advertising {topic} ({type_name})")
        for topic in [t for t in self._channels if t not in present]:
            # Gone from the graph (its nodes stopped): clients see it unadvertised.
            channel = self._channels.pop(topic)
            self._topic_of.pop(channel.id(), None)
            self._unsubscribe_dds(topic)
            channel.close()
            self.get_logger().info(f"{topic} left the graph; unadvertised")

    # -- client subscriptions ------------------------------------------------------------
    def note_subscription(self, client: int, channel_id: int, subscribed: bool) -> None:
        """A client's subscribe or unsubscribe, on the SDK's thread: noted, applied later."""
        now = time.monotonic()
        with self.lock:
            if client in self.flooding:
                return
            start, changes = self._change_window.get(client, (now, 0))
            if now - start >= 1.0:
                start, changes = now, 0
            changes += 1
            self._change_window[client] = (start, changes)
            if changes > FLOOD_CHANGES_PER_S:
                self.flooding.add(client)
                self._change_window.pop(client, None)
                self._flood_notes.append((client, changes))
                for channel, clients in self._subscribers.items():
                    if client in clients:
                        clients.discard(client)
                        self._dirty.add(channel)
                return
            clients = self._subscribers[channel_id]
            if subscribed:
                clients.add(client)
            else:
                clients.discard(client)
            self._dirty.add(channel_id)

    def _apply_subscriptions(self) -> None:
        """The net state of each changed channel onto DDS: one change per channel at most."""
        now = time.monotonic()
        with self.lock:
            # Windows a second old are over: a client that left leaves nothing behind.
            for client in [c for c, (start, _) in self._change_window.items()
                           if now - start >= 1.0]:
                del self._change_window[client]
            if not self._dirty and not self._flood_notes:
                return
            wanted = {channel: bool(self._subscribers.get(channel)) for channel in self._dirty}
            self._dirty.clear()
            notes, self._flood_notes = self._flood_notes, []
        for client, changes in notes:
            self.get_logger().warning(
                f"client {client} is flooding: {changes} subscription changes within 1 s "
                f"(limit {FLOOD_CHANGES_PER_S}); its subscriptions are ignored from now on "
                "(they hold no DDS subscription) while other clients are served as before")
        for channel_id, want in wanted.items():
            topic = self._topic_of.get(channel_id)
            if topic is None:
                continue
            if want and topic not in self._subs:
                self._subscribe_dds(topic)
            elif not want and topic in self._subs:
                self._unsubscribe_dds(topic)
                self._report_client_counts()

    def _subscribe_dds(self, topic: str) -> None:
        type_name = self._types[topic]
        qos = adapted_qos(self.get_publishers_info_by_topic(topic), SUBSCRIPTION_DEPTH)
        self._subs[topic] = self.create_subscription(
            schemas.import_type(type_name), topic, functools.partial(self._on_message, topic),
            qos, raw=True)
        self._last_seq.pop(topic, None)
        self.get_logger().info(f"a client subscribed to {topic}: subscribed on DDS")

    def _unsubscribe_dds(self, topic: str) -> None:
        sub = self._subs.pop(topic, None)
        if sub is not None:
            self.destroy_subscription(sub)
            self.get_logger().info(
                f"no client subscribes to {topic} any more: DDS subscription removed "
                f"({self.received[topic]} messages taken, {self.sent[topic]} sent, "
                f"{self.throttled[topic]} held back by the rate limit, "
                f"{self.dds_lost[topic]} lost before the bridge took them so far)")

    def _report_client_counts(self) -> None:
        with self.lock:
            reports = sum(self.outbox_full.values())
        if reports:
            self.get_logger().warning(
                f"clients' outboxes were full {reports} time(s) so far: messages were dropped "
                "for slow clients (the pipeline was not slowed)")

    def _on_message(self, topic: str, data: bytes, info: dict) -> None:
        self.received[topic] += 1
        seq = info.get("publication_sequence_number") or 0
        last = self._last_seq.get(topic)
        self._last_seq[topic] = seq
        if last and seq > last + 1:
            sub = self._subs.get(topic)
            # Sequence numbers are per publisher: a gap means a loss only with one of them.
            if sub is not None and sub.get_publisher_count() == 1:
                self.dds_lost[topic] += seq - last - 1
        channel = self._channels.get(topic)
        if channel is None:
            return
        if self.large_rate_hz > 0 and len(data) >= self.large_bytes:
            now = time.monotonic()
            if now - self._last_large.get(topic, -1e9) < 1.0 / self.large_rate_hz:
                self.throttled[topic] += 1
                return
            self._last_large[topic] = now
        channel.log(data, log_time=info.get("received_timestamp") or time.time_ns())
        self.sent[topic] += 1

    def close(self) -> None:
        self.server.stop()
        logging.getLogger("foxglove").removeHandler(self._sdk_log)
        with self.lock:
            reports = dict(self.outbox_full)
        self.get_logger().info(
            f"foxglove bridge stopped: {sum(self.sent.values())} messages sent on "
            f"{len(self.sent)} topics, {sum(self.throttled.values())} held back by the rate "
            f"limit, {sum(self.dds_lost.values())} lost in DDS before the bridge took them"
            + (f"; full outboxes reported for {', '.join(sorted(reports))}"
               if reports else "; no client's outbox was ever full"))


def main(args=None):
    node = None
    rc = 0
    try:
        with stopped_quietly():
            with start_up_signals_held():
                rclpy.init(args=args)
                node = FoxgloveBridge()
                executor = SingleThreadedExecutor()
                executor.add_node(node)
            executor.spin()
    except BridgeError as exc:
        print(f"foxglove bridge: error: {exc}", file=sys.stderr)
        rc = exc.exit_code
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        try_shutdown()
    if rc:
        # Refused at start-up: nothing is left to finish, and the interpreter's
        # teardown beside the SDK's own threads once ended such a run in SIGSEGV
        # after its error line (one CI run in hundreds; not reproduced in 175
        # runs under load).  Leave without that teardown.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(rc)
    sys.exit(rc)


if __name__ == "__main__":
    main()
