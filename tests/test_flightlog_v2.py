"""Run-log format ``flightval-log/2`` (ROS 2 CDR messages written by numpy, own MCAP writer):
independent decoding by the mcap project's ROS 2 decoder, time order, the fast reader, summary
logs, field names ROS 2 does not allow, truncation and recovery, and reading the committed
``flightval-log/1`` (JSON) fixture."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from scipy.spatial.transform import Rotation

import flightval.flightlog.reader as reader_module
from flightval.errors import InputError
from flightval.flightlog import (
    CONTRACT_FIELDS,
    LOG_FORMAT,
    TOPIC_EVENTS,
    TOPIC_FIX,
    TOPIC_POSE,
    RunLogWriter,
    foxglove_layout,
    iter_log,
    iter_logs,
    log_info,
    ned_to_geodetic,
    read_log,
    recover,
    write_run_log,
)
from test_flightlog import synthetic_channels

DATA = Path(__file__).resolve().parent / "data"
ORIGIN = (45.0, 7.0, 100.0)
EVENTS = [(0.0, "info", "trim converged"), (1.0, "info", "command step q_rps 0 -> 0.0873"),
          (2.5, "warning", "elevator saturated"), (4.99, "info", "end")]  # fmt: skip


def _full_log(path: Path, n: int = 500, dt: float = 0.01) -> tuple[Path, dict]:
    channels = synthetic_channels(n, seed=5)
    st = channels["/aircraft/state"]  # a flyable attitude and position for pose and fix
    k = np.arange(n)
    st["phi_rad"], st["theta_rad"], st["psi_rad"] = 0.3 * np.sin(k / 50), 0.1 + 0 * k, k / 100
    st["north_ft"], st["east_ft"], st["alt_ft"] = 500.0 * k, -20.0 * k, 1e4 + k
    st["alt_ft"][7] = math.nan  # no pose or fix at that sample
    write_run_log(path, dt_s=dt, channels=channels, events=EVENTS, geodetic_origin=ORIGIN,
                  metadata={"run": {"model": "casadi"}}, flush_every_s=1.0,
                  attachments={"trim": {"alpha": 0.03}})  # fmt: skip
    return path, channels


def test_every_message_decodes_with_the_mcap_ros2_decoder_to_read_log_values(tmp_path):
    path, channels = _full_log(tmp_path / "v2.mcap")
    log = read_log(path)
    assert log.metadata["flightval_log"]["format"] == LOG_FORMAT == "flightval-log/2"
    decoded: dict[str, list] = {}
    times: dict[str, list[int]] = {}
    schemas: dict[str, tuple[str, str, str]] = {}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        cdr_topics = [c.topic for c in reader.get_summary().channels.values()
                      if c.message_encoding == "cdr"]  # fmt: skip
        assert set(cdr_topics) == {*channels, TOPIC_POSE, TOPIC_FIX}
        for schema, channel, message, obj in reader.iter_decoded_messages(topics=cdr_topics):
            decoded.setdefault(channel.topic, []).append(obj)
            times.setdefault(channel.topic, []).append(message.log_time)
            schemas[channel.topic] = (schema.name, schema.encoding, channel.message_encoding)
    for topic, fields in channels.items():
        assert schemas[topic][1:] == ("ros2msg", "cdr")
        assert schemas[topic][0].startswith("flightval_msgs/msg/")
        for name in fields:
            got = np.array([getattr(m, name) for m in decoded[topic]])
            assert np.array_equal(got.view(np.uint64), log.topics[topic][name].view(np.uint64))
            assert np.array_equal(got.view(np.uint64), fields[name].view(np.uint64))
        assert np.array_equal(np.array(times[topic]), log.steps[topic] * 10_000_000)
    assert schemas["/aircraft/state"][0] == "flightval_msgs/msg/AircraftState"
    assert schemas["/controller/gains"][0] == "flightval_msgs/msg/ControllerGains"

    # pose: the world -> ned turn once, then ned -> aircraft at every finite state sample
    st = log.topics["/aircraft/state"]
    ok = np.isfinite(st["alt_ft"])
    world, *poses = decoded[TOPIC_POSE]
    assert schemas[TOPIC_POSE][0] == "foxglove_msgs/msg/FrameTransform"
    assert (world.parent_frame_id, world.child_frame_id) == ("world", "ned")
    assert [world.rotation.x, world.rotation.w] == [1.0, 0.0]
    assert len(poses) == ok.sum() == 499
    assert {(p.parent_frame_id, p.child_frame_id) for p in poses} == {("ned", "aircraft")}
    t_ns = np.array(times[TOPIC_POSE][1:])
    assert np.array_equal(t_ns, log.steps["/aircraft/state"][ok] * 10_000_000)
    stamp = np.array([p.timestamp.sec * 10**9 + p.timestamp.nanosec for p in poses])
    assert np.array_equal(stamp, t_ns)
    trans = np.array([[p.translation.x, p.translation.y, p.translation.z] for p in poses])
    ft = 0.3048
    assert np.array_equal(trans, np.column_stack(
        (st["north_ft"][ok] * ft, st["east_ft"][ok] * ft, -st["alt_ft"][ok] * ft)))  # fmt: skip
    quat = np.array([[p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w] for p in poses])
    ref = Rotation.from_euler("ZYX", np.column_stack(
        (st["psi_rad"][ok], st["theta_rad"][ok], st["phi_rad"][ok]))).as_quat()  # fmt: skip
    assert np.allclose(np.abs(np.sum(quat * ref, axis=1)), 1.0, atol=1e-12)

    fixes = decoded[TOPIC_FIX]
    assert schemas[TOPIC_FIX][0] == "foxglove_msgs/msg/LocationFix" and len(fixes) == 499
    lat, lon = ned_to_geodetic(st["north_ft"][ok] * ft, st["east_ft"][ok] * ft, ORIGIN)
    assert np.array_equal([f.latitude for f in fixes], lat)
    assert np.array_equal([f.longitude for f in fixes], lon)
    assert np.array_equal([f.altitude for f in fixes], ORIGIN[2] + st["alt_ft"][ok] * ft)
    assert {f.frame_id for f in fixes} == {"aircraft"}
    assert all(list(f.position_covariance) == [0.0] * 9 for f in fixes)
    assert [(e.level, e.text) for e in log.events] == [(lv, tx) for _t, lv, tx in EVENTS]
    assert log.attachments == ("trim",) and log.metadata["run"] == {"model": "casadi"}


def test_messages_come_in_time_order_and_chunks_carry_indexes(tmp_path):
    path, _ch = _full_log(tmp_path / "o.mcap")
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        last = -1
        n = 0
        for _s, _c, message in reader.iter_messages(log_time_order=True):
            assert message.log_time >= last
            last, n = message.log_time, n + 1
    assert n == summary.statistics.message_count
    assert all(c.message_index_offsets for c in summary.chunk_indexes)
    assert len(summary.chunk_indexes) == 5  # 5 s, a chunk per flush_every_s = 1 s
    info = log_info(path)
    assert info.complete and info.chunks_have_message_indexes
    fields = {t.topic: t.fields for t in info.topics}
    assert fields["/aircraft/state"] == CONTRACT_FIELDS["/aircraft/state"]
    assert fields[TOPIC_POSE][:3] == ("timestamp", "parent_frame_id", "child_frame_id")


def test_v2_logs_take_the_fast_path_and_iter_log_agrees(tmp_path, monkeypatch):
    path, channels = _full_log(tmp_path / "f.mcap")

    def no_fallback(*_a, **_k):
        raise AssertionError("the fast reader fell back to the mcap reader")

    monkeypatch.setattr(reader_module, "_read_with_mcap", no_fallback)
    log = read_log(path, ["/aircraft/outputs"])
    assert list(log.topics) == ["/aircraft/outputs"] and len(log.events) == len(EVENTS)
    with pytest.raises(InputError, match="not in the log"):
        read_log(path, ["/nope"])
    monkeypatch.undo()
    streamed = [s for s in iter_log(path, ["/aircraft/outputs"])]
    assert np.array_equal(
        [s.values["mach"] for s in streamed], channels["/aircraft/outputs"]["mach"]
    )
    assert [s.step for s in streamed] == list(range(500))


def test_summary_logs_keep_state_and_outputs_at_10_hz(tmp_path):
    n, dt = 1000, 1.0 / 120.0
    channels = synthetic_channels(n, seed=2)
    path = write_run_log(tmp_path / "s.mcap", dt_s=dt, channels=channels, events=EVENTS,
                         metadata={"verdicts": {"ok": True}}, geodetic_origin=ORIGIN,
                         mode="summary")  # fmt: skip
    log = read_log(path)
    meta = log.metadata["flightval_log"]
    assert (meta["mode"], meta["decimation"]) == ("summary", "12")  # ceil(0.1 / dt)
    assert set(log.topics) == {"/aircraft/state", "/aircraft/outputs"}
    assert np.array_equal(log.steps["/aircraft/state"], np.arange(0, n, 12))
    assert np.array_equal(log.time_s["/aircraft/outputs"], np.arange(0, n, 12) * dt)
    for topic in log.topics:
        for name, v in channels[topic].items():
            assert np.array_equal(log.topics[topic][name], v[::12])
    assert [e.text for e in log.events] == [t for _t, _l, t in EVENTS]
    assert json.loads(log.metadata["verdicts"]["ok"]) is True
    assert {t.topic for t in log_info(path).topics} == {*log.topics, TOPIC_EVENTS}
    # streaming writer, same mode: the same samples
    with RunLogWriter(tmp_path / "w.mcap", dt_s=dt, mode="summary") as w:
        for k in range(n):
            w.write_sample(k, {t: {f: v[k] for f, v in fs.items()} for t, fs in channels.items()})
    streamed = read_log(tmp_path / "w.mcap")
    assert np.array_equal(streamed.steps["/aircraft/state"], np.arange(0, n, 12))
    assert set(streamed.topics) == set(log.topics)
    with pytest.raises(InputError, match="log mode"):
        write_run_log(tmp_path / "x.mcap", dt_s=dt, channels=channels, mode="sometimes")  # type: ignore[arg-type]


def test_field_names_ros2_does_not_allow_round_trip(tmp_path):
    names = ("K_q", "x-int", "2nd", "k__a", "k_")
    ch = {"/controller/gains": {f: np.arange(3.0) + i for i, f in enumerate(names)}}
    path = write_run_log(tmp_path / "n.mcap", dt_s=0.01, channels=ch)
    log = read_log(path)
    assert tuple(log.topics["/controller/gains"]) == names
    assert [tuple(s.values) for s in iter_log(path)] == [names] * 3
    assert {t.topic: t.fields for t in log_info(path).topics}["/controller/gains"] == names
    with path.open("rb") as f:  # the schema itself is valid ROS 2: the decoder parses it
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        first = next(iter(reader.iter_decoded_messages()))[3]
    assert [getattr(first, a) for a in first.__slots__] == [0.0, 1.0, 2.0, 3.0, 4.0]
    # another run, other gains: the same schema name, its own schema text in its own file
    other = {"/controller/gains": {"k_alpha": np.ones(2)}}
    write_run_log(tmp_path / "o.mcap", dt_s=0.01, channels=other)
    logs = {Path(d.path).name: d for d in iter_logs(tmp_path)}
    assert tuple(logs["o.mcap"].topics["/controller/gains"]) == ("k_alpha",)
    assert tuple(logs["n.mcap"].topics["/controller/gains"]) == names


def test_truncated_v2_log_is_reported_and_recovered_with_binary_messages(tmp_path):
    path, channels = _full_log(tmp_path / "t.mcap")
    data = path.read_bytes()
    with path.open("rb") as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)  # fmt: skip
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(data[: chunks[3].chunk_start_offset + 100])  # in the 4th chunk
    with pytest.raises(InputError, match="truncated"):
        read_log(broken)
    info = log_info(broken)
    assert not info.complete and info.chunk_count == 3
    assert {t.topic: t.schema for t in info.topics}[
        TOPIC_POSE
    ] == "foxglove_msgs/msg/FrameTransform"
    report = recover(broken, tmp_path / "fixed.mcap")
    assert report.chunks == 3 and not report.source_complete
    log = read_log(tmp_path / "fixed.mcap")
    assert np.array_equal(log.steps["/aircraft/state"], np.arange(300))
    assert np.array_equal(log.topics["/gust"]["u_w_fps"], channels["/gust"]["u_w_fps"][:300])
    with (tmp_path / "fixed.mcap").open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        poses = [m for _s, _c, _m, m in reader.iter_decoded_messages(topics=[TOPIC_POSE])]
    assert len(poses) == 300 and poses[0].child_frame_id == "ned"


def test_foxglove_layout_paths_exist_in_a_v2_log(tmp_path):
    ch = synthetic_channels(10)
    ch["/reference"] = {f: np.zeros(10) for f in
                        ("alpha_rad", "q_rps", "nz_g", "beta_rad", "phi_rad", "p_rps")}  # fmt: skip
    path = write_run_log(tmp_path / "l.mcap", dt_s=0.01, channels=ch, events=EVENTS[:1],
                         geodetic_origin=ORIGIN)  # fmt: skip
    info = {t.topic: t for t in log_info(path).topics}
    layout = foxglove_layout()["configById"]
    for pid, cfg in layout.items():
        for series in cfg.get("paths", []):
            topic, name = series["value"].rsplit(".", 1)
            assert name in info[topic].fields, (pid, series["value"])
    assert info[TOPIC_POSE].schema == "foxglove_msgs/msg/FrameTransform"
    assert info[layout["Map!track"]["followTopic"]].schema == "foxglove_msgs/msg/LocationFix"
    assert info[layout["RosOut!events"]["topicToRender"]].schema == "foxglove.Log"


# --------------------------------------------------------------------------------------------
# flightval-log/1 fixture (written by the JSON writer, before the CDR format)
# --------------------------------------------------------------------------------------------


def v1_fixture_channels(n: int = 150) -> dict[str, dict[str, np.ndarray]]:
    """The channels tests/data/log_v1.mcap was written with (exact binary arithmetic)."""
    fields = dict(CONTRACT_FIELDS)
    fields["/controller/state"] = ("x_int_q",)
    fields["/controller/gains"] = ("k_q", "k_i")
    fields["/reference"] = ("q_rps",)
    fields["/sensors/measured"] = ("q_rps", "nz_g")
    fields["/sensors/noise"] = ("q_rps", "nz_g")
    k = np.arange(n, dtype=float)
    out: dict[str, dict[str, np.ndarray]] = {}
    j = 0
    for topic, names in fields.items():
        out[topic] = {}
        for name in names:
            j += 1
            out[topic][name] = (k * j) / 7.0 + j * 0.125
    st = out["/aircraft/state"]
    st["phi_rad"], st["theta_rad"], st["psi_rad"] = k / 1000.0, 0.05 + k / 2000.0, k / 500.0
    st["alt_ft"] = 10000.0 + k * 2.5
    st["alpha_rad"][5] = np.nan  # written as null
    return out


def test_v1_fixture_reads_as_before():
    path = DATA / "log_v1.mcap"
    assert path.stat().st_size < 100_000
    log = read_log(path)
    assert log.metadata["flightval_log"]["format"] == "flightval-log/1"
    expected = v1_fixture_channels()
    assert list(log.topics) == list(expected)
    for topic, fields in expected.items():
        assert list(log.topics[topic]) == list(fields)
        for name, values in fields.items():
            got = log.topics[topic][name]
            if np.isnan(values).any():
                assert np.array_equal(got, values, equal_nan=True)
            else:
                assert np.array_equal(got.view(np.uint64), values.view(np.uint64)), (topic, name)
        assert np.array_equal(log.steps[topic], np.arange(150))
    assert log.dt_s == 0.02 and log.time_s["/gust"][-1] == 149 * 0.02
    assert [e.level for e in log.events] == ["info", "info", "warning", "info"]
    assert log.events[1].text == "command step q_rps 0 -> 0.0873" and log.events[1].step == 50
    assert log.metadata["run"]["seed"] == "7" and log.attachments == ("linear_model",)
    q = [s.values["q_rps"] for s in iter_log(path, ["/aircraft/state"])]
    assert np.array_equal(q, expected["/aircraft/state"]["q_rps"])
    info = log_info(path)
    assert info.complete and info.message_count == 1805 and info.chunk_count == 3
    schemas = {t.topic: t.schema for t in info.topics}
    assert schemas["/aircraft/state"] == "flightval.aircraft.state"
    assert schemas[TOPIC_POSE] == "foxglove.FrameTransform"


def test_v1_fixture_through_the_cli(tmp_path):
    path = DATA / "log_v1.mcap"
    run = subprocess.run([sys.executable, "-m", "flightval", "log", "info", str(path), "--json"],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["message_count"] == 1805
    rep = subprocess.run([sys.executable, "-m", "flightval", "replay", str(path), "--json"],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert rep.returncode == 0, rep.stderr
    report = recover(path, tmp_path / "copy.mcap")
    assert report.source_complete and report.messages == 1805
    assert np.array_equal(read_log(tmp_path / "copy.mcap").topics["/gust"]["u_w_fps"],
                          v1_fixture_channels()["/gust"]["u_w_fps"])  # fmt: skip


def test_a_damaged_chunk_is_an_input_error(tmp_path):
    path, _ch = _full_log(tmp_path / "d.mcap")
    with path.open("rb") as f:
        chunk = make_reader(f).get_summary().chunk_indexes[1]
    data = bytearray(path.read_bytes())
    data[chunk.chunk_start_offset + chunk.chunk_length // 2] ^= 0xFF  # inside the zstd data
    path.write_bytes(bytes(data))
    with pytest.raises(InputError, match="damaged"):
        read_log(path)
    assert log_info(path).complete  # the summary is intact
