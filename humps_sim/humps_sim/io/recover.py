"""``humps mcap-recover``: a valid log from every verifiable part of a broken one.

A recorder killed hard (SIGKILL, power loss) leaves a file with no summary
and no footer, possibly ending in half a chunk; a corrupted file has a bad
record somewhere.  Readers that seek (rosbags, Foxglove, mcap's
SeekingReader) refuse both, and a reader that streams front to back stops
at the first bad record, losing everything after it.

This walks the data section record by record.  A record that is not what
its opening says (an unknown opcode, a length that runs past the file or
disagrees with the record's own fields, a chunk failing its CRC or its
decompression) is skipped, and reading resynchronises on the next record
that can be verified: the next chunk of the chunk index when the file's
summary is intact (footer present, summary passing its CRC), else the next
offset where a chunk opens whose fields agree with each other and whose
uncompressed records pass the chunk's CRC.  Messages are only kept from
chunks that pass their CRC (the recorder writes every message in a chunk,
and a chunk's CRC covers its uncompressed records), so nothing kept is
altered.  A chunk whose outer length field alone is corrupted is still
kept: its own fields give its length and its CRC verifies it; so is one
whose uncompressed-size field alone is corrupted (the size is a hint for
the decompressor; the records are decompressed without trusting it and the
CRC over them verifies them, as a reader checking CRCs does).  Schemas and
channels come from the chunks read and, when it is intact, the summary (a
channel first declared in a lost chunk is still known).  The output has the
summary, the rosbag2 metadata (rebuilt from what was recovered) and the
footer.
"""

from __future__ import annotations

import mmap
import struct
import zlib
from dataclasses import dataclass, field
from io import BytesIO

from humps_sim.core.errors import HumpsError
from humps_sim.io.mcap_reader import (
    _READ_ERRORS,
    MAGIC,
    LogError,
    _check_footer,
    _open,
    check_output,
    check_path,
    read_header,
)

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_ATTACHMENT, OP_ATTACHMENT_INDEX = 7, 8, 9, 10
OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 11, 12, 13, 14, 15
_KNOWN = set(range(1, 16))
_COMPRESSIONS = ("", "zstd", "lz4")
_CHUNK_FIXED = 8 + 8 + 8 + 4 + 4  # start, end, uncompressed size, crc, compression length
MAX_UNCOMPRESSED = 1 << 32
"""A chunk claiming more uncompressed bytes is taken as corrupted (the recorder's are 0.5 MB)."""


@dataclass
class Skipped:
    start: int          # byte offset of the first unreadable byte
    end: int            # where reading resumed (or the end of the data)
    reason: str


@dataclass
class RecoverResult:
    messages: int
    topics: int
    first_ns: int
    last_ns: int
    complete: bool          # the source was a finished file and nothing was skipped
    stopped_at: int         # byte offset where the data section ended (or the file did)
    source_size: int
    reason: str             # why reading ended / what was skipped, in one phrase
    chunks_kept: int = 0
    chunks_lost: int = 0
    chunks_repaired: int = 0   # kept although a length or size field was corrupted (CRC passed)
    skipped: list[Skipped] = field(default_factory=list)
    unknown_channel: int = 0   # verified messages whose channel is nowhere defined
    expected: int | None = None  # messages the intact summary counts (None: no summary)

    @property
    def duration_s(self) -> float:
        return (self.last_ns - self.first_ns) / 1e9 if self.messages else 0.0

    @property
    def skipped_bytes(self) -> int:
        return sum(s.end - s.start for s in self.skipped)


class _Bad(HumpsError):
    """A record at this offset is not readable or not verified."""


