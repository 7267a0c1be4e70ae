"""A minimal MCAP writer that takes a chunk's messages as ready-made byte blocks.

The pure-Python ``mcap`` ``Writer`` costs microseconds per message; run logs have fixed-size
messages built by numpy a chunk at a time (:mod:`flightval.flightlog.cdr`), so this writer emits
whole blocks: Header, Schema, Channel, Metadata and Attachment records, zstd Chunks each
followed by one MessageIndex record per channel (Foxglove refuses chunks without them),
DataEnd, and the summary section (Schema, Channel, Statistics, ChunkIndex, AttachmentIndex,
MetadataIndex records), its SummaryOffset records, Footer and the closing magic
(https://mcap.dev/spec). Chunk CRCs are computed; the data-section CRC is 0 (not computed, as
the spec allows).
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import BinaryIO

import numpy as np

from flightval.flightlog.schema import MCAP_MAGIC

OP_HEADER = 0x01
OP_FOOTER = 0x02
OP_SCHEMA = 0x03
OP_CHANNEL = 0x04
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_MESSAGE_INDEX = 0x07
OP_CHUNK_INDEX = 0x08
OP_ATTACHMENT = 0x09
OP_ATTACHMENT_INDEX = 0x0A
OP_STATISTICS = 0x0B
OP_METADATA = 0x0C
OP_METADATA_INDEX = 0x0D
OP_SUMMARY_OFFSET = 0x0E
OP_DATA_END = 0x0F

#: Bytes of a Message record before its data: opcode, length, channel id, sequence, log and
#: publish time.
MESSAGE_HEAD = 1 + 8 + 2 + 4 + 8 + 8


def _str(text: str) -> bytes:
    raw = text.encode()
    return struct.pack("<I", len(raw)) + raw


def _map(items: Mapping[str, str]) -> bytes:
    body = b"".join(_str(k) + _str(v) for k, v in items.items())
    return struct.pack("<I", len(body)) + body


def record(opcode: int, body: bytes) -> bytes:
    """One MCAP record: opcode, uint64 content length, content."""
    return struct.pack("<BQ", opcode, len(body)) + body


@dataclass(frozen=True)
class MessageBlock:
    """Messages of one channel, ready for a chunk: the Message records as one blob, the offset
    of each record in the blob and its log time [ns]."""

    channel_id: int
    data: bytes | memoryview
    offsets: np.ndarray
    log_time: np.ndarray

    @property
    def count(self) -> int:
        return int(self.log_time.size)


def fixed_size_block(channel_id: int, log_time: np.ndarray, payloads: np.ndarray) -> MessageBlock:
    """Message records of fixed-size payloads, vectorised.

    Parameters
    ----------
    channel_id : the channel
    log_time : (n,) log (= publish) times [ns]
    payloads : (n, size) uint8 message data, or a structured array of n messages
    """
    n = int(np.size(log_time))
    data = np.ascontiguousarray(payloads).view(np.uint8).reshape(n, -1)
    size = data.shape[1]
    head = struct.pack("<BQHI", OP_MESSAGE, MESSAGE_HEAD - 9 + size, channel_id, 0)
    out = np.empty((n, MESSAGE_HEAD + size), dtype=np.uint8)
    out[:, :15] = np.frombuffer(head, dtype=np.uint8)
    times = np.ascontiguousarray(log_time, dtype="<u8").view(np.uint8).reshape(n, 8)
    out[:, 15:23] = times
    out[:, 23:31] = times
    out[:, 31:] = data
    offsets = np.arange(n, dtype=np.uint64) * np.uint64(MESSAGE_HEAD + size)
    # a view, not a copy: cut into chunks without copying, joined once per chunk
    data_view = out.data.cast("B")
    return MessageBlock(channel_id, data_view, offsets, np.asarray(log_time, dtype=np.uint64))


def variable_size_block(
    channel_id: int, log_time: Sequence[int], payloads: Sequence[bytes]
) -> MessageBlock:
    """Message records of payloads of any size (a few messages, e.g. events)."""
    parts, offsets, pos = [], [], 0
    for t, p in zip(log_time, payloads, strict=True):
        rec = struct.pack("<BQHIQQ", OP_MESSAGE, MESSAGE_HEAD - 9 + len(p), channel_id, 0, t, t)
        parts += [rec, p]
        offsets.append(pos)
        pos += len(rec) + len(p)
    return MessageBlock(
        channel_id,
        b"".join(parts),
        np.asarray(offsets, dtype=np.uint64),
        np.asarray(log_time, dtype=np.uint64),
    )


class McapFileWriter:
    """Writes one MCAP file record by record; :meth:`write_chunk` takes whole message blocks.

    Parameters
    ----------
    stream : binary stream positioned at the start of the file (not closed by the writer)
    library : the Header's library string
    compression_level : zstd level of the chunks
    """

    def __init__(self, stream: BinaryIO, *, library: str, compression_level: int = 1) -> None:
        import zstandard

        self._stream = stream
        self._zstd = zstandard.ZstdCompressor(level=compression_level)
        self._pos = 0
        self._schemas: dict[tuple[str, str, bytes], int] = {}
        self._schema_records: list[bytes] = []
        self._channel_records: list[bytes] = []
        self._pending: list[bytes] = []  # schemas/channels not yet in the file
        self._chunk_indexes: list[bytes] = []
        self._attachment_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self._counts: dict[int, int] = {}
        self._start: int | None = None
        self._end = 0
        self.n_messages = 0
        self.n_chunks = 0
        self._finished = False
        self._write(MCAP_MAGIC + record(OP_HEADER, _str("") + _str(library)))

    def _write(self, data: bytes) -> None:
        self._stream.write(data)
        self._pos += len(data)

    def _write_pending(self) -> None:
        if self._pending:
            self._write(b"".join(self._pending))
            self._pending.clear()

    # records ----------------------------------------------------------------------------------
    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Id of the schema (the same name, encoding and data give the same id)."""
        key = (name, encoding, data)
        known = self._schemas.get(key)
        if known is not None:
            return known
        sid = self._schemas[key] = len(self._schemas) + 1
        rec = record(
            OP_SCHEMA,
            struct.pack("<H", sid) + _str(name) + _str(encoding) + struct.pack("<I", len(data))
            + data,
        )  # fmt: skip
        self._schema_records.append(rec)
        self._pending.append(rec)
        return sid

    def add_channel(
        self,
        topic: str,
        message_encoding: str,
        schema_id: int,
        metadata: Mapping[str, str] | None = None,
    ) -> int:
        """Id of a new channel (written to the file before the next chunk)."""
        cid = len(self._channel_records) + 1
        rec = record(
            OP_CHANNEL,
            struct.pack("<HH", cid, schema_id) + _str(topic) + _str(message_encoding)
            + _map(metadata or {}),
        )  # fmt: skip
        self._channel_records.append(rec)
        self._pending.append(rec)
        self._counts[cid] = 0
        return cid

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """A Metadata record (str -> str), written at once."""
        rec = record(OP_METADATA, _str(name) + _map(data))
        self._metadata_indexes.append(
            record(OP_METADATA_INDEX, struct.pack("<QQ", self._pos, len(rec)) + _str(name))
        )
        self._write(rec)

    def add_attachment(
        self, name: str, media_type: str, data: bytes, *, log_time: int, create_time: int
    ) -> None:
        """An Attachment record (with its CRC), written at once."""
        body = (
            struct.pack("<QQ", log_time, create_time) + _str(name) + _str(media_type)
            + struct.pack("<Q", len(data)) + data
        )  # fmt: skip
        rec = record(OP_ATTACHMENT, body + struct.pack("<I", zlib.crc32(body)))
        self._attachment_indexes.append(
            record(
                OP_ATTACHMENT_INDEX,
                struct.pack("<QQQQQ", self._pos, len(rec), log_time, create_time, len(data))
                + _str(name)
                + _str(media_type),
            )
        )
        self._write(rec)

    def write_chunk(self, blocks: Sequence[MessageBlock]) -> None:
        """One zstd Chunk holding ``blocks`` (one after the other; each block's messages in
        time order), then its MessageIndex records (one per channel) and nothing else."""
        blocks = [b for b in blocks if b.count]
        if not blocks:
            return
        self._write_pending()
        data = b"".join(b.data for b in blocks)
        start = min(int(b.log_time[0]) for b in blocks)
        end = max(int(b.log_time[-1]) for b in blocks)
        compressed = self._zstd.compress(data)
        body = (
            struct.pack("<QQQI", start, end, len(data), zlib.crc32(data)) + _str("zstd")
            + struct.pack("<Q", len(compressed))
        )  # fmt: skip
        chunk_start = self._pos
        head = struct.pack("<BQ", OP_CHUNK, len(body) + len(compressed)) + body
        chunk_length = len(head) + len(compressed)
        # one MessageIndex per channel (a channel may have several blocks in the chunk)
        by_channel: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}
        base = 0
        for b in blocks:
            by_channel.setdefault(b.channel_id, []).append(
                (b.log_time, b.offsets + np.uint64(base))
            )
            base += len(b.data)
            self._counts[b.channel_id] += b.count
            self.n_messages += b.count
        index_start = chunk_start + chunk_length
        index_offsets = []
        parts = [head, compressed]
        pos = index_start
        for cid, pieces in by_channel.items():
            if len(pieces) == 1:
                pairs = np.column_stack(pieces[0]).astype("<u8", copy=False)
            else:
                pairs = np.column_stack(
                    [
                        np.concatenate([t for t, _o in pieces]),
                        np.concatenate([o for _t, o in pieces]),
                    ]
                ).astype("<u8", copy=False)
                pairs = pairs[np.argsort(pairs[:, 0], kind="stable")]
            rec = record(OP_MESSAGE_INDEX, struct.pack("<HI", cid, pairs.nbytes) + pairs.tobytes())
            index_offsets.append(struct.pack("<HQ", cid, pos))
            parts.append(rec)
            pos += len(rec)
        self._write(b"".join(parts))
        offsets = b"".join(index_offsets)
        self._chunk_indexes.append(
            record(
                OP_CHUNK_INDEX,
                struct.pack("<QQQQI", start, end, chunk_start, chunk_length, len(offsets))
                + offsets
                + struct.pack("<Q", self._pos - index_start)
                + _str("zstd")
                + struct.pack("<QQ", len(compressed), len(data)),
            )
        )
        self._start = start if self._start is None else min(self._start, start)
        self._end = max(self._end, end)
        self.n_chunks += 1

    def flush(self) -> None:
        """Push the written records to the operating system."""
        self._stream.flush()

    def finish(self) -> None:
        """DataEnd, the summary section, SummaryOffsets, Footer and magic; safe to call twice."""
        if self._finished:
            return
        self._finished = True
        self._write_pending()
        self._write(record(OP_DATA_END, struct.pack("<I", 0)))
        summary_start = self._pos
        counts = b"".join(struct.pack("<HQ", c, n) for c, n in self._counts.items())
        statistics = record(
            OP_STATISTICS,
            struct.pack(
                "<QHIIIIQQI",
                self.n_messages,
                len(self._schema_records),
                len(self._channel_records),
                len(self._attachment_indexes),
                len(self._metadata_indexes),
                self.n_chunks,
                self._start or 0,
                self._end,
                len(counts),
            )
            + counts,
        )
        groups = [
            (OP_SCHEMA, self._schema_records),
            (OP_CHANNEL, self._channel_records),
            (OP_STATISTICS, [statistics]),
            (OP_CHUNK_INDEX, self._chunk_indexes),
            (OP_ATTACHMENT_INDEX, self._attachment_indexes),
            (OP_METADATA_INDEX, self._metadata_indexes),
        ]
        summary, offsets, pos = [], [], summary_start
        for opcode, recs in groups:
            if not recs:
                continue
            blob = b"".join(recs)
            summary.append(blob)
            offsets.append(record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", opcode, pos, len(blob))))
            pos += len(blob)
        summary_offset_start = pos
        tail = b"".join(summary) + b"".join(offsets)
        footer_head = struct.pack("<BQQQ", OP_FOOTER, 20, summary_start, summary_offset_start)
        crc = zlib.crc32(footer_head, zlib.crc32(tail))
        self._write(tail + footer_head + struct.pack("<I", crc) + MCAP_MAGIC)
        self._stream.flush()
