"""Envelope map of the verdicts: flying-qualities Level and worst phase margin per point, and
the path of a transition flight across it."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from flightval.requirements.verdict import RequirementVerdict

__all__ = ["plot_envelope_map"]


def plot_envelope_map(
    points: Sequence[Any],
    verdicts: Sequence[RequirementVerdict],
    model: str,
    out_dir: Path,
    paths: Sequence[tuple[str, Sequence[float], Sequence[float]]] = (),
) -> Path:
    """One model's envelope (VT [ft/s] x altitude [ft]): each point coloured by its verdicts
    (red: a requirement that fails the run is not met, amber: only WARN, green: all met),
    annotated with the flying-qualities Level reached, the worst loop-at-a-time phase margin
    [deg] and the numbers of FAIL and WARN verdicts.

    Parameters
    ----------
    points : the run's envelope points (``condition.vt_fps``, ``condition.alt_ft``, ``label``)
    verdicts : every verdict of the run
    model : model whose verdicts are drawn
    out_dir : folder of the PNG (``envelope_map_<model>.png``)
    paths : flown paths drawn over the map, (label, VT [ft/s], altitude [ft]) each: a
        transition flight of this model (start marked o, end x)
    """
    from flightval.analysis.plots import figure_axes

    fig, ax = figure_axes()
    for p in points:
        here = [v for v in verdicts if v.point == p.label and v.model == model]
        if not here:
            continue
        level = next((v.measured for v in here if v.name == "fq_level"), math.nan)
        pms = [v.measured for v in here if v.name.startswith("margin_phase_")]
        n_fail = sum(v.fails_run for v in here)
        n_warn = sum(not v.passed and v.severity == "warn" for v in here)
        colour = "#c62828" if n_fail else "#f9a825" if n_warn else "#2e7d32"
        x, y = p.condition.vt_fps, p.condition.alt_ft
        ax.scatter([x], [y], s=2600, c=colour, marker="s", edgecolors="k")
        lines = [f"Level {level:.0f}" if math.isfinite(level) else "Level -"]
        if pms:
            lines.append(f"PM {min(pms):.0f}°")
        if n_fail or n_warn:
            lines.append(f"{n_fail} FAIL\n{n_warn} WARN")
        ax.annotate("\n".join(lines), (x, y), ha="center", va="center", fontsize=7)
    vts = [p.condition.vt_fps for p in points]
    alts = [p.condition.alt_ft for p in points]
    for label, vt_path, alt_path in paths:
        if len(vt_path) == 0:
            continue
        ax.plot(vt_path, alt_path, "-", color="#1565c0", lw=2.0, zorder=5, label=label)
        ax.plot([vt_path[0]], [alt_path[0]], "o", color="#1565c0", zorder=6)
        ax.plot([vt_path[-1]], [alt_path[-1]], "x", color="#1565c0", ms=9, mew=2, zorder=6)
        vts += [min(vt_path), max(vt_path)]
        alts += [min(alt_path), max(alt_path)]
    if paths:
        ax.legend(  # below the axes: clear of the points and the path
            loc="upper center",
            bbox_to_anchor=(0.5, -0.14),
            fontsize=7,
            title="flown path (o start, x end)",
            title_fontsize=7,
            ncol=2,
        )
    pad_x = max(25.0, 0.15 * (max(vts) - min(vts)))
    pad_y = max(1000.0, 0.15 * (max(alts) - min(alts)))
    ax.set_xlim(min(vts) - pad_x, max(vts) + pad_x)
    ax.set_ylim(min(alts) - pad_y, max(alts) + pad_y)
    ax.set_xlabel("true airspeed VT [ft/s]")
    ax.set_ylabel("altitude [ft]")
    ax.set_title(
        f"{model}: verdicts per point (green all met, amber WARN only, red FAIL)\n"
        "flying-qualities Level, worst loop-at-a-time phase margin"
        + (", transition flight path" if paths else ""),
        fontsize=10,
    )
    ax.grid(True, alpha=0.3)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    out = out_dir / f"envelope_map_{model}.png"
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    return out
