"""The tables of a run's report and terminal summary: the requirements not met, the envelope
grid and table, trims, simulations and the CasADi-vs-JSBSim differences (each a
``ReportTable``), built from the pipeline's result dataclasses."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from flightval.conventions import STATE_INDEX
from flightval.pipeline.results import RunResult
from flightval.report.document import (
    Link,
    ReportTable,
)
from flightval.requirements.verdict import RequirementVerdict
from flightval.serialize import to_jsonable

__all__ = [
    "DEG",
    "design_summary",
    "envelope_grid",
    "envelope_map",
    "point_anchor",
    "requirement_tables",
    "summary_tables",
]


DEG = math.pi / 180.0


def design_summary(d) -> dict:
    """One design as results.json lists it: method, stability, named gains, poles [1/s],
    the recipe's choice and notes."""
    return {
        "method": d.method,
        "stable": d.stable,
        "gains": {k: float(v) for k, v in d.controller.gains.items()},
        "max_real_pole_1ps": float(np.max(d.poles.real)) if d.poles.size else None,
        "poles": [{"real": float(z.real), "imag": float(z.imag)} for z in np.sort_complex(d.poles)],
        "choice": to_jsonable(d.choice),
        "notes": list(d.notes),
    }


def point_anchor(label: str, design: str = "") -> str:
    """The HTML id of a point's section (``pt-<label>``) or of a design's section in it."""
    safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in label)
    if design:
        safe += "--" + "".join(c if c.isalnum() or c in "-_" else "_" for c in design)
    return f"pt-{safe}"


def _status(v: RequirementVerdict) -> str:
    if v.passed:
        return "PASS"
    return "FAIL" if v.fails_run else "WARN"


def _verdict_row(v: RequirementVerdict, labels: frozenset[str] = frozenset()) -> tuple:
    point: object = v.point or None
    if v.point and v.point in labels:
        point = Link(v.point, "#" + point_anchor(v.point, v.design if v.design else ""))
    return (
        _status(v),
        v.name,
        point,
        v.design or None,
        v.model or None,
        _num(v.measured),
        f"{'≥' if v.comparison == '>=' else '≤'} {_num(v.required)}",
        _num(v.margin),
        v.unit or None,
        v.source,
    )


_VERDICT_HEADERS = (
    "status",
    "requirement",
    "point",
    "design",
    "model",
    "measured [unit]",
    "required [unit]",
    "margin [unit]",
    "unit",
    "source",
)


def _num(x: float | None, digits: int = 4) -> str | None:
    """A number with ``digits`` significant digits; None for None or NaN, ∞ for infinity."""
    if x is None or not math.isfinite(x):
        return None if x is None or math.isnan(x) else ("∞" if x > 0 else "−∞")
    return format(x, f".{digits}g")


def requirement_tables(result: RunResult) -> dict[str, ReportTable]:
    """The requirement tables: failed and warned verdicts, the envelope map, and every verdict."""
    attention = [*result.failed_requirements, *result.warned_requirements]
    labels = frozenset(p.label for p in result.points)
    groups: dict[tuple[str, str, str, str], list[RequirementVerdict]] = {}
    for v in attention:
        groups.setdefault((_status(v), v.name, v.design, v.model), []).append(v)
    rows = []
    for (status, name, design, model), vs in groups.items():
        worst = min(vs, key=lambda v: v.margin if math.isfinite(v.margin) else -math.inf)
        where: object = None
        if worst.point in labels:
            where = Link(worst.point, "#" + point_anchor(worst.point, worst.design))
        elif worst.point:
            where = worst.point
        n_points = len({v.point for v in vs if v.point})
        rows.append(
            (
                status,
                name,
                design or None,
                model or None,
                n_points or None,
                where,
                _num(worst.measured),
                f"{'≥' if worst.comparison == '>=' else '≤'} {_num(worst.required)}",
                _num(worst.margin),
                worst.unit or None,
                worst.source if len(worst.source) <= 40 else worst.source[:38] + "…",
            )
        )
    tables = {
        "attention": ReportTable(
            (
                "status",
                "requirement",
                "design",
                "model",
                "points",
                "worst at",
                "measured [unit]",
                "required [unit]",
                "margin [unit]",
                "unit",
                "source",
            ),
            tuple(sorted(rows, key=lambda r: r[0] != "FAIL")),
            caption=f"Requirements not met: {len(result.failed_requirements)} FAIL (fail the "
            f"run), {len(result.warned_requirements)} WARN (reported only), of "
            f"{len(result.verdicts)} judged; one row per requirement, design and model, at "
            "the point where it is missed by most (every point's verdicts are in its section)",
        ),
        "map": envelope_map(result),
        "all": ReportTable(
            _VERDICT_HEADERS,
            tuple(_verdict_row(v, labels) for v in result.verdicts),
            caption="Every requirement verdict (margin: distance to the requirement, positive "
            "when met)",
        ),
    }
    return tables


