"""The fast path of :func:`flightval.flightlog.read_log` for ``flightval-log/2`` files: walk the
file's own records (:mod:`flightval.flightlog.mcap_scan`), decompress each chunk once and decode
every channel's fixed-size CDR messages with numpy, gathered by the MessageIndex offsets."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from flightval.flightlog import cdr
from flightval.flightlog.mcap_file import MESSAGE_HEAD, OP_MESSAGE
from flightval.flightlog.mcap_scan import (
    Scan,
    ScanError,
    chunk_data,
    gather,
    message_index,
    metadata_record,
)
from flightval.flightlog.schema import FOXGLOVE_TOPICS, TOPIC_EVENTS


@dataclass(frozen=True)
class RawTopic:
    """A data topic as read: field names, log times [ns] (sorted) and values (n, n_fields)."""

    fields: tuple[str, ...]
    log_time: np.ndarray
    values: np.ndarray


def file_metadata(buf: memoryview, scan: Scan) -> dict[str, dict[str, str]]:
    """The metadata records of a file, from its MetadataIndex offsets."""
    return dict(metadata_record(buf, offset) for _name, offset in scan.metadata_offsets)


def data_channels(scan: Scan) -> dict[int, tuple[str, tuple[str, ...]]]:
    """channel id -> (topic, field names) of the flat float64 CDR channels (data topics)."""
    out = {}
    for cid, ch in scan.channels.items():
        if ch.topic in FOXGLOVE_TOPICS or ch.message_encoding != cdr.MESSAGE_ENCODING:
            continue
        schema = scan.schemas.get(ch.schema_id)
        if schema is None:
            raise ScanError(f"channel {ch.topic}: no schema")
        names = cdr.channel_field_names(schema.encoding, schema.data, ch.metadata)
        if names is None:
            raise ScanError(f"channel {ch.topic}: not a flat float64 schema")
        out[cid] = (ch.topic, names)
    return out


def _record_dtype(n_fields: int) -> np.dtype:
    """A Message record holding a data message of ``n_fields`` float64 values."""
    return np.dtype(
        [("op", "u1"), ("len", "<u8"), ("cid", "<u2"), ("seq", "<u4"), ("lt", "<u8"),
         ("pt", "<u8"), ("enc", "V4"), ("v", "<f8", (n_fields,))]
    )  # fmt: skip


def _fixed_records(data: bytes, offsets: np.ndarray, cid: int, n_fields: int) -> np.ndarray:
    """The Message records at ``offsets`` as a structured array (checked): a view of the chunk
    when they are back to back (as flightval writes them), else gathered."""
    dtype = _record_dtype(n_fields)
    m, size = offsets.size, dtype.itemsize
    first = int(offsets[0]) if m else 0
    if m and int(offsets[-1]) - first == (m - 1) * size and first + m * size <= len(data):
        contiguous = m == 1 or bool(np.all(np.diff(offsets) == size))
    else:
        contiguous = False
    if contiguous:
        rec = np.frombuffer(data, dtype=dtype, count=m, offset=first)
    else:
        rec = gather(data, offsets, size).view(dtype).reshape(m)
    if m and (
        np.any(rec["op"] != OP_MESSAGE)
        or np.any(rec["len"] != size - 9)
        or np.any(rec["cid"] != cid)
    ):
        raise ScanError(f"channel {cid}: messages are not of the expected fixed size")
    return rec


def read_channels(
    buf: memoryview, scan: Scan, topics: Sequence[str] | None
) -> tuple[dict[str, RawTopic], list[tuple[int, bytes]]]:
    """Data topics (``topics``, default all) and the /events messages (log time, data).

    Raises ScanError for anything the fast path does not handle (the caller then uses the
    mcap reader).
    """
    channels = data_channels(scan)
    wanted = {cid: tc for cid, tc in channels.items() if topics is None or tc[0] in topics}
    event_ids = {cid for cid, ch in scan.channels.items() if ch.topic == TOPIC_EVENTS}
    fields: dict[str, tuple[str, ...]] = {}
    for topic, names in wanted.values():
        if fields.setdefault(topic, names) != names:
            raise ScanError(f"topic {topic}: channels with different fields")
    times: dict[str, list[np.ndarray]] = {t: [] for t in fields}
    values: dict[str, list[np.ndarray]] = {t: [] for t in fields}
    events: list[tuple[int, bytes]] = []
    for index in sorted(scan.chunks, key=lambda c: (c.message_start_time, c.chunk_start_offset)):
        ids = [cid for cid in index.message_index_offsets if cid in wanted or cid in event_ids]
        if not ids:
            continue
        data = chunk_data(buf, index)
        for cid in ids:
            got, pairs = message_index(buf, index.message_index_offsets[cid])
            if got != cid:
                raise ScanError(f"chunk at byte {index.chunk_start_offset}: bad message index")
            if cid in event_ids:
                events += _variable_messages(data, pairs[:, 1])
                continue
            topic, names = wanted[cid]
            rec = _fixed_records(data, pairs[:, 1], cid, len(names))
            times[topic].append(rec["lt"])
            values[topic].append(rec["v"])
    out = {}
    for topic, names in fields.items():
        if not times[topic]:
            continue
        log_time = np.concatenate(times[topic]).astype(np.int64)
        vals = np.concatenate(values[topic]).astype(np.float64)  # native byte order
        if np.any(np.diff(log_time) < 0):
            order = np.argsort(log_time, kind="stable")
            log_time, vals = log_time[order], vals[order]
        out[topic] = RawTopic(names, log_time, vals)
    return out, events


def _variable_messages(data: bytes, offsets: np.ndarray) -> list[tuple[int, bytes]]:
    out = []
    view = memoryview(data)
    for off in offsets.tolist():
        if off + MESSAGE_HEAD > len(data) or data[off] != OP_MESSAGE:
            raise ScanError("a message index points at no message")
        length = int.from_bytes(view[off + 1 : off + 9], "little")
        log_time = int.from_bytes(view[off + 15 : off + 23], "little")
        out.append((log_time, bytes(view[off + MESSAGE_HEAD : off + 9 + length])))
    return out