def _decompress(compression: str, data, size: int) -> bytes:
    """The chunk's records; ``size`` (the chunk's own field) is only a hint.

    zstd is first given ``size`` as the output bound (a frame without its
    content size needs one); when that fails the field may be the corrupted
    part, so the frame is decompressed again as a stream, bounded by
    MAX_UNCOMPRESSED, and the caller's CRC decides.
    """
    if compression == "zstd":
        import zstandard

        if 0 < size <= MAX_UNCOMPRESSED:
            try:
                return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
            except zstandard.ZstdError:
                pass
        reader = zstandard.ZstdDecompressor().stream_reader(bytes(data))
        parts, total = [], 0
        while part := reader.read(1 << 20):    # never one buffer of the bound's size
            parts.append(part)
            total += len(part)
            if total > MAX_UNCOMPRESSED:
                raise _Bad("chunk decompresses to more than 4 GiB")
        return b"".join(parts)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    return bytes(data)


def _chunk_at(buf, pos: int, end: int, outer_length: int | None):
    """(records bytes, next offset, whether a length or size field was wrong) of a verified
    chunk.

    The chunk's own fields give its length; ``outer_length`` (the record's
    length field) may disagree when only it is corrupted, and so may the
    uncompressed-size field: the CRC then decides.  Without a CRC (0: not
    computed) every field must agree.  Raises _Bad.
    """
    body = pos + 9
    if body + _CHUNK_FIXED > end:
        raise _Bad("chunk runs past the end of the data")
    _, _, size, crc, clen = struct.unpack_from("<QQQII", buf, body)
    if clen > 8 or (not crc and size > MAX_UNCOMPRESSED):
        raise _Bad("chunk fields out of range")
    cpos = body + _CHUNK_FIXED
    if cpos + clen + 8 > end:
        raise _Bad("chunk runs past the end of the data")
    compression = bytes(buf[cpos:cpos + clen]).decode("ascii", "replace")
    if compression not in _COMPRESSIONS:
        raise _Bad(f"chunk compression {compression!r} unknown")
    (dlen,) = struct.unpack_from("<Q", buf, cpos + clen)
    dpos = cpos + clen + 8
    if dpos + dlen > end:
        raise _Bad("chunk runs past the end of the data")
    implied = _CHUNK_FIXED + clen + 8 + dlen
    if crc == 0 and outer_length != implied:
        raise _Bad("chunk without CRC whose length disagrees with its fields")
    try:
        records = _decompress(compression, buf[dpos:dpos + dlen], size)
    except _READ_ERRORS as exc:
        raise _Bad(f"chunk does not decompress ({type(exc).__name__})") from None
    if len(records) != size and not crc:
        raise _Bad("chunk without CRC decompresses to another size than it says")
    if crc and zlib.crc32(records) != crc:
        raise _Bad("chunk fails its CRC")
    return records, body + implied, implied != outer_length or len(records) != size


def _inner_records(records: bytes):
    """(opcode, body) of a verified chunk's records; _Bad if their framing is broken."""
    pos, n = 0, len(records)
    while pos < n:
        if pos + 9 > n:
            raise _Bad("chunk records end mid-record")
        opcode, length = struct.unpack_from("<BQ", records, pos)
        if pos + 9 + length > n:
            raise _Bad("chunk record runs past the chunk")
        yield opcode, records[pos + 9:pos + 9 + length]
        pos += 9 + length


def _plain_record(buf, pos: int, end: int):
    """(opcode, body view, next offset) of a record outside chunks; _Bad if implausible."""
    if pos + 9 > end:
        raise _Bad("record opening runs past the end of the data")
    opcode, length = struct.unpack_from("<BQ", buf, pos)
    if opcode not in _KNOWN:
        raise _Bad(f"no record opens here (opcode {opcode:#04x})")
    if pos + 9 + length > end:
        raise _Bad("record length runs past the end of the data")
    nxt = pos + 9 + length
    if opcode == OP_MESSAGE_INDEX:
        # channel id, then a byte array of (time, offset) pairs: the framing must agree.
        if length < 6:
            raise _Bad("message index too short")
        (alen,) = struct.unpack_from("<I", buf, pos + 9 + 2)
        if 6 + alen != length or alen % 16:
            raise _Bad("message index length disagrees with its fields")
    elif opcode == OP_DATA_END and length != 4:
        raise _Bad("data end record of the wrong length")
    # Whatever follows must open a record too (or be the end of the data).
    if nxt < end and (nxt + 9 > end or buf[nxt] not in _KNOWN):
        raise _Bad("record length does not lead to another record")
    return opcode, buf[pos + 9:nxt], nxt


