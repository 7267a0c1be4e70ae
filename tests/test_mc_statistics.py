"""Monte Carlo statistics: Clopper-Pearson intervals against analytic values and scipy's exact
binomial test, summaries against numpy, order independence, exceedance, the records file."""

from __future__ import annotations

import json
import math
import random
import tracemalloc
from dataclasses import dataclass, field

import numpy as np
import pytest
from scipy.stats import binomtest

from flightval.simulate.mc_records import RecordsWriter, iter_records, read_records
from flightval.simulate.mc_statistics import (
    MetricLimit,
    StatisticsAccumulator,
    clopper_pearson,
    metric_unit,
    summarize,
)


@dataclass(frozen=True)
class Rec:
    case_id: str
    ok: bool = True
    model: str = "casadi"
    point: str = "vt502_h0"
    departed: bool | None = False
    departure_reason: str | None = None
    departure_time_s: float | None = None
    error: str | None = None
    metrics: dict = field(default_factory=dict)


def test_clopper_pearson_edges_are_the_analytic_values():
    low, high = clopper_pearson(0, 10)
    assert low == 0.0
    assert high == pytest.approx(1 - 0.025 ** (1 / 10), rel=1e-12)
    assert high == pytest.approx(0.3085, abs=5e-5)
    for n in (1, 7, 50, 1000):
        low, high = clopper_pearson(n, n)
        assert high == 1.0 and low == pytest.approx(0.025 ** (1 / n), rel=1e-12)
    assert clopper_pearson(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        clopper_pearson(3, 2)


@pytest.mark.parametrize("k,n", [(1, 10), (3, 10), (5, 10), (1, 100), (17, 250), (999, 1000)])
def test_clopper_pearson_matches_scipy_exact_binomial_test(k, n):
    # scipy's exact interval is found by root finding (brentq, its own tolerance): 1e-6
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    low, high = clopper_pearson(k, n)
    assert low == pytest.approx(ci.low, rel=1e-6)
    assert high == pytest.approx(ci.high, rel=1e-6)
    if k == 1:  # P(X >= 1) = 1 - (1 - low)^n = 0.025 in closed form
        assert low == pytest.approx(1 - 0.975 ** (1 / n), rel=1e-12)
    # the published table value for 1 of 10 (e.g. Clopper & Pearson 1934; 0.0025 .. 0.4450)
    if (k, n) == (1, 10):
        assert (round(low, 4), round(high, 4)) == (0.0025, 0.4450)


def test_summary_statistics_are_numpy_on_a_known_array():
    rng = np.random.default_rng(3)
    x = rng.normal(2.0, 0.5, 257)
    s = summarize("nz_max_g", np.concatenate([x, [np.nan, np.inf]]))
    assert (s.n, s.n_nonfinite, s.unit) == (257, 2, "g")
    assert s.mean == np.mean(x) and s.std == np.std(x, ddof=1)
    assert (s.min, s.max) == (np.min(x), np.max(x))
    for q, v in zip((5, 50, 95, 99), (s.p5, s.p50, s.p95, s.p99), strict=True):
        assert v == np.percentile(x, q, method="linear")
    # linear interpolation between order statistics: 0..10 -> p5 = 0.5, p99 = 9.9
    t = summarize("x", np.arange(11.0))
    assert (t.p5, t.p50, t.p95, t.p99) == pytest.approx((0.5, 5.0, 9.5, 9.9))
    assert summarize("x", np.array([1.0])).std is None
    assert summarize("x", np.array([np.nan])).n == 0
    assert metric_unit("q_max_abs_rps") == "rad/s" and metric_unit("tracking_max_gamma") == ""


def _records(n: int, seed: int = 0) -> list[Rec]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        point = "vt502_h0" if i % 3 else "vt600_h10000"
        if i % 17 == 5:
            out.append(Rec(f"c{i}", ok=False, point=point, departed=None, error=f"boom {i}"))
            continue
        dep = i % 11 == 3
        out.append(
            Rec(
                f"c{i}",
                point=point,
                departed=dep,
                departure_reason="alpha beyond data range" if dep else None,
                departure_time_s=1.5 + i * 0.01 if dep else None,
                metrics={
                    "alpha_max_deg": float(rng.normal(10, 3)),
                    "nz_min_g": float(rng.normal(0.5, 1.0)),
                    "rms_q_rps": float("nan") if dep else float(rng.uniform(0, 0.1)),
                },
            )
        )
    return out


LIMITS = (
    MetricLimit("alpha_max_deg", "alpha_max_deg", 14.0, "<=", "deg", "simulation.limits.x"),
    MetricLimit("nz_min_g", "nz_min_g", -0.5, ">=", "g", "simulation.limits.y"),
    MetricLimit("rms_q_rps", "gust_rms_q_rps", 0.09, "<=", "rad/s", "requirements.z"),
)


def test_statistics_do_not_depend_on_the_order_of_the_records():
    recs = _records(300)
    ordered = StatisticsAccumulator(LIMITS, max_listed=5)
    for i, r in enumerate(recs):
        ordered.add(i, r)
    shuffled = StatisticsAccumulator(LIMITS, max_listed=5)
    idx = list(range(len(recs)))
    random.Random(1).shuffle(idx)
    for i in idx:
        shuffled.add(i, recs[i])
    a, b = ordered.finish(), shuffled.finish()
    assert json.dumps(a.to_dict()) == json.dumps(b.to_dict())  # bit for bit
    assert a.worst_cases() == b.worst_cases()


def test_exceedance_departures_and_failures_are_counted():
    recs = _records(300)
    acc = StatisticsAccumulator(LIMITS, max_listed=4)
    for i, r in enumerate(recs):
        acc.add(i, r)
    stats = acc.finish()
    assert [g.point for g in stats.groups] == ["vt502_h0", "vt600_h10000"]
    for g in stats.groups:
        mine = [(i, r) for i, r in enumerate(recs) if r.point == g.point]
        ok = [(i, r) for i, r in mine if r.ok]
        assert (g.n_runs, g.n_ok, g.n_failed) == (len(mine), len(ok), len(mine) - len(ok))
        dep = [(i, r) for i, r in ok if r.departed]
        assert g.departure.k == len(dep) and g.departure.n == len(ok)
        assert g.departure.ci95 == clopper_pearson(len(dep), len(ok))
        assert [d["index"] for d in g.departures] == [i for i, _ in dep][:4]
        assert g.departures[0]["time_s"] == dep[0][1].departure_time_s
        assert g.departure_causes == {"alpha beyond data range": len(dep)}
        assert [f["index"] for f in g.failed] == [i for i, r in mine if not r.ok][:4]
        by_name = {ex.limit.name: ex for ex in g.limits}
        alpha = np.array([r.metrics["alpha_max_deg"] for _, r in ok])
        nz = np.array([r.metrics["nz_min_g"] for _, r in ok])
        rms = np.array([r.metrics["rms_q_rps"] for _, r in ok])
        assert by_name["alpha_max_deg"].exceed.k == int(np.sum(alpha > 14.0))
        assert by_name["nz_min_g"].exceed.k == int(np.sum(nz < -0.5))
        # a non-finite value (a departed run's) counts as beyond the limit
        assert by_name["gust_rms_q_rps"].exceed.k == int(np.sum(~(rms <= 0.09)))
        worst = by_name["alpha_max_deg"].worst
        assert [w.value for w in worst] == sorted(alpha, reverse=True)[:3]
        assert worst[0].excess == pytest.approx(max(alpha) - 14.0)
        m = {s.metric: s for s in g.metrics}
        assert m["alpha_max_deg"].mean == np.mean(alpha)
        assert m["rms_q_rps"].n == int(np.isfinite(rms).sum())
    d = stats.to_dict()["groups"][0]
    lim = d["metrics"]["alpha_max_deg"]["limits"][0]
    assert set(lim) >= {"name", "value", "unit", "source", "p_exceed", "ci95", "n", "k"}


def test_records_file_round_trip(tmp_path):
    from flightval.simulate.mc_records import MonteCarloRecord

    path = tmp_path / "mc" / "records.jsonl"
    recs = [
        MonteCarloRecord(f"c{i}", True, "casadi", {}, {}, point="p", metrics={"x": float(i)})
        for i in range(5)
    ]
    recs[2] = MonteCarloRecord("c2", True, "casadi", {}, {}, point="p", metrics={"x": math.nan})
    with RecordsWriter(path) as w:
        for i in (3, 1, 0, 4, 2):  # completion order
            w.write(i, recs[i])
    back = read_records(path)
    assert [r["index"] for r in back] == [0, 1, 2, 3, 4]
    assert back[2]["metrics"]["x"] is None and back[4]["metrics"]["x"] == 4.0
    with path.open("a") as f:
        f.write('{"index": 5, "case_id": "c5"')  # a sweep killed while writing its last line
    assert [r["index"] for r in iter_records(path)] == [3, 1, 0, 4, 2]


def _accumulation_peak(n: int) -> int:
    recs = _records(50)
    tracemalloc.start()
    acc = StatisticsAccumulator(LIMITS)
    for i in range(n):
        acc.add(i, recs[i % 50])
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def test_accumulation_memory_is_the_values_only():
    """200 -> 2000 records: the growth is the float arrays (16 B per run and metric plus
    array over-allocation), not record objects."""
    small, large = _accumulation_peak(200), _accumulation_peak(2000)
    per_record = (large - small) / 1800
    assert per_record < 100, per_record  # 3 metrics: 8 B index + 3 x 8 B values, ~2x slack


def test_limits_of_a_scenario_name_their_keys():
    """[simulation.limits] always; tracking limits for ramps and transitions only (a step jumps:
    no response follows it at once); gust-only runs add the [requirements] gust limits."""
    from pathlib import Path

    from flightval.pipeline.montecarlo_stage import monte_carlo_limits
    from flightval.scenario import load_scenario

    pitch = Path(__file__).resolve().parents[1] / "scenarios" / "pitch_rate_cas.toml"
    step = {lim.name: lim for lim in monte_carlo_limits(load_scenario(pitch))}
    assert step["alpha_max_deg"].value == 25.0 and step["nz_min_g"].op == ">="
    assert step["alpha_max_deg"].source == "simulation.limits.alpha_max_deg"
    assert not any(n.startswith(("tracking", "gust", "surface")) for n in step)
    ramp = load_scenario(
        pitch,
        {"simulation.command[0].kind": "ramp", "simulation.limits.tracking_max_fraction": 0.2},
    )
    by_name = {lim.name: lim for lim in monte_carlo_limits(ramp)}
    assert by_name["tracking_max_q_rps"].value == pytest.approx(0.2 * 0.0873)
    assert by_name["tracking_max_q_rps"].unit == "rad/s"
    calm = load_scenario(
        pitch, {"simulation.command[0].kind": "none", "requirements.gust_rms_q_max_rps": 0.02}
    )
    by_name = {lim.name: lim for lim in monte_carlo_limits(calm)}
    assert by_name["gust_rms_q_rps"].value == 0.02
    assert by_name["gust_rms_q_rps"].source == "requirements.gust_rms_q_max_rps"
    assert "gust_rms_alpha_rad" not in by_name  # 0: not judged
    assert by_name["surface_position_elevator_deg"].value == pytest.approx(25.0)
