"""The report of a scenario run: requirement tables, the envelope map, trims, designs,
simulations, the CasADi-vs-JSBSim differences (``build_report``), and the summary printed at
the end of ``flightval run`` (``terminal_summary``).

Data flows one way: this module reads the pipeline's result dataclasses
(``flightval.pipeline.results``) and never runs a stage.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from flightval.conventions import STATE_INDEX
from flightval.pipeline.results import RunResult
from flightval.report.document import (
    MISSING,
    Link,
    Report,
    ReportSection,
    ReportTable,
    text_table,
)
from flightval.requirements.verdict import RequirementVerdict
from flightval.scenario import Scenario
from flightval.serialize import to_jsonable

__all__ = [
    "build_report",
    "design_summary",
    "envelope_map",
    "requirement_tables",
    "summary_tables",
    "terminal_summary",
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
                    _log_link(result, s.log_path),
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


def _verdict_line(result: RunResult) -> str:
    n_fail, n_warn = len(result.failed_requirements), len(result.warned_requirements)
    if result.passed:
        return f"PASS: all {len(result.verdicts)} requirements that fail the run are met" + (
            f"; {n_warn} WARN" if n_warn else ""
        )
    return f"FAIL: {len(result.failures)} failure(s), {n_fail} requirement(s) not met" + (
        f", {n_warn} WARN" if n_warn else ""
    )


def build_report(sc: Scenario, result: RunResult) -> Report:
    """The run report, a reviewer's page: first the verdict, the requirements not met and
    the envelope maps (each grid cell links to its point); then one collapsible section per
    point (trims, flying qualities, per design its verdicts and σ-plots, the simulations
    there with their MCAP logs), the gain schedules, the simulations, the model differences,
    Monte Carlo, and every verdict."""
    tables = summary_tables(result)
    req = requirement_tables(result)
    other = [f for f in result.failures if not f.startswith(("FAIL ", "WARN "))]
    models = list(dict.fromkeys(v.model for v in result.verdicts if v.model))
    labels = {p.label for p in result.points}
    unplaced = [v for v in result.verdicts if v.point not in labels]
    sections = [
        ReportSection(
            "Requirements not met",
            (
                sc.config.scenario.description or sc.name,
                "FAIL verdicts fail the run; WARN verdicts are reported only (requirements."
                "fail_on and requirements.judged_models say which are which).",
                *(f"Other failure: {f}" for f in other),
            ),
            tables=(req["attention"],) if req["attention"].rows else (),
            anchor="requirements-not-met",
        ),
        ReportSection(
            "Envelope map",
            (
                "Per model: the verdicts of each point (a cell links to the point's section), "
                "then the maps coloured by worst relative margin, flying-qualities Level "
                "(MIL-F-8785C) and the gain schedule's neighbour-pair checks; a transition "
                "flight's path (VT, altitude as flown) is drawn over its model's map.",
            ),
            tables=tuple(envelope_grid(result, m) for m in models),
            figures=tuple(_envelope_figures(result)),
            anchor="envelope",
            subsections=(
                ReportSection(
                    "Worst margins per point and model",
                    tables=(req["map"], *_transition_table(result)),
                    collapsible=True,
                    open=True,
                ),
            ),
        ),
        ReportSection(
            "Points",
            ("One section per envelope point (click to open).",),
            anchor="points",
            subsections=tuple(_point_sections(result)),
        ),
    ]
    for s in result.schedules:
        files = [Path(f) for f in s.get("plots", []) if Path(f).exists()]
        figs = tuple(f for f in files if f.suffix.lower() in (".png", ".svg"))
        data_links = tuple(_log_link(result, f) for f in files if f not in figs)
        sections.append(
            ReportSection(
                f"Gain schedule: {s.get('recipe', '')} ({'PASS' if s['passed'] else 'FAIL'})",
                (
                    f"{'PASS' if s['passed'] else 'FAIL'}: {s['n_pairs'] - s['n_pairs_failed']} "
                    f"of {s['n_pairs']} neighbour checks pass on a {len(s['grid']['vt_fps'])} x "
                    f"{len(s['grid']['alt_ft'])} grid after {s['rounds']} refinement round(s).",
                    *(f"unresolved: {u}" for u in s["unresolved"]),
                ),
                tables=(_pair_table(s),),
                figures=figs,
                links=data_links,
                anchor=f"schedule-{point_anchor(str(s.get('recipe', '')))[3:]}",
                collapsible=True,
            )
        )
    if result.simulations:
        sections.append(_simulation_section(result, tables[3]))
    diff_tables = tuple(t for t in tables if t.caption.startswith("JSBSim minus"))
    if diff_tables:
        sections.append(
            ReportSection(
                "CasADi vs JSBSim",
                (
                    "The two models differ in aerodynamic data, engine deck and mass model; "
                    "the model-form checks turn the difference of their linearisations "
                    "into an uncertainty bound m(w).",
                ),
                tables=diff_tables,
                collapsible=True,
            )
        )
    if result.monte_carlo:
        mc = result.monte_carlo
        sections.append(
            ReportSection(
                "Monte Carlo",
                (
                    f"{mc['n_ok']} of {mc['n_cases']} runs completed, "
                    f"{mc['runs_per_s']:.2f} runs/s "
                    f"on {mc['workers']} worker(s) ({mc['executor']})",
                ),
                collapsible=True,
                open=True,
            )
        )
    sections += [
        ReportSection("Trim", tables=(tables[2],), collapsible=True),
        ReportSection("Designs", tables=(_design_table(result),), collapsible=True),
        ReportSection(
            "Requirement verdicts",
            (
                f"Scenario file: {sc.path}",
                "The verdicts judged at an envelope point are in the point's section (Points); "
                "here are the others (schedule, transition flights).",
            ),
            tables=(_verdict_table(result, unplaced, "Verdicts not judged at an envelope point"),)
            if unplaced
            else (),
            anchor="all-verdicts",
            collapsible=True,
        ),
    ]
    return Report(f"flightval run: {sc.name}", _verdict_line(result), tuple(sections))


def _verdict_table(
    result: RunResult, verdicts: list[RequirementVerdict], caption: str, *, at_point: bool = False
) -> ReportTable:
    """Verdicts as a table; ``at_point``: inside a point's section (no point column, and no
    design column when every verdict is of one design or none)."""
    labels = frozenset(p.label for p in result.points)
    rows = tuple(_verdict_row(v, labels) for v in verdicts)
    if not at_point:
        return ReportTable(_VERDICT_HEADERS, rows, caption=caption)
    drop = ("point", "design") if len({v.design for v in verdicts}) <= 1 else ("point",)
    keep = [i for i, h in enumerate(_VERDICT_HEADERS) if h not in drop]
    return ReportTable(
        tuple(_VERDICT_HEADERS[i] for i in keep),
        tuple(tuple(r[i] for i in keep) for r in rows),
        caption=caption,
    )


def _counts(verdicts: list[RequirementVerdict]) -> str:
    n_fail = sum(v.fails_run for v in verdicts)
    n_warn = sum(not v.passed and v.severity == "warn" for v in verdicts)
    if n_fail:
        return f"FAIL {n_fail}" + (f", WARN {n_warn}" if n_warn else "")
    return f"WARN {n_warn}" if n_warn else "PASS"


def _point_sections(result: RunResult) -> list[ReportSection]:
    """One collapsible section per point: trims, verdicts without a design (flying
    qualities), one subsection per design (verdicts, σ-plots), the simulations there."""
    out = []
    trims = summary_tables(result)[2]
    for p in sorted(result.points, key=lambda p: (p.condition.alt_ft, p.condition.vt_fps)):
        here = [v for v in result.verdicts if v.point == p.label]
        subs = []
        for c in result.checks:
            if c.point != p.label:
                continue
            mine = [v for v in here if v.design == c.design]
            subs.append(
                ReportSection(
                    f"{c.design} ({_counts(mine)}): margins and σ-plots at the plant {c.loop_at}",
                    tables=(
                        _verdict_table(result, mine, f"{c.design} at {p.label}", at_point=True),
                    ),
                    figures=tuple(Path(f) for f in c.figures if Path(f).exists()),
                    anchor=point_anchor(p.label, c.design),
                    collapsible=True,
                )
            )
        sims = [s for s in result.simulations if s.point == p.label]
        if sims:
            subs.append(_point_simulations(result, p.label, sims))
        checked = {c.design for c in result.checks if c.point == p.label}
        no_design = [v for v in here if v.design not in checked]
        tables = [
            ReportTable(
                trims.headers,
                tuple(r for r in trims.rows if r[0] == p.label),
                caption="Trim",
                floatfmt=trims.floatfmt,
            ),
        ]
        if no_design:
            tables.append(
                _verdict_table(
                    result,
                    no_design,
                    "Flying qualities and other verdicts of the point",
                    at_point=True,
                )
            )
        cond = p.condition
        out.append(
            ReportSection(
                f"{p.label}: VT {cond.vt_fps:.0f} ft/s, h {cond.alt_ft:.0f} ft ({_counts(here)})"
                + (", schedule refinement node" if p.refinement else ""),
                ("Node added by the schedule's refinement.",) if p.refinement else (),
                tables=tuple(tables),
                anchor=point_anchor(p.label),
                collapsible=True,
                subsections=tuple(subs),
            )
        )
    return out


def _point_simulations(result: RunResult, label: str, sims: list) -> ReportSection:
    """The nonlinear runs at one point: responses of both models overlaid (one model: its
    time history), the linear prediction, links to the logs (gusty and calm-air runs)."""
    from flightval.flightlog import read_log
    from flightval.replay import plot_history, plot_overlay

    fig_dir = result.run_dir / "figures"
    figs: list[Path] = []
    logs = [read_log(s.log_path) for s in sims]
    if len(logs) > 1:
        figs.append(plot_overlay(logs, fig_dir, name=f"overlay_{point_anchor(label)}.png"))
    else:
        figs.append(plot_history(logs[0], fig_dir))
    links = []
    for s in sims:
        links.append(_log_link(result, s.log_path))
        calm = Path(s.log_path).with_name(
            Path(s.log_path).name.replace(f"seed{s.seed}", "seedcalm")
        )
        if calm != Path(s.log_path) and calm.exists():
            links.append(_log_link(result, calm))
    paragraphs = [
        f"{s.model} seed {s.seed}: linear predicted RMS {_fmt(s.linear_rms.get('predicted_rms'))}, "
        f"nonlinear measured {_fmt(s.linear_rms.get('measured_rms'))}"
        for s in sims
        if s.linear_rms and "predicted_rms" in s.linear_rms
    ]
    return ReportSection(
        f"Nonlinear simulation ({', '.join(dict.fromkeys(s.model for s in sims))})",
        (
            "Responses of the models overlaid, differences from the first on the right; "
            "MCAP logs (open in Foxglove):",
            *paragraphs,
        ),
        figures=tuple(figs),
        links=tuple(links),
        collapsible=True,
    )


def _pair_table(s: dict) -> ReportTable:
    """The neighbour-pair checks of one schedule."""
    rows = tuple(
        (
            "PASS" if pr.get("passed") else "FAIL",
            f"{pr['i']['vt_fps']:.0f}/{pr['i']['alt_ft']:.0f}",
            f"{pr['j']['vt_fps']:.0f}/{pr['j']['alt_ft']:.0f}",
            pr.get("axis"),
            pr.get("kind"),
            pr.get("sigma_margin_db"),
            pr.get("segment_margin_db"),
            pr.get("worst_margin_db"),
        )
        for pr in s.get("pairs", [])
    )
    return ReportTable(
        (
            "status",
            "node i VT/h [ft/s, ft]",
            "node j VT/h [ft/s, ft]",
            "axis",
            "kind",
            "σ margin [dB]",
            "segment margin [dB]",
            "worst margin [dB]",
        ),
        rows,
        caption="Neighbour-pair checks",
        floatfmt=".3g",
    )


def _simulation_section(result: RunResult, table: ReportTable) -> ReportSection:
    """Every nonlinear run: the table, estimator errors, and the flights not at an envelope
    point (transition flights: time history, log links)."""
    from flightval.flightlog import read_log
    from flightval.replay import plot_history

    labels = {p.label for p in result.points}
    estimator = [
        f"{s.point} {s.model} seed {s.seed}: alpha estimation error RMS "
        f"{_num(s.estimator['alpha_error_rms_rad'] / DEG, 3)} deg (Kalman prediction "
        f"{_num((s.estimator['predicted_alpha_error_rms_rad'] or math.nan) / DEG, 3) or MISSING}"
        " deg)"
        for s in result.simulations
        if s.estimator
    ]
    elsewhere = [s for s in result.simulations if s.point not in labels]
    figs = []
    for s in elsewhere[:2]:
        figs.append(plot_history(read_log(s.log_path), result.run_dir / "figures"))
    return ReportSection(
        "Nonlinear simulation",
        tuple(estimator),
        tables=(table,),
        figures=tuple(figs),
        links=tuple(_log_link(result, s.log_path) for s in elsewhere),
        anchor="simulations",
        collapsible=True,
        open=bool(elsewhere),
    )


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


def _envelope_figures(result: RunResult) -> list[Path]:
    """Envelope maps (VT x altitude) of the Level and worst phase margin, one per model."""
    if not result.verdicts or not result.points:
        return []
    from flightval.requirements.plots import plot_envelope_map

    fig_dir = result.run_dir / "figures"
    return [
        plot_envelope_map(
            result.points,
            result.verdicts,
            model,
            fig_dir,
            flown_paths(result, model),
            schedules=result.schedules,
        )
        for model in dict.fromkeys(v.model for v in result.verdicts if v.model)
    ]


def _transition_table(result: RunResult) -> list[ReportTable]:
    """The limits of each transition flight (none: no table)."""
    rows = []
    for s in result.simulations:
        lim = s.limits
        if not lim:
            continue
        track = ", ".join(
            f"{t['channel']} max {t['max_abs']:.3g} rms {t['rms']:.3g}" for t in lim["tracking"]
        )
        n_bad = sum(not v.passed for v in s.limit_verdicts)
        rows.append(
            (
                s.point,
                s.model,
                s.seed,
                "DEPARTED" if s.departed else "ok",
                math.degrees(lim["alpha_min_rad"]),
                math.degrees(lim["alpha_max_rad"]),
                lim["nz_min_g"],
                lim["nz_max_g"],
                max(
                    [
                        *lim["position_saturation_s"].values(),
                        *lim["rate_saturation_s"].values(),
                        lim["throttle_saturation_s"],
                    ]
                ),
                track,
                f"{len(s.limit_verdicts) - n_bad} of {len(s.limit_verdicts)} met",
            )
        )
    if not rows:
        return []
    headers = (
        "flight",
        "model",
        "seed",
        "status",
        "alpha min [deg]",
        "alpha max [deg]",
        "nz min [g]",
        "nz max [g]",
        "saturated [s]",
        "tracking r - y",
        "limits",
    )
    return [
        ReportTable(
            headers,
            tuple(rows),
            caption="Transition flights: limits monitored along the path (simulation.limits; "
            "the 'transition' verdicts judge them), worst saturation time over the surfaces "
            "and the throttle",
        )
    ]


def flown_paths(result: RunResult, model: str) -> list[tuple[str, list[float], list[float]]]:
    """The transition flights of ``model`` as (label, VT [ft/s], altitude [ft]) paths, from
    the paths each run keeps (``SimRun.limits['path']``, the VT and altitude the run flew)."""
    out = []
    for s in result.simulations:
        path = (s.limits or {}).get("path")
        if s.model == model and path:
            out.append((f"{s.point} seed {s.seed}", list(path["vt_fps"]), list(path["alt_ft"])))
    return out


def _fmt(d: dict | None) -> str:
    if not d:
        return MISSING
    return ", ".join(f"{k} {_num(v, 3) or MISSING}" for k, v in d.items())


def terminal_summary(result: RunResult) -> str:
    """The summary printed at the end of ``flightval run``."""
    tables = "\n\n".join(text_table(t) for t in summary_tables(result))
    n_warn = len(result.warned_requirements)
    status = "PASS" if result.passed else f"FAIL ({len(result.failures)} failures)"
    status += f", {len(result.verdicts)} requirements judged" + (
        f", {n_warn} WARN (see the first table)" if n_warn else ""
    )
    lines = [f"result: {status}"]
    lines += [f"  - {f}" for f in result.failures[:20]]
    if len(result.failures) > 20:
        lines.append(f"  ... {len(result.failures) - 20} more in results.json")
    lines.append(f"report: {result.report_path}")
    lines.append(f"results: {result.results_path}")
    lines += [f"log: {s.log_path}" for s in result.simulations]
    return tables + "\n\n" + "\n".join(lines)
