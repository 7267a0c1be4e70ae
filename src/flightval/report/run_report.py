"""The report of a scenario run: requirement tables, the envelope map, trims, designs,
simulations, the CasADi-vs-JSBSim differences (``build_report``), and the summary printed at
the end of ``flightval run`` (``terminal_summary``).

Data flows one way: this module reads the pipeline's result dataclasses
(``flightval.pipeline.results``) and never runs a stage.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from flightval.conventions import STATE_INDEX
from flightval.pipeline.results import RunResult
from flightval.report.document import Report, ReportSection, ReportTable, text_table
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


def _verdict_row(v: RequirementVerdict) -> tuple:
    return (
        v.status,
        v.name,
        v.point or "-",
        v.design or "-",
        v.model or "-",
        v.measured,
        f"{v.comparison} {v.required:.4g}",
        v.unit,
        v.margin,
        v.source,
    )


_VERDICT_HEADERS = (
    "status",
    "requirement",
    "point",
    "design",
    "model",
    "measured",
    "required",
    "unit",
    "margin",
    "source",
)


def requirement_tables(result: RunResult) -> dict[str, ReportTable]:
    """The requirement tables: failed and warned verdicts, the envelope map, and every verdict."""
    attention = [*result.failed_requirements, *result.warned_requirements]
    tables = {
        "attention": ReportTable(
            _VERDICT_HEADERS,
            tuple(_verdict_row(v) for v in attention),
            caption=f"Requirements not met: {len(result.failed_requirements)} FAIL (fail the "
            f"run), {len(result.warned_requirements)} WARN (reported only), of "
            f"{len(result.verdicts)} judged",
        ),
        "map": envelope_map(result),
        "all": ReportTable(
            _VERDICT_HEADERS,
            tuple(_verdict_row(v) for v in result.verdicts),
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
                    p.label,
                    model,
                    f"Level {level:.0f}" if math.isfinite(level) else "-",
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
            "worst GM dB",
            "worst PM deg",
            "disk input dB",
            "disk output dB",
            "FAIL",
            "WARN",
        ),
        tuple(rows),
        caption="Envelope map: Level and worst margins per point and model",
    )


def summary_tables(result: RunResult) -> list[ReportTable]:
    """The tables of the terminal summary: requirements not met, the envelope map, trims,
    simulations and the CasADi-vs-JSBSim differences (the report adds every verdict)."""
    req = requirement_tables(result)
    trims = ReportTable(
        ("point", "model", "converged", "alpha deg", "theta deg", "throttle", "elevator deg"),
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
                    Path(s.log_path).name,
                )
            )
        tables.append(
            ReportTable(
                (
                    "point",
                    "model",
                    "seed",
                    "status",
                    "calm rise s",
                    "calm overshoot %",
                    "calm settling s",
                    "alpha rms rad",
                    "nz rms g",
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
                    "d alpha deg",
                    "d theta deg",
                    "d elevator deg",
                    "d throttle",
                    "rms d q rad/s",
                    "rms d alpha rad",
                    "rms d nz g",
                ),
                tuple(diff_rows),
                caption="JSBSim minus CasADi: trims, and RMS differences of the closed-loop runs",
            )
        )
    return tables


def build_report(sc: Scenario, result: RunResult) -> Report:
    """The run report: verdict, tables, σ-plots, schedule plots, time histories."""
    from flightval.flightlog import read_log
    from flightval.replay import plot_history, plot_overlay

    n_fail, n_warn = len(result.failed_requirements), len(result.warned_requirements)
    verdict = (
        f"PASS: all {len(result.verdicts)} requirements that fail the run are met"
        + (f"; {n_warn} WARN" if n_warn else "")
        if result.passed
        else f"FAIL: {len(result.failures)} failure(s), {n_fail} requirement(s) not met"
        + (f", {n_warn} WARN" if n_warn else "")
    )
    tables = summary_tables(result)
    req = requirement_tables(result)
    other = [f for f in result.failures if not f.startswith(("FAIL ", "WARN "))]
    sections = [
        ReportSection(
            "Scenario",
            (sc.config.scenario.description or sc.name, f"Scenario file: {sc.path}"),
        ),
        ReportSection(
            "Requirements not met",
            (
                "FAIL verdicts fail the run; WARN verdicts are reported only (requirements."
                "fail_on and requirements.judged_models say which are which).",
                *(f"Other failure: {f}" for f in other),
            ),
            tables=(req["attention"],),
        ),
        ReportSection(
            "Envelope map",
            (
                "Flying-qualities Level (MIL-F-8785C) and worst margins per point and model; a "
                "transition flight's path (VT, altitude as flown) is drawn over its model's map.",
            ),
            tables=(req["map"], *_transition_table(result)),
            figures=tuple(_envelope_figures(result)),
        ),
        ReportSection("Trim", tables=(tables[2],)),
        ReportSection("Designs", tables=(_design_table(result),)),
        ReportSection(
            "Requirement verdicts",
            tables=(req["all"],),
            figures=tuple(f for c in result.checks for f in c.figures),
        ),
    ]
    for s in result.schedules:
        figs = tuple(Path(f) for f in s.get("plots", []) if Path(f).exists())
        sections.append(
            ReportSection(
                f"Gain schedule: {s.get('recipe', '')}",
                (
                    f"{'PASS' if s['passed'] else 'FAIL'}: {s['n_pairs'] - s['n_pairs_failed']} "
                    f"of {s['n_pairs']} neighbour checks pass on a {len(s['grid']['vt_fps'])} x "
                    f"{len(s['grid']['alt_ft'])} grid after {s['rounds']} refinement round(s).",
                    *(f"unresolved: {u}" for u in s["unresolved"]),
                ),
                figures=figs,
            )
        )
    if result.simulations:
        fig_dir = result.run_dir / "figures"
        sim_figs: list[Path] = []
        logs = [read_log(s.log_path) for s in result.simulations[:4]]
        for log in logs[:2]:
            sim_figs.append(plot_history(log, fig_dir))
        if len(logs) > 1:
            sim_figs.append(plot_overlay(logs, fig_dir))
        consistency = [
            f"{s.point} {s.model} seed {s.seed}: linear predicted RMS "
            f"{_fmt(s.linear_rms.get('predicted_rms'))}, nonlinear measured "
            f"{_fmt(s.linear_rms.get('measured_rms'))}"
            for s in result.simulations
            if s.linear_rms and "predicted_rms" in s.linear_rms
        ]
        estimator = [
            f"{s.point} {s.model} seed {s.seed}: alpha estimation error RMS "
            f"{s.estimator['alpha_error_rms_rad'] / DEG:.3g} deg (Kalman prediction "
            f"{(s.estimator['predicted_alpha_error_rms_rad'] or math.nan) / DEG:.3g} deg)"
            for s in result.simulations
            if s.estimator
        ]
        sections.append(
            ReportSection(
                "Nonlinear simulation",
                tuple(consistency + estimator),
                tables=(tables[3],),
                figures=tuple(sim_figs),
            )
        )
    diff_tables = tuple(t for t in tables if t.caption.startswith("JSBSim minus"))
    if diff_tables:
        sections.append(
            ReportSection(
                "CasADi vs JSBSim",
                (
                    "The two models differ in aerodynamic data, engine deck and mass model; "
                    "the model-form checks above turn the difference of their linearisations "
                    "into an uncertainty bound m(w).",
                ),
                tables=diff_tables,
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
            )
        )
    return Report(f"flightval run: {sc.name}", verdict, tuple(sections))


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
            rows.append((name, label, d["method"], gains or "-", poles))
    return ReportTable(
        ("design", "point", "method", "gains", "closed-loop poles 1/s"),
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
            result.points, result.verdicts, model, fig_dir, flown_paths(result, model)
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
    headers = ("flight", "model", "seed", "status", "alpha min deg", "alpha max deg",
               "nz min g", "nz max g", "saturated s", "tracking r - y", "limits")  # fmt: skip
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
        return "-"
    return ", ".join(f"{k} {v:.3g}" for k, v in d.items())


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
