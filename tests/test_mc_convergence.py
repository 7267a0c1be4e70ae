"""Histograms and running estimates of a Monte Carlo sweep (``simulate.mc_convergence``)
against numpy and the closed-form interval, and the report's Monte Carlo figures from a real
sweep (CLI subprocess)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flightval.simulate.mc_convergence import (
    checkpoints,
    histogram,
    running_mean,
    running_proportion,
)
from flightval.simulate.mc_statistics import clopper_pearson

ROOT = Path(__file__).resolve().parents[1]


def test_checkpoints_are_increasing_and_end_at_n() -> None:
    for n in (1, 5, 10, 11, 200, 100_000):
        ns = checkpoints(n)
        assert ns[-1] == n and ns[0] == min(10, n)
        assert np.all(np.diff(ns) > 0) and ns.size <= 20
    assert checkpoints(0).size == 0


def test_histogram_counts_every_finite_value_like_numpy() -> None:
    x = np.random.default_rng(4).normal(size=1000)
    x[:7] = np.nan
    h = histogram(x)
    counts, edges = np.histogram(x[7:], bins=20)
    assert h is not None
    assert h["counts"] == counts.tolist() and np.allclose(h["edges"], edges, rtol=0, atol=0)
    assert sum(h["counts"]) == 993
    assert histogram(np.full(5, 2.0)) == {"edges": [2.0, 2.0], "counts": [5]}
    assert histogram(np.array([np.nan])) is None


def test_running_estimates_end_at_the_full_sample() -> None:
    rng = np.random.default_rng(7)
    x = rng.exponential(size=300)
    r = running_mean(x)
    assert r is not None and r["n"][-1] == 300
    assert r["mean"][-1] == pytest.approx(float(np.mean(x)), rel=1e-12)
    n10 = r["n"][0]
    assert r["mean"][0] == pytest.approx(float(np.mean(x[:n10])), rel=1e-12)
    beyond = x > 2.0
    p = running_proportion(beyond, 0.95)
    assert p is not None
    k = int(beyond.sum())
    assert p["p"][-1] == k / 300
    lo, hi = clopper_pearson(k, 300, 0.95)
    assert (p["low"][-1], p["high"][-1]) == (lo, hi)
    # the interval narrows as runs are added
    assert p["high"][-1] - p["low"][-1] < p["high"][0] - p["low"][0]


@pytest.mark.slow
def test_report_shows_the_monte_carlo_figures(tmp_path) -> None:
    sets = [
        "simulation.monte_carlo_runs=12",
        "simulation.duration_s=4.0",
        'simulation.models=["casadi"]',
        'envelope.models=["casadi"]',
        "envelope.vt_fps=[600.0]",
    ]
    cmd = [sys.executable, "-m", "flightval", "run", str(ROOT / "scenarios/monte_carlo.toml"),
           "--log-dir", str(tmp_path), "--no-progress", "--json"]  # fmt: skip
    for s in sets:
        cmd += ["--set", s]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode in (0, 1), proc.stderr
    out = json.loads(proc.stdout)
    run_dir = Path(out["run_dir"])
    mc = json.loads((run_dir / "results.json").read_text())["monte_carlo"]
    group = mc["statistics"]["groups"][0]
    alpha = group["metrics"]["alpha_max_deg"]
    assert sum(alpha["histogram"]["counts"]) == alpha["n"] == 12
    assert alpha["running"]["n"][-1] == 12
    html = (run_dir / "report.html").read_text()
    assert "Monte Carlo at vt600_h5000 casadi" in html
    for kind in ("hist", "bands", "convergence"):
        assert re.search(rf"alt='mc_vt600_h5000_casadi_{kind}'", html), kind
