"""Hardening: SIGINT / SIGTERM stop ``flightval run`` promptly with aborted results, and the plant
is integrated at its own step whatever the controller's rate.

The signal tests run the real CLI in subprocesses (real models, real compiler, a real process
pool) and signal it once a marker shows the stage to interrupt: the run folder, the JIT's C
file, the first log. They check the exit status (130 SIGINT, 143 SIGTERM), the time from the
signal to the exit, results.json marked aborted, the one JSON object on stdout and that every
log left behind opens with the standard MCAP reader (or is salvaged by ``flightval log
recover``).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from flightval.simulate import SimConfig, simulate_casadi, simulate_jsbsim
from flightval.simulate.handmade import pitch_rate_pi
from flightval.turbulence import GustHistory

ROOT = Path(__file__).resolve().parents[1]
PITCH = ROOT / "scenarios" / "pitch_rate_cas.toml"
#: The run must be gone this long after the signal (it takes 0.3-1.5 s on an idle machine).
EXIT_WITHIN_S = 6.0
#: Generous bound for a marker to appear (start-up, trim, design, checks, simulations).
MARKER_TIMEOUT_S = 240.0


def _start(log_dir: Path, *sets: str, extra: tuple[str, ...] = (), env=None, session=False):
    args = [sys.executable, "-m", "flightval", "run", str(PITCH), "--json", "--no-progress",
            "--log-dir", str(log_dir), *extra]  # fmt: skip
    for s in sets:
        args += ["--set", s]
    return subprocess.Popen(
        args,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=session,
    )


def _wait_for(proc: subprocess.Popen, found, what: str) -> None:
    deadline = time.monotonic() + MARKER_TIMEOUT_S
    while not found():
        if proc.poll() is not None:
            _, err = proc.communicate()
            pytest.fail(f"flightval exited ({proc.returncode}) before {what}: {err[-2000:]}")
        if time.monotonic() > deadline:
            proc.kill()
            proc.communicate()
            pytest.fail(f"no {what} within {MARKER_TIMEOUT_S:g} s")
        time.sleep(0.02)


def _signal(proc: subprocess.Popen, sig: int, group: bool = False) -> tuple[str, str, float]:
    """Send the signal (to the process, or to its process group as a terminal Ctrl-C does);
    return (stdout, stderr, seconds from the signal to the exit)."""
    t0 = time.monotonic()
    if group:
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    try:
        out, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f"still running 120 s after {signal.Signals(sig).name}: {err[-2000:]}")
    return out, err, time.monotonic() - t0


def _assert_aborted(proc, out: str, err: str, elapsed: float, log_dir: Path, name: str) -> dict:
    code = {"SIGINT": 130, "SIGTERM": 143}[name]
    assert proc.returncode == code, err[-3000:]
    assert elapsed < EXIT_WITHIN_S, f"exited {elapsed:.1f} s after {name}"
    (results,) = log_dir.glob("*/results.json")
    data = json.loads(results.read_text())
    assert data["aborted"] == name and data["passed"] is False and data["exit_code"] == code
    lines = out.splitlines()
    assert len(lines) == 1, out[-2000:]  # --json: exactly one JSON object, the aborted results
    assert json.loads(lines[0]) == data
    for path in data["logs"]:
        with open(path, "rb") as f:
            assert make_reader(f).get_summary().statistics.message_count > 0, path
    assert set(data["interrupted_logs"]) <= set(data["logs"])
    for path in data["unfinished_logs"]:  # no footer: flightval log recover salvages it
        fixed = log_dir / (Path(path).stem + "-fixed.mcap")
        rec = subprocess.run(
            [sys.executable, "-m", "flightval", "log", "recover", path, "-o", str(fixed)],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert rec.returncode == 0, rec.stderr
        with open(fixed, "rb") as f:
            assert make_reader(f).get_summary() is not None
    return data


def _children(pid: int) -> list[int]:
    """PIDs of the live child processes of ``pid`` (Linux /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            out.append(int(stat.parent.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


# ------------------------------------------------------------------------------- signals


@pytest.mark.slow
def test_sigint_half_a_second_into_start_up(tmp_path):
    """SIGINT 0.5 s after the run folder appears (trim/linearise under way): exit 130 at once,
    results.json aborted 'SIGINT', one JSON object on stdout."""
    proc = _start(tmp_path)
    _wait_for(proc, lambda: any(p.is_dir() for p in tmp_path.iterdir()), "run folder")
    time.sleep(0.5)
    out, err, elapsed = _signal(proc, signal.SIGINT)
    data = _assert_aborted(proc, out, err, elapsed, tmp_path, "SIGINT")
    assert data["scenario"] == "pitch_rate_cas" and Path(data["run_dir"]).is_dir()


@pytest.mark.slow
@pytest.mark.parametrize("to_group", [False, True], ids=["to-process", "to-process-group"])
def test_sigint_while_the_jit_compiles_is_not_swallowed(tmp_path, to_group):
    """SIGINT while the C compiler builds the closed loop (the first simulation). It used to be
    lost: CasADi ran the compiler through system(), which ignores SIGINT in the caller, and a
    Ctrl-C to the whole group (which kills the compiler too) came back as 'JIT compilation
    failed', after which the run went on in the virtual machine."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    logs = tmp_path / "runs"
    proc = _start(logs, env={**os.environ, "TMPDIR": str(tmp)}, session=True)
    _wait_for(proc, lambda: any(tmp.glob("flightval-jit-*/*.c")), "JIT C file")
    time.sleep(0.2)
    out, err, elapsed = _signal(proc, signal.SIGINT, group=to_group)
    _assert_aborted(proc, out, err, elapsed, logs, "SIGINT")
    assert "virtual machine" not in err  # no fallback: the interrupt was an interrupt
    left = [p.name for p in tmp.iterdir()]
    assert not left, f"compiler / JIT files left behind: {left}"


@pytest.mark.slow
def test_sigterm_mid_simulation_of_several_seeds(tmp_path):
    """SIGTERM while the seeds are flown on both models: exit 143 within seconds, the finished
    logs kept (the one being written is closed and readable), results.json aborted."""
    seeds = "simulation.seeds=[" + ", ".join(str(i) for i in range(30)) + "]"
    proc = _start(tmp_path, seeds, "simulation.duration_s=20.0")
    _wait_for(proc, lambda: any(tmp_path.glob("*/logs/*__seed0.mcap")), "first seed log")
    time.sleep(0.3)
    out, err, elapsed = _signal(proc, signal.SIGTERM)
    data = _assert_aborted(proc, out, err, elapsed, tmp_path, "SIGTERM")
    assert 1 <= len(data["logs"]) < 2 * 30 + 2  # 2 models x 30 seeds (+ 2 calm-air runs)
    assert set(data["logs"]) | set(data["unfinished_logs"]) == {
        str(p) for p in tmp_path.glob("*/logs/**/*.mcap")
    }


@pytest.mark.slow
def test_sigterm_during_monte_carlo_on_a_process_pool(tmp_path):
    """SIGTERM during a Monte Carlo sweep on two worker processes: the queued runs are
    cancelled, the workers stopped (none left, no log written after the exit), the finished
    runs' records and logs kept, exit 143 within seconds."""
    # 400 runs per model: the sweep (about 100 summary-logged runs/s per worker) is still
    # running when the signal comes
    proc = _start(tmp_path, "simulation.monte_carlo_runs=400", extra=("--workers", "2"))
    _wait_for(proc, lambda: any(tmp_path.glob("*/logs/montecarlo/*.mcap")), "Monte Carlo log")
    time.sleep(0.3)
    workers = _children(proc.pid)
    out, err, elapsed = _signal(proc, signal.SIGTERM)
    data = _assert_aborted(proc, out, err, elapsed, tmp_path, "SIGTERM")
    mc = data["monte_carlo"]
    assert mc["aborted"] is True and mc["n_cases"] == 800  # 2 models x 400 runs
    from flightval.simulate.montecarlo import read_records

    records = read_records(mc["records_path"])  # streamed as each batch completed
    failed = [(r["case_id"], r.get("error")) for r in records if not r["ok"]]
    assert not failed, f"cases the stop interrupted were recorded as failed runs: {failed}"
    assert mc["n_finished"] == len(records) == mc["n_ok"] < mc["n_cases"]
    on_disk = {str(p) for p in tmp_path.glob("*/logs/montecarlo/*.mcap")}
    assert 1 <= len(on_disk) < 800
    time.sleep(1.0)
    assert {str(p) for p in tmp_path.glob("*/logs/montecarlo/*.mcap")} == on_disk
    assert workers and not [w for w in workers if _alive(w)], "worker processes left running"
    assert "Traceback" not in err, err[-3000:]


def _c_handlers() -> dict[int, int]:
    """The C-level handler address of SIGINT and SIGTERM (glibc's struct sigaction: the
    handler is its first member on every Linux architecture; only that member is read)."""
    import ctypes

    class Sigaction(ctypes.Structure):
        _fields_ = [("handler", ctypes.c_void_p), ("mask", ctypes.c_ulong * 16),
                    ("flags", ctypes.c_int), ("restorer", ctypes.c_void_p)]  # fmt: skip

    libc = ctypes.CDLL(None, use_errno=True)
    out = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        sa = Sigaction()
        assert libc.sigaction(int(sig), None, ctypes.byref(sa)) == 0
        out[int(sig)] = sa.handler or 0
    return out


def test_models_and_jit_leave_the_abort_handlers_in_place(f16, nominal_trim):
    """Neither JSBSim nor CasADi (trim, linearisation, the JIT compile) installs its own
    SIGINT/SIGTERM handler, at the Python or the C level: what flightval run installs first
    stays in force for the whole run."""
    from flightval.abort import handlers_installed, install_abort_handlers
    from flightval.models import cached_model
    from flightval.simulate.casadi_loop import CompiledLoop, LoopDims

    restore = install_abort_handlers()
    try:
        before = _c_handlers()
        assert handlers_installed() and all(before.values())
        jsb = cached_model("jsbsim", dt_s=0.01)
        jsb.session(jsb.trim(nominal_trim.condition)).step(10)
        f16.linearize(f16.trim(nominal_trim.condition))
        loop = CompiledLoop(f16.function, LoopDims(2, 1, 1, 1, 0, 1, 1, 0, 3, False), None, "gcc")
        assert loop.jit  # compiled by the child-process compiler
        assert handlers_installed() and _c_handlers() == before
    finally:
        restore()


# ------------------------------------------------------------------------------- plant step


def _held_gust(dt_s: float, n: int, step_at_s: float = 0.5) -> GustHistory:
    """A 5 ft/s vertical gust step, sampled at dt_s (the same held signal at any rate)."""
    t = np.arange(n) * dt_s
    g = np.zeros((n, 6))
    g[t >= step_at_s - 1e-9, 2] = 5.0
    return GustHistory(t, g, dt_s)


def test_plant_substeps_follow_the_controller_period():
    for hz, n in ((100.0, 1), (50.0, 2), (10.0, 10), (1.0 / 0.3, 30)):
        cfg = SimConfig(dt_s=1.0 / hz)
        assert cfg.plant_substeps == cfg.jsbsim_substeps == n
        assert cfg.plant_step_s <= 0.01 + 1e-15 and cfg.jsbsim_step_s <= 0.01 + 1e-15
    assert SimConfig(dt_s=0.1, plant_substeps=4).plant_substeps == 4  # explicit counts kept


def test_casadi_10_hz_controller_takes_10_plant_steps(f16, nominal_trim):
    """With a 10 Hz controller the CasADi plant takes 10 RK4 steps of 0.01 s per controller
    step: a run whose controller holds the trim surfaces (zero gains, so its rate cannot
    matter) reproduces every 10th sample of the same run at 100 Hz, gust step included, while
    one RK4 step of 0.1 s (the old behaviour) does not."""
    hold = pitch_rate_pi(0.0, 0.0, 0.0)
    slow = simulate_casadi(
        f16, nominal_trim, hold, SimConfig(duration_s=3.0, dt_s=0.1), gust=_held_gust(0.1, 30)
    )
    fast = simulate_casadi(
        f16, nominal_trim, hold, SimConfig(duration_s=3.0, dt_s=0.01), gust=_held_gust(0.01, 300)
    )
    assert slow.info["plant_substeps"] == 10 and slow.info["plant_step_s"] == pytest.approx(0.01)
    assert fast.info["plant_substeps"] == 1
    assert slow.x.shape == (30, 13) and slow.t_s[1] == pytest.approx(0.1)  # logs at 10 Hz
    np.testing.assert_allclose(slow.x, fast.x[::10], rtol=1e-10, atol=1e-10)
    old = simulate_casadi(
        f16,
        nominal_trim,
        hold,
        SimConfig(duration_s=3.0, dt_s=0.1, plant_substeps=1),
        gust=_held_gust(0.1, 30),
    )
    assert np.max(np.abs(old.x - fast.x[::10])) > 1e3 * np.max(np.abs(slow.x - fast.x[::10]))


def test_calm_zero_command_run_at_10_hz_stays_at_trim(f16, nominal_trim):
    res = simulate_casadi(f16, nominal_trim, pitch_rate_pi(), SimConfig(duration_s=5.0, dt_s=0.1))
    assert not res.departed
    assert res.info["plant_substeps"] == 10
    assert np.max(np.abs(res.x[:, 1:3] - nominal_trim.x[1:3])) < 1e-6  # alpha, beta
    assert np.max(np.abs(res.x[:, 7])) < 1e-6  # q


def test_jsbsim_10_hz_controller_steps_jsbsim_at_its_own_dt(nominal_trim):
    """JSBSim steps at 0.01 s under a 10 Hz controller: the hold-trim run matches every 10th
    sample of the 100 Hz run exactly (the same FDM steps with the same held inputs)."""
    from flightval.models import cached_model

    jsb = cached_model("jsbsim", dt_s=0.01)
    cond = nominal_trim.condition
    hold = pitch_rate_pi(0.0, 0.0, 0.0)
    slow = simulate_jsbsim(
        jsb, cond, hold, SimConfig(duration_s=3.0, dt_s=0.1), gust=_held_gust(0.1, 30)
    )
    fast = simulate_jsbsim(
        jsb, cond, hold, SimConfig(duration_s=3.0, dt_s=0.01), gust=_held_gust(0.01, 300)
    )
    assert slow.info["plant_step_s"] == pytest.approx(0.01) and slow.info["plant_substeps"] == 10
    np.testing.assert_allclose(slow.x, fast.x[::10], rtol=1e-12, atol=1e-12)


@pytest.mark.slow
def test_gust_only_jsbsim_run_at_10_hz_no_longer_departs(f16, nominal_trim):
    """The pitch-rate CAS at 10 Hz in moderate turbulence for 25 s: with JSBSim stepped at the
    controller period (0.1 s, the old behaviour) the run departs (alpha beyond the data range
    at 15-22 s); at its own 0.01 s step it does not, nor does the CasADi run."""
    from flightval.design.recipes import design_recipe
    from flightval.models import cached_model
    from flightval.simulate import make_gust

    ctrl = design_recipe("pitch_rate_cas", f16.linearize(nominal_trim)).controller
    cond = nominal_trim.condition
    cfg = SimConfig(duration_s=25.0, dt_s=0.1)
    old_cfg = SimConfig(duration_s=25.0, dt_s=0.1, plant_substeps=1, jsbsim_substeps=1)
    gust = make_gust(cond.vt_fps, cond.alt_ft, cfg, 2)
    new = simulate_jsbsim(cached_model("jsbsim", dt_s=0.01), cond, ctrl, cfg, gust=gust, seed=2)
    cas = simulate_casadi(f16, nominal_trim, ctrl, cfg, gust=gust, seed=2)
    assert not new.departed and not cas.departed, (new.departure_reason, cas.departure_reason)
    old = simulate_jsbsim(cached_model("jsbsim", dt_s=0.1), cond, ctrl, old_cfg, gust=gust, seed=2)
    assert old.departed  # what the controller's rate used to do to the physics


def _run_json(log_dir: Path, *sets: str) -> dict:
    args = [sys.executable, "-m", "flightval", "run", str(PITCH), "--json", "--no-progress",
            "--log-dir", str(log_dir)]  # fmt: skip
    for s in sets:
        args += ["--set", s]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert proc.stdout.count("\n") == 1, proc.stderr[-3000:]
    return json.loads(proc.stdout)


@pytest.mark.slow
@pytest.mark.parametrize("rate_hz", [10, 100])
def test_pitch_rate_step_on_both_models_at_10_and_100_hz(tmp_path, rate_hz):
    """The pitch-rate CAS scenario (a 5 deg/s step, moderate turbulence) at a 10 Hz and a 100 Hz
    controller: no run departs on either model, and the logs are at the controller rate."""
    from flightval.flightlog import read_log

    result = _run_json(tmp_path, f"simulation.controller_rate_hz={rate_hz}")
    sims = result["simulations"]
    assert {s["model"] for s in sims} == {"casadi", "jsbsim"}
    for s in sims:
        assert not s["departed"], (s["model"], s["seed"], s["departure_reason"])
        assert not s["command_response"]["departed"], s["model"]
    assert read_log(sims[0]["log_path"]).dt_s == pytest.approx(1.0 / rate_hz)


def test_a_signal_whose_exception_was_lost_still_stops_the_run():
    """Python ignores an exception raised by a signal handler that ran inside a weakref
    callback or ``__del__`` ("Exception ignored in ..."), seen in the SIGTERM test: the run's
    progress steps then raise it (``raise_if_aborted``) until the run is stopping."""

    from flightval import abort

    restore = abort.install_abort_handlers()
    try:
        abort.raise_if_aborted()  # nothing received: no exception
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.2)
        except abort.RunAborted:
            pass  # swallowed, as in a weakref callback
        assert abort.abort_requested() == "SIGTERM"
        with pytest.raises(abort.RunAborted) as info:
            abort.raise_if_aborted()
        assert info.value.exit_code == 143
        abort.mark_stopping()
        abort.raise_if_aborted()  # stopping: the clean-up is not interrupted again
    finally:
        restore()
        abort._STATE.update(received=None, count=0, stopping=False)
