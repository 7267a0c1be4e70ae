"""One call for the whole robustness picture of a loop (G, K): loops, peaks, margins, verdicts."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flightval.analysis.bounds import Bound, check_bound, robust_stability_check
from flightval.analysis.hinf import HinfPeak, hinf_peak
from flightval.analysis.loops import LoopQuantities, loop_quantities, loop_systems
from flightval.analysis.margins import (
    DiskMargin,
    LoopAtATimeMargins,
    disk_margin_from_loop,
    loop_at_a_time_margins,
)
from flightval.analysis.verdict import BoundCheck
from flightval.serialize import to_jsonable as to_plain

__all__ = ["LoopReport", "loop_report"]


@dataclass(frozen=True)
class LoopReport:
    """Loop quantities, H∞ peaks of S and T, margins and verdicts at the output and input."""

    loops: dict[str, LoopQuantities]
    peaks: dict[str, HinfPeak]
    disk_margins: dict[str, DiskMargin]
    loop_at_a_time: dict[str, LoopAtATimeMargins]
    verdicts: tuple[BoundCheck, ...] = field(default=())

    @property
    def passed(self) -> bool:
        return all(v.passed for v in self.verdicts)

    def to_dict(self, include_curves: bool = False) -> dict:
        """Kept: curves only on request (include_curves); tests call it."""
        out: dict[str, Any] = {
            "passed": self.passed,
            "verdicts": [v.to_dict() for v in self.verdicts],
            "peaks": {k: p.to_dict() for k, p in self.peaks.items()},
            "disk_margins": {k: d.to_dict() for k, d in self.disk_margins.items()},
            "loop_at_a_time": {k: m.to_dict() for k, m in self.loop_at_a_time.items()},
        }
        if include_curves:
            out["loops"] = {k: lq.to_dict() for k, lq in self.loops.items()}
        return to_plain(out)


def loop_report(
    G: Any,
    K: Any,
    omega_rps: Any,
    bounds: Sequence[Bound] = (),
    m_output: Any = None,
    m_input: Any = None,
    uncertainty_source: str = "m(omega)",
) -> LoopReport:
    """Analyse the negative-feedback loop u = -K y around G at the plant output and input.

    Parameters
    ----------
    G, K : systems (control.StateSpace / (A, B, C, D)); K may be a constant matrix
    omega_rps : array_like
        Frequency grid [rad/s] for the curves and the bound checks.
    bounds : sequence of Bound
        Checked at the plant output (where they are usually specified).
    m_output, m_input : array_like on ``omega_rps``, optional
        Multiplicative uncertainty bounds for the robust-stability checks at each point.
    """
    w = np.atleast_1d(np.asarray(omega_rps, dtype=float)).ravel()
    loops, peaks, disks, lat = {}, {}, {}, {}
    verdicts: list[BoundCheck] = []
    for at in ("output", "input"):
        lq = loop_quantities(G, K, w, at)
        ls = loop_systems(G, K, at)
        loops[at] = lq
        peaks[f"S_{at}"] = hinf_peak(ls.S)
        peaks[f"T_{at}"] = hinf_peak(ls.T)
        disks[at] = disk_margin_from_loop(ls.L, at=at)
        lat[at] = loop_at_a_time_margins(G, K, at)
    verdicts.extend(check_bound(b, loops["output"]) for b in bounds)
    if m_output is not None:
        verdicts.append(robust_stability_check(loops["output"], m_output, uncertainty_source))
    if m_input is not None:
        verdicts.append(robust_stability_check(loops["input"], m_input, uncertainty_source))
    return LoopReport(loops, peaks, disks, lat, tuple(verdicts))
