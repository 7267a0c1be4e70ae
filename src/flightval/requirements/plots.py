"""Envelope maps of the verdicts (VT x altitude): per point the worst margin, the
flying-qualities Level and the schedule's neighbour-pair checks, with the path of a transition
flight across it."""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from flightval.requirements.verdict import RequirementVerdict

if TYPE_CHECKING:
    from flightval.requirements.disk_margins import DiskMarginCurve

__all__ = ["plot_disk_margins", "plot_envelope_map", "worst_relative_margin"]

_RED, _AMBER, _GREEN, _GREY = "#c62828", "#f9a825", "#2e7d32", "#9e9e9e"
_LEVEL_COLOURS = {1: _GREEN, 2: _AMBER, 3: _RED}


def worst_relative_margin(verdicts: Sequence[RequirementVerdict]) -> RequirementVerdict | None:
    """The verdict closest to (or furthest past) its limit: smallest margin relative to the
    limit, ``margin / max(|required|, 1)`` (margins of different units become comparable);
    verdicts without a finite margin and the discrete Level (``fq_level``, drawn on its own)
    are skipped (None when none is left)."""
    best: tuple[float, RequirementVerdict] | None = None
    for v in verdicts:
        if not math.isfinite(v.margin) or v.name == "fq_level":
            continue
        rel = v.margin / max(abs(v.required), 1.0)
        if best is None or rel < best[0]:
            best = (rel, v)
    return None if best is None else best[1]


def _spacing(values: Sequence[float], default: float) -> float:
    """Smallest gap between distinct values (``default`` for fewer than two)."""
    distinct = sorted(set(values))
    gaps = [b - a for a, b in itertools.pairwise(distinct)]
    return min(gaps) if gaps else default