def _read_summary(stream, path, size):
    """(schemas, channels, chunk offsets, data end) from an intact summary, else Nones."""
    from mcap.reader import SeekingReader

    try:
        summary_start, footer_at = _check_footer(stream, path, size)
        stream.seek(0)
        summary = SeekingReader(stream, validate_crcs=True).get_summary()
    except (LogError, *_READ_ERRORS):
        return None
    if summary is None:
        return None
    offsets = sorted(i.chunk_start_offset for i in summary.chunk_indexes)
    count = summary.statistics.message_count if summary.statistics else None
    return summary.schemas, summary.channels, offsets, summary_start or footer_at, count


def recover(source, destination) -> RecoverResult:
    from mcap.data_stream import ReadDataStream
    from mcap.records import Channel, Message, Metadata, Schema

    from humps_sim.io.mcap_writer import LogWriter

    source, destination = check_path(source), check_output(destination)
    if destination.exists() and destination.resolve() == source.resolve():
        raise LogError(f"{destination}: is the file being recovered; give another output path")
    with _open(source) as stream:
        size = stream.seek(0, 2)
        stream.seek(0)
        profile, _ = read_header(stream, source)
        if profile != "ros2":
            raise LogError(f"{source}: an MCAP file but not a ROS 2 log (profile {profile!r}, "
                           "expected 'ros2')")
        summary = _read_summary(stream, source, size)
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        indexed: list[int] = []
        end = size
        if summary is not None:
            schemas.update(summary[0])
            channels.update(summary[1])
            indexed, end = summary[2], summary[3]
        buf = mmap.mmap(stream.fileno(), 0, access=mmap.ACCESS_READ) if size else b""
        try:
            writer = LogWriter(destination)
        except OSError as exc:
            raise LogError(f"{destination}: cannot write: {exc.strerror or exc}") from None
        try:
            result = _walk(source, buf, end, size, indexed, schemas, channels, writer,
                           ReadDataStream, Schema, Channel, Message, Metadata)
        except LogError:
            writer.finish()
            destination.unlink(missing_ok=True)
            raise
        finally:
            if isinstance(buf, mmap.mmap):
                buf.close()
        writer.finish()
    stats = writer.stats
    result.messages = stats.messages
    result.first_ns = stats.first_log_time or 0
    result.last_ns = stats.last_log_time or 0
    result.source_size = size
    if summary is not None:
        result.expected = summary[4]
    return result


