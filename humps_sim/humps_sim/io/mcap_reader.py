"""Reading a log offline: no DDS, no node, the same answer every time.

``open_log(path)`` checks the file (it exists, is an MCAP file, has the
``ros2`` profile, was finished, its summary passes its CRC, its channels
are CDR) and raises ``LogError`` with one line saying what is wrong
otherwise; every later read error (a chunk failing its CRC, a message that
does not decode) is a ``LogError`` too.  Messages are deserialized with
``rclpy.serialization.deserialize_message`` into the workspace's own
types, which needs the rclpy library but no ROS context.
"""

from __future__ import annotations

import io
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator

import yaml

from humps_sim.core.errors import HumpsError

MAGIC = b"\x89MCAP0\r\n"
FOOTER_OPCODE = 0x02
FOOTER_RECORD = 1 + 8 + 8 + 8 + 4  # opcode, length, summary_start, summary_offset_start, crc
RECOVER_HINT = "humps mcap-recover"


class LogError(HumpsError):
    """A log that cannot be read, with the reason in one line."""


@dataclass
class Topic:
    name: str
    type_name: str
    channel_id: int
    schema_encoding: str
    message_count: int = 0
    offered_qos_profiles: str = ""
    type_hash: str = ""
    schema_data: bytes = b""     # the recorded message definition (ros2msg text)

    @property
    def namespace(self) -> str:
        head = self.name.rsplit("/", 1)[0]
        return head or "/"


@dataclass
class Record:
    """One recorded message: raw CDR bytes and the two timestamps [ns]."""

    topic: Topic
    log_time: int
    publish_time: int
    data: bytes
    sequence: int = 0


@dataclass
class Log:
    path: Path
    size: int
    library: str
    topics: dict[str, Topic]
    message_count: int
    start_ns: int
    end_ns: int
    chunk_count: int
    compressions: set[str] = field(default_factory=set)
    rosbag2: dict | None = None
    metadata_names: list[str] = field(default_factory=list)

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9 if self.message_count else 0.0

    # -- messages --------------------------------------------------------------------
    def records(self, topics: Iterable[str] | None = None) -> Iterator[Record]:
        """Raw messages of ``topics`` (all if None), in log-time order."""
        from mcap.reader import SeekingReader

        by_channel = {t.channel_id: t for t in self.topics.values()}
        wanted = None if topics is None else set(topics)
        with _open(self.path) as stream:
            reader = SeekingReader(stream, validate_crcs=True)
            try:
                for _, channel, message in reader.iter_messages(topics=wanted):
                    yield Record(by_channel[channel.id], message.log_time,
                                 message.publish_time, message.data, message.sequence)
            except LogError:
                raise
            except _READ_ERRORS as exc:
                raise LogError(f"{self.path}: corrupted: {describe_error(exc)}") from None

    def missing_types(self, topics: Iterable[str] | None = None) -> list[str]:
        """The types of ``topics`` that this workspace cannot import."""
        from humps_sim.io.schemas import SchemaError, import_type

        missing = set()
        for t in self.select(topics):
            try:
                import_type(t.type_name)
            except SchemaError:
                missing.add(t.type_name)
        return sorted(missing)

    def earlier_layouts(self, topics: Iterable[str] | None = None) -> list[Topic]:
        """The topics of ``topics`` recorded with another layout of their type than the
        installed one (their type hash differs: a log written before a message changed)."""
        from humps_sim.io.schemas import type_hash

        return [t for t in self.select(topics)
                if t.type_hash and type_hash(t.type_name)
                and t.type_hash != type_hash(t.type_name)]

    def select(self, topics) -> list[Topic]:
        if topics is None:
            return list(self.topics.values())
        return [self.topics[name] for name in topics if name in self.topics]

    def topics_of_type(self, type_name: str) -> list[Topic]:
        return [t for t in self.topics.values() if t.type_name == type_name]


