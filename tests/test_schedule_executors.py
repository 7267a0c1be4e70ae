"""The schedule on every executor (``flightval.executors``): the same results in this process,
in a spawn pool and on a Dask cluster; one BLAS thread per worker; bad ``--scheduler`` values
refused with exit 2 before any work."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from flightval.errors import InputError
from flightval.executors import (
    _loaded_blas,
    blas_threads,
    check_scheduler_address,
    open_executor,
    scheduler_host_port,
)
from flightval.schedule import ScheduleSettings, run_schedules
from flightval.serialize import to_jsonable

SMALL = (
    ScheduleSettings(
        vt_fps=(500.0, 600.0), alt_ft=(0.0, 5000.0), recipe="pitch_rate_cas", refine=False,
        model_form=True,
    ),
    ScheduleSettings(
        vt_fps=(500.0, 600.0), alt_ft=(0.0, 5000.0), recipe="pitch_rate_cas", refine=False,
        xcg=0.30,
    ),
)  # fmt: skip


SCENARIO = """
[scenario]
name = "sched"

[envelope]
vt_fps = [500.0, 600.0]
alt_ft = [0.0]

[[design]]
recipe = "pitch_rate_cas"

[schedule]
enabled = true
refine = false
"""


def _differences(a, b, path: str = "") -> list[tuple[str, object, object]]:
    """(path, a, b) wherever two JSON-like objects differ."""
    if isinstance(a, dict) and isinstance(b, dict) and a.keys() == b.keys():
        return [d for k in a for d in _differences(a[k], b[k], f"{path}.{k}")]
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        pairs = enumerate(zip(a, b, strict=True))
        return [d for i, (x, y) in pairs for d in _differences(x, y, f"{path}[{i}]")]
    return [] if a == b else [(path, a, b)]


def _assert_same(serial, other) -> None:
    """Identical for everything from the CasADi model; JSBSim model-form numbers to 1e-6
    relative (JSBSim's trim moves at 1e-12 with the history of its process, as in
    benchmarks/bench_schedule.py)."""
    for r1, r2 in zip(serial, other, strict=True):
        d1, d2 = to_jsonable(r1.to_dict()), to_jsonable(r2.to_dict())
        d1.pop("plots")
        d2.pop("plots")
        for path, a, b in _differences(d1, d2):
            assert ".model_form." in path, (path, a, b)
            assert isinstance(a, float) and isinstance(b, float), (path, a, b)
            assert abs(a - b) <= 1e-6 * max(abs(a), abs(b)), (path, a, b)


@pytest.fixture(scope="module")
def serial():
    return run_schedules(SMALL)


@pytest.fixture(scope="module")
def cluster():
    """A Dask cluster of 2 worker processes, one thread each, on loopback."""
    import distributed

    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=":0",
    ) as c:  # fmt: skip
        yield c


@pytest.mark.slow
def test_dask_local_cluster_gives_the_serial_results(serial, cluster):
    with open_executor(scheduler=cluster.scheduler_address) as choice:
        assert choice.kind.startswith("dask") and choice.n_workers == 2
        on_dask = run_schedules(SMALL, executor=choice.executor)
    again = run_schedules(SMALL, scheduler=cluster.scheduler_address)
    assert [r.settings for r in on_dask] == list(SMALL)
    assert sum(p.ok for p in on_dask[0].points) == 4 and len(on_dask[0].pairs) == 8  # 4 x 2 ways
    _assert_same(serial, on_dask)
    _assert_same(serial, again)


@pytest.mark.slow
def test_schedule_cli_on_a_dask_cluster(tmp_path: Path, cluster):
    """``flightval schedule --scheduler`` gives the JSON of the in-process run."""
    path = tmp_path / "sched.toml"
    path.write_text(SCENARIO)
    out = {}
    for name, extra in (("dask", ["--scheduler", cluster.scheduler_address]), ("local", [])):
        proc = subprocess.run(
            [sys.executable, "-m", "flightval", "schedule", str(path), "--json",
             "--out", str(tmp_path / name), *extra],
            capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr[-2000:]
        out[name] = json.loads(proc.stdout)
    for d in out.values():
        d.pop("out_dir")
        for sched in d["schedules"]:
            sched.pop("plots")
    assert out["dask"] == out["local"]


def test_process_pool_workers_run_one_blas_thread():
    with open_executor(workers=2) as choice:
        assert choice.kind == "process pool (spawn)" and choice.n_workers == 2
        counts = choice.executor.submit(_blas_counts).result()
    assert counts and set(counts) == {1}


def _blas_counts() -> list[int]:
    import numpy  # noqa: F401  (the BLAS libraries loaded)
    import scipy.linalg  # noqa: F401

    return [int(getattr(lib, getter)()) for lib, _, getter in _loaded_blas()]


def test_blas_threads_is_restored():
    before = _blas_counts()
    with blas_threads(1):
        assert set(_blas_counts()) <= {1}
    assert _blas_counts() == before


def test_workers_one_makes_no_executor():
    with open_executor(workers=1) as choice:
        assert choice.executor is None and choice.kind == "in process"
    with pytest.raises(InputError, match="--workers 0"):
        with open_executor(workers=0):
            pass


@pytest.mark.parametrize("address", ["tcp://127.0.0.1", "tcp://:8786", "tcp://host:port"])
def test_malformed_scheduler_address_is_refused(address):
    with pytest.raises(InputError, match=r"--scheduler .*HOST:PORT"):
        scheduler_host_port(address)


def test_unreachable_scheduler_is_refused():
    with pytest.raises(InputError, match=r"--scheduler .*cannot reach"):
        check_scheduler_address("tcp://127.0.0.1:1", timeout_s=1.0)


@pytest.mark.parametrize("command", ["schedule", "run"])
@pytest.mark.parametrize("address", ["tcp://127.0.0.1", "tcp://127.0.0.1:1"])
def test_cli_refuses_a_bad_scheduler_before_work(tmp_path: Path, command, address):
    path = tmp_path / "sched.toml"
    path.write_text(SCENARIO + f'\n[output]\nlog_dir = "{tmp_path / "logs"}"\n')
    extra = ["--out", str(tmp_path / "out")] if command == "schedule" else []
    proc = subprocess.run(
        [sys.executable, "-m", "flightval", command, str(path), "--scheduler", address, *extra],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert "--scheduler" in proc.stderr and "allowed:" in proc.stderr
    assert not (tmp_path / "out").exists() and not (tmp_path / "logs").exists()


@pytest.mark.slow
def test_run_schedule_stage_on_a_dask_cluster(tmp_path: Path, cluster):
    """``flightval run``'s schedule stage (``--scheduler``) gives the in-process results, with
    the nodes its refinement adds."""
    from flightval.models.session import ModelSession
    from flightval.pipeline.design_stage import design_all
    from flightval.pipeline.progress import RunProgress
    from flightval.pipeline.schedule_stage import gain_schedules
    from flightval.pipeline.trim_stage import trim_points
    from flightval.scenario import load_scenario

    path = tmp_path / "sched.toml"
    path.write_text(SCENARIO.replace("refine = false", "refine = true"))
    sc = load_scenario(path, {"envelope.vt_fps": [400.0, 600.0]})
    out = []
    with ModelSession() as session, RunProgress(False) as prog:
        trimmed = trim_points(sc, ["casadi"], prog, session)
        designed = design_all(sc, trimmed.points, prog)
        for where, scheduler in (("serial", None), ("dask", cluster.scheduler_address)):
            stage = gain_schedules(
                sc, trimmed.points, designed.designs, tmp_path / where, 1, prog, session, scheduler
            )
            schedules = [dict(s) for s in to_jsonable(stage.schedules)]
            for s in schedules:
                s.pop("plots")
            out.append((schedules, [p.condition for p in stage.new_points]))
    assert out[0] == out[1]