def envelope_map(result: RunResult) -> ReportTable:
    """Per point and model: the flying-qualities Level reached, the worst loop-at-a-time gain
    and phase margins, the worst disk margin, and how many requirements failed or warned."""
    rows = []
    for p in result.points:
        for model in p.trims:
            here = [v for v in result.verdicts if v.point == p.label and v.model == model]
            if not here:
                continue

            def worst(prefix: str, vs=here) -> float:
                vals = [v.measured for v in vs if v.name.startswith(prefix)]
                return min(vals) if vals else math.nan

            level = next((v.measured for v in here if v.name == "fq_level"), math.nan)
            rows.append(
                (
                    Link(p.label, "#" + point_anchor(p.label)),
                    model,
                    f"Level {level:.0f}" if math.isfinite(level) else None,
                    worst("margin_gain_"),
                    worst("margin_phase_"),
                    worst("disk_margin_input_gain"),
                    worst("disk_margin_output_gain"),
                    sum(v.fails_run for v in here),
                    sum(not v.passed and v.severity == "warn" for v in here),
                )
            )
    return ReportTable(
        (
            "point",
            "model",
            "flying qualities",
            "worst GM [dB]",
            "worst PM [deg]",
            "disk input [dB]",
            "disk output [dB]",
            "FAIL",
            "WARN",
        ),
        tuple(rows),
        caption="Envelope map: Level and worst margins per point and model",
        floatfmt=".3g",
    )


def envelope_grid(result: RunResult, model: str) -> ReportTable:
    """One model's envelope as a VT x altitude grid (highest altitude first): each cell the
    point's FAIL and WARN counts and Level, linked to the point's section; – where the grid
    has no point judged on ``model``."""
    vts = sorted({p.condition.vt_fps for p in result.points})
    alts = sorted({p.condition.alt_ft for p in result.points}, reverse=True)
    at = {(p.condition.vt_fps, p.condition.alt_ft): p for p in result.points}
    rows = []
    for h in alts:
        row: list[object] = [f"{h:.0f}"]
        for vt in vts:
            p = at.get((vt, h))
            here = [v for v in result.verdicts if p and v.point == p.label and v.model == model]
            if p is None or not here:
                row.append(None)
                continue
            n_fail = sum(v.fails_run for v in here)
            n_warn = sum(not v.passed and v.severity == "warn" for v in here)
            level = next((v.measured for v in here if v.name == "fq_level"), math.nan)
            status = f"FAIL {n_fail}" if n_fail else f"WARN {n_warn}" if n_warn else "PASS"
            lev = f", Level {level:.0f}" if math.isfinite(level) else ""
            row.append(Link(f"{status}{lev}", "#" + point_anchor(p.label)))
        rows.append(tuple(row))
    return ReportTable(
        ("altitude [ft] / VT [ft/s]", *(f"{vt:.0f}" for vt in vts)),
        tuple(rows),
        caption=f"{model}: verdicts per envelope point (click a cell for the point)",
    )