def describe_error(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def _read_errors():
    errors = [ValueError, KeyError, IndexError, EOFError, struct.error, OSError, zlib.error,
              UnicodeDecodeError, MemoryError, RuntimeError]
    from mcap.exceptions import McapError

    errors.append(McapError)
    try:
        import zstandard

        errors.append(zstandard.ZstdError)
    except ImportError:
        pass
    return tuple(errors)


_READ_ERRORS = _read_errors()


def _open(path: Path):
    from humps_sim.io.files import NotRegularFile, open_regular

    try:
        return open_regular(path, "rb", what="MCAP file")
    except NotRegularFile as exc:
        raise LogError(str(exc)) from None
    except OSError as exc:
        raise LogError(f"{path}: cannot open: {exc.strerror or exc}") from None


def check_path(path) -> Path:
    """The path of an existing regular file; LogError (one line) otherwise.

    A FIFO, a device or a socket is refused here, before anything opens it:
    ``open()`` on a FIFO blocks until something writes to it.
    """
    from humps_sim.io.files import regular_file_problem

    path = Path(path)
    if not path.exists():
        raise LogError(f"{path}: no such file")
    problem = regular_file_problem(path, "MCAP file")
    if problem:
        raise LogError(f"{path}: {problem}")
    return path


def check_output(path) -> Path:
    """An output path that is absent or a regular file (a FIFO would block the writer)."""
    from humps_sim.io.files import regular_file_problem

    path = Path(path)
    problem = regular_file_problem(path, "file")
    if problem:
        raise LogError(f"{path}: {problem}; give the path of a file to write")
    return path


def read_header(stream, path: Path) -> tuple[str, str]:
    """(profile, library) of the Header record; LogError if this is not MCAP."""
    head = stream.read(8)
    if head != MAGIC:
        raise LogError(f"{path}: not an MCAP file (it does not start with the MCAP magic)")
    opcode = stream.read(1)
    length = stream.read(8)
    if opcode != b"\x01" or len(length) < 8:
        raise LogError(f"{path}: corrupted: no MCAP header record after the magic")
    (n,) = struct.unpack("<Q", length)
    body = stream.read(min(n, 1 << 20))
    try:
        (plen,) = struct.unpack_from("<I", body, 0)
        profile = body[4:4 + plen].decode()
        (llen,) = struct.unpack_from("<I", body, 4 + plen)
        library = body[8 + plen:8 + plen + llen].decode()
    except (struct.error, UnicodeDecodeError):
        raise LogError(f"{path}: corrupted: unreadable MCAP header record") from None
    return profile, library


def _check_footer(stream, path: Path, size: int) -> tuple[int, int]:
    """(summary_start, footer offset); LogError if unfinished or the summary CRC fails."""
    unfinished = (f"{path}: truncated or not finished (no MCAP footer at its end; the "
                  f"recorder was killed?): `{RECOVER_HINT} {path} FIXED.mcap` makes a valid "
                  "file of its readable part")
    if size < 8 + FOOTER_RECORD + 8:
        raise LogError(unfinished)
    stream.seek(size - 8 - FOOTER_RECORD)
    tail = stream.read(FOOTER_RECORD + 8)
    if tail[-8:] != MAGIC or tail[0] != FOOTER_OPCODE:
        raise LogError(unfinished)
    summary_start, summary_offset_start, crc = struct.unpack_from("<QQI", tail, 9)
    footer_at = size - 8 - FOOTER_RECORD
    if summary_start and not 8 < summary_start <= footer_at:
        raise LogError(f"{path}: corrupted: the footer points outside the file")
    if crc:
        start = summary_start or footer_at
        stream.seek(start)
        data = stream.read(footer_at + 1 + 8 + 8 + 8 - start)
        if zlib.crc32(data) != crc:
            raise LogError(f"{path}: corrupted: the summary section fails its CRC")
    return summary_start, footer_at


def open_log(path) -> Log:
    """Check a log and read its summary; LogError (one line) if it is unusable."""
    from mcap.reader import SeekingReader

    path = check_path(path)
    with _open(path) as stream:
        size = stream.seek(0, io.SEEK_END)
        stream.seek(0)
        profile, library = read_header(stream, path)
        if profile != "ros2":
            raise LogError(f"{path}: an MCAP file but not a ROS 2 log (profile {profile!r}, "
                           "expected 'ros2')")
        _check_footer(stream, path, size)
        stream.seek(0)
        try:
            reader = SeekingReader(stream, validate_crcs=True)
            summary = reader.get_summary()
            metadata = list(reader.iter_metadata())
        except _READ_ERRORS as exc:
            raise LogError(f"{path}: corrupted: {describe_error(exc)}") from None
    if summary is None:
        raise LogError(f"{path}: has no summary section (not written by a ROS 2 recorder?)")

    counts = summary.statistics.channel_message_counts if summary.statistics else {}
    topics = {}
    for channel in summary.channels.values():
        if channel.message_encoding != "cdr":
            raise LogError(f"{path}: not a ROS 2 log: topic {channel.topic} has message "
                           f"encoding {channel.message_encoding!r}, expected 'cdr'")
        schema = summary.schemas.get(channel.schema_id)
        if schema is None or schema.encoding not in ("ros2msg", "ros2idl"):
            encoding = schema.encoding if schema is not None else "none"
            raise LogError(f"{path}: not a ROS 2 log: topic {channel.topic} has schema "
                           f"encoding {encoding!r}, expected 'ros2msg'")
        topics[channel.topic] = Topic(
            channel.topic, schema.name, channel.id, schema.encoding,
            counts.get(channel.id, 0), channel.metadata.get("offered_qos_profiles", ""),
            channel.metadata.get("topic_type_hash", ""), bytes(schema.data))

    rosbag2 = None
    for record in metadata:
        if record.name == "rosbag2" and "serialized_metadata" in record.metadata:
            try:
                rosbag2 = yaml.safe_load(record.metadata["serialized_metadata"])
            except yaml.YAMLError:
                raise LogError(f"{path}: corrupted: its rosbag2 metadata is not YAML") from None
    stats = summary.statistics
    return Log(path=path, size=size, library=library, topics=topics,
               message_count=stats.message_count if stats else 0,
               start_ns=stats.message_start_time if stats else 0,
               end_ns=stats.message_end_time if stats else 0,
               chunk_count=len(summary.chunk_indexes),
               compressions={c.compression or "none" for c in summary.chunk_indexes},
               rosbag2=rosbag2, metadata_names=[m.name for m in metadata])


def open_logs(paths) -> list[Log]:
    return [open_log(p) for p in paths]
