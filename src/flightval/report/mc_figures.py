"""Report figures of a Monte Carlo sweep, per point and model: histograms of the limited metrics
with their limits, percentile bands of α, q and nz over time, and the estimates against the
number of runs.

The histograms and running estimates come from ``results.json``'s ``monte_carlo.statistics``
(``flightval.simulate.mc_statistics``, ``mc_convergence``); the bands from the runs' logs
(summary logs carry α, q, nz at 10 Hz), the first :data:`MAX_BAND_RUNS` runs in case order.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["MAX_BAND_RUNS", "monte_carlo_figures"]

#: Runs read for the percentile bands of one group (the first in case order).
MAX_BAND_RUNS: int = 200
#: Band signals: topic, field, label, scale to the plotted unit.
_BAND_SIGNALS = (
    ("/aircraft/state", "alpha_rad", "α [deg]", 180.0 / np.pi),
    ("/aircraft/state", "q_rps", "q [deg/s]", 180.0 / np.pi),
    ("/aircraft/outputs", "nz_g", "nz [g]", 1.0),
)
_BLUE, _RED = "#1565c0", "#c62828"


def _figure(rows: int, cols: int, height: float):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, height), dpi=72)
    return fig, fig.subplots(rows, cols, squeeze=False)


def _save(fig: Any, path: Path, title: str) -> Path:
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, pil_kwargs={"optimize": True})
    return path


def _limited(group: Mapping[str, Any]) -> list[tuple[str, dict, dict]]:
    """(metric, summary, limit) of every limit of the group whose metric varies over the runs
    (a metric constant over every run, e.g. no saturation at all, has nothing to draw), in
    metric order."""
    return [
        (name, m, lim)
        for name, m in sorted(group.get("metrics", {}).items())
        for lim in m.get("limits", ())
        if m.get("histogram") and len(m["histogram"]["counts"]) > 1
    ]


def constant_metrics(group: Mapping[str, Any]) -> list[str]:
    """Limited metrics with the same value in every run ("name = value unit")."""
    out = []
    for name, m in sorted(group.get("metrics", {}).items()):
        h = m.get("histogram")
        if m.get("limits") and h and len(h["counts"]) == 1:
            out.append(f"{name} = {h['edges'][0]:.3g} {m.get('unit') or ''}".strip())
    return out


def plot_histograms(group: Mapping[str, Any], path: Path) -> Path | None:
    """A histogram per limited metric with the limit (red) and P(exceed) [95 % interval]."""
    limited = _limited(group)
    if not limited:
        return None
    cols = min(3, len(limited))
    rows = -(-len(limited) // cols)
    fig, axes = _figure(rows, cols, 1.9 * rows + 0.6)
    for ax, (name, m, lim) in zip(axes.flat, limited, strict=False):
        h = m["histogram"]
        edges, counts = np.asarray(h["edges"]), np.asarray(h["counts"])
        ax.stairs(counts, edges, fill=True, color=_BLUE, alpha=0.6)
        ax.axvline(lim["value"], color=_RED, lw=1.4)
        lo, hi = lim["ci95"]
        ax.set_title(
            f"{name}: P({lim['op'].replace('<=', '>').replace('>=', '<')} {lim['value']:.3g}) = "
            f"{lim['p_exceed']:.3g} [{lo:.2g}, {hi:.2g}]",
            fontsize=7,
        )
        ax.set_xlabel(f"{name} [{m.get('unit') or '-'}]", fontsize=7)
        ax.tick_params(labelsize=6)
    for ax in list(axes.flat)[len(limited) :]:
        ax.set_visible(False)
    axes[0, 0].set_ylabel("runs", fontsize=7)
    title = f"{group['point']} {group['model']}: {group['n_ok']} runs, limits in red"
    return _save(fig, path, title)


def plot_convergence(group: Mapping[str, Any], path: Path) -> Path | None:
    """P(exceed) of each limit with its 95 % interval, and the running mean of each limited
    metric relative to its final value, against the number of runs (log scale)."""
    limited = [x for x in _limited(group) if x[2].get("running")][:6]
    if not limited:
        return None
    fig, axes = _figure(1, 2, 2.7)
    ax_p, ax_m = axes[0]
    colours = ["#1565c0", "#c62828", "#2e7d32", "#6a1b9a", "#e65100", "#00838f"]
    for k, (name, m, lim) in enumerate(limited):
        c = colours[k % len(colours)]
        r = lim["running"]
        ax_p.semilogx(r["n"], r["p"], "-", color=c, lw=1.2, label=lim["name"])
        ax_p.fill_between(r["n"], r["low"], r["high"], color=c, alpha=0.15, lw=0)
        run = m.get("running")
        final = m.get("mean")
        if run and final:
            mean = np.array([np.nan if v is None else v for v in run["mean"]], float)
            ax_m.semilogx(run["n"], mean / final, "-", color=c, lw=1.2, label=name)
    ax_p.set_ylim(0.0, 1.0)
    ax_p.set_ylabel("P(exceed), 95 % interval", fontsize=7)
    ax_m.set_ylabel("running mean / final mean", fontsize=7)
    ax_m.axhline(1.0, color="k", lw=0.6)
    for ax in (ax_p, ax_m):
        ax.set_xlabel("runs", fontsize=7)
        ax.grid(True, which="both", alpha=0.3)
        ax.tick_params(labelsize=6)
        ax.legend(fontsize=6, frameon=False)
    return _save(fig, path, f"{group['point']} {group['model']}: estimates against runs")


def plot_bands(group: Mapping[str, Any], log_paths: list[str], path: Path) -> Path | None:
    """p5-p95 and p50 of α, q, nz over time across the runs' logs (NaN after a departure)."""
    from flightval.flightlog import read_log

    logs = [read_log(p) for p in log_paths[:MAX_BAND_RUNS] if Path(p).exists()]
    logs = [lg for lg in logs if all(lg.has(t, f) for t, f, _, _ in _BAND_SIGNALS)]
    if len(logs) < 2:
        return None
    fig, axes = _figure(3, 1, 5.0)
    for ax, (topic, field, label, scale) in zip(axes[:, 0], _BAND_SIGNALS, strict=True):
        n = max(lg.field(topic, field).size for lg in logs)
        t = next(lg.time_s[topic] for lg in logs if lg.time_s[topic].size == n)
        data = np.full((len(logs), n), np.nan)
        for i, lg in enumerate(logs):
            v = lg.field(topic, field)
            data[i, : v.size] = scale * v
        p5, p50, p95 = np.nanpercentile(data, [5, 50, 95], axis=0, method="linear")
        ax.fill_between(t, p5, p95, color=_BLUE, alpha=0.25, lw=0, label="p5-p95")
        ax.plot(t, p50, color=_BLUE, lw=1.2, label="p50")
        ax.set_ylabel(label, fontsize=7)
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=6)
    axes[0, 0].legend(fontsize=6, frameon=False, loc="best")
    axes[-1, 0].set_xlabel("time [s]", fontsize=7)
    title = f"{group['point']} {group['model']}: percentile bands over {len(logs)} runs"
    return _save(fig, path, title)


def monte_carlo_figures(mc: Mapping[str, Any], fig_dir: Path) -> list[tuple[str, list[Path]]]:
    """(group label, figures) for every group of a sweep's statistics: histograms, bands
    and convergence (figures that have nothing to show are left out)."""
    from flightval.simulate.mc_records import iter_records

    groups = (mc.get("statistics") or {}).get("groups") or []
    logs: dict[tuple[str, str], list[tuple[int, str]]] = {}
    records = mc.get("records_path")
    if records and Path(records).exists():
        for r in iter_records(records):
            if r.get("ok") and r.get("log_path"):
                logs.setdefault((r["point"], r["model"]), []).append((r["index"], r["log_path"]))
    out = []
    for g in groups:
        stem = f"mc_{g['point']}_{g['model']}".replace("/", "_")
        paths = [p for _, p in sorted(logs.get((g["point"], g["model"]), []))]
        figs = [
            plot_histograms(g, fig_dir / f"{stem}_hist.png"),
            plot_bands(g, paths, fig_dir / f"{stem}_bands.png"),
            plot_convergence(g, fig_dir / f"{stem}_convergence.png"),
        ]
        out.append((f"{g['point']} {g['model']}", [f for f in figs if f is not None]))
    return out
