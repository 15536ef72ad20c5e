"""The study record: the study's results JSON, published once into its own log.

``humps study`` publishes its ``study.json`` as one ``std_msgs/String`` on
``<namespace>/study_results`` after the study, when a recorder runs in the
pipeline's namespace (``ros_ws/run.sh`` records by default).  The recorder
records every topic of the namespace, so the log then holds, besides every
run's messages, the study's settings and structure: which designs the GA
evaluated and which the sweep did, the search bounds, the speeds.  The
report rebuilt from the log takes its numbers from the run messages and
only these labels and settings from the record (see ``sources``).

Why a topic and not an MCAP attachment: the recorder owns the file while
it runs and finishes it on shutdown; a topic needs no second writer and no
rewrite of a finished file, and the record replays and shows in
``humps info`` like every other message.

QoS: reliable and transient local, so that the recorder (which adapts to
the offer) gets the message even if it subscribes after it was sent; the
publisher waits until the recorder has acknowledged it before returning.
"""

from __future__ import annotations

import json
import time

STUDY_RECORD_TOPIC = "study_results"
STUDY_RECORD_TYPE = "std_msgs/msg/String"
RECORD_FORMAT = "humps-study-record/1"


def record_text(study: dict) -> str:
    """The message text: the study JSON with a format tag (readers check it)."""
    return json.dumps({"format": RECORD_FORMAT, "study": study})


def parse_record(text: str) -> dict | None:
    """The study dict of a record's text, or None if it is not a study record."""
    try:
        value = json.loads(text)
    except ValueError:
        return None
    if not isinstance(value, dict) or value.get("format") != RECORD_FORMAT:
        return None
    study = value.get("study")
    return study if isinstance(study, dict) else None


def recorder_running(node) -> bool:
    """True if a node named ``recorder`` runs in ``node``'s namespace."""
    namespace = node.get_namespace()
    return any(name == "recorder" and ns == namespace
               for name, ns in node.get_node_names_and_namespaces())


def publish_study_record(node, spin_once, study: dict, wait_s: float = 10.0) -> str:
    """Publish ``study`` on ``study_results`` if a recorder runs; a one-line outcome.

    ``spin_once(timeout_s)`` spins the node's executor.  Returns what
    happened (published, no recorder, or why it was not acknowledged) and
    never raises: the record is an extra of the log, and a failure here must
    not cost the study its results, which are written after this.
    """
    try:
        return _publish(node, spin_once, study, wait_s)
    except Exception as exc:  # noqa: BLE001 - see above
        return f"the study record was not published ({type(exc).__name__}: {exc})"


def _publish(node, spin_once, study: dict, wait_s: float) -> str:
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    # The graph may still be filling in for a short-lived client: give it a moment.
    deadline = time.monotonic() + min(wait_s, 2.0)
    while not recorder_running(node):
        if time.monotonic() > deadline:
            return "no recorder in the namespace: the study record was not published"
        spin_once(0.05)
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    publisher = node.create_publisher(String, STUDY_RECORD_TOPIC, qos)
    try:
        # The recorder discovers new topics every 0.5 s.
        deadline = time.monotonic() + wait_s
        while publisher.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                return (f"the recorder did not subscribe to {STUDY_RECORD_TOPIC} within "
                        f"{wait_s:g} s: the study record is not in the log")
            spin_once(0.05)
        publisher.publish(String(data=record_text(study)))
        if not publisher.wait_for_all_acked(Duration(seconds=wait_s)):
            return (f"the recorder did not acknowledge the study record within {wait_s:g} s: "
                    "it may be missing from the log")
        return f"study record published on {publisher.topic_name}"
    finally:
        node.destroy_publisher(publisher)
