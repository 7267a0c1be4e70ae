"""Monte Carlo sweeps: process pool, Dask LocalCluster, failures, seed independence."""

from __future__ import annotations

import pytest

from flightval.simulate import SimConfig, Step
from flightval.simulate.handmade import pitch_rate_pi
from flightval.simulate.montecarlo import MonteCarloCase, make_cases, run_monte_carlo
from flightval.trim import FlightCondition

CFG = SimConfig(duration_s=2.0)
NOMINAL = FlightCondition(vt_fps=502.0, alt_ft=0.0, xcg=0.35)


def _cases():
    # 2 points x 2 perturbations (xcg, mass) x 2 seeds; the 50 ft/s point cannot be trimmed.
    return make_cases(
        [NOMINAL, FlightCondition(vt_fps=50.0, alt_ft=0.0, xcg=0.35)],
        pitch_rate_pi(),
        n_seeds=2,
        root_seed=123,
        perturbations=[{"xcg": 0.30}, {"mass_slug": 670.0}],
        config=CFG,
        commands=(Step("q", 0.02, 0.5),),
    )


def _key(records):
    return [(r.case_id, r.ok, r.rms_deviation, r.final_state) for r in records]


@pytest.fixture(scope="module")
def serial():
    return run_monte_carlo(_cases(), workers=0, progress=False)


def test_failures_are_reported_without_losing_the_others(serial):
    recs = serial.records
    assert len(recs) == 8 and serial.n_ok == 4
    for r in recs:
        if r.condition["vt_fps"] == 50.0:
            assert not r.ok and r.error is not None and "trim did not converge" in r.error
        else:
            assert r.ok and not r.departed
    # seeds differ between cases of the same point; perturbations change the response
    ok = [r for r in recs if r.ok]
    assert len({r.rms_deviation["alpha_rad"] for r in ok if r.rms_deviation}) == 4
    assert {r.overrides.get("mass_slug") for r in ok} == {None, 670.0}


def test_record_json_keeps_the_dict_shape(serial):
    """A record's JSON form has the keys of a finished run, or of a failure, in this order."""
    from flightval.serialize import to_jsonable

    done = [
        "case_id", "ok", "point", "model", "condition", "overrides", "seed_spawn_key",
        "departed", "departure_reason", "departure_time_s", "rms_deviation",
        "max_abs_surface_deg", "final_state", "metrics", "wall_time_s", "log_path",
    ]  # fmt: skip
    failed = ["case_id", "ok", "point", "model", "condition", "overrides", "error", "traceback"]
    for r in serial.records:
        assert list(to_jsonable(r)) == (done if r.ok else failed)
        assert to_jsonable(r) == r.to_dict()
    summary = serial.to_dict()
    assert "records" not in summary  # results.json keeps counts and statistics, not records
    assert (summary["n_cases"], summary["n_ok"], summary["n_failed"]) == (8, 4, 4)


@pytest.mark.slow
def test_process_pool_gives_the_same_records(serial, capfd):
    pooled = run_monte_carlo(_cases(), workers=2, progress=True)
    assert _key(pooled.records) == _key(serial.records)
    assert pooled.executor == "process pool (spawn)" and pooled.workers == 2
    err = capfd.readouterr()
    assert "Monte Carlo" in err.err and "Monte Carlo" not in err.out  # progress on stderr


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_records(serial):
    import distributed

    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0"
    ) as cluster:
        res = run_monte_carlo(_cases(), scheduler=cluster.scheduler_address, progress=False)
    assert res.executor.startswith("dask") and res.workers == 2
    assert _key(res.records) == _key(serial.records)


def test_jsbsim_case_runs_in_a_sweep():
    case = MonteCarloCase(
        "jsb", NOMINAL, pitch_rate_pi(), seed=5, model="jsbsim", turbulence="light", config=CFG
    )
    res = run_monte_carlo([case], workers=0, progress=False)
    (rec,) = res.records
    assert rec.ok, rec.error
    assert rec.model == "jsbsim" and not rec.departed
    assert res.to_dict()["n_ok"] == 1


@pytest.mark.slow
def test_dask_tcp_loopback_cluster_with_worker_processes():
    import distributed

    cases = make_cases([NOMINAL], pitch_rate_pi(), n_seeds=4, root_seed=3, config=CFG)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=":0"
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        res = run_monte_carlo(cases, scheduler=cluster.scheduler_address, progress=False)
    local = run_monte_carlo(cases, workers=0, progress=False)
    assert res.n_ok == 4 and res.workers == 2
    assert _key(res.records) == _key(local.records)


def test_pool_warm_up_writes_no_log(tmp_path):
    """The pool's warm-up flies case 0 for one step to build its model, trim and loop; it
    writes no file, so a sweep stopped before case 0 runs leaves no log that is not case 0's."""
    from dataclasses import replace

    from flightval.executors import process_pool
    from flightval.simulate.montecarlo import warm_worker

    case = replace(_cases()[0], log_path=str(tmp_path / "case0.mcap"))
    pool = process_pool(1, warm_worker, (case,))
    try:
        assert pool.submit(sum, (1, 2)).result(timeout=120) == 3  # the initializer has run
    finally:
        pool.shutdown(wait=True)
    assert list(tmp_path.iterdir()) == []
