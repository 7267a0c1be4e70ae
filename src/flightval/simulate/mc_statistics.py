"""Statistics of a Monte Carlo sweep, accumulated in one pass over streamed records.

Per envelope point and model (a *group*) and per metric a record carries
(``MonteCarloRecord.metrics``: peaks, RMS deviations, saturation times, tracking errors),
:class:`StatisticsAccumulator` keeps the values only, as compact float64 arrays with the case
index of each run (8 bytes per run and metric, 8 per run; never the record objects), and
:meth:`StatisticsAccumulator.finish` computes, with the values put in case-index order first
(so that neither the arrival order nor the executor changes a bit of any result):

- ``n``: finite values; ``mean`` = sum(x) / n; ``std`` the sample standard deviation
  sqrt(sum((x - mean)^2) / (n - 1)) (None for n < 2); ``min``, ``max``;
- ``p5``, ``p50``, ``p95``, ``p99``: ``numpy.percentile(x, q, method="linear")``, i.e. the
  order statistic at the fractional rank (n - 1) q / 100, interpolated linearly between its
  two neighbours (the default of numpy, type 7 of Hyndman & Fan 1996);
- per :class:`MetricLimit` on the metric, the probability of exceeding it, p = k / n over the
  n runs that flew (a missing or non-finite value counts as exceeding: a run that blew up is not
  within a limit), with its exact (Clopper–Pearson) two-sided interval at confidence 1 - a
  (:func:`clopper_pearson`), and the worst few runs (largest excess over the limit);
- departures (p and its interval, the causes, the first runs by case index with their times)
  and failed cases (the first by case index with their errors).

Memory: the values (8 B x runs x (metrics + 1) per group) and bounded lists; 1e5 runs of 30
metrics hold about 25 MB.
"""

from __future__ import annotations

import heapq
import math
from array import array
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, Final, Literal, Protocol

import numpy as np

from flightval.simulate.mc_convergence import histogram, running_mean, running_proportion

__all__ = [
    "CONFIDENCE",
    "PERCENTILES",
    "PERCENTILE_METHOD",
    "GroupStatistics",
    "LimitExceedance",
    "MetricLimit",
    "MetricSummary",
    "MonteCarloStatistics",
    "Proportion",
    "StatisticsAccumulator",
    "clopper_pearson",
    "metric_unit",
    "summarize",
]

#: Confidence of the exceedance and departure intervals [-].
CONFIDENCE: float = 0.95
#: Percentiles reported per metric [%].
PERCENTILES: tuple[int, ...] = (5, 50, 95, 99)
#: How they are computed (``numpy.percentile(..., method=PERCENTILE_METHOD)``).
PERCENTILE_METHOD: Final = "linear"
#: Departed and failed runs listed per group (the first by case index; all are counted).
MAX_LISTED: int = 100
#: Worst runs kept per limit.
N_WORST: int = 3

#: Unit of a metric by the suffix of its name.
_UNITS = {"deg": "deg", "dps": "deg/s", "rad": "rad", "rps": "rad/s", "g": "g", "s": "s",
          "fps": "ft/s", "ft": "ft", "pct": "%"}  # fmt: skip


def metric_unit(name: str) -> str:
    """The unit of a metric from the suffix of its name (e.g. 'nz_max_g' -> 'g'; '' when the
    name carries none)."""
    return _UNITS.get(name.rpartition("_")[2], "")