def plot_envelope_map(
    points: Sequence[Any],
    verdicts: Sequence[RequirementVerdict],
    model: str,
    out_dir: Path,
    paths: Sequence[tuple[str, Sequence[float], Sequence[float]]] = (),
    schedules: Sequence[Mapping[str, Any]] = (),
) -> Path:
    """One model's envelope (VT [ft/s] x altitude [ft]) in three panels, one figure.

    Top, the verdicts: each point red when a requirement that fails the run is not met, amber
    when only WARN verdicts are, green when all are met, annotated with the numbers of FAIL
    and WARN verdicts and the worst relative margin (:func:`worst_relative_margin`: its
    requirement and margin in its unit). Bottom left, the flying-qualities Level reached (1 green,
    2 amber, 3 red, none grey). Bottom right, the gain schedule's neighbour-pair checks (a segment
    per pair, green passed, red failed; ``schedules`` as in ``results.json``) over the nodes.
    Flown paths are drawn on every panel.

    Parameters
    ----------
    points : the run's envelope points (``condition.vt_fps``, ``condition.alt_ft``, ``label``)
    verdicts : every verdict of the run
    model : model whose verdicts are drawn
    out_dir : folder of the PNG (``envelope_map_<model>.png``)
    paths : flown paths drawn over the map, (label, VT [ft/s], altitude [ft]) each: a
        transition flight of this model (start marked o, end x)
    schedules : the run's gain schedules (``pairs``: ``i``, ``j`` nodes, ``passed``,
        ``worst_margin_db``); none: the schedule panel says so
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    fig = Figure(figsize=(12.0, 8.6), dpi=85)
    grid = fig.add_gridspec(2, 2, height_ratios=(1.15, 1.0))
    ax_v = fig.add_subplot(grid[0, :])
    ax_l = fig.add_subplot(grid[1, 0], sharex=ax_v, sharey=ax_v)
    ax_s = fig.add_subplot(grid[1, 1], sharex=ax_v, sharey=ax_v)
    vts = [p.condition.vt_fps for p in points]
    alts = [p.condition.alt_ft for p in points]
    # a cell per point, 80 % of the grid spacing (of the padding where one VT or altitude)
    cell_w = 0.8 * _spacing(vts, 60.0)
    cell_h = 0.8 * _spacing(alts, 2500.0)

    def cell(ax: Any, x: float, y: float, colour: str) -> None:
        ax.add_patch(Rectangle((x - cell_w / 2, y - cell_h / 2), cell_w, cell_h,
                               facecolor=colour, edgecolor="k", zorder=3))  # fmt: skip

    for p in points:
        here = [v for v in verdicts if v.point == p.label and v.model == model]
        if not here:
            continue
        x, y = p.condition.vt_fps, p.condition.alt_ft
        n_fail = sum(v.fails_run for v in here)
        n_warn = sum(not v.passed and v.severity == "warn" for v in here)
        colour = _RED if n_fail else _AMBER if n_warn else _GREEN
        cell(ax_v, x, y, colour)
        worst = worst_relative_margin(here)
        text = [f"{n_fail} FAIL, {n_warn} WARN"]
        if worst is not None:
            text += [worst.name[:22], f"{worst.margin:+.3g} {worst.unit.strip('-')}".strip()]
        ax_v.annotate("\n".join(text), (x, y), ha="center", va="center", fontsize=8, zorder=4)
        level = next((v.measured for v in here if v.name == "fq_level"), math.nan)
        lev = int(level) if math.isfinite(level) else 0
        cell(ax_l, x, y, _LEVEL_COLOURS.get(lev, _GREY))
        ax_l.annotate(f"Level {lev}" if lev else "Level –", (x, y), ha="center", va="center",
                      fontsize=7, zorder=4)  # fmt: skip
    styles = ["-", "--", ":", "-."]
    span_x = max(100.0, max(vts) - min(vts)) if vts else 100.0
    span_y = max(3000.0, max(alts) - min(alts)) if alts else 3000.0
    for k, s in enumerate(schedules):
        shift = k - (len(schedules) - 1) / 2.0  # schedules side by side on a shared segment
        for pair in s.get("pairs", []):
            xi, yi = pair["i"]["vt_fps"], pair["i"]["alt_ft"]
            xj, yj = pair["j"]["vt_fps"], pair["j"]["alt_ft"]
            if yi == yj:
                yi = yj = yi + 0.04 * span_y * shift
            else:
                xi, xj = xi + 0.03 * span_x * shift, xj + 0.03 * span_x * shift
            ax_s.plot([xi, xj], [yi, yj], styles[k % len(styles)], lw=2.5, zorder=2,
                      color=_GREEN if pair.get("passed") else _RED)  # fmt: skip
            vts += [xi, xj]
            alts += [yi, yj]
        grid = s.get("grid", {})
        gx = [vt for vt in grid.get("vt_fps", []) for _ in grid.get("alt_ft", [])]
        gy = [h for _ in grid.get("vt_fps", []) for h in grid.get("alt_ft", [])]
        ax_s.plot(gx, gy, "ko", ms=4, zorder=3)
        ax_s.plot([], [], styles[k % len(styles)], color="k", label=str(s.get("recipe", k)))
    if schedules:
        ax_s.legend(loc="upper center", bbox_to_anchor=(0.5, -0.15), fontsize=7, ncol=3,
                    title="schedule (green pass, red fail)", title_fontsize=7)  # fmt: skip
    else:
        ax_s.text(0.5, 0.5, "no gain schedule", transform=ax_s.transAxes, ha="center")
    for label, vt_path, alt_path in paths:
        if len(vt_path) == 0:
            continue
        for ax in (ax_v, ax_l, ax_s):
            ax.plot(vt_path, alt_path, "-", color="#1565c0", lw=1.8, zorder=5, label=label)
            ax.plot([vt_path[0]], [alt_path[0]], "o", color="#1565c0", zorder=6)
            ax.plot([vt_path[-1]], [alt_path[-1]], "x", color="#1565c0", ms=8, mew=2, zorder=6)
        vts += [min(vt_path), max(vt_path)]
        alts += [min(alt_path), max(alt_path)]
    if paths:
        ax_l.legend(loc="upper center", bbox_to_anchor=(0.5, -0.15), fontsize=7, ncol=2,
                    title="flown path (o start, x end)", title_fontsize=7)  # fmt: skip
    pad_x = max(cell_w, 0.1 * (max(vts) - min(vts)))
    pad_y = max(cell_h, 0.15 * (max(alts) - min(alts)))
    ax_v.set_xlim(min(vts) - pad_x, max(vts) + pad_x)
    ax_v.set_ylim(min(alts) - pad_y, max(alts) + pad_y)
    titles = (
        "verdicts (red FAIL, amber WARN, green met)\nworst relative margin",
        "flying-qualities Level\n(MIL-F-8785C)",
        "gain schedule neighbour-pair checks\n",
    )
    for ax, title in zip((ax_v, ax_l, ax_s), titles, strict=True):
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("true airspeed VT [ft/s]")
        ax.grid(True, alpha=0.3)
    ax_v.set_ylabel("altitude [ft]")
    ax_l.set_ylabel("altitude [ft]")
    fig.suptitle(f"{model}: envelope map", fontsize=10)
    fig.tight_layout()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    out = out_dir / f"envelope_map_{model}.png"
    fig.savefig(out, pil_kwargs={"optimize": True})
    return out


def plot_disk_margins(
    curves: Mapping[str, DiskMarginCurve],
    alpha_required: float,
    path: Path,
    title: str,
) -> Path:
    """Disk gain margin over frequency at the loop points, against the required margin.

    Each curve is the symmetric disk margin α(ω) (:func:`disk_margin_curve`) drawn as its gain
    margin 20 log₁₀((2 + α)/(2 - α)) [dB] (Seiler, Packard & Gahinet 2020, eq. 4), blue at the
    plant input, red at the output: the loop-independent bound of the first two curves (the
    first model) solid with their full-complex companions dotted, further models dashed. The
    band below the required disk (MIL-F-9490D ±6 dB as α = 2/3 by default, the scenario's
    ``disk_margin_alpha``) is shaded;
    a curve entering it at some ω means a perturbation of that size destabilises the loop there.
    A curve of an unstable nominal closed loop lies at 0 dB, "closed loop unstable" in its label.

    Parameters
    ----------
    curves : label (e.g. "casadi input") -> curve
    alpha_required : the required symmetric disk margin α [absolute]
    path : PNG file to write
    title : figure title
    """
    from matplotlib.figure import Figure

    from flightval.requirements.disk_margins import disk_alpha_gain_db, disk_alpha_phase_deg

    fig = Figure(figsize=(7.0, 2.9), dpi=72)
    ax = fig.add_subplot(1, 1, 1)
    req_db = disk_alpha_gain_db(alpha_required)
    colours = {"input": "#1565c0", "output": "#c62828"}
    lo = math.inf
    for k, (label, c) in enumerate(curves.items()):
        colour = colours.get(c.at, "#2e7d32")
        first = k < 2  # the first model's curves solid, with their full-complex companions
        shown = label if c.closed_loop_stable else f"{label} (closed loop unstable)"
        li = disk_alpha_gain_db(np.asarray(c.loop_independent_alpha, float))
        ax.semilogx(c.omega_rps, li, "-" if first else "--", color=colour, lw=1.4, label=shown)
        if first:
            fc = disk_alpha_gain_db(np.asarray(c.full_complex_alpha, float))
            ax.semilogx(c.omega_rps, fc, ":", color=colour, lw=0.9, label=f"{label} (full)")
        lo = min(lo, float(np.nanmin(li)))
    top = max(3.0 * req_db, 20.0)
    ax.axhspan(0.0, req_db, color="#c62828", alpha=0.15, lw=0,
               label=f"below α = {alpha_required:.3g} "
               f"(±{req_db:.2f} dB, ±{disk_alpha_phase_deg(alpha_required):.1f}°)")  # fmt: skip
    ax.set_ylim(0.0, top)
    ax.set_xlabel("frequency ω [rad/s]")
    ax.set_ylabel("disk gain margin [dB]")
    ax.set_title(
        title + (f" (lowest loop-independent {lo:.2f} dB)" if math.isfinite(lo) else ""), fontsize=9
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper left", fontsize=6, ncol=3, frameon=False)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, pil_kwargs={"optimize": True})
    return out