def summary_tables(result: RunResult) -> list[ReportTable]:
    """The tables of the terminal summary: requirements not met, the envelope map, trims,
    simulations and the CasADi-vs-JSBSim differences (the report adds every verdict)."""
    req = requirement_tables(result)
    trims = ReportTable(
        (
            "point",
            "model",
            "converged",
            "alpha [deg]",
            "theta [deg]",
            "throttle [0-1]",
            "elevator [deg]",
        ),
        tuple(
            (
                p.label,
                m,
                "yes" if t.converged else "NO",
                t.x[STATE_INDEX["alpha"]] / DEG,
                t.x[STATE_INDEX["theta"]] / DEG,
                t.u[0],
                t.u[1],
            )
            for p in result.points
            for m, t in p.trims.items()
        ),
        caption="Trim per point and model",
        floatfmt=".4g",
    )
    tables = [req["attention"], req["map"], trims]
    if result.simulations:
        rows = []
        for s in result.simulations:
            stats = {st["name"]: st for st in s.metrics.get("signals", [])}
            rms = {k: v.get("rms_deviation") for k, v in stats.items()}
            calm = s.command_response or {}
            rows.append(
                (
                    s.point,
                    s.model,
                    s.seed,
                    "DEPARTED" if s.departed else "ok",
                    calm.get("rise_time_s"),
                    calm.get("overshoot_pct"),
                    calm.get("settling_time_s"),
                    rms.get("alpha_rad"),
                    rms.get("nz_g"),
                    _log_link(result, s.log_path) if s.log_path else None,
                )
            )
        tables.append(
            ReportTable(
                (
                    "point",
                    "model",
                    "seed",
                    "status",
                    "calm rise [s]",
                    "calm overshoot [%]",
                    "calm settling [s]",
                    "alpha rms [rad]",
                    "nz rms [g]",
                    "log",
                ),
                tuple(rows),
                caption="Closed-loop nonlinear runs: step metrics of the calm-air run (scenario "
                "commands, no gust), RMS of the gusty run (metrics from the replayed MCAP logs)",
            )
        )
    if result.model_differences:
        diff_rows = []
        for d in result.model_differences:
            t = d["trim"]
            diffs: dict[str, float] = {}
            for run in d["runs"]:
                for sd in run["differences"]:
                    key = sd["name"]
                    diffs[key] = max(diffs.get(key, 0.0), sd["rms_difference"] or 0.0)
            diff_rows.append(
                (
                    d["point"],
                    t["alpha_deg"],
                    t["theta_deg"],
                    t["elevator_deg"],
                    t["throttle"],
                    diffs.get("q_rps"),
                    diffs.get("alpha_rad"),
                    diffs.get("nz_g"),
                )
            )
        tables.append(
            ReportTable(
                (
                    "point",
                    "Δ alpha [deg]",
                    "Δ theta [deg]",
                    "Δ elevator [deg]",
                    "Δ throttle [0-1]",
                    "rms Δ q [rad/s]",
                    "rms Δ alpha [rad]",
                    "rms Δ nz [g]",
                ),
                tuple(diff_rows),
                caption="JSBSim minus CasADi: trims, and RMS differences of the closed-loop runs",
            )
        )
    return tables


def _log_link(result: RunResult, log_path: str | Path) -> Link:
    """A link to a file of the run (an MCAP log, a JSON file), relative to the report's folder
    (the run folder)."""
    rel = os.path.relpath(Path(log_path).resolve(), Path(result.run_dir).resolve())
    return Link(Path(log_path).name, Path(rel).as_posix())


def _design_table(result: RunResult) -> ReportTable:
    """Each design at each point: method, named gains and closed-loop poles of the design loop."""

    def pole(z: dict) -> str:
        re_, im = z["real"], z["imag"]
        if im < 0:
            return ""
        return f"{re_:.3g}" if im == 0 else f"{re_:.3g} ± {im:.3g}j"

    rows = []
    for name, by_point in result.designs.items():
        for label, d in by_point.items():
            gains = ", ".join(f"{k} {v:.4g}" for k, v in d["gains"].items())
            poles = ", ".join(p for p in (pole(z) for z in d.get("poles", [])) if p)
            rows.append((name, label, d["method"], gains or None, poles or None))
    return ReportTable(
        ("design", "point", "method", "gains", "closed-loop poles [1/s]"),
        tuple(rows),
        caption="Designs per point (poles of the design loop: design plant and controller)",
    )


