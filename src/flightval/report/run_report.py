"""The report of a scenario run: requirement tables, the envelope map, trims, designs,
simulations, the CasADi-vs-JSBSim differences (``build_report``), and the summary printed at
the end of ``flightval run`` (``terminal_summary``).

Data flows one way: this module reads the pipeline's result dataclasses
(``flightval.pipeline.results``) and never runs a stage.
"""

from __future__ import annotations

import math
from pathlib import Path

from flightval.pipeline.results import RunResult
from flightval.report.document import (
    MISSING,
    Report,
    ReportSection,
    ReportTable,
    text_table,
)
from flightval.report.run_sections import monte_carlo_groups, point_simulations
from flightval.report.run_tables import (
    _VERDICT_HEADERS,
    DEG,
    _design_table,
    _log_link,
    _num,
    _verdict_row,
    design_summary,
    envelope_grid,
    envelope_map,
    monte_carlo_table,
    point_anchor,
    requirement_tables,
    robustness_table,
    summary_tables,
)
from flightval.requirements.verdict import RequirementVerdict
from flightval.scenario import Scenario

__all__ = [
    "build_report",
    "design_summary",
    "envelope_map",
    "requirement_tables",
    "summary_tables",
    "terminal_summary",
]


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
        rob = mc.get("robustness") or {}
        statements = tuple(
            f"{r['point']}, {r['design']}, {r['model']}: {r['statement']}"
            for r in rob.get("rows", ())
        )
        sections.append(
            ReportSection(
                "Monte Carlo",
                (
                    f"{mc['n_ok']} of {mc['n_cases']} runs completed, "
                    f"{mc.get('n_departed', 0)} departed, {mc['runs_per_s']:.2f} runs/s "
                    f"on {mc['workers']} worker(s) ({mc['executor']}); records: "
                    f"{mc.get('records_path')}",
                    *statements,
                ),
                tables=tuple(
                    t for t in (robustness_table(mc), monte_carlo_table(mc)) if t is not None
                ),
                collapsible=True,
                open=True,
                subsections=monte_carlo_groups(result, mc),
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
            subs.append(point_simulations(result, p.label, sims))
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
    elsewhere = [s for s in result.simulations if s.point not in labels and s.log_path]
    logs = [str(s.log_path) for s in elsewhere]
    figs = []
    for path in logs[:2]:
        figs.append(plot_history(read_log(path), result.run_dir / "figures"))
    return ReportSection(
        "Nonlinear simulation",
        tuple(estimator),
        tables=(table,),
        figures=tuple(figs),
        links=tuple(_log_link(result, path) for path in logs),
        anchor="simulations",
        collapsible=True,
        open=bool(elsewhere),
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
