"""Multivariable Bode magnitude plots (matplotlib, Agg backend, saved to files).

σ_max and σ_min (optionally every σ_i) in dB against log ω, with bounds as shaded forbidden
regions: below a lower bound (performance) and above an upper bound (noise, robustness).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flightval.analysis.bounds import Bound
from flightval.analysis.loops import LoopQuantities
from flightval.analysis.sigma import SigmaResponse

__all__ = ["figure_axes", "plot_loop_vs_target", "plot_sensitivities", "plot_sigma"]

_FORBIDDEN = {"lower": "#d62728", "upper": "#9467bd"}


def figure_axes() -> tuple[Any, Any]:
    # A bare Figure renders through the Agg canvas on savefig: no pyplot, no GUI backend, and
    # the caller's pyplot backend is left alone.
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 5.0), dpi=90)  # 720 x 450 px: small embedded in reports
    ax = fig.add_subplot(1, 1, 1)
    return fig, ax


def _db(x: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(np.asarray(x, dtype=float))


def _draw_bounds(ax: Any, bounds: Sequence[Bound], omega_rps: np.ndarray) -> None:
    ylo, yhi = ax.get_ylim()
    for b in bounds:
        lo = max(b.omega_lo_rps, float(omega_rps[0]))
        hi = min(b.omega_hi_rps, float(omega_rps[-1]))
        if not lo < hi:
            continue
        w = np.geomspace(lo, hi, 200)
        lev = _db(b.evaluate(w))
        edge = ylo if b.kind == "lower" else yhi
        ax.fill_between(w, lev, edge, color=_FORBIDDEN[b.kind], alpha=0.18, linewidth=0,
                        label=f"forbidden: {b.name} ({b.quantity})")  # fmt: skip
        ax.plot(w, lev, color=_FORBIDDEN[b.kind], linewidth=1.0, linestyle="--")
    ax.set_ylim(ylo, yhi)


def _finish(fig: Any, ax: Any, title: str, path: str | Path) -> Path:
    ax.set_xscale("log")
    ax.set_xlabel("frequency ω [rad/s]")
    ax.set_ylabel("singular value [dB]")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.axhline(0.0, color="k", linewidth=0.6)
    ax.legend(loc="best", fontsize=8)
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.11, top=0.92)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out


def _ylim(ax: Any, curves: list[np.ndarray]) -> None:
    vals = np.concatenate([c[np.isfinite(c)] for c in curves] or [np.zeros(1)])
    if vals.size == 0:
        return
    lo, hi = float(vals.min()), float(vals.max())
    pad = max(5.0, 0.08 * (hi - lo))
    ax.set_ylim(math.floor((lo - pad) / 10) * 10, math.ceil((hi + pad) / 10) * 10)


def plot_sigma(
    responses: dict[str, SigmaResponse] | SigmaResponse,
    path: str | Path,
    bounds: Sequence[Bound] = (),
    all_sv: bool = False,
    title: str = "Multivariable Bode magnitude",
) -> Path:
    """σ_max/σ_min (and optionally all σ_i) of one or more responses, bounds shaded.

    Returns the path of the saved image (format from the suffix, e.g. .png, .svg).
    """
    if isinstance(responses, SigmaResponse):
        responses = {"G": responses}
    fig, ax = figure_axes()
    curves = []
    colors = ["#1f77b4", "#ff7f0e", "#2ca02c", "#8c564b", "#e377c2", "#17becf"]
    for i, (label, r) in enumerate(responses.items()):
        col = colors[i % len(colors)]
        db = _db(r.sv)
        curves.append(db)
        if all_sv and r.sv.shape[1] > 2:
            for j in range(1, r.sv.shape[1] - 1):
                ax.plot(r.omega_rps, db[:, j], color=col, linewidth=0.8, alpha=0.6)
        ax.plot(r.omega_rps, db[:, 0], color=col, linewidth=1.8, label=f"σ_max({label})")
        if r.sv.shape[1] > 1:
            ax.plot(r.omega_rps, db[:, -1], color=col, linewidth=1.8, linestyle=":",
                    label=f"σ_min({label})")  # fmt: skip
    _ylim(ax, curves)
    w_all = np.concatenate([r.omega_rps for r in responses.values()])
    w_all = np.sort(w_all[w_all > 0])
    if w_all.size:
        _draw_bounds(ax, bounds, w_all)
    return _finish(fig, ax, title, path)


def plot_loop_vs_target(
    achieved: SigmaResponse,
    target: SigmaResponse,
    path: str | Path,
    bounds: Sequence[Bound] = (),
    title: str = "Target vs achieved loop",
) -> Path:
    """Target loop (e.g. K Φ B or C Φ L) against the achieved (recovered) loop, with bounds."""
    return plot_sigma({"target": target, "achieved": achieved}, path, bounds, title=title)


def plot_sensitivities(
    lq: LoopQuantities,
    path: str | Path,
    bounds: Sequence[Bound] = (),
    title: str | None = None,
) -> Path:
    """σ_max(S) and σ_max(T) together (with σ_min dotted), e.g. with 1/m(ω) on T."""
    rs = lq.sigma("S")
    rt = lq.sigma("T")
    return plot_sigma(
        {f"S_{lq.at}": rs, f"T_{lq.at}": rt},
        path,
        bounds,
        title=title or f"Sensitivity and complementary sensitivity at the plant {lq.at}",
    )
