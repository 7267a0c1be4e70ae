"""Monte Carlo probability verdicts (``requirements.monte_carlo_p_exceed_max``): the upper end
of the exact 95 % interval of P(departure) and of P(beyond a limit) is judged, against the
closed form of the Clopper–Pearson bound."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from flightval.pipeline.montecarlo_stage import exceedance_verdicts
from flightval.requirements.policy import RequirementSettings
from flightval.simulate.mc_statistics import MetricLimit, StatisticsAccumulator


@dataclass(frozen=True)
class Record:
    case_id: str
    metrics: dict = field(default_factory=dict)
    ok: bool = True
    model: str = "casadi"
    point: str = "vt500_h0"
    departed: bool = False
    departure_reason: str | None = None
    departure_time_s: float | None = None
    error: str | None = None


LIMIT = MetricLimit("alpha_max_deg", "alpha_max_deg", 12.0, "<=", "deg", "simulation.limits")


def _stats(alphas: list[float]):
    acc = StatisticsAccumulator([LIMIT])
    for i, a in enumerate(alphas):
        acc.add(i, Record(f"c{i}", {"alpha_max_deg": a}))
    return acc.finish()


def _by_name(verdicts):
    return {v.name: v for v in verdicts}


def test_not_judged_without_a_required_probability() -> None:
    assert exceedance_verdicts(_stats([5.0] * 12), RequirementSettings()) == ()


def test_no_run_beyond_the_limit_is_judged_by_the_upper_bound() -> None:
    # k = 0 of n = 12: upper bound 1 - 0.025**(1/12) = 0.2646 (closed form)
    upper = 1.0 - 0.025 ** (1.0 / 12.0)
    ok = _by_name(exceedance_verdicts(_stats([5.0] * 12), RequirementSettings(
        monte_carlo_p_exceed_max=0.3, fail_on=("monte_carlo",))))  # fmt: skip
    v = ok["monte_carlo_alpha_max_deg"]
    assert v.measured == pytest.approx(upper, rel=1e-12) and v.passed
    assert v.point == "vt500_h0" and v.model == "casadi" and v.severity == "fail"
    assert ok["monte_carlo_departure"].passed
    # the same runs cannot show P <= 0.2: too few runs for that confidence
    few = _by_name(exceedance_verdicts(_stats([5.0] * 12), RequirementSettings(
        monte_carlo_p_exceed_max=0.2, fail_on=("monte_carlo",))))  # fmt: skip
    assert not few["monte_carlo_alpha_max_deg"].passed
    assert few["monte_carlo_alpha_max_deg"].fails_run


def test_runs_beyond_the_limit_fail_and_warn_by_default() -> None:
    # k = n: lower bound 0.025**(1/n), upper 1
    v = _by_name(exceedance_verdicts(_stats([20.0] * 10), RequirementSettings(
        monte_carlo_p_exceed_max=0.5)))["monte_carlo_alpha_max_deg"]  # fmt: skip
    assert v.measured == 1.0 and not v.passed
    assert v.severity == "warn" and "fail_on" in v.note  # not in requirements.fail_on
