"""The worst-case search on real closed-loop runs (CasADi F-16, pitch-rate CAS): the search
finds the 1-cosine gust length a brute-force scan says is worst, gives the same answer on 1
and 2 workers, and ``flightval worst-case`` keeps the CLI contract (subprocesses)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flightval.executors import open_executor
from flightval.models.session import ModelSession
from flightval.scenario import load_scenario
from flightval.worstcase import Evaluator, ExecutorMap, differential_evolution_search
from flightval.worstcase.run import warm_worker
from flightval.worstcase.setup import build_problem

ROOT = Path(__file__).resolve().parents[1]

#: One envelope point, the pitch CAS alone, no command, no random gust: the only searched
#: quantity is the length of an upward 1-cosine pulse of 20 ft/s (its onset and direction
#: fixed). The gust raises the aerodynamic alpha; the aircraft rises with it, so the state's
#: (inertial) alpha dips, deepest for a gust length in the middle of the range (about 1600 ft
#: at 500 ft/s). The limits make that dip the binding requirement (alpha_min 0.5 deg; alpha_max
#: and nz far away), so the worst case is an interior gust length that a scan locates.
GUST_SCENARIO = """
[scenario]
name = "wc_gust"
[aircraft]
name = "f16"
xcg = 0.35
[envelope]
vt_fps = [500.0]
alt_ft = [5000.0]
models = ["casadi"]
[[design]]
recipe = "pitch_rate_cas"
[simulation]
models = ["casadi"]
duration_s = 5.0
[simulation.limits]
alpha_min_deg = 0.5
alpha_max_deg = 45.0
nz_min_g = -20.0
nz_max_g = 20.0
[[simulation.command]]
kind = "none"
[worst_case]
seed = 3
maxiter = 5
popsize = 8
dryden = "none"
discrete_gust_fps = [20.0, 20.0]
discrete_gust_length_ft = [100.0, 4000.0]
discrete_gust_onset_s = [1.0, 1.0]
discrete_gust_direction_deg = [180.0, 180.0]
discrete_gust_shape = "pulse"
[output]
log_dir = "logs"
"""


@pytest.fixture(scope="module")
def gust_problem(tmp_path_factory):
    path = tmp_path_factory.mktemp("wc") / "wc_gust.toml"
    path.write_text(GUST_SCENARIO)
    sc = load_scenario(path)
    with ModelSession() as session:
        yield sc, build_problem(sc, session), session


@pytest.mark.slow
def test_search_finds_the_worst_gust_length_of_a_brute_force_scan(gust_problem):
    _, problem, session = gust_problem
    assert problem.space.names == ("discrete_gust_length_ft",)
    lengths = np.linspace(100.0, 4000.0, 40)
    scan = [problem.evaluate([d], session) for d in lengths]
    margins = np.array([e.margin for e in scan])
    k = int(np.argmin(margins))
    assert 0 < k < len(lengths) - 1  # an interior worst: a tuned gust length
    mapper = ExecutorMap(None)
    out = differential_evolution_search(
        Evaluator(problem, session=session), problem.space, mapper, seed=3, maxiter=5, popsize=8
    )
    assert out.margin <= margins[k] + 1e-9  # at least as bad as the scan's worst
    assert lengths[k - 1] <= out.x[0] <= lengths[k + 1]  # and at the same gust length
    assert out.evaluations == 48 and mapper.count == 48
    # the worst requirement is the one the scan says: the alpha dip
    assert problem.evaluate(out.x, session).requirement == scan[k].requirement
    assert scan[k].requirement == "worst_case_alpha_min"


@pytest.mark.slow
def test_search_on_simulations_is_the_same_on_one_and_two_workers(gust_problem):
    _, problem, session = gust_problem
    kw = {"seed": 4, "maxiter": 2, "popsize": 5}
    one = differential_evolution_search(
        Evaluator(problem, session=session), problem.space, ExecutorMap(None), **kw
    )
    with open_executor(2, None, warm_worker, (problem,)) as choice:
        two = differential_evolution_search(
            Evaluator(problem), problem.space, ExecutorMap(choice.executor, 2), **kw
        )
    assert two.x == one.x and two.margin == one.margin and two.history == one.history


def flightval(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "flightval", *args], capture_output=True, text=True, timeout=600
    )


@pytest.mark.slow
def test_cli_json_log_and_exit_status(tmp_path):
    from flightval.flightlog import read_log

    small = ("worst_case.maxiter=1", "worst_case.popsize=2", "simulation.duration_s=3.0")
    args = [
        "worst-case",
        str(ROOT / "scenarios" / "worst_case.toml"),
        "--json",
        "--no-progress",
        "--log-dir",
        str(tmp_path),
    ]
    for s in small:
        args += ["--set", s]
    proc = flightval(*args)
    assert proc.returncode in (0, 1), proc.stderr
    d = json.loads(proc.stdout)  # exactly one JSON object
    assert set(d) >= {"worst", "monte_carlo_worst", "evaluations", "search", "space", "run_dir"}
    w = d["worst"]
    assert set(w) >= {"margin", "requirement", "case", "log", "verdicts", "passed"}
    assert w["requirement"].startswith("worst_case_") and w["reproduced"]
    assert (proc.returncode == 0) == w["passed"] == d["passed"]
    n_dims = len(d["space"])
    assert d["evaluations"] == 2 * n_dims * 2 == d["monte_carlo_worst"]["evaluations"]
    mc = d["monte_carlo_worst"]
    assert math.isfinite(mc["margin"]) and mc["requirement"].startswith("worst_case_")
    assert {v["name"] for v in w["verdicts"]} >= {"worst_case_alpha_max", "worst_case_nz_max"}
    log = Path(w["log"])
    assert log.is_file() and Path(d["run_dir"]) in log.parents
    assert Path(d["run_dir"]).parent == tmp_path  # nothing written outside the log folder
    assert json.loads((Path(d["run_dir"]) / "worst_case.json").read_text())["worst"] == w
    rl = read_log(log)
    assert 0 < rl.field("/aircraft/state", "alpha_rad").size <= round(3.0 / rl.dt_s) + 1
    # bad input: exit 2 with FILE:LINE, key and allowed values, before any work
    bad = tmp_path / "bad.toml"
    text = (ROOT / "scenarios" / "worst_case.toml").read_text()
    bad.write_text(text.replace('optimizer = "differential_evolution"', 'optimizer = "nelder"'))
    line = next(i for i, t in enumerate(bad.read_text().splitlines(), 1) if "nelder" in t)
    proc = flightval("worst-case", str(bad), "--json", "--log-dir", str(tmp_path / "b"))
    assert proc.returncode == 2
    err = json.loads(proc.stdout)
    assert err["exit_code"] == 2 and f"bad.toml:{line}: key 'worst_case.optimizer'" in err["error"]
    assert "differential_evolution | random" in err["error"]
    assert not (tmp_path / "b").exists()
