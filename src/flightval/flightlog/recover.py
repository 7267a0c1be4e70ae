"""Salvaging truncated run logs (a killed writer, no footer): :func:`recover`
(-> :class:`RecoverReport`)."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from flightval import __version__
from flightval.errors import InputError
from flightval.flightlog.info import (
    _stream_records,
)
from flightval.flightlog.reader import (
    _step_time,
    _time_base,
)
from flightval.flightlog.schema import (
    _check_magic,
)


@dataclass(frozen=True)
class RecoverReport:
    """What :func:`recover` salvaged from a (possibly truncated) log."""

    source: str
    output: str
    source_complete: bool
    chunks: int
    messages: int
    schemas: int
    channels: int
    metadata: int
    attachments: int
    last_time_s: float | None
    stopped: str


@contextlib.contextmanager
def _replacing(dst: Path) -> Iterator[BinaryIO]:
    """A temporary file in ``dst``'s folder, renamed onto ``dst`` when the block completes and
    removed when it fails (``dst`` is untouched until then)."""
    try:
        dst.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=dst.parent, prefix=f".{dst.name}.", suffix=".part")
    except OSError as exc:
        raise InputError(
            f"-o {dst}: cannot write in {dst.parent} ({exc.strerror or exc}); allowed: a file "
            "in a writable folder"
        ) from None
    try:
        with os.fdopen(fd, "wb") as out:
            yield out
            out.flush()
            os.fsync(out.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # as a plain open() would create it
        os.replace(tmp, dst)  # a symlink at dst is replaced, never the file it points to
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def recover(broken: str | Path, fixed: str | Path, *, force: bool = False) -> RecoverReport:
    """Copy every complete chunk (messages, schemas, channels) and metadata/attachments of a log
    into a new, finished MCAP file that the standard reader opens.

    Streams the source with the mcap ``StreamReader`` (chunk CRCs checked) until the data ends
    or the first damaged/incomplete record.

    The input is never written: ``fixed`` must not be the input (same path, a hard or symbolic
    link to it), an existing ``fixed`` is replaced only with ``force``, and the output is
    written to a temporary file in its folder and renamed into place when complete.

    Raises
    ------
    InputError
        The input is not an MCAP file, or ``fixed`` is the input, a folder, or exists (without
        ``force``).
    """
    from mcap.records import Attachment, Channel, Message, Metadata, Schema
    from mcap.writer import CompressionType, IndexType, Writer

    src, dst = Path(broken), Path(fixed)
    _check_magic(src)
    if dst.exists() and os.path.samefile(src, dst):  # same inode: the path, a hard or soft link
        raise InputError(
            f"-o {dst}: is the input log {src} itself (the same file, or a link to it); "
            "allowed: a different file (the input is never written)"
        )
    if dst.is_dir():
        raise InputError(f"-o {dst}: is a folder; allowed: a file name such as FIXED.mcap")
    if (dst.exists() or dst.is_symlink()) and not force:
        raise InputError(
            f"-o {dst}: the file exists; allowed: a new file name, or --force to replace it"
        )
    schema_map: dict[int, int] = {}
    channel_map: dict[int, int] = {}
    n = {"chunks": 0, "messages": 0, "metadata": 0, "attachments": 0}
    metadata: dict[str, dict[str, str]] = {}
    last_time: int | None = None
    with src.open("rb") as stream, _replacing(dst) as out:
        writer = Writer(out, compression=CompressionType.ZSTD, index_types=IndexType.ALL)
        writer.start(profile="", library=f"flightval {__version__} (recovered)")
        gen = _stream_records(stream)
        stopped = "end of data"
        try:
            while True:
                kind, payload = next(gen)
                recs = payload if kind == "chunk" else [payload]
                n["chunks"] += kind == "chunk"
                for rec in recs:
                    if isinstance(rec, Schema):
                        if rec.id not in schema_map:
                            schema_map[rec.id] = writer.register_schema(
                                name=rec.name, encoding=rec.encoding, data=rec.data
                            )
                    elif isinstance(rec, Channel):
                        if rec.id not in channel_map:
                            channel_map[rec.id] = writer.register_channel(
                                topic=rec.topic,
                                message_encoding=rec.message_encoding,
                                schema_id=schema_map.get(rec.schema_id, 0),
                                metadata=dict(rec.metadata),
                            )
                    elif isinstance(rec, Message):
                        cid = channel_map.get(rec.channel_id)
                        if cid is None:  # a message whose channel record was lost
                            continue
                        writer.add_message(
                            channel_id=cid,
                            log_time=rec.log_time,
                            publish_time=rec.publish_time,
                            data=rec.data,
                            sequence=rec.sequence,
                        )
                        n["messages"] += 1
                        last_time = (
                            rec.log_time if last_time is None else max(last_time, rec.log_time)
                        )
                    elif isinstance(rec, Metadata):
                        writer.add_metadata(rec.name, dict(rec.metadata))
                        metadata[rec.name] = dict(rec.metadata)
                        n["metadata"] += 1
                    elif isinstance(rec, Attachment):
                        writer.add_attachment(
                            create_time=rec.create_time,
                            log_time=rec.log_time,
                            name=rec.name,
                            media_type=rec.media_type,
                            data=rec.data,
                        )
                        n["attachments"] += 1
        except StopIteration as stop:
            stopped = stop.value or stopped
        writer.finish()
    dt_s, dt_ns = _time_base(metadata)
    return RecoverReport(
        source=str(src),
        output=str(dst),
        source_complete=stopped == "footer",
        chunks=n["chunks"],
        messages=n["messages"],
        schemas=len(schema_map),
        channels=len(channel_map),
        metadata=n["metadata"],
        attachments=n["attachments"],
        last_time_s=None if last_time is None else _step_time(last_time, dt_s, dt_ns)[1],
        stopped=stopped,
    )
