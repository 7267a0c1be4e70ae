"""MCAP run logs: exact round trip, Foxglove extras, flush cadence, crash safety, bad input."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from scipy.spatial.transform import Rotation

from flightval.errors import InputError
from flightval.flightlog import (
    CONTRACT_FIELDS,
    DATA_TOPICS,
    TOPIC_EVENTS,
    TOPIC_FIX,
    TOPIC_POSE,
    RunLogWriter,
    foxglove_layout,
    foxglove_layout_json,
    iter_log,
    iter_logs,
    log_file_name,
    log_info,
    read_log,
    run_metadata,
    write_run_log,
)

REPO = Path(__file__).resolve().parents[1]
DT_S = 1.0 / 120.0


def synthetic_channels(n: int, seed: int = 0) -> dict[str, dict[str, np.ndarray]]:
    """Every contract topic with random float64 values (including awkward ones)."""
    rng = np.random.default_rng(seed)
    fields = dict(CONTRACT_FIELDS)
    fields["/controller/state"] = ("x_int_q", "x_hat_alpha")
    fields["/controller/gains"] = ("k_alpha", "k_q", "k_i")
    fields["/reference"] = ("q_rps", "nz_g")
    fields["/sensors/measured"] = ("alpha_rad", "q_rps", "nz_g")
    fields["/sensors/noise"] = ("alpha_rad", "q_rps", "nz_g")
    fields["/prediction/linear"] = ("q_rps", "alpha_rad", "nz_g")
    out = {t: {f: rng.standard_normal(n) * 10.0 ** rng.integers(-8, 8) for f in fs}
           for t, fs in fields.items()}  # fmt: skip
    # values whose decimal text is long or extreme (v1 wrote JSON text) survive bit for bit
    out["/aircraft/state"]["vt_fps"][:4] = [0.1 + 0.2, 5e-324, 1.7976931348623157e308, -0.0]
    return out


def test_round_trip_is_bit_exact(tmp_path):
    n = 600
    channels = synthetic_channels(n)
    events = [(0.0, "info", "trim converged"), (1.0, "info", "command step q_rps 0 -> 0.0873"),
              (2.5, "warning", "elevator saturated"), ((n - 1) * DT_S, "info", "end")]  # fmt: skip
    metadata = {
        "run": {"scenario": "pitch", "point": "vt502_h0", "model": "casadi", "seed": "7"},
        "trim": {"state": json.dumps({"alpha": 0.0376})},
    }
    path = write_run_log(
        tmp_path / "a.mcap",
        dt_s=DT_S,
        channels=channels,
        events=events,
        metadata=metadata,
        attachments={"linear_model": {"A": [[1.0, 2.0]]}},
    )
    log = read_log(path)
    assert set(log.topics) == set(DATA_TOPICS)
    for topic, fields in channels.items():
        assert list(log.topics[topic]) == list(fields)
        for name, values in fields.items():
            got = log.topics[topic][name]
            # bit-exact (also keeps -0.0 and the subnormal)
            assert got.dtype == np.float64
            assert np.array_equal(got.view(np.uint64), values.view(np.uint64)), (topic, name)
        assert np.array_equal(log.time_s[topic], np.arange(n) * DT_S)
        assert np.array_equal(log.steps[topic], np.arange(n))
    assert [(e.level, e.text) for e in log.events] == [(lv, tx) for _t, lv, tx in events]
    # event times land on the sample grid: |t - t_event| <= dt/2
    for e, (t, _lv, _tx) in zip(log.events, events, strict=True):
        assert abs(e.t_s - t) <= DT_S / 2
    assert log.metadata["run"] == metadata["run"]
    assert log.metadata["trim"] == metadata["trim"]
    assert float(log.metadata["flightval_log"]["dt_s"]) == DT_S
    assert log.attachments == ("linear_model",)
    assert log.label() == "casadi seed 7"


def test_streamed_write_equals_batch_write_and_streamed_read(tmp_path):
    n = 240
    channels = synthetic_channels(n, seed=3)
    with RunLogWriter(tmp_path / "s.mcap", dt_s=DT_S) as w:
        for k in range(n):
            w.write_sample(k, {t: {f: v[k] for f, v in fs.items()} for t, fs in channels.items()})
    write_run_log(tmp_path / "b.mcap", dt_s=DT_S, channels=channels)
    a, b = read_log(tmp_path / "s.mcap"), read_log(tmp_path / "b.mcap")
    for topic in channels:
        for name in channels[topic]:
            assert np.array_equal(a.topics[topic][name], b.topics[topic][name])
    # streaming reader: same values, in time order
    q = [s.values["q_rps"] for s in iter_log(tmp_path / "s.mcap", ["/aircraft/state"])]
    assert np.array_equal(np.array(q), channels["/aircraft/state"]["q_rps"])
    assert [Path(d.path).name for d in iter_logs(tmp_path)] == ["b.mcap", "s.mcap"]


def test_nan_and_infinity_are_stored_as_they_are(tmp_path):
    values = np.array([0.1, math.nan, math.inf, -math.inf])
    values[1:2].view(np.uint64)[0] |= 0xBEEF  # a NaN with a payload survives bit for bit
    ch = {"/aircraft/state": {"alpha_rad": values}}
    log = read_log(write_run_log(tmp_path / "n.mcap", dt_s=0.01, channels=ch))
    got = log.topics["/aircraft/state"]["alpha_rad"]
    assert np.array_equal(got.view(np.uint64), values.view(np.uint64))


def test_chunks_are_indexed_and_flushed_every_flush_period(tmp_path):
    dt, flush = 0.01, 0.5
    n = 1001  # 10 s
    ch = {"/aircraft/state": {"q_rps": np.linspace(0, 1, n)}}
    path = write_run_log(tmp_path / "f.mcap", dt_s=dt, channels=ch, flush_every_s=flush)
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.message_start_time)
    assert len(chunks) >= 10 / flush
    for c in chunks:
        assert c.message_index_offsets, "every chunk must carry message indexes (Foxglove)"
        # a chunk never spans more than the flush period of sim time
        assert (c.message_end_time - c.message_start_time) * 1e-9 <= flush + 1e-9
    info = log_info(path)
    assert info.complete and info.chunks_have_message_indexes
    assert info.chunk_count == len(chunks)
    assert info.start_time_s == 0.0 and info.end_time_s == pytest.approx(10.0, abs=1e-12)


@pytest.mark.parametrize("exc", [RuntimeError, KeyboardInterrupt])
def test_writer_finishes_file_on_exception(tmp_path, exc):
    path = tmp_path / "x.mcap"
    with pytest.raises(exc), RunLogWriter(path, dt_s=0.01) as w:
        for k in range(50):
            w.write_sample(k, {"/aircraft/state": {"q_rps": 0.01 * k}})
        raise exc("boom")
    log = read_log(path)  # the standard (seeking) reader opens it: footer written
    assert log.topics["/aircraft/state"]["q_rps"].size == 50
    assert log.events[-1].level == "error" and exc.__name__ in log.events[-1].text


def test_pose_and_location_fix(tmp_path):
    phi, theta, psi = 0.3, -0.2, 2.0
    north_ft, east_ft, alt_ft = 6076.12, 0.0, 1000.0  # one nautical mile north
    state = {"north_ft": north_ft, "east_ft": east_ft, "alt_ft": alt_ft,
             "phi_rad": phi, "theta_rad": theta, "psi_rad": psi}  # fmt: skip
    path = tmp_path / "p.mcap"
    with RunLogWriter(path, dt_s=0.02, geodetic_origin=(45.0, 7.0, 100.0)) as w:
        w.write_sample(3, {"/aircraft/state": state})
    with path.open("rb") as f:  # decoded by the mcap project's own ROS 2 (CDR) decoder
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        msgs = {}
        for schema, channel, message, decoded in reader.iter_decoded_messages(
            topics=[TOPIC_POSE, TOPIC_FIX]
        ):
            msgs.setdefault(channel.topic, []).append((schema.name, message, decoded))
    (world_schema, _m0, world), (_s, m1, pose) = msgs[TOPIC_POSE]
    assert world_schema == "foxglove_msgs/msg/FrameTransform"
    assert (world.parent_frame_id, world.child_frame_id) == ("world", "ned")
    assert m1.log_time == 3 * 20_000_000
    assert (pose.timestamp.sec, pose.timestamp.nanosec) == (0, 60_000_000)
    assert (pose.parent_frame_id, pose.child_frame_id) == ("ned", "aircraft")
    # independent reference: scipy's intrinsic z-y'-x'' rotation body -> NED
    ref = Rotation.from_euler("ZYX", [psi, theta, phi]).as_quat()  # (x, y, z, w)
    got = np.array([getattr(pose.rotation, k) for k in "xyzw"])
    assert np.allclose(got, ref, atol=1e-12) or np.allclose(got, -ref, atol=1e-12)
    t = pose.translation
    assert (t.x, t.y, t.z) == pytest.approx((north_ft * 0.3048, 0.0, -alt_ft * 0.3048), abs=1e-9)
    schema_name, _m, fix = msgs[TOPIC_FIX][0]
    assert schema_name == "foxglove_msgs/msg/LocationFix"
    assert fix.frame_id == "aircraft" and (fix.timestamp.sec, fix.timestamp.nanosec) == (0, 6e7)
    # 1 nautical mile of latitude is about 1 arc minute (varies by 0.5 % with latitude)
    assert fix.latitude - 45.0 == pytest.approx(1 / 60, rel=5e-3)
    assert fix.longitude == pytest.approx(7.0, abs=1e-12)
    assert fix.altitude == pytest.approx(100.0 + 304.8, abs=1e-9)
    assert list(fix.position_covariance) == [0.0] * 9 and fix.position_covariance_type == 0


def test_log_file_name_is_safe_and_says_everything():
    name = log_file_name("pitch step/gusts", "vt 502, h=0", "JSBSim", 42)
    assert name.endswith(".mcap")
    assert all(c.isalnum() or c in "._+-" for c in name)
    for part in ("pitch_step_gusts", "vt_502_h_0", "JSBSim", "seed42"):
        assert part in name


WRITER_SCRIPT = textwrap.dedent(
    """
    import math, sys, time
    from flightval.flightlog import RunLogWriter

    with RunLogWriter(sys.argv[1], dt_s=0.01, flush_every_s=0.25,
                      metadata={"run": {"model": "casadi", "seed": "1"}}) as w:
        w.event(0, "info", "start")
        last = -1
        for k in range(100000):
            w.write_sample(k, {"/aircraft/state": {"q_rps": math.sin(0.01 * k), "alt_ft": k},
                               "/aircraft/outputs": {"nz_g": 1.0 + 0.001 * k}})
            if w.last_flush_step != last:
                last = w.last_flush_step
                print("FLUSHED", last, flush=True)
            time.sleep(0.001)
    """
)


def test_sigkill_then_recover_loses_nothing_before_last_flush(tmp_path):
    script = tmp_path / "writer.py"
    script.write_text(WRITER_SCRIPT)
    broken, fixed = tmp_path / "broken.mcap", tmp_path / "fixed.mcap"
    proc = subprocess.Popen([sys.executable, str(script), str(broken)], stdout=subprocess.PIPE,
                            text=True)  # fmt: skip
    flushed = []
    try:
        for line in proc.stdout:
            flushed.append(int(line.split()[1]))
            if len(flushed) == 4:
                break
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        proc.stdout.close()
    assert proc.returncode == -signal.SIGKILL
    last_flush = flushed[-1]
    assert last_flush >= 75  # four flushes of 25 samples each happened before the kill

    with pytest.raises(InputError, match="truncated"):
        read_log(broken)
    info = log_info(broken)
    assert not info.complete

    run = subprocess.run(
        [sys.executable, "-m", "flightval", "log", "recover", str(broken), "-o", str(fixed),
         "--json"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout)
    assert report["source_complete"] is False and report["messages"] > 0

    with fixed.open("rb") as f:  # the standard reader opens the recovered file
        reader = make_reader(f)
        assert reader.get_summary().statistics.message_count == report["messages"]
    log = read_log(fixed)
    steps = log.steps["/aircraft/state"]
    assert steps[-1] >= last_flush
    assert np.array_equal(steps, np.arange(steps.size))  # a contiguous prefix, nothing missing
    assert np.array_equal(log.topics["/aircraft/state"]["q_rps"], np.sin(0.01 * steps))
    assert np.array_equal(
        log.steps["/aircraft/outputs"][: last_flush + 1], np.arange(last_flush + 1)
    )
    assert log.metadata["run"] == {"model": "casadi", "seed": "1"}
    assert log.events[0].text == "start"


def test_ctrl_c_leaves_a_finished_file(tmp_path):
    script = tmp_path / "writer.py"
    script.write_text(WRITER_SCRIPT)
    path = tmp_path / "interrupted.mcap"
    # SIGINT at its default in the child, whatever the test runner's worker inherited (an
    # ignored SIGINT would be inherited and Python would then never raise KeyboardInterrupt)
    proc = subprocess.Popen(
        [sys.executable, str(script), str(path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        for n_flushes, _line in enumerate(proc.stdout, start=1):
            if n_flushes == 2:
                break
        os.kill(proc.pid, signal.SIGINT)
        _out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
        for pipe in (proc.stdout, proc.stderr):
            if pipe is not None:
                pipe.close()
    assert "KeyboardInterrupt" in err
    log = read_log(path)  # footer written: the standard reader opens it without recovery
    assert log_info(path).complete
    assert log.events[-1].level == "error" and "KeyboardInterrupt" in log.events[-1].text
    steps = log.steps["/aircraft/state"]
    assert np.array_equal(steps, np.arange(steps.size)) and steps.size > 50


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "flightval", *map(str, args)],
                          capture_output=True, text=True, timeout=120)  # fmt: skip


def test_log_info_cli(tmp_path):
    path = write_run_log(tmp_path / "i.mcap", dt_s=0.01, channels=synthetic_channels(100),
                         metadata={"run": {"model": "jsbsim"}})  # fmt: skip
    run = _cli("log", "info", path, "--json")
    assert run.returncode == 0, run.stderr
    info = json.loads(run.stdout)
    counts = {t["topic"]: t["message_count"] for t in info["topics"]}
    assert counts["/aircraft/state"] == 100 and counts[TOPIC_POSE] == 101
    assert info["metadata"]["run"] == ["model"]
    assert info["end_time_s"] == pytest.approx(0.99, abs=1e-12)
    human = _cli("log", "info", path)
    assert human.returncode == 0 and "/aircraft/outputs" in human.stdout


def test_log_info_and_replay_take_a_file_or_a_folder_alike(tmp_path):
    """One CLI convention: a folder means its ``*.mcap`` logs; both commands say what they found."""
    folder = tmp_path / "logs"
    folder.mkdir()
    for name in ("a.mcap", "b.mcap"):
        write_run_log(folder / name, dt_s=0.01, channels=synthetic_channels(50))
    run = _cli("log", "info", folder, "--json")
    assert run.returncode == 0, run.stderr
    d = json.loads(run.stdout)
    assert d["found"] == 2 and [Path(x["path"]).name for x in d["logs"]] == ["a.mcap", "b.mcap"]
    assert f"found 2 logs in {folder}" in run.stderr
    one = json.loads(_cli("log", "info", folder / "a.mcap", "--json").stdout)
    assert one == d["logs"][0]  # a single file: its summary, as before
    rep = _cli("replay", folder, "--json")
    assert rep.returncode == 0 and f"found 2 logs in {folder}" in rep.stderr
    missing = _cli("log", "info", tmp_path / "nowhere", "--json")
    assert missing.returncode == 2 and "no such log file or folder" in missing.stdout


def test_bad_input_exits_2(tmp_path):
    text = tmp_path / "notes.mcap"
    text.write_text("this is not an MCAP file\n")
    for args in (
        ("log", "info", text),
        ("replay", text),
        ("log", "recover", text, "-o", tmp_path / "o.mcap"),
    ):
        run = _cli(*args, "--json")
        assert run.returncode == 2, args
        assert "not an MCAP file" in json.loads(run.stdout)["error"]
        assert str(text) in run.stderr
    run = _cli("replay", tmp_path / "missing.mcap")
    assert run.returncode == 2 and "no such log" in run.stderr
    with RunLogWriter(tmp_path / "empty.mcap", dt_s=0.01):
        pass
    run = _cli("replay", tmp_path / "empty.mcap")
    assert run.returncode == 2 and "holds no messages" in run.stderr
    write_run_log(tmp_path / "g.mcap", dt_s=0.01, channels={"/gust": {"u_w_fps": np.zeros(3)}})
    with pytest.raises(InputError, match="no topic /aircraft/state"):
        read_log(tmp_path / "g.mcap").field("/aircraft/state", "alpha_rad")
    run = _cli("replay", tmp_path / "g.mcap")
    assert run.returncode == 2 and "/aircraft/state missing" in run.stderr


def test_foxglove_layout_file_matches_and_uses_logged_paths():
    text = (REPO / "foxglove" / "flightval-layout.json").read_text()
    assert text == foxglove_layout_json(), "regenerate foxglove/flightval-layout.json"
    layout = foxglove_layout()
    kinds = {pid.split("!")[0] for pid in layout["configById"]}
    assert {"Plot", "3D", "RosOut", "Map", "Tab"} <= kinds
    known = {**CONTRACT_FIELDS, "/reference": ("alpha_rad", "q_rps", "nz_g", "beta_rad",
                                               "phi_rad", "p_rps")}  # fmt: skip
    for pid, cfg in layout["configById"].items():
        for series in cfg.get("paths", []):
            topic, name = series["value"].rsplit(".", 1)
            assert name in known[topic], (pid, series["value"])
    assert layout["configById"]["RosOut!events"]["topicToRender"] == TOPIC_EVENTS


def test_run_metadata_names_the_run_and_versions(tmp_path):
    import importlib.metadata as im

    meta = run_metadata(scenario="pitch", point="p1", model="jsbsim", seed=3, dt_s=DT_S,
                        verdicts={"ok": True})  # fmt: skip
    assert (meta["model"], meta["seed"], float(meta["dt_s"])) == ("jsbsim", "3", DT_S)
    assert json.loads(meta["package_versions"])["mcap"] == im.version("mcap")
    assert json.loads(meta["verdicts"]) == {"ok": True}
    assert all(isinstance(v, str) for v in meta.values())
    log = read_log(write_run_log(tmp_path / "m.mcap", dt_s=DT_S, metadata={"run": meta},
                                 channels={"/aircraft/state": {"q_rps": np.zeros(2)}}))  # fmt: skip
    assert log.metadata["run"] == meta


def test_topics_without_fields_are_left_out(tmp_path):
    # a controller without states gives /controller/state with no fields
    ch = {"/aircraft/state": {"q_rps": np.arange(3.0)}, "/controller/state": {}}
    log = read_log(write_run_log(tmp_path / "e.mcap", dt_s=0.01, channels=ch))
    assert list(log.topics) == ["/aircraft/state"]
