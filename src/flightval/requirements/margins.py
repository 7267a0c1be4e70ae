"""Stability-margin requirements (MIL-F-9490D 3.1.3.6) and multiloop disk margins, as verdicts.

MIL-F-9490D requirements and loop-at-a-time verdicts live here; the classical margins are
computed in :mod:`flightval.requirements.loop_margins` and the disk margins in
:mod:`flightval.requirements.disk_margins`, whose names are re-exported.

Requirements
    MIL-F-9490D (Flight control systems - design, installation and test of piloted aircraft,
    general specification for, 1975) 3.1.3.6 and its Table III: ±6 dB gain margin and ±45°
    phase margin per loop, broken at each actuator input and each measured output, in the
    band between 0.06 Hz and the first structural mode; ±4.5 dB / ±30° for a mode below
    0.06 Hz; ±8 dB / ±60° above the first structural mode (the crossover frequency at which a
    margin is measured stands for the mode frequency of the table).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

from flightval.analysis.loops import loop_systems
from flightval.errors import InputError
from flightval.requirements.disk_margins import DEFAULT_DISK_ALPHA as DEFAULT_DISK_ALPHA
from flightval.requirements.disk_margins import DISK_SOURCE as DISK_SOURCE
from flightval.requirements.disk_margins import Judged as Judged
from flightval.requirements.disk_margins import MultiloopDiskMargin as MultiloopDiskMargin
from flightval.requirements.disk_margins import _cheap_mu_upper as _cheap_mu_upper
from flightval.requirements.disk_margins import _perron_log_scaling as _perron_log_scaling
from flightval.requirements.disk_margins import _scaled as _scaled
from flightval.requirements.disk_margins import _sigma_max as _sigma_max
from flightval.requirements.disk_margins import disk_alpha_gain_db as disk_alpha_gain_db
from flightval.requirements.disk_margins import disk_alpha_phase_deg as disk_alpha_phase_deg
from flightval.requirements.disk_margins import disk_margin_verdicts as disk_margin_verdicts
from flightval.requirements.disk_margins import mu_diagonal_upper_bound as mu_diagonal_upper_bound
from flightval.requirements.disk_margins import multiloop_disk_margin as multiloop_disk_margin
from flightval.requirements.disk_margins import (
    multiloop_disk_margin_from_loop as multiloop_disk_margin_from_loop,
)
from flightval.requirements.loop_margins import _POINTS_PER_DECADE as _POINTS_PER_DECADE
from flightval.requirements.loop_margins import BrokenLoopMargins as BrokenLoopMargins
from flightval.requirements.loop_margins import LoopPoint as LoopPoint
from flightval.requirements.loop_margins import _as_control_ss as _as_control_ss
from flightval.requirements.loop_margins import _check_points as _check_points
from flightval.requirements.loop_margins import _has_dc_gain as _has_dc_gain
from flightval.requirements.loop_margins import _integrator_tol as _integrator_tol
from flightval.requirements.loop_margins import _is_loop_point as _is_loop_point
from flightval.requirements.loop_margins import _sign_change_roots as _sign_change_roots
from flightval.requirements.loop_margins import _unit_feedback_stable as _unit_feedback_stable
from flightval.requirements.loop_margins import _wrap_deg as _wrap_deg
from flightval.requirements.loop_margins import broken_loop_margins as broken_loop_margins
from flightval.requirements.loop_margins import margin_frequency_grid as margin_frequency_grid
from flightval.requirements.loop_margins import scalar_loop_margins as scalar_loop_margins
from flightval.requirements.verdict import RequirementVerdict, judge

__all__ = [
    "DEFAULT_DISK_ALPHA",
    "BrokenLoopMargins",
    "Judged",
    "LoopPoint",
    "MarginRequirements",
    "MultiloopDiskMargin",
    "broken_loop_margins",
    "disk_alpha_gain_db",
    "disk_alpha_phase_deg",
    "disk_margin_verdicts",
    "margin_frequency_grid",
    "margin_requirements",
    "margin_verdicts",
    "mu_diagonal_upper_bound",
    "multiloop_disk_margin",
    "multiloop_disk_margin_from_loop",
    "scalar_loop_margins",
]


CLASSICAL_SOURCE = "MIL-F-9490D 3.1.3.6 (Table III)"

#: Table III band edge: a mode (crossover) below this frequency takes the low-band margins [Hz].
_LOW_BAND_HZ = 0.06


# --------------------------------------------------------------------------------------------
# MIL-F-9490D requirements
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MarginRequirements:
    """Gain and phase margin requirements per loop (MIL-F-9490D 3.1.3.6, Table III).

    Attributes
    ----------
    gain_db : float
        Gain margin required, both upward and downward [dB] (the band between 0.06 Hz and
        the first structural mode when ``bands``).
    phase_deg : float
        Phase margin required [deg] (same band).
    bands : bool
        Apply Table III's frequency bands: a margin measured at a crossover below 0.06 Hz
        needs ``low_gain_db`` / ``low_phase_deg``, one above ``structural_mode_hz`` needs
        ``high_gain_db`` / ``high_phase_deg``.
    structural_mode_hz : float
        First structural (aeroelastic) mode frequency [Hz]; 0 = no structural mode.
    low_gain_db, low_phase_deg : float
        Table III below 0.06 Hz [dB], [deg].
    high_gain_db, high_phase_deg : float
        Table III above the first structural mode [dB], [deg].
    """

    gain_db: float = 6.0
    phase_deg: float = 45.0
    bands: bool = False
    structural_mode_hz: float = 0.0
    low_gain_db: float = 4.5
    low_phase_deg: float = 30.0
    high_gain_db: float = 8.0
    high_phase_deg: float = 60.0

    def band(self, omega_rps: float) -> Literal["low", "mid", "high"]:
        """Table III band of a crossover frequency [rad/s] ("mid" without bands or crossing)."""
        if not self.bands or math.isnan(omega_rps):
            return "mid"
        f_hz = omega_rps / (2 * math.pi)
        if f_hz < _LOW_BAND_HZ:
            return "low"
        if self.structural_mode_hz > 0 and f_hz > self.structural_mode_hz:
            return "high"
        return "mid"

    def gain_db_at(self, omega_rps: float) -> float:
        """Gain margin required at a phase-crossover frequency [rad/s] → [dB]."""
        return {"low": self.low_gain_db, "mid": self.gain_db, "high": self.high_gain_db}[
            self.band(omega_rps)
        ]

    def phase_deg_at(self, omega_rps: float) -> float:
        """Phase margin required at a gain-crossover frequency [rad/s] → [deg]."""
        return {"low": self.low_phase_deg, "mid": self.phase_deg, "high": self.high_phase_deg}[
            self.band(omega_rps)
        ]

    def to_dict(self) -> dict[str, Any]:
        """Kept: ``flightval.design.lateral_ltr`` calls it; shape: the fields."""
        return {
            "gain_db": self.gain_db,
            "phase_deg": self.phase_deg,
            "bands": self.bands,
            "structural_mode_hz": self.structural_mode_hz,
            "low_gain_db": self.low_gain_db,
            "low_phase_deg": self.low_phase_deg,
            "high_gain_db": self.high_gain_db,
            "high_phase_deg": self.high_phase_deg,
        }


def margin_requirements(
    gain_db: float = 6.0,
    phase_deg: float = 45.0,
    bands: bool = False,
    structural_mode_hz: float = 0.0,
) -> MarginRequirements:
    """MIL-F-9490D margin requirements (defaults: ±6 dB, ±45°, no frequency bands).

    Parameters
    ----------
    gain_db : float
        Gain margin required upward and downward [dB], > 0.
    phase_deg : float
        Phase margin required [deg], in (0, 180).
    bands : bool
        Use Table III's bands (4.5 dB / 30° below 0.06 Hz, 8 dB / 60° above the first
        structural mode, ``gain_db`` / ``phase_deg`` in between).
    structural_mode_hz : float
        First structural mode [Hz], ≥ 0 (0: none, no upper band).

    Raises
    ------
    InputError
        For a non-positive margin or a negative mode frequency.
    """
    if not (math.isfinite(gain_db) and gain_db > 0):
        raise InputError(f"margin requirement gain_db={gain_db}; allowed: > 0 dB")
    if not (0 < phase_deg < 180):
        raise InputError(f"margin requirement phase_deg={phase_deg}; allowed: 0 < deg < 180")
    if not (math.isfinite(structural_mode_hz) and structural_mode_hz >= 0):
        raise InputError(
            f"margin requirement structural_mode_hz={structural_mode_hz}; allowed: >= 0 Hz"
        )
    return MarginRequirements(float(gain_db), float(phase_deg), bool(bands), structural_mode_hz)


def _band_text(req: MarginRequirements, omega_rps: float) -> str:
    if not req.bands:
        return ""
    f_hz = omega_rps / (2 * math.pi)
    where = "no crossing" if math.isnan(omega_rps) else f"crossover {f_hz:.3g} Hz"
    return f", Table III {req.band(omega_rps)} band ({where})"


def _gain_verdict(m: BrokenLoopMargins, req: MarginRequirements) -> RequirementVerdict:
    r_up = req.gain_db_at(m.omega_gain_margin_up_rps)
    r_down = req.gain_db_at(m.omega_gain_margin_down_rps)
    # With bands, upward and downward may need different margins: judge the tighter one.
    if m.gain_margin_up_db - r_up <= m.gain_margin_down_db - r_down:
        measured, required, omega = m.gain_margin_up_db, r_up, m.omega_gain_margin_up_rps
    else:
        measured, required, omega = m.gain_margin_down_db, r_down, m.omega_gain_margin_down_rps
    note = "" if m.closed_loop_stable else "closed loop unstable: no gain margin"
    return judge(
        f"margin_gain_{m.at}_{m.name}",
        measured,
        required,
        ">=",
        "dB",
        f"gain margin of loop '{m.name}' broken at the plant {m.at} (other loops closed), "
        f"min(upward, downward) >= {required:g} dB{_band_text(req, omega)}",
        CLASSICAL_SOURCE,
        note=note,
        details={
            "closed_loop_stable": m.closed_loop_stable,
            "gain_margin_up_db": m.gain_margin_up_db,
            "omega_gain_margin_up_rps": m.omega_gain_margin_up_rps,
            "required_up_db": r_up,
            "gain_margin_down_db": m.gain_margin_down_db,
            "omega_gain_margin_down_rps": m.omega_gain_margin_down_rps,
            "required_down_db": r_down,
            "phase_crossings_rps": list(m.phase_crossings_rps),
            "gain_factors": list(m.gain_factors),
        },
    )


def _phase_verdict(m: BrokenLoopMargins, req: MarginRequirements) -> RequirementVerdict:
    if m.closed_loop_stable and m.gain_crossings_rps:
        # Each crossover against its own band; the worst one decides.
        cand = [
            (pm - req.phase_deg_at(om), pm, req.phase_deg_at(om), om)
            for pm, om in zip(m.phase_margins_deg, m.gain_crossings_rps, strict=True)
        ]
        _, measured, required, omega = min(cand)
    else:
        measured, omega = m.phase_margin_deg, m.omega_phase_margin_rps
        required = req.phase_deg_at(omega)
    note = "" if m.closed_loop_stable else "closed loop unstable: no phase margin"
    return judge(
        f"margin_phase_{m.at}_{m.name}",
        measured,
        required,
        ">=",
        "deg",
        f"phase margin of loop '{m.name}' broken at the plant {m.at} (other loops closed) "
        f">= {required:g} deg{_band_text(req, omega)}",
        CLASSICAL_SOURCE,
        note=note,
        details={
            "closed_loop_stable": m.closed_loop_stable,
            "omega_crossover_rps": omega,
            "gain_crossings_rps": list(m.gain_crossings_rps),
            "phase_margins_deg": list(m.phase_margins_deg),
        },
    )


def margin_verdicts(
    G: Any,
    K: Any,
    input_names: Sequence[str],
    output_names: Sequence[str],
    requirements: MarginRequirements | None = None,
    *,
    points: Sequence[LoopPoint] = ("input", "output"),
    omega_rps: Any = None,
) -> tuple[RequirementVerdict, ...]:
    """MIL-F-9490D loop-at-a-time gain and phase margin verdicts at the plant input and output.

    Parameters
    ----------
    G : (A, B, C, D) or control system
        Plant, actuator commands → measured outputs (``flightval.checks.design_loop``).
    K : (A, B, C, D), control system or ndarray
        Compensator in negative feedback, u = -K y.
    input_names : sequence of str
        Name of each plant input (actuator), used for the loops broken at the input.
    output_names : sequence of str
        Name of each plant output (measurement), used for the loops broken at the output.
    requirements : MarginRequirements, optional
        Default :func:`margin_requirements` () (±6 dB, ±45°).
    points : sequence of {"input", "output"}
        Where to break the loops.
    omega_rps : array_like, optional
        Crossing-search grid [rad/s] (default :func:`margin_frequency_grid`).

    Returns
    -------
    tuple of RequirementVerdict
        ``margin_gain_<at>_<name>`` [dB] (measured = min(upward, downward); details carry both
        with their frequencies) and ``margin_phase_<at>_<name>`` [deg] (details carry the
        crossover frequency), per loop, in the order input loops then output loops. A loop
        that never crosses passes with measured inf.
    """
    req = margin_requirements() if requirements is None else requirements
    out: list[RequirementVerdict] = []
    for at in _check_points(points):
        ls = loop_systems(G, K, at)
        names = input_names if at == "input" else output_names
        for m in broken_loop_margins(ls.L, names, at=at, omega_rps=omega_rps):
            out += [_gain_verdict(m, req), _phase_verdict(m, req)]
    return tuple(out)
