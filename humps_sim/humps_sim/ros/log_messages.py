"""The messages of a log as the installed ROS types (rclpy's deserializer).

The I/O layer (``humps_sim.io.mcap_reader``) reads the container, the
schemas and the raw CDR of every record without ROS; turning the bytes into
instances of the installed message classes needs rclpy, so it lives here.
"""

from __future__ import annotations

from typing import Iterable

from humps_sim.io.mcap_reader import Log, LogError, describe_error


def typed_messages(log: Log, topics: Iterable[str] | None = None):
    """(Record, message) of ``topics`` of ``log``, deserialized into the installed types.

    Raises :class:`LogError` when a type is not installed or a message does
    not decode (a corrupted file).
    """
    from rclpy.serialization import deserialize_message

    from humps_sim.io.schemas import import_type

    selected = log.select(topics)
    missing = log.missing_types([t.name for t in selected])
    if missing:
        raise LogError(f"{log.path}: this workspace lacks the type(s) "
                       + ", ".join(missing))
    classes = {t.name: import_type(t.type_name) for t in selected}
    # A topic recorded with an earlier layout of its type is decoded with the definition
    # the log holds: the installed class would misread its bytes.
    earlier = {t.name: _recorded_decoder(log, t) for t in log.earlier_layouts(
        [t.name for t in selected])}
    for record in log.records([t.name for t in selected]):
        try:
            decode = earlier.get(record.topic.name)
            msg = (decode(record.data) if decode is not None
                   else deserialize_message(record.data, classes[record.topic.name]))
        except Exception as exc:  # noqa: BLE001 - any decoding failure is a bad file
            offset_s = (record.log_time - log.start_ns) / 1e9
            raise LogError(f"{log.path}: corrupted: a message on {record.topic.name} at "
                           f"{record.log_time} ns ({offset_s:.3f} s into the log) does not "
                           "decode as "
                           f"{record.topic.type_name} ({describe_error(exc)})") from None
        yield record, msg


def _recorded_decoder(log: Log, topic):
    """A decoder of ``topic``'s messages by the definition recorded in the log (mcap_ros2's
    dynamic decoder: objects with the recorded fields as attributes)."""
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory

    schema = Schema(id=0, name=topic.type_name, encoding=topic.schema_encoding,
                    data=topic.schema_data)
    try:
        decoder = DecoderFactory().decoder_for("cdr", schema)
        if decoder is None:
            raise ValueError(f"no decoder for schema encoding {topic.schema_encoding!r}")
        return decoder
    except Exception as exc:  # noqa: BLE001 - a definition that does not parse is a bad file
        raise LogError(f"{log.path}: topic {topic.name} was recorded with an earlier layout of "
                       f"{topic.type_name} whose recorded definition does not parse "
                       f"({describe_error(exc)})") from None
