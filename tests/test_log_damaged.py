"""Damaged and truncated MCAP logs give a clear InputError, never a raw library exception."""

from __future__ import annotations

import struct
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest

from flightval.errors import InputError
from flightval.flightlog import iter_log, log_info, mcap_scan, read_log, write_run_log
from flightval.flightlog.mcap_file import OP_CHANNEL
from test_flightlog import synthetic_channels

N_FLIPS = 20


def _outcome(fn) -> str:
    """ "ok", "incomplete" (log_info streamed) or "InputError"; anything else propagates."""
    try:
        result = fn()
    except InputError as exc:
        text = str(exc)
        assert "\n" not in text and text, text
        return "InputError"
    return "incomplete" if getattr(result, "complete", True) is False else "ok"


@pytest.fixture(scope="module")
def damaged(tmp_path_factory) -> list[Path]:
    folder = tmp_path_factory.mktemp("damaged")
    good = write_run_log(folder / "good.mcap", dt_s=0.01, channels=synthetic_channels(300, seed=3),
                         events=[(0.5, "info", "step"), (2.0, "warning", "saturated")],
                         metadata={"run": {"model": "casadi", "seed": "7"}}, flush_every_s=0.5,
                         attachments={"trim": {"alpha": 0.03}})  # fmt: skip
    data = good.read_bytes()
    size = len(data)
    copies = []
    for n in (10, 30, size // 2, size - 20):
        p = folder / f"trunc_{n}.mcap"
        p.write_bytes(data[:n])
        copies.append(p)
    for i in range(N_FLIPS):  # deterministic offsets spread over the file (past the magic)
        offset = 8 + (size - 9) * i // (N_FLIPS - 1)
        flipped = bytearray(data)
        flipped[offset] ^= 0xFF
        p = folder / f"flip_{offset}.mcap"
        p.write_bytes(bytes(flipped))
        copies.append(p)
    for name, blob in _targeted(data).items():
        p = folder / f"{name}.mcap"
        p.write_bytes(blob)
        copies.append(p)
    return copies


def _targeted(data: bytes) -> dict[str, bytes]:
    """Copies damaged where each record type is read: a chunk's zstd frame, a MessageIndex
    length, a summary Channel record and a Metadata record."""
    scan = mcap_scan.scan(memoryview(data))
    chunk = scan.chunks[1]
    out = {}
    # chunk: opcode, length, start, end, size, crc, "zstd", records length, then the frame
    frame = chunk.chunk_start_offset + 9 + 8 + 8 + 8 + 4 + 4 + 4 + 8
    out["zstd_frame"] = _patch(data, frame, b"\x00\x00\x00\x00")
    index = min(chunk.message_index_offsets.values())
    length = struct.unpack_from("<I", data, index + 9 + 2)[0]
    out["message_index_length"] = _patch(data, index + 9 + 2, struct.pack("<I", length - 4))
    summary_start = struct.unpack_from("<Q", data, len(data) - 8 - 29 + 9)[0]
    pos = summary_start
    while data[pos] != OP_CHANNEL:
        pos += 9 + struct.unpack_from("<Q", data, pos + 1)[0]
    out["summary_channel"] = _patch(data, pos + 9 + 2, b"\xff\xff")  # unknown schema id
    _name, offset = scan.metadata_offsets[0]
    out["metadata_name"] = _patch(data, offset + 9 + 4, b"\xff")  # invalid UTF-8
    return out


def _patch(data: bytes, offset: int, new: bytes) -> bytes:
    return data[:offset] + new + data[offset + len(new) :]


def test_damaged_logs_raise_input_error_or_read(damaged):
    outcomes: dict[str, Counter] = {"read_log": Counter(), "log_info": Counter(),
                                    "iter_log": Counter()}  # fmt: skip
    for path in damaged:
        outcomes["read_log"][_outcome(lambda p=path: read_log(p))] += 1
        outcomes["log_info"][_outcome(lambda p=path: log_info(p))] += 1
        outcomes["iter_log"][_outcome(lambda p=path: list(iter_log(p)))] += 1
    assert outcomes["read_log"]["InputError"] >= 1, outcomes
    assert outcomes["iter_log"]["InputError"] >= 1, outcomes
    assert outcomes["log_info"]["incomplete"] >= 1, outcomes  # log_info falls back instead


def test_truncated_to_a_few_bytes_names_the_file(damaged):
    short = damaged[1]  # 30 bytes: shorter than magic + footer (the mcap reader seeks before 0)
    for fn in (read_log, lambda p: list(iter_log(p))):
        with pytest.raises(InputError, match=f"{short.name}: the MCAP file is truncated"):
            fn(short)
    assert not log_info(short).complete  # summarised by streaming its records


def test_each_damaged_record_type(damaged):
    by_name = {p.stem: p for p in damaged}
    for name in ("zstd_frame", "summary_channel", "metadata_name"):
        for fn in (read_log, lambda p: list(iter_log(p))):
            with pytest.raises(InputError, match=f"{name}.mcap: the MCAP file is damaged"):
                fn(by_name[name])
    # a bad message index: the fast reader gives up, the mcap reader reads the chunks
    assert read_log(by_name["message_index_length"]).topics
    # a bad Metadata record: summarised by streaming the records (which stops at it)
    assert not log_info(by_name["metadata_name"]).complete


def test_missing_file_keeps_its_error(tmp_path):
    for fn in (read_log, log_info, lambda p: list(iter_log(p))):
        with pytest.raises(InputError, match="no such log file"):
            fn(tmp_path / "nope.mcap")


def test_cli_log_info_on_damaged_logs_exits_cleanly(damaged):
    by_name = {p.stem: p for p in damaged}
    for name in ("trunc_30", "metadata_name", "summary_channel"):
        cmd = [sys.executable, "-m", "flightval", "log", "info", str(by_name[name])]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        assert proc.returncode in (0, 2), (name, proc.returncode, proc.stderr)
        assert "Traceback" not in proc.stderr, (name, proc.stderr)
