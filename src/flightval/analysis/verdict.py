"""Frequency-domain comparisons q(ω) against a bound b(ω) (JSON-serialisable).

A ``BoundCheck`` is the raw result of one comparison; the product reports it as a
:class:`flightval.requirements.verdict.RequirementVerdict` (``flightval.checks``).

A check compares a quantity q(ω) (a singular value of a loop) with a bound b(ω) on a grid. The
margin in dB is 20 log10(q/b) for a lower bound (q must stay above b) and 20 log10(b/q) for an
upper bound; the check passes when the margin is positive at every grid point considered.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flightval.serialize import finite_or_none
from flightval.serialize import to_jsonable as to_plain

__all__ = ["BoundCheck", "compare", "violating_ranges"]


@dataclass(frozen=True)
class BoundCheck:
    """Result of one check.

    Attributes
    ----------
    name : str
        Check name, e.g. ``"robust_stability_output"``.
    passed : bool
    worst_margin_db : float
        Smallest margin over the frequencies checked [dB]; negative when violated (+inf when
        the quantity is infinite against a lower bound, e.g. an integrator at ω = 0).
    worst_omega_rps : float
        Frequency of the smallest margin [rad/s].
    violating_ranges_rps : tuple of (float, float)
        Grid intervals [ω_lo, ω_hi] where the margin is ≤ 0 [rad/s].
    compared : str
        What was compared with what, e.g. ``"sigma_max(T_out) < 1/m(omega)"``.
    details : dict
        Extra plain data (bound levels, limits, ...).
    """

    name: str
    passed: bool
    worst_margin_db: float
    worst_omega_rps: float
    violating_ranges_rps: tuple[tuple[float, float], ...]
    compared: str
    details: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON data (non-finite numbers become None); kept for checks.py and tests."""
        return {
            "name": self.name,
            "passed": bool(self.passed),
            "worst_margin_db": finite_or_none(self.worst_margin_db),
            "worst_omega_rps": finite_or_none(self.worst_omega_rps),
            "violating_ranges_rps": [[float(a), float(b)] for a, b in self.violating_ranges_rps],
            "compared": self.compared,
            "details": to_plain(self.details),
        }


def violating_ranges(omega_rps: np.ndarray, bad: np.ndarray) -> tuple[tuple[float, float], ...]:
    """Contiguous runs of ``bad`` grid points as (ω_first, ω_last) pairs [rad/s]."""
    bad = np.asarray(bad, dtype=bool)
    if not bad.any():
        return ()
    edges = np.diff(np.concatenate([[0], bad.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    stops = np.flatnonzero(edges == -1) - 1
    return tuple(
        (float(omega_rps[a]), float(omega_rps[b])) for a, b in zip(starts, stops, strict=True)
    )


def compare(
    name: str,
    omega_rps: Any,
    quantity: Any,
    bound: Any,
    kind: str,
    compared: str,
    mask: Any = None,
    details: dict[str, Any] | None = None,
) -> BoundCheck:
    """Compare q(ω) with a lower or upper bound b(ω) (both absolute, not dB).

    Parameters
    ----------
    name, compared : str
        Check name and a human description of the comparison.
    omega_rps, quantity, bound : array_like, shape (n,)
        Grid [rad/s], q(ω) ≥ 0 and b(ω) ≥ 0 (b may be a scalar).
    kind : {"lower", "upper"}
        "lower": q must exceed b; "upper": q must stay below b.
    mask : array_like of bool, optional
        Grid points where the bound applies (default: all).
    """
    w = np.atleast_1d(np.asarray(omega_rps, dtype=float))
    q = np.broadcast_to(np.asarray(quantity, dtype=float), w.shape)
    b = np.broadcast_to(np.asarray(bound, dtype=float), w.shape)
    if kind not in ("lower", "upper"):
        raise ValueError(f"kind={kind!r}; allowed: 'lower', 'upper'")
    sel = np.ones(w.shape, bool) if mask is None else np.asarray(mask, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = q / b if kind == "lower" else b / q
        margin = 20.0 * np.log10(ratio)
    margin = np.where(np.isnan(margin), -np.inf, margin)
    if not sel.any():
        note = {"note": "no grid point in the bound's frequency range"}
        return BoundCheck(name, True, math.inf, math.nan, (), compared, {**note, **(details or {})})
    m_sel = np.where(sel, margin, np.inf)
    k = int(np.argmin(m_sel))
    worst = float(m_sel[k])
    bad = sel & (margin <= 0.0)
    return BoundCheck(
        name=name,
        passed=bool(not bad.any()),
        worst_margin_db=worst,
        worst_omega_rps=float(w[k]),
        violating_ranges_rps=violating_ranges(w, bad),
        compared=compared,
        details=details or {},
    )
