"""Reading an MCAP file's summary, metadata, chunks and message indexes straight from its bytes
(the fast path of :func:`flightval.flightlog.read_log` for ``flightval-log/2`` files).

:func:`scan` parses the Footer and the summary section (Schema, Channel, Statistics,
ChunkIndex, AttachmentIndex, MetadataIndex records); :func:`chunk_data` decompresses one chunk
and :func:`message_index` gives a channel's (log time, offset) pairs in it, so fixed-size
messages are gathered with numpy instead of being parsed one by one.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field

import numpy as np

from flightval.flightlog.mcap_file import (
    OP_ATTACHMENT_INDEX,
    OP_CHANNEL,
    OP_CHUNK,
    OP_CHUNK_INDEX,
    OP_FOOTER,
    OP_MESSAGE_INDEX,
    OP_METADATA,
    OP_METADATA_INDEX,
    OP_SCHEMA,
    OP_STATISTICS,
)
from flightval.flightlog.schema import MCAP_MAGIC


class ScanError(ValueError):
    """The bytes are not the MCAP structure expected (truncated, damaged or unsupported)."""


class DamagedChunkError(ScanError):
    """A chunk whose data does not match its CRC or size: the file is damaged."""


class _Cursor:
    def __init__(self, buf: memoryview, pos: int = 0, end: int | None = None) -> None:
        self.buf, self.pos = buf, pos
        self.end = len(buf) if end is None else end

    def take(self, n: int) -> memoryview:
        if n < 0 or self.pos + n > self.end:
            raise ScanError(f"record runs past its end at byte {self.pos}")
        out = self.buf[self.pos : self.pos + n]
        self.pos += n
        return out

    def unpack(self, fmt: str) -> tuple:
        return struct.unpack(fmt, self.take(struct.calcsize(fmt)))

    def u16(self) -> int:
        return int(self.unpack("<H")[0])

    def u32(self) -> int:
        return int(self.unpack("<I")[0])

    def u64(self) -> int:
        return int(self.unpack("<Q")[0])

    def string(self) -> str:
        return bytes(self.take(self.u32())).decode()

    def bytes32(self) -> bytes:
        return bytes(self.take(self.u32()))

    def str_map(self) -> dict[str, str]:
        end = self.pos + self.u32()
        out = {}
        while self.pos < end:
            key = self.string()
            out[key] = self.string()
        return out


@dataclass(frozen=True)
class SchemaRec:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class ChannelRec:
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


@dataclass(frozen=True)
class ChunkIndexRec:
    message_start_time: int
    message_end_time: int
    chunk_start_offset: int
    chunk_length: int
    message_index_offsets: dict[int, int]
    compression: str


@dataclass(frozen=True)
class Scan:
    """The summary section of a file: schemas, channels, message count, chunk indexes,
    metadata (name, offset) and attachment names."""

    schemas: dict[int, SchemaRec] = field(default_factory=dict)
    channels: dict[int, ChannelRec] = field(default_factory=dict)
    message_count: int | None = None
    chunks: list[ChunkIndexRec] = field(default_factory=list)
    metadata_offsets: list[tuple[str, int]] = field(default_factory=list)
    attachments: list[str] = field(default_factory=list)


def _record(buf: memoryview, pos: int, opcode: int) -> _Cursor:
    """A cursor over the content of the record at ``pos`` (which must have ``opcode``)."""
    if pos + 9 > len(buf):
        raise ScanError(f"no record at byte {pos}")
    op, length = struct.unpack_from("<BQ", buf, pos)
    if op != opcode or pos + 9 + length > len(buf):
        raise ScanError(f"expected record 0x{opcode:02x} at byte {pos}, found 0x{op:02x}")
    return _Cursor(buf, pos + 9, pos + 9 + length)


def scan(buf: memoryview) -> Scan:
    """The summary section of a complete file (ScanError when there is no footer or summary)."""
    n = len(buf)
    if n < 2 * len(MCAP_MAGIC) + 29 or bytes(buf[n - 8 :]) != MCAP_MAGIC:
        raise ScanError("no footer (the file does not end with the MCAP magic)")
    footer = _record(buf, n - 8 - 29, OP_FOOTER)
    summary_start, summary_offset_start, _crc = footer.unpack("<QQI")
    if summary_start == 0:
        raise ScanError("no summary section")
    end = summary_offset_start or n - 8 - 29
    out = Scan()
    pos = summary_start
    count = None
    while pos < end:
        op, length = struct.unpack_from("<BQ", buf, pos)
        c = _Cursor(buf, pos + 9, pos + 9 + length)
        if c.end > end:
            raise ScanError(f"summary record at byte {pos} runs past the summary")
        if op == OP_SCHEMA:
            sid = c.u16()
            name, enc = c.string(), c.string()
            out.schemas[sid] = SchemaRec(sid, name, enc, c.bytes32())
        elif op == OP_CHANNEL:
            cid, sid = c.unpack("<HH")
            topic, enc = c.string(), c.string()
            out.channels[cid] = ChannelRec(cid, sid, topic, enc, c.str_map())
        elif op == OP_STATISTICS:
            count = c.u64()
        elif op == OP_CHUNK_INDEX:
            start, stop, offset, chunk_len = c.unpack("<QQQQ")
            idx_end = c.pos + c.u32()
            offsets = {}
            while c.pos < idx_end:
                ch, off = c.unpack("<HQ")
                offsets[ch] = off
            c.u64()
            out.chunks.append(ChunkIndexRec(start, stop, offset, chunk_len, offsets, c.string()))
        elif op == OP_ATTACHMENT_INDEX:
            c.unpack("<QQQQQ")
            out.attachments.append(c.string())
        elif op == OP_METADATA_INDEX:
            offset, _length = c.unpack("<QQ")
            out.metadata_offsets.append((c.string(), offset))
        pos += 9 + length
    return Scan(out.schemas, out.channels, count, out.chunks, out.metadata_offsets,
                out.attachments)  # fmt: skip


def metadata_record(buf: memoryview, offset: int) -> tuple[str, dict[str, str]]:
    """Name and content of the Metadata record at ``offset``."""
    c = _record(buf, offset, OP_METADATA)
    return c.string(), c.str_map()


def chunk_data(buf: memoryview, index: ChunkIndexRec) -> bytes:
    """The uncompressed records of a chunk (zstd or uncompressed; CRC checked when set)."""
    c = _record(buf, index.chunk_start_offset, OP_CHUNK)
    _start, _end, size, crc = c.unpack("<QQQI")
    compression = c.string()
    raw = c.take(c.u64())
    if compression == "zstd":
        import zstandard

        try:
            data = zstandard.ZstdDecompressor().decompress(raw, max_output_size=size)
        except zstandard.ZstdError as exc:
            at = index.chunk_start_offset
            raise DamagedChunkError(f"chunk at byte {at}: zstd data damaged ({exc})") from None
    elif compression == "":
        data = bytes(raw)
    else:
        raise ScanError(f"chunk compression {compression!r} is not supported by the fast reader")
    if len(data) != size:
        at = index.chunk_start_offset
        raise DamagedChunkError(f"chunk at byte {at}: {len(data)} B, expected {size}")
    if crc and zlib.crc32(data) != crc:
        raise DamagedChunkError(f"chunk at byte {index.chunk_start_offset}: CRC mismatch")
    return data


def message_index(buf: memoryview, offset: int) -> tuple[int, np.ndarray]:
    """(channel id, (m, 2) uint64 array of log time [ns] and offset in the chunk)."""
    c = _record(buf, offset, OP_MESSAGE_INDEX)
    cid = c.u16()
    n = c.u32()
    if n % 16:
        raise ScanError(f"message index at byte {offset}: length {n} is not a multiple of 16")
    pairs = np.frombuffer(c.take(n), dtype="<u8").reshape(-1, 2)
    return cid, pairs


def gather(data: bytes, offsets: np.ndarray, width: int) -> np.ndarray:
    """(m, width) uint8 bytes of ``data`` starting at each offset (bounds checked)."""
    buf = np.frombuffer(data, dtype=np.uint8)
    offsets = offsets.astype(np.int64)
    if offsets.size and (offsets.min() < 0 or offsets.max() + width > buf.size):
        raise ScanError("a message index points outside its chunk")
    if offsets.size > 1:
        step = int(offsets[1] - offsets[0])
        if step >= width and np.all(np.diff(offsets) == step):  # evenly spaced: a strided view
            first = int(offsets[0])
            view = np.lib.stride_tricks.as_strided(
                buf[first:], shape=(offsets.size, width), strides=(step, 1)
            )
            return np.array(view)
    return buf[offsets[:, None] + np.arange(width)]