def clopper_pearson(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Exact two-sided binomial interval of a proportion k / n (Clopper & Pearson 1934).

    low = B^-1(a/2; k, n - k + 1) and high = B^-1(1 - a/2; k + 1, n - k), with a = 1 -
    confidence and B^-1 the inverse regularised incomplete beta function
    (``scipy.stats.beta.ppf``); low = 0 for k = 0, high = 1 for k = n. E.g. k = 0 of n:
    high = 1 - (a/2)^(1/n); k = n: low = (a/2)^(1/n). n = 0: (0, 1).
    """
    from scipy.stats import beta

    if not 0 <= k <= n:
        raise ValueError(f"k = {k} of n = {n}: need 0 <= k <= n")
    if n == 0:
        return 0.0, 1.0
    a = 1.0 - confidence
    low = 0.0 if k == 0 else float(beta.ppf(a / 2, k, n - k + 1))
    high = 1.0 if k == n else float(beta.ppf(1 - a / 2, k + 1, n - k))
    return low, high


@dataclass(frozen=True)
class Proportion:
    """k of n runs, p = k / n (None for n = 0), and its Clopper–Pearson interval ``ci95``."""

    k: int
    n: int
    p: float | None
    ci95: tuple[float, float]

    @classmethod
    def of(cls, k: int, n: int, confidence: float = CONFIDENCE) -> Proportion:
        return cls(k, n, k / n if n else None, clopper_pearson(k, n, confidence))


@dataclass(frozen=True)
class MetricLimit:
    """A requirement limit on a metric: ``metric op value`` is within it.

    Attributes
    ----------
    metric : the record metric it limits (e.g. 'alpha_max_deg')
    name : the limit's name (e.g. 'alpha_max_deg')
    value : the limit [unit]
    op : '<=' (a value above it exceeds) or '>=' (a value below it exceeds)
    unit : unit of the value
    source : the scenario key it comes from (e.g. 'simulation.limits.alpha_max_deg')
    """

    metric: str
    name: str
    value: float
    op: Literal["<=", ">="]
    unit: str
    source: str

    def excess(self, values: np.ndarray) -> np.ndarray:
        """How far beyond the limit (> 0: exceeded) [unit]; +inf for a non-finite value."""
        v = np.asarray(values, float)
        e = v - self.value if self.op == "<=" else self.value - v
        return np.where(np.isfinite(v), e, math.inf)

    def excess_of(self, value: float | None) -> float:
        """:meth:`excess` of one value (+inf for None or a non-finite value) [unit]."""
        if value is None or not math.isfinite(value):
            return math.inf
        return value - self.value if self.op == "<=" else self.value - value


@dataclass(frozen=True)
class MetricSummary:
    """Summary statistics of one metric over a group's runs (module docstring: formulas)."""

    metric: str
    unit: str
    n: int
    n_nonfinite: int
    mean: float | None
    std: float | None
    min: float | None
    max: float | None
    p5: float | None
    p50: float | None
    p95: float | None
    p99: float | None
    histogram: dict[str, Any] | None = None
    running: dict[str, list] | None = None


def summarize(metric: str, values: np.ndarray) -> MetricSummary:
    """:class:`MetricSummary` of ``values`` (in the order given; the accumulator passes them
    in case-index order): finite values only, percentiles by ``numpy.percentile(...,
    method="linear")``, the sample standard deviation (ddof = 1)."""
    v = np.asarray(values, float)
    x = v[np.isfinite(v)]
    n = int(x.size)
    if n == 0:
        return MetricSummary(metric, metric_unit(metric), 0, int(v.size), *([None] * 8))
    pct = np.percentile(x, list(PERCENTILES), method=PERCENTILE_METHOD)
    p5, p50, p95, p99 = (float(p) for p in pct)
    return MetricSummary(  # histogram and running mean: ``mc_convergence``
        metric,
        metric_unit(metric),
        n,
        int(v.size - n),
        float(np.mean(x)),
        float(np.std(x, ddof=1)) if n > 1 else None,
        float(np.min(x)),
        float(np.max(x)),
        p5,
        p50,
        p95,
        p99,
        histogram=histogram(x),
        running=running_mean(v),
    )


@dataclass(frozen=True)
class WorstCase:
    """A run near or beyond a limit: its case, value and excess over the limit [unit]."""

    case_id: str
    index: int
    value: float | None
    excess: float | None


@dataclass(frozen=True)
class LimitExceedance:
    """A limit, the proportion of runs beyond it and the worst runs (largest excess first)."""

    limit: MetricLimit
    exceed: Proportion
    worst: tuple[WorstCase, ...] = ()
    running: dict[str, list] | None = None

    def to_dict(self) -> dict[str, Any]:
        lim = self.limit
        return {
            "name": lim.name,
            "metric": lim.metric,
            "value": lim.value,
            "op": lim.op,
            "unit": lim.unit,
            "source": lim.source,
            "n": self.exceed.n,
            "k": self.exceed.k,
            "p_exceed": self.exceed.p,
            "ci95": list(self.exceed.ci95),
            "worst": [w.__dict__ for w in self.worst],
            "running": self.running,
        }


@dataclass(frozen=True)
class GroupStatistics:
    """Statistics of the runs of one point and model.

    Attributes
    ----------
    point, model : the group
    n_runs, n_ok, n_failed : cases, runs that flew, cases that failed
    departure : runs that departed of those that flew, with the interval
    departure_causes : departed runs per cause
    departures : the first departed runs by case index: case_id, index, time_s [s], reason
    failed : the first failed cases by case index: case_id, index, error
    metrics : one summary per metric
    limits : one exceedance per limit whose metric the records carry
    dispersions : the parameter samples the runs flew: ``applied`` (any run dispersed),
        ``n_runs`` (runs with a sample), ``parameters`` (the names sampled, in first-seen
        order), ``not_applied`` (names the group's model did not take, e.g. JSBSim's)
    """

    point: str
    model: str
    n_runs: int
    n_ok: int
    n_failed: int
    departure: Proportion
    departure_causes: dict[str, int] = field(default_factory=dict)
    departures: tuple[dict[str, Any], ...] = ()
    failed: tuple[dict[str, Any], ...] = ()
    metrics: tuple[MetricSummary, ...] = ()
    limits: tuple[LimitExceedance, ...] = ()
    dispersions: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        by_metric: dict[str, list] = {}
        for ex in self.limits:
            by_metric.setdefault(ex.limit.metric, []).append(ex.to_dict())
        return {
            "point": self.point,
            "model": self.model,
            "n_runs": self.n_runs,
            "n_ok": self.n_ok,
            "n_failed": self.n_failed,
            "n_departed": self.departure.k,
            "p_departure": self.departure.p,
            "departure_ci95": list(self.departure.ci95),
            "departure_causes": dict(self.departure_causes),
            "departures": list(self.departures),
            "failed": list(self.failed),
            "dispersions": dict(self.dispersions),
            "metrics": {
                m.metric: {**m.__dict__, "limits": by_metric.get(m.metric, [])}
                for m in self.metrics
            },
        }


@dataclass(frozen=True)
class MonteCarloStatistics:
    """The statistics of every group (sorted by point, then model)."""

    groups: tuple[GroupStatistics, ...] = ()
    confidence: float = CONFIDENCE

    def worst_cases(self) -> list[dict[str, Any]]:
        """The worst run of each limit of each group (point, model, limit, case, value)."""
        return [
            {"point": g.point, "model": g.model, "limit": ex.limit.name, **ex.worst[0].__dict__}
            for g in self.groups
            for ex in g.limits
            if ex.worst
        ]

    def to_dict(self) -> dict[str, Any]:
        return {
            "confidence": self.confidence,
            "interval": "Clopper-Pearson (exact binomial), scipy.stats.beta.ppf",
            "percentiles": list(PERCENTILES),
            "percentile_method": f"numpy.percentile(method={PERCENTILE_METHOD!r}), "
            "values in case-index order",
            "std": "sample standard deviation (ddof = 1)",
            "groups": [g.to_dict() for g in self.groups],
        }


class StatRecord(Protocol):
    """What the accumulator reads of a record (``MonteCarloRecord``)."""

    @property
    def case_id(self) -> str: ...
    @property
    def ok(self) -> bool: ...
    @property
    def model(self) -> str: ...
    @property
    def point(self) -> str: ...
    @property
    def departed(self) -> bool | None: ...
    @property
    def departure_reason(self) -> str | None: ...
    @property
    def departure_time_s(self) -> float | None: ...
    @property
    def error(self) -> str | None: ...
    @property
    def metrics(self) -> Mapping[str, float] | None: ...


class _Group:
    """The values of one group: case indices and one float64 array per metric."""

    def __init__(self, limits: Iterable[MetricLimit], n_keep: int) -> None:
        self.indices: array = array("q")
        self.values: dict[str, array] = {}
        self.n_failed = 0
        self.causes: Counter[str] = Counter()
        self.departed: list[tuple[int, int, str, float | None, str | None]] = []
        self.failed: list[tuple[int, int, str, str | None]] = []
        self.n_departed = 0
        self.worst: dict[MetricLimit, list[tuple[float, int, str, float]]] = {
            lim: [] for lim in limits
        }
        self.n_keep = n_keep
        self.n_dispersed = 0
        self.sampled: dict[str, None] = {}  # ordered sets of names
        self.not_applied: dict[str, None] = {}


def _keep_first(heap: list, item: tuple, size: int) -> None:
    """Keep the ``size`` items of smallest index (item[1] = index, item[0] = -index)."""
    if len(heap) < size:
        heapq.heappush(heap, item)
    elif item[0] > heap[0][0]:
        heapq.heapreplace(heap, item)


class StatisticsAccumulator:
    """One pass over a sweep's records, in any order (:meth:`add`), then :meth:`finish`.

    Parameters
    ----------
    limits : the requirement limits (each applies to the groups whose records carry its metric)
    max_listed : departed and failed runs listed per group
    n_worst : worst runs kept per limit and group
    """

    def __init__(
        self,
        limits: Iterable[MetricLimit] = (),
        *,
        max_listed: int = MAX_LISTED,
        n_worst: int = N_WORST,
    ) -> None:
        self.limits = tuple(limits)
        self.max_listed = max_listed
        self.n_worst = n_worst
        self._groups: dict[tuple[str, str], _Group] = {}

    def add(self, index: int, record: StatRecord) -> None:
        """Take one record; ``index`` is its case's position in the sweep (the order in which
        the statistics see the values, whatever the order of the calls)."""
        key = (record.point, record.model)
        g = self._groups.get(key)
        if g is None:
            g = self._groups[key] = _Group(self.limits, self.n_worst)
        sample = getattr(record, "parameters", None)  # records read back may lack it
        if sample:
            g.n_dispersed += 1
            g.sampled.update(dict.fromkeys(sample))
            g.not_applied.update(dict.fromkeys(getattr(record, "parameters_not_applied", ())))
        if not record.ok:
            g.n_failed += 1
            _keep_first(g.failed, (-index, index, record.case_id, record.error), self.max_listed)
            return
        if record.departed:
            g.n_departed += 1
            g.causes[str(record.departure_reason)] += 1
            dep = (-index, index, record.case_id, record.departure_time_s,
                   record.departure_reason)  # fmt: skip
            _keep_first(g.departed, dep, self.max_listed)
        row = len(g.indices)
        g.indices.append(index)
        metrics = record.metrics or {}
        for name, value in metrics.items():
            col = g.values.get(name)
            if col is None:  # a metric first seen now: the earlier runs did not have it
                col = g.values[name] = array("d", [math.nan]) * row
            col.append(float(value) if value is not None else math.nan)
        for col in g.values.values():
            if len(col) == row:  # a metric this record does not have
                col.append(math.nan)
        for lim, heap in g.worst.items():
            if lim.metric in metrics:
                v = metrics[lim.metric]
                v = math.nan if v is None else float(v)
                item: tuple[float, int, str, float] = (lim.excess_of(v), -index, record.case_id, v)
                if len(heap) < self.n_worst:
                    heapq.heappush(heap, item)
                elif item > heap[0]:
                    heapq.heapreplace(heap, item)

    def finish(self) -> MonteCarloStatistics:
        """The statistics of every record added (the accumulator may take more records and
        be finished again)."""
        return MonteCarloStatistics(
            tuple(self._group_stats(k, g) for k, g in sorted(self._groups.items()))
        )

    def _group_stats(self, key: tuple[str, str], g: _Group) -> GroupStatistics:
        order = np.argsort(np.frombuffer(g.indices, dtype=np.int64), kind="stable")
        n_ok = len(g.indices)
        metrics, limits = [], []
        for name in sorted(g.values):
            v = np.frombuffer(g.values[name], dtype=np.float64)[order]
            metrics.append(summarize(name, v))
            for lim in self.limits:
                if lim.metric != name:
                    continue
                beyond = lim.excess(v) > 0
                k = int(np.count_nonzero(beyond))
                worst = tuple(
                    WorstCase(cid, -neg, _finite(val), _finite(ex))
                    for ex, neg, cid, val in sorted(g.worst[lim], reverse=True)
                )
                running = running_proportion(beyond, CONFIDENCE)
                limits.append(LimitExceedance(lim, Proportion.of(k, n_ok), worst, running))
        return GroupStatistics(
            point=key[0],
            model=key[1],
            n_runs=n_ok + g.n_failed,
            n_ok=n_ok,
            n_failed=g.n_failed,
            departure=Proportion.of(g.n_departed, n_ok),
            departure_causes=dict(sorted(g.causes.items())),
            departures=tuple(
                {"case_id": c, "index": i, "time_s": t, "reason": r}
                for _, i, c, t, r in sorted(g.departed, key=lambda it: it[1])
            ),
            failed=tuple(
                {"case_id": c, "index": i, "error": e}
                for _, i, c, e in sorted(g.failed, key=lambda it: it[1])
            ),
            metrics=tuple(metrics),
            limits=tuple(limits),
            dispersions={
                "applied": g.n_dispersed > 0,
                "n_runs": g.n_dispersed,
                "parameters": list(g.sampled),
                "not_applied": list(g.not_applied),
            },
        )


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None
