"""Linear vs nonlinear robustness to the parameter dispersions, side by side.

For each envelope point and design with parameter-box verdicts (``flightval.uncertainty.point``:
the linear bound σ̄(T)·m < 1 over the box of the ``[uncertainty]`` dispersions, first order and
exact, and the largest covered joint scale) and each model whose Monte Carlo runs flew that
point with the same dispersions sampled (``flightval.simulate.mc_records.case_parameters``),
one row: the linear verdict beside the nonlinear outcome (runs that departed or crossed an α or
nz limit of ``[simulation.limits]``, the proportion with its exact Clopper–Pearson 95 %
interval, per limit, and the worst run) and a one-line agreement statement.

The two answer different questions, and the statement says which way they differ: the linear
bound is a sufficient condition for robust stability of the linearised loop over the box
(conservative: "not covered" does not mean the aircraft departs), the nonlinear runs sample the
box with the scenario's gusts and commands, so they can exceed a limit without any loss of
stability, and can only bound the probability of an exceedance, never exclude one. The
nonlinear runs fly every design of the point together (the controller the deterministic runs
fly), so the designs of one point share their nonlinear numbers; the linear box holds the
CasADi parameters only (the simulation-side ones, e.g. ``actuator_delay_s``, are sampled by
the runs and named in the statement as outside the box).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = ["LIMIT_METRICS", "agreement", "linear_summary", "robustness"]

#: The metrics whose limits the nonlinear side counts (``[simulation.limits]`` α and nz).
LIMIT_METRICS: tuple[str, ...] = ("alpha_max_deg", "alpha_min_deg", "nz_max_g", "nz_min_g")


def linear_summary(verdicts: Iterable[Any]) -> dict[str, Any] | None:
    """The parameter-box verdicts of one design at one point, compact.

    Returns
    -------
    dict or None
        ``first_order_met``, ``exact_met`` (the bound at scale 1; None: not checked),
        ``segment_exact_met``, ``scale_first_order``, ``scale_exact`` [-] (largest joint
        scale of the box covered), ``scale`` (the exact one when checked, else first order),
        ``covered`` (``scale`` ≥ 1), ``parameters`` (the CasADi parameters of the box),
        ``scale_max`` (the cap of the scale search: a scale there is a lower bound); None
        when the design has no parameter-box verdict. :func:`robustness` adds
        ``not_in_box``, the dispersed parameters the box does not hold.
    """
    by = {v.name: v for v in verdicts if v.name.startswith("parameter_box_")}
    if not by:
        return None

    def met(key: str) -> bool | None:
        v = by.get(f"parameter_box_{key}")
        return None if v is None else bool(v.passed)

    def scale(key: str) -> float | None:
        v = by.get(f"parameter_box_scale_{key}")
        return None if v is None or not math.isfinite(v.measured) else float(v.measured)

    s_fo, s_ex = scale("first_order"), scale("exact")
    s = s_ex if s_ex is not None else s_fo
    details: Mapping[str, Any] = next(
        (v.details for k, v in by.items() if k.startswith("parameter_box_scale")), {}
    )
    return {
        "first_order_met": met("first_order"),
        "exact_met": met("exact"),
        "segment_exact_met": met("segment_exact"),
        "scale_first_order": s_fo,
        "scale_exact": s_ex,
        "scale": s,
        "covered": None if s is None else s >= 1.0,
        "parameters": list((details or {}).get("parameters", [])),
        "scale_max": float((details or {}).get("scale_max", math.inf)),
    }


def _nonlinear(
    records: Iterable[Mapping[str, Any]], limits: Sequence[Any], confidence: float
) -> dict[str, Any]:
    """Counts of one group's records: runs beyond any α/nz limit or departed (the union), per
    limit, and the worst run (largest excess relative to max(|limit|, 1))."""
    from flightval.simulate.mc_statistics import Proportion

    n_ok = n_failed = n_departed = k_any = 0
    per = {lim.name: 0 for lim in limits}
    worst: dict[str, Any] | None = None
    for r in records:
        if not r.get("ok"):
            n_failed += 1
            continue
        n_ok += 1
        m = r.get("metrics") or {}
        beyond = bool(r.get("departed"))
        n_departed += beyond
        for lim in limits:
            ex = lim.excess_of(m.get(lim.metric))
            rel = ex / max(abs(lim.value), 1.0)
            if ex > 0:
                per[lim.name] += 1
                beyond = True
            if worst is None or rel > worst["relative_excess"]:
                worst = {
                    "case_id": r.get("case_id"),
                    "limit": lim.name,
                    "value": m.get(lim.metric),
                    "excess": None if not math.isfinite(ex) else ex,
                    "relative_excess": rel,
                    "parameters": r.get("parameters", {}),
                }
        k_any += beyond
    p = Proportion.of(k_any, n_ok, confidence)
    if worst is not None and not math.isfinite(worst["relative_excess"]):
        worst["relative_excess"] = None
    return {
        "n_ok": n_ok,
        "n_failed": n_failed,
        "n_departed": n_departed,
        "k_beyond": k_any,
        "p_beyond": p.p,
        "ci95": list(p.ci95),
        "per_limit": {
            name: {
                "k": k,
                "p_exceed": k / n_ok if n_ok else None,
                "ci95": list(Proportion.of(k, n_ok, confidence).ci95),
            }
            for name, k in per.items()
        },
        "worst": worst,
    }


def agreement(linear: Mapping[str, Any] | None, nl: Mapping[str, Any]) -> tuple[str, str]:
    """(verdict, one line) of a row: 'agree', 'disagree', 'nonlinear only' or 'no runs'.

    Agree: the bound covers the box and no run departed or crossed an α/nz limit, or it does
    not cover it and some did. Disagree otherwise, with the reason: runs beyond a limit where
    the bound covers the box (the bound is robust stability of the linearised loop, the runs
    also carry gusts, commands and large-amplitude effects), or none where it does not (the
    bound is sufficient, not necessary).
    """
    n, k = int(nl["n_ok"]), int(nl["k_beyond"])
    lo, hi = nl["ci95"]
    failed = f"; {nl['n_failed']} not flown (trim or run failed)" if nl["n_failed"] else ""
    if n == 0:
        return "no runs", f"nonlinear: no run flew{failed}"
    if k == 0:
        runs = f"nonlinear: 0 of {n} runs beyond a limit, P ≤ {hi:.2g} (95 %){failed}"
    else:
        which = ", ".join(f"{name} {v['k']}" for name, v in nl["per_limit"].items() if v["k"])
        dep = f"departed {nl['n_departed']}" if nl["n_departed"] else ""
        what = ", ".join(x for x in (which, dep) if x)
        runs = (
            f"nonlinear: {k} of {n} runs beyond a limit ({what}), P = {k / n:.2g} "
            f"[{lo:.2g}, {hi:.2g}] (95 %){failed}"
        )
    if linear is None or linear.get("covered") is None:
        return "nonlinear only", f"linear: no CasADi parameter in the box; {runs}"
    s = linear["scale"]
    scale = f"scale {s:.3g}" if s < linear.get("scale_max", math.inf) else f"scale ≥ {s:.3g}"
    if linear.get("not_in_box"):
        scale += f"; box without {', '.join(linear['not_in_box'])}"
    if linear["covered"]:
        head = f"linear says covered ({scale})"
        if k == 0:
            return "agree", f"agree: {head}, {runs}"
        return "disagree", (
            f"disagree: {head}, {runs}; the bound is robust stability of the linearised loop, "
            "the runs add gusts, commands and large-amplitude effects"
        )
    head = f"linear says not covered ({scale})"
    if k == 0:
        return "disagree", (
            f"disagree: {head}, {runs}; the linear bound is sufficient, not necessary"
        )
    return "agree", f"agree: {head}, {runs}"


def robustness(
    checks: Sequence[Any],
    records_path: str | Path | None,
    limits: Sequence[Any],
    dispersed: Sequence[str],
    coverage_sigma: float,
    confidence: float = 0.95,
) -> dict[str, Any]:
    """The side-by-side of a run (results.json ``monte_carlo.robustness``).

    Parameters
    ----------
    checks : the run's ``PointChecks`` (their parameter-box verdicts)
    records_path : the Monte Carlo records file (``RecordsWriter``), read once, streamed
    limits : the Monte Carlo limits (``MetricLimit``); those on :data:`LIMIT_METRICS` count
    dispersed : the names of the dispersed parameters (``[uncertainty]``)
    coverage_sigma : the Gaussian box half-width [σ]
    confidence : of the intervals [-]

    Returns
    -------
    dict
        ``dispersions``, ``coverage_sigma``, ``limits`` (the names counted) and ``rows``: per
        point, design and model ``linear`` (:func:`linear_summary`), ``nonlinear`` (counts,
        P and interval, per limit, worst run), ``agreement`` and ``statement``.
    """
    from flightval.simulate.mc_records import iter_records

    lims = [lim for lim in limits if lim.metric in LIMIT_METRICS]
    groups: dict[tuple[str, str], list[dict]] = {}
    if records_path is not None and Path(records_path).exists():
        for r in iter_records(records_path):
            keep = {k: r.get(k) for k in ("ok", "departed", "metrics", "case_id", "parameters")}
            groups.setdefault((r.get("point", ""), r.get("model", "")), []).append(keep)
    nl = {key: _nonlinear(recs, lims, confidence) for key, recs in sorted(groups.items())}
    rows = []
    seen_points = set()
    for c in checks:
        lin = linear_summary(c.verdicts)
        if lin is not None and lin["parameters"]:
            lin["not_in_box"] = [n for n in dispersed if n not in lin["parameters"]]
        for (point, model), out in nl.items():
            if point != c.point or (lin is None and point in seen_points):
                continue
            verdict, line = agreement(lin, out)
            rows.append({"point": point, "design": c.design, "model": model, "linear": lin,
                         "nonlinear": out, "agreement": verdict, "statement": line})  # fmt: skip
        seen_points.add(c.point)
    return {
        "dispersions": list(dispersed),
        "coverage_sigma": coverage_sigma,
        "limits": [lim.name for lim in lims],
        "rows": rows,
    }
