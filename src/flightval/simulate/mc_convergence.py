"""Distribution and convergence of Monte Carlo estimates: histograms of a metric and the
estimates after the first n runs (does the estimate settle as runs are added?).

Both work on the values in case-index order (``mc_statistics``), so they are as reproducible as
the statistics. Convergence is reported at about 20 checkpoints n_1 < n_2 < ... = N spaced
logarithmically from ``min(10, N)``: the running mean of a metric, and the running
probability of exceeding a limit with its exact (Clopper–Pearson) interval, whose width
shrinks as 1/sqrt(n) once k > 0.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["CHECKPOINTS", "HISTOGRAM_BINS", "checkpoints", "histogram", "running_mean",
           "running_proportion"]  # fmt: skip

#: Bins of a metric's histogram.
HISTOGRAM_BINS: int = 20
#: Checkpoints of the convergence estimates (at most).
CHECKPOINTS: int = 20


def checkpoints(n: int, count: int = CHECKPOINTS) -> np.ndarray:
    """Numbers of runs at which the running estimates are reported: distinct integers from
    ``min(10, n)`` to ``n``, logarithmically spaced (empty for n = 0)."""
    if n <= 0:
        return np.zeros(0, dtype=np.int64)
    start = min(10, n)
    ns = np.unique(np.round(np.geomspace(start, n, count)).astype(np.int64))
    return ns[(ns >= 1) & (ns <= n)]


def histogram(values: np.ndarray, bins: int = HISTOGRAM_BINS) -> dict[str, Any] | None:
    """Counts of the finite values in ``bins`` equal bins over [min, max] (numpy.histogram);
    None without finite values. A constant metric gets one bin of zero width."""
    x = np.asarray(values, float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return None
    lo, hi = float(x.min()), float(x.max())
    if lo == hi:
        return {"edges": [lo, hi], "counts": [int(x.size)]}
    counts, edges = np.histogram(x, bins=bins, range=(lo, hi))
    return {"edges": [float(e) for e in edges], "counts": [int(c) for c in counts]}


def running_mean(values: np.ndarray) -> dict[str, list] | None:
    """Mean of the finite values among the first n runs, at the :func:`checkpoints`."""
    x = np.asarray(values, float)
    ns = checkpoints(x.size)
    if ns.size == 0:
        return None
    finite = np.isfinite(x)
    total = np.cumsum(np.where(finite, x, 0.0))
    count = np.cumsum(finite)
    mean = [float(total[n - 1] / count[n - 1]) if count[n - 1] else None for n in ns.tolist()]
    return {"n": ns.tolist(), "mean": mean}


def running_proportion(exceeds: np.ndarray, confidence: float) -> dict[str, list] | None:
    """P(exceed) = k/n among the first n runs with its Clopper–Pearson interval, at the
    :func:`checkpoints`."""
    from flightval.simulate.mc_statistics import clopper_pearson

    e = np.asarray(exceeds, bool)
    ns = checkpoints(e.size)
    if ns.size == 0:
        return None
    k = np.cumsum(e)
    ps, lows, highs = [], [], []
    for n in ns.tolist():
        kn = int(k[n - 1])
        lo, hi = clopper_pearson(kn, n, confidence)
        ps.append(kn / n)
        lows.append(lo)
        highs.append(hi)
    return {"n": ns.tolist(), "p": ps, "low": lows, "high": highs}
