"""Seeds, scheduling, worker count and executor never change a Monte Carlo statistic: in
process, a 2-worker process pool and a Dask LocalCluster give identical statistics (exact
equality), and the records files hold the same records."""

from __future__ import annotations

import json

import pytest

from flightval.simulate import Doublet, SimConfig
from flightval.simulate.handmade import pitch_rate_pi
from flightval.simulate.mc_statistics import MetricLimit
from flightval.simulate.montecarlo import make_cases, read_records, run_monte_carlo
from flightval.trim import FlightCondition

NOMINAL = FlightCondition(vt_fps=502.0, alt_ft=0.0, xcg=0.35)
LIMITS = (
    MetricLimit("alpha_max_deg", "alpha_max_deg", 4.0, "<=", "deg", "simulation.limits.x"),
    MetricLimit("nz_max_g", "nz_max_g", 1.1, "<=", "g", "simulation.limits.y"),
    MetricLimit("tracking_max_q_rps", "tracking_max_q_rps", 0.01, "<=", "rad/s", "s.l.z"),
)


def _cases():
    # 2 points (the second at another xcg: its own group) x 4 seeds, 2 s runs with a doublet
    return make_cases(
        [NOMINAL, NOMINAL.with_(alt_ft=5000.0)],
        pitch_rate_pi(),
        n_seeds=4,
        root_seed=77,
        config=SimConfig(duration_s=2.0),
        commands=(Doublet("q", 0.03, 0.5, 0.5),),
        turbulence="moderate",
    )


def _run(tmp_path, name: str, **kw):
    path = tmp_path / f"{name}.jsonl"
    res = run_monte_carlo(_cases(), progress=False, records_path=path, limits=LIMITS, **kw)
    records = read_records(path)
    for r in records:  # the only fields that depend on where and when a run ran
        r.pop("wall_time_s", None)
    return res, records


@pytest.mark.slow
def test_in_process_pool_and_dask_give_identical_statistics(tmp_path):
    import distributed

    serial, rec_serial = _run(tmp_path, "serial", workers=0)
    assert serial.n_ok == 8 and len(serial.statistics.groups) == 2
    assert serial.records == ()  # streamed to the file, not kept
    pooled, rec_pooled = _run(tmp_path, "pool", workers=2, batch_size=1)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0"
    ) as cluster:
        dask, rec_dask = _run(tmp_path, "dask", scheduler=cluster.scheduler_address)
    assert pooled.executor == "process pool (spawn)" and dask.executor.startswith("dask")
    want = json.dumps(serial.statistics.to_dict())
    assert json.dumps(pooled.statistics.to_dict()) == want
    assert json.dumps(dask.statistics.to_dict()) == want
    assert serial.statistics.worst_cases() == dask.statistics.worst_cases()
    assert rec_serial == rec_pooled == rec_dask
    # the statistics see every metric of every run
    g = serial.statistics.groups[0]
    names = {m.metric for m in g.metrics}
    assert {"alpha_max_deg", "nz_min_g", "rms_q_rps", "tracking_max_q_rps"} <= names
    assert {ex.limit.name for ex in g.limits} == {lim.name for lim in LIMITS}


def test_statistics_are_the_records_file_read_back(tmp_path):
    """The statistics accumulated while streaming equal those of the records file read back
    (in any order) into a fresh accumulator: nothing is lost on the way to disk."""
    import random
    from types import SimpleNamespace

    from flightval.simulate.mc_statistics import StatisticsAccumulator

    cases = _cases()[:3]
    path = tmp_path / "r.jsonl"
    res = run_monte_carlo(cases, workers=0, progress=False, records_path=path, limits=LIMITS)
    back = read_records(path)
    random.Random(0).shuffle(back)
    acc = StatisticsAccumulator(LIMITS)
    blank = dict.fromkeys(("departed", "departure_reason", "departure_time_s", "error", "metrics"))
    for r in back:
        acc.add(r["index"], SimpleNamespace(**{**blank, **r}))
    assert json.dumps(acc.finish().to_dict()) == json.dumps(res.statistics.to_dict())
