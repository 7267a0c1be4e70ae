"""Envelope map of the verdicts: flying-qualities Level and worst phase margin per point."""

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
) -> Path:
    """One model's envelope (VT [ft/s] x altitude [ft]): each point coloured by the
    flying-qualities Level it reached (green 1, amber 2, red 3 or worse, grey not judged),
    annotated with its worst loop-at-a-time phase margin [deg] and the number of failed
    requirements.

    Parameters
    ----------
    points : the run's envelope points (``condition.vt_fps``, ``condition.alt_ft``, ``label``)
    verdicts : every verdict of the run
    model : model whose verdicts are drawn
    out_dir : folder of the PNG (``envelope_map_<model>.png``)
    """
    from flightval.analysis.plots import figure_axes

    fig, ax = figure_axes()
    colours = {1: "#2e7d32", 2: "#f9a825", 3: "#c62828", 4: "#c62828"}
    for p in points:
        here = [v for v in verdicts if v.point == p.label and v.model == model]
        level = next((v.measured for v in here if v.name == "fq_level"), math.nan)
        pms = [v.measured for v in here if v.name.startswith("margin_phase_")]
        n_fail = sum(v.fails_run for v in here)
        colour = colours.get(int(level), "#9e9e9e") if math.isfinite(level) else "#9e9e9e"
        x, y = p.condition.vt_fps, p.condition.alt_ft
        ax.scatter([x], [y], s=900, c=colour, marker="s", edgecolors="k")
        text = f"L{level:.0f}" if math.isfinite(level) else "-"
        if pms:
            text += f"\nPM {min(pms):.0f}°"
        if n_fail:
            text += f"\n{n_fail} FAIL"
        ax.annotate(text, (x, y), ha="center", va="center", fontsize=7, color="white")
    vts = [p.condition.vt_fps for p in points]
    alts = [p.condition.alt_ft for p in points]
    pad_x = max(25.0, 0.15 * (max(vts) - min(vts)))
    pad_y = max(1000.0, 0.15 * (max(alts) - min(alts)))
    ax.set_xlim(min(vts) - pad_x, max(vts) + pad_x)
    ax.set_ylim(min(alts) - pad_y, max(alts) + pad_y)
    ax.set_xlabel("true airspeed VT [ft/s]")
    ax.set_ylabel("altitude [ft]")
    ax.set_title(f"{model}: flying-qualities Level, worst phase margin, failed requirements")
    ax.grid(True, alpha=0.3)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    out = out_dir / f"envelope_map_{model}.png"
    fig.savefig(out, dpi=110)
    return out