def monte_carlo_table(mc: dict) -> ReportTable | None:
    """The Monte Carlo limits of results.json's ``monte_carlo.statistics``: per point, model
    and limit the metric's median, 95th and 99th percentiles and the probability of exceeding
    the limit with its 95 % Clopper-Pearson interval; None without statistics."""
    groups = (mc.get("statistics") or {}).get("groups") or []
    rows: list[tuple[Any, ...]] = []
    for g in groups:
        rows.append(
            (g["point"], g["model"], "departure", None, None, None, None, None,
             g["p_departure"], _interval(g["departure_ci95"]), g["n_ok"])
        )  # fmt: skip
        for name, m in g["metrics"].items():
            for lim in m.get("limits", ()):
                rows.append(
                    (g["point"], g["model"], name, m.get("unit"), f"{lim['op']} {lim['value']:.4g}",
                     m["p50"], m["p95"], m["p99"], lim["p_exceed"], _interval(lim["ci95"]),
                     lim["n"])
                )  # fmt: skip
    if not rows:
        return None
    return ReportTable(
        ("point", "model", "metric", "unit", "limit", "p50", "p95", "p99", "P(exceed) [-]",
         "95 % CI [-]", "n"),
        tuple(rows),
        caption="Monte Carlo: percentiles (numpy linear) and probability of exceeding each "
        "limit (exact Clopper-Pearson 95 % interval); every run in the records file",
    )  # fmt: skip


def robustness_table(mc: dict) -> ReportTable | None:
    """Linear vs nonlinear over the same parameter dispersions (results.json's
    ``monte_carlo.robustness``): per point, design and model the parameter-box bound at
    scale 1 (first order / exact), the largest covered scale, the nonlinear runs beyond an
    α/nz limit or departed with P and its 95 % interval, the worst run and the agreement;
    None without dispersions."""
    rob = mc.get("robustness") or {}
    rows: list[tuple[Any, ...]] = []

    def met(v: bool | None) -> str | None:
        return None if v is None else ("met" if v else "not met")

    for r in rob.get("rows", ()):
        lin, nl = r.get("linear") or {}, r["nonlinear"]
        w = nl.get("worst") or {}
        worst = None
        if w:
            value = w.get("value")
            worst = f"{w['limit']} = {value:.4g}" if value is not None else f"{w['limit']}: —"
            worst += f" ({w['case_id']})"
        rows.append(
            (r["point"], r["design"], r["model"],
             f"{met(lin.get('first_order_met'))} / {met(lin.get('exact_met'))}" if lin else None,
             lin.get("scale"), f"{nl['k_beyond']} of {nl['n_ok']}", nl["p_beyond"],
             _interval(nl["ci95"]), worst, r["agreement"])
        )  # fmt: skip
    if not rows:
        return None
    names = ", ".join(rob.get("dispersions", ()))
    return ReportTable(
        ("point", "design", "model", "bound (1st order / exact)", "covered scale [-]",
         "runs beyond a limit", "P [-]", "95 % CI [-]", "worst run", "agreement"),
        tuple(rows),
        caption=f"Linear parameter box vs nonlinear Monte Carlo over the same dispersions "
        f"({names}; Gaussian box {rob.get('coverage_sigma', 3.0):g} σ): a run counts when it "
        "departed or crossed an α or nz limit; the bound is sufficient for robust stability "
        "of the linearised loop, not necessary",
    )  # fmt: skip


def _interval(ci: list | tuple) -> str:
    return f"[{ci[0]:.3g}, {ci[1]:.3g}]"
