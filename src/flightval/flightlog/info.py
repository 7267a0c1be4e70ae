"""Summaries of run logs: :func:`log_info` (-> :class:`LogInfo`, :class:`TopicInfo`), from
the summary section or, for a truncated log, by streaming its records."""

from __future__ import annotations

import json
from collections.abc import Generator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

from flightval.flightlog import cdr
from flightval.flightlog.reader import (
    _metadata,
    _step_time,
    _time_base,
    damage_errors,
)
from flightval.flightlog.schema import (
    _check_magic,
)


@dataclass(frozen=True)
class TopicInfo:
    """One channel of a log: topic, schema name, message count and field names."""

    topic: str
    schema: str
    message_count: int
    fields: tuple[str, ...]


@dataclass(frozen=True)
class LogInfo:
    """Summary of a log: topics, counts, time range [s], metadata keys, chunk indexing.

    ``complete`` is False for a file without footer (then the counts come from streaming the
    complete chunks, which is what :func:`recover` would salvage).
    """

    path: str
    complete: bool
    message_count: int
    start_time_s: float | None
    end_time_s: float | None
    dt_s: float | None
    topics: tuple[TopicInfo, ...]
    metadata: dict[str, tuple[str, ...]]
    attachments: tuple[str, ...]
    chunk_count: int
    chunks_have_message_indexes: bool

    __json_extra__ = ("duration_s",)

    @property
    def duration_s(self) -> float | None:
        if self.start_time_s is None or self.end_time_s is None:
            return None
        return self.end_time_s - self.start_time_s


def _schema_fields(schema, channel=None) -> tuple[str, ...]:
    """Top-level field names of a JSON schema (v1) or ros2msg schema (v2); the flightval
    names of a data channel whose names are not ROS 2 field names."""
    if schema is None:
        return ()
    if schema.encoding == cdr.SCHEMA_ENCODING:
        if channel is not None:
            names = cdr.channel_field_names(schema.encoding, schema.data, channel.metadata)
            if names is not None:
                return names
        return cdr.schema_fields(schema.encoding, schema.data)
    if schema.encoding != "jsonschema":
        return ()
    try:
        return tuple(json.loads(schema.data).get("properties", {}))
    except ValueError:
        return ()


def log_info(path: str | Path) -> LogInfo:
    """Summarise a log (also a truncated one: then ``complete`` is False)."""
    from mcap.reader import make_reader

    path = Path(path)
    _check_magic(path)
    with path.open("rb") as stream:
        try:
            reader = make_reader(stream)
            summary = reader.get_summary()
            if summary is not None:
                metadata = _metadata(reader)
                attachments = tuple(a.name for a in reader.iter_attachments())
        except damage_errors():
            summary = None  # a damaged summary or record: what streaming the file finds
        if summary is None:
            return _streamed_info(path)
    dt_s, dt_ns = _time_base(metadata)
    stats = summary.statistics
    counts = dict(stats.channel_message_counts) if stats else {}
    topics = tuple(
        TopicInfo(
            ch.topic,
            summary.schemas[ch.schema_id].name if ch.schema_id in summary.schemas else "",
            int(counts.get(cid, 0)),
            _schema_fields(summary.schemas.get(ch.schema_id), ch),
        )
        for cid, ch in sorted(summary.channels.items())
    )
    n = int(stats.message_count) if stats else sum(t.message_count for t in topics)
    start = end = None
    if stats and n:
        start = _step_time(stats.message_start_time, dt_s, dt_ns)[1]
        end = _step_time(stats.message_end_time, dt_s, dt_ns)[1]
    chunks = summary.chunk_indexes
    return LogInfo(
        path=str(path),
        complete=True,
        message_count=n,
        start_time_s=start,
        end_time_s=end,
        dt_s=dt_s,
        topics=topics,
        metadata={k: tuple(v) for k, v in metadata.items()},
        attachments=attachments,
        chunk_count=len(chunks),
        chunks_have_message_indexes=all(bool(c.message_index_offsets) for c in chunks),
    )


def _stream_records(stream: BinaryIO) -> Generator[tuple[str, Any], None, str]:
    """Yield ("chunk", [records]) and ("record", record) until the data ends or breaks.

    The generator returns the reason it stopped ("footer" for a complete file).
    """
    from mcap.records import Chunk, Footer
    from mcap.stream_reader import StreamReader, breakup_chunk

    reader = StreamReader(stream, emit_chunks=True, validate_crcs=True)
    records = reader.records
    while True:
        try:
            record = next(records)
            if isinstance(record, Chunk):
                yield "chunk", breakup_chunk(record, validate_crc=True)
            else:
                yield "record", record
            if isinstance(record, Footer):
                return "footer"
        except StopIteration:
            return "footer"
        except Exception as exc:  # any damage at the tail ends the salvage (McapError, zstd, ...)
            return f"{type(exc).__name__}: {exc}".strip(": ")


def _streamed_info(path: Path) -> LogInfo:
    from mcap.records import Attachment, Channel, Message, Metadata, Schema

    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    counts: dict[int, int] = {}
    metadata: dict[str, dict[str, str]] = {}
    attachments: list[str] = []
    times: list[int] = []
    n_chunks = 0
    with path.open("rb") as stream:
        for kind, payload in _stream_records(stream):
            recs = payload if kind == "chunk" else [payload]
            n_chunks += kind == "chunk"
            for rec in recs:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    counts[rec.channel_id] = counts.get(rec.channel_id, 0) + 1
                    if not times:
                        times = [rec.log_time, rec.log_time]
                    times = [min(times[0], rec.log_time), max(times[1], rec.log_time)]
                elif isinstance(rec, Metadata):
                    metadata[rec.name] = dict(rec.metadata)
                elif isinstance(rec, Attachment):
                    attachments.append(rec.name)
    dt_s, dt_ns = _time_base(metadata)
    topics = tuple(
        TopicInfo(
            ch.topic,
            schemas[ch.schema_id].name if ch.schema_id in schemas else "",
            counts.get(cid, 0),
            _schema_fields(schemas.get(ch.schema_id), ch),
        )
        for cid, ch in sorted(channels.items())
    )
    return LogInfo(
        path=str(path),
        complete=False,
        message_count=sum(counts.values()),
        start_time_s=_step_time(times[0], dt_s, dt_ns)[1] if times else None,
        end_time_s=_step_time(times[1], dt_s, dt_ns)[1] if times else None,
        dt_s=dt_s,
        topics=topics,
        metadata={k: tuple(v) for k, v in metadata.items()},
        attachments=tuple(attachments),
        chunk_count=n_chunks,
        chunks_have_message_indexes=False,
    )
