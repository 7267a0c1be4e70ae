"""Sections of the run report that show the nonlinear runs: the simulations at a point
(``point_simulations``) and the Monte Carlo groups (``monte_carlo_groups``)."""

from __future__ import annotations

from pathlib import Path

from flightval.pipeline.results import RunResult
from flightval.report.document import MISSING, ReportSection
from flightval.report.run_tables import _log_link, _num, point_anchor

__all__ = ["fmt_values", "monte_carlo_groups", "point_simulations"]


def point_simulations(result: RunResult, label: str, sims: list) -> ReportSection:
    """The nonlinear runs at one point: the calm-air command response of each model beside its
    linear prediction, the gusty runs beside the linear ±RMS band (one compact figure,
    ``report.figures.plot_point_responses``), links to the logs (gusty and calm-air runs)."""
    from flightval.flightlog import read_log
    from flightval.report.figures import plot_point_responses, predicted_rms_by_model

    calm_paths = list(
        dict.fromkeys(
            s.command_response["log"]
            for s in sims
            if s.command_response and s.command_response.get("log")
        )
    )
    calm_paths = [p for p in calm_paths if Path(p).exists()]
    gusty_paths = [s.log_path for s in sims if s.log_path and Path(s.log_path).exists()]
    gusty = [read_log(p) for p in gusty_paths]
    calm = [read_log(p) for p in calm_paths]
    models = ", ".join(dict.fromkeys(s.model for s in sims))
    figures: tuple[Path, ...] = ()
    if calm or gusty:  # no logs (e.g. simulation.log = "none"): no empty figure
        figures = (
            plot_point_responses(
                calm,
                gusty,
                predicted_rms_by_model(sims),
                result.run_dir / "figures" / f"responses_{point_anchor(label)}.png",
                f"{label}: nonlinear runs ({models}) and linear predictions",
            ),
        )
    links = [_log_link(result, p) for p in gusty_paths]
    links += [_log_link(result, p) for p in calm_paths]
    paragraphs = [
        f"{s.model} seed {s.seed}: linear predicted RMS "
        f"{fmt_values(s.linear_rms.get('predicted_rms'))}, "
        f"nonlinear measured {fmt_values(s.linear_rms.get('measured_rms'))}"
        for s in sims
        if s.linear_rms and "predicted_rms" in s.linear_rms
    ]
    intro = (
        "Left: calm-air command response of each model (solid) and its linear prediction "
        "(dotted). Right: the gusty runs over the linear prediction ± the predicted gust "
        "RMS. MCAP logs (open in Foxglove; `flightval replay` overlays them in full):"
        if figures
        else "No MCAP log of these runs was found (none is written with "
        'simulation.log = "none"), so there is no response figure.'
    )
    return ReportSection(
        f"Nonlinear simulation ({models})",
        (intro, *paragraphs),
        figures=figures,
        links=tuple(links),
        collapsible=True,
    )


def monte_carlo_groups(result: RunResult, mc: dict) -> tuple[ReportSection, ...]:
    """A collapsible section per point and model: histograms with the limits, percentile
    bands over time, the estimates against the number of runs (``report.mc_figures``)."""
    from flightval.report.mc_figures import constant_metrics, monte_carlo_figures

    groups = {f"{g['point']} {g['model']}": g for g in mc["statistics"]["groups"]}
    out = []
    for label, figs in monte_carlo_figures(mc, result.run_dir / "figures"):
        constant = constant_metrics(groups[label])
        text = [
            "Histograms of the limited metrics (limits in red, P(exceed) with its exact 95 % "
            "interval), p5-p95 bands of α, q, nz over time, and the estimates against the "
            "number of runs: a converged estimate is flat at the right."
        ]
        if constant:
            text.append("The same in every run: " + ", ".join(constant) + ".")
        out.append(
            ReportSection(
                f"Monte Carlo at {label}", tuple(text), figures=tuple(figs), collapsible=True
            )
        )
    return tuple(out)


def fmt_values(d: dict | None) -> str:
    if not d:
        return MISSING
    return ", ".join(f"{k} {_num(v, 3) or MISSING}" for k, v in d.items())