def _walk(source, buf, end, size, indexed, schemas, channels, writer, ReadDataStream, Schema,
          Channel, Message, Metadata) -> RecoverResult:
    topics: dict[int, object] = {}
    result = RecoverResult(0, 0, 0, 0, False, 0, size, "end of file")

    def message(body: bytes):
        record = Message.read(ReadDataStream(BytesIO(body)), len(body))
        topic = topics.get(record.channel_id)
        if topic is None:
            channel = channels.get(record.channel_id)
            if channel is None:
                result.unknown_channel += 1
                return
            topic = _add_topic(source, writer, channel, schemas)
            topics[record.channel_id] = topic
        writer.write(topic, record.data, record.log_time, record.publish_time, record.sequence)

    def define(opcode: int, body: bytes):
        stream = ReadDataStream(BytesIO(body))
        if opcode == OP_SCHEMA:
            schema = Schema.read(stream)
            schemas[schema.id] = schema
        elif opcode == OP_CHANNEL:
            channel = Channel.read(stream)
            channels[channel.id] = channel

    pos = len(MAGIC)
    skipping: Skipped | None = None
    while pos < end:
        try:
            opcode = buf[pos]
            if opcode == OP_CHUNK:
                outer = struct.unpack_from("<Q", buf, pos + 1)[0] if pos + 9 <= end else None
                records, nxt, repaired = _chunk_at(buf, pos, end, outer)
                # Check the framing of every record before keeping any of them.
                inner = list(_inner_records(records))
                for op, body in inner:
                    if op in (OP_SCHEMA, OP_CHANNEL):
                        define(op, body)
                for op, body in inner:
                    if op == OP_MESSAGE:
                        message(body)
                result.chunks_kept += 1
                result.chunks_repaired += repaired
            else:
                op, body, nxt = _plain_record(buf, pos, end)
                if op in (OP_SCHEMA, OP_CHANNEL):
                    define(op, bytes(body))
                elif op == OP_MESSAGE:
                    # Outside a chunk a message has no CRC; the framing check is all there is.
                    message(bytes(body))
                elif op == OP_METADATA:
                    meta = Metadata.read(ReadDataStream(BytesIO(bytes(body))))
                    if meta.name != "rosbag2":
                        writer.add_metadata(meta.name, meta.metadata)
                elif op in (OP_DATA_END, OP_FOOTER):
                    result.complete = (skipping is None and not result.skipped
                                       and not result.chunks_repaired)
                    result.reason = "complete file"
                    pos = nxt
                    break
            if skipping is not None:
                skipping.end = pos
                result.skipped.append(skipping)
                skipping = None
            pos = nxt
        except LogError:
            raise
        except (_Bad, *_READ_ERRORS) as exc:
            if buf[pos] == OP_CHUNK:
                result.chunks_lost += 1
            if skipping is None:
                reason = str(exc) if isinstance(exc, _Bad) else type(exc).__name__
                skipping = Skipped(pos, end, reason)
            pos = _resync(buf, pos + 1, end, indexed)
    if skipping is not None:
        skipping.end = end
        result.skipped.append(skipping)
    result.stopped_at = pos
    result.topics = len(topics)
    if result.skipped:
        first = result.skipped[0]
        result.complete = False
        result.reason = (f"{len(result.skipped)} unreadable region(s), "
                         f"{sum(s.end - s.start for s in result.skipped)} bytes; the first at "
                         f"byte {first.start}: {first.reason}")
    elif result.chunks_repaired:
        result.complete = False
        result.reason = (f"{result.chunks_repaired} chunk length or size field(s) corrupted; "
                         "repaired")
    return result


def _resync(buf, start: int, end: int, indexed: list[int]) -> int:
    """The next offset at or after ``start`` where a verified chunk opens, else ``end``."""
    import bisect

    if indexed:
        i = bisect.bisect_left(indexed, start)
        return indexed[i] if i < len(indexed) else end
    pos = start
    opening = bytes([OP_CHUNK])
    while True:
        pos = buf.find(opening, pos, end)
        if pos < 0:
            return end
        try:
            outer = struct.unpack_from("<Q", buf, pos + 1)[0] if pos + 9 <= end else None
            _chunk_at(buf, pos, end, outer)
            return pos
        except (_Bad, *_READ_ERRORS):
            pos += 1


def _add_topic(source, writer, channel, schemas):
    schema = schemas.get(channel.schema_id)
    if channel.message_encoding != "cdr" or schema is None:
        raise LogError(f"{source}: not a ROS 2 log: topic {channel.topic} is not CDR with a "
                       "schema")
    meta = channel.metadata
    # The recorded schema text, not the installed one: the recovered file
    # describes the data as it was recorded.
    return writer.add_topic(channel.topic, schema.name, meta.get("offered_qos_profiles", ""),
                            meta.get("topic_type_hash", ""), schema_data=schema.data,
                            schema_encoding=schema.encoding)
