"""Trim: flight conditions, trim results, and the exact-derivative trim of a CasADi model.

The result types here are the contract between the model backends (CasADi, JSBSim) and the
later stages: field names may be added to, never renamed.

The trim follows Stevens, Lewis & Johnson, *Aircraft Control and Simulation*, 3rd ed., Sec. 3.6
(and docs/architecture.md, "Trim constraints"): the free variables are
throttle, elevator, aileron, rudder, alpha and beta; the attitude and body rates follow from the
flight condition through the rate-of-climb and coordinated-turn constraints; the residuals are
VT-dot, alpha-dot, beta-dot, P-dot, Q-dot, R-dot, weighted as in the Stevens cost
``VT'^2 + 100 (alpha'^2 + beta'^2) + 10 (P'^2 + Q'^2 + R'^2)``. Six equations in six unknowns are
solved by a bounded Newton iteration with the exact CasADi Jacobian, with a bounded
least-squares fallback that reports the residual and the active limit when no trim exists
(``flightval.models.casadi_trim.CasadiTrimmer``, what ``CasadiF16.trim`` runs).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from flightval.conventions import (
    INPUT_INDEX,
    INPUT_NAMES,
    INPUT_UNITS,
    OUTPUT_INDEX,
    OUTPUT_NAMES,
    OUTPUT_UNITS,
    STATE_INDEX,
    STATE_NAMES,
    STATE_UNITS,
)
from flightval.errors import InputError
from flightval.serialize import finite_or_none

if TYPE_CHECKING:
    from flightval.models.protocol import AircraftModel


@dataclass(frozen=True)
class FlightCondition:
    """A steady flight condition to trim at.

    Parameters
    ----------
    vt_fps : true airspeed [ft/s]
    alt_ft : altitude [ft]
    xcg : centre of gravity [fraction of mean aerodynamic chord]
    gamma_rad : flight-path angle [rad] (climb positive)
    turn_rate_rps : steady coordinated-turn rate psi-dot [rad/s]
    pull_up_rate_rps : steady pull-up pitch rate theta-dot [rad/s]
    allow_throttle_above_one : let throttle exceed 1 (the published pull-up needs 1.023)
    """

    vt_fps: float
    alt_ft: float
    xcg: float = 0.35
    gamma_rad: float = 0.0
    turn_rate_rps: float = 0.0
    pull_up_rate_rps: float = 0.0
    allow_throttle_above_one: bool = False

    @property
    def kind(self) -> str:
        """'level' (wings level, any gamma), 'turn' or 'pull-up'."""
        if self.turn_rate_rps != 0.0:
            return "turn"
        if self.pull_up_rate_rps != 0.0:
            return "pull-up"
        return "level"

    def with_(self, **changes) -> FlightCondition:
        """A copy with some fields changed."""
        return replace(self, **changes)

    def to_dict(self) -> dict:
        """Kept: ``flightval.pipeline.results`` calls it; the fields + ``kind``, no throttle."""
        return {
            "kind": self.kind,
            "vt_fps": self.vt_fps,
            "alt_ft": self.alt_ft,
            "xcg": self.xcg,
            "gamma_rad": self.gamma_rad,
            "turn_rate_rps": self.turn_rate_rps,
            "pull_up_rate_rps": self.pull_up_rate_rps,
        }


@dataclass(frozen=True)
class TrimResult:
    """The outcome of a trim.

    Attributes
    ----------
    converged : whether the trim met its tolerance
    cost : weighted trim cost at the solution (Stevens & Lewis cost)
    x : state, shape (13,), order and units of ``conventions.STATE_NAMES``
    u : controls, shape (4,): throttle [0-1], elevator, aileron, rudder [deg]
    condition : the flight condition asked for
    model : backend name ('casadi' or 'jsbsim')
    message : why it did not converge (which constraint, residual, at what limit), or ''
    xdot : state derivative at the solution, shape (13,)
    y : model outputs at the solution, shape (4,): nz [g], ny [g], qbar [lbf/ft^2], mach [-]
    iterations : solver iterations used
    warnings : trim values outside the range of the aircraft's data tables (extrapolated), one
        line each; the numbers are unchanged
    """

    converged: bool
    cost: float
    x: np.ndarray
    u: np.ndarray
    condition: FlightCondition
    model: str
    message: str = ""
    xdot: np.ndarray = field(default_factory=lambda: np.zeros(len(STATE_NAMES)))
    y: np.ndarray = field(default_factory=lambda: np.full(len(OUTPUT_NAMES), np.nan))
    iterations: int = 0
    warnings: tuple[str, ...] = ()

    @property
    def state(self) -> dict[str, float]:
        return {n: float(v) for n, v in zip(STATE_NAMES, self.x, strict=True)}

    @property
    def controls(self) -> dict[str, float]:
        return {n: float(v) for n, v in zip(INPUT_NAMES, self.u, strict=True)}

    def to_dict(self) -> dict:
        """The trim object of the CLI contract (docs/architecture.md)."""
        return {
            "converged": bool(self.converged),
            "cost": float(self.cost),
            "model": self.model,
            "message": self.message,
            "state": self.state,
            "controls": self.controls,
            "units": {**STATE_UNITS, **INPUT_UNITS},
            "condition": self.condition.to_dict(),
            "xdot": [float(v) for v in self.xdot],
            "outputs": {n: finite_or_none(v) for n, v in zip(OUTPUT_NAMES, self.y, strict=True)},
            "output_units": dict(OUTPUT_UNITS),
            "iterations": int(self.iterations),
            "warnings": list(self.warnings),
        }


#: Residuals of the trim (state derivatives that must vanish) and their Stevens cost weights.
RESIDUAL_NAMES: tuple[str, ...] = ("vt_dot", "alpha_dot", "beta_dot", "p_dot", "q_dot", "r_dot")
RESIDUAL_UNITS: tuple[str, ...] = ("ft/s^2", "rad/s", "rad/s", "rad/s^2", "rad/s^2", "rad/s^2")
COST_WEIGHTS: tuple[float, ...] = (1.0, 100.0, 100.0, 10.0, 10.0, 10.0)
#: Free variables of the trim and their units.
FREE_NAMES: tuple[str, ...] = ("throttle", "elevator", "aileron", "rudder", "alpha", "beta")
FREE_UNITS: tuple[str, ...] = ("fraction", "deg", "deg", "deg", "rad", "rad")
_RESIDUAL_STATE_INDEX = tuple(STATE_INDEX[n] for n in ("vt", "alpha", "beta", "p", "q", "r"))
#: Breakpoint names of the aircraft tables -> (what, unit, its value at a trim from x, u, y).
_TABLE_AXES = {
    "mach": ("Mach", "", lambda x, u, y: y[OUTPUT_INDEX["mach"]]),
    "alt_ft": ("altitude", " ft", lambda x, u, y: x[STATE_INDEX["alt"]]),
    "alpha_deg": ("alpha", " deg", lambda x, u, y: math.degrees(x[STATE_INDEX["alpha"]])),
    "beta_deg": ("beta", " deg", lambda x, u, y: math.degrees(x[STATE_INDEX["beta"]])),
    "el_deg": ("elevator", " deg", lambda x, u, y: u[INPUT_INDEX["elevator"]]),
}


def data_range_warnings(tables, x, u, y) -> tuple[str, ...]:
    """Warnings for trim values beyond the breakpoints of the aircraft's data tables.

    The model extrapolates its tables linearly (``aircraft/f16/PROVENANCE.md``), so a trim there
    (e.g. Mach above the thrust tables' last Mach 1.0, altitude above 50,000 ft) rests on no
    data. The trim itself is not changed.

    Parameters
    ----------
    tables : {name: table} with ``row_name``, ``rows``, ``col_name``, ``cols``
        (``CasadiF16.tables``)
    x, u, y : state, controls and outputs of the trim (``conventions`` order and units)
    """
    edges: dict[tuple[str, str, float], list[str]] = {}
    for name, table in tables.items():
        for axis, grid in ((table.row_name, table.rows), (table.col_name, table.cols)):
            if axis not in _TABLE_AXES:
                continue
            try:
                lo, hi = min(float(g) for g in grid), max(float(g) for g in grid)
                value = float(_TABLE_AXES[axis][2](x, u, y))
            except (TypeError, ValueError, IndexError):
                continue
            if not math.isfinite(value):
                continue
            if value > hi + 1e-9 * max(1.0, abs(hi)):
                edges.setdefault((axis, "above the last", hi), []).append(name)
            elif value < lo - 1e-9 * max(1.0, abs(lo)):
                edges.setdefault((axis, "below the first", lo), []).append(name)
    out = []
    for (axis, side, edge), names in edges.items():
        what, unit, get = _TABLE_AXES[axis]
        out.append(
            f"{what} {float(get(x, u, y)):.6g}{unit} is {side} {what} breakpoint {edge:g}{unit} "
            f"of the table(s) {', '.join(names)}: the data are extrapolated linearly there"
        )
    return tuple(out)


def validate_condition(condition: FlightCondition) -> None:
    """Raise InputError for a flight condition no trim can mean (names the field and range)."""
    checks = [
        ("vt_fps", condition.vt_fps, lambda v: v > 0, "> 0 ft/s"),
        ("alt_ft", condition.alt_ft, lambda v: -1000.0 <= v <= 100000.0, "-1000..100000 ft"),
        ("xcg", condition.xcg, lambda v: 0.0 <= v <= 1.0, "0..1 (fraction of cbar)"),
        ("gamma_rad", condition.gamma_rad, lambda v: abs(v) < math.pi / 2, "|gamma| < 90 deg"),
        ("turn_rate_rps", condition.turn_rate_rps, lambda v: abs(v) < 2.0, "|rate| < 2 rad/s"),
        ("pull_up_rate_rps", condition.pull_up_rate_rps, lambda v: abs(v) < 2.0,
         "|rate| < 2 rad/s"),
    ]  # fmt: skip
    for name, value, ok, allowed in checks:
        if not (isinstance(value, (int, float)) and math.isfinite(value) and ok(value)):
            raise InputError(f"flight condition {name}={value!r}: allowed {allowed}")
    if condition.turn_rate_rps != 0.0 and condition.pull_up_rate_rps != 0.0:
        raise InputError(
            "flight condition: turn_rate_rps and pull_up_rate_rps both set; allowed: one of them"
        )


def rate_of_climb_theta(alpha, beta, phi, gamma, sin=math.sin, cos=math.cos, sqrt=math.sqrt,
                        atan=math.atan):  # fmt: skip
    """Pitch attitude from the rate-of-climb constraint (Stevens & Lewis eq. 3.6-4) [rad].

    Parameters
    ----------
    alpha, beta, phi, gamma : angle of attack, sideslip, bank, flight-path angle [rad]
    sin, cos, sqrt, atan : the math functions to use (``casadi`` ones for symbols)
    """
    a = cos(alpha) * cos(beta)
    b = sin(phi) * sin(beta) + cos(phi) * sin(alpha) * cos(beta)
    sg = sin(gamma)
    return atan((a * b + sg * sqrt(a**2 - sg**2 + b**2)) / (a**2 - sg**2))


def coordinated_turn_phi(alpha, beta, gamma, turn_rate_rps, vt_fps, g_fps2, sin=math.sin,
                         cos=math.cos, tan=math.tan, sqrt=math.sqrt, atan=math.atan):  # fmt: skip
    """Bank angle from the coordinated-turn constraint (Stevens & Lewis eq. 3.6-5) [rad].

    Parameters
    ----------
    alpha, beta, gamma : angle of attack, sideslip, flight-path angle [rad]
    turn_rate_rps : psi-dot [rad/s]
    vt_fps : true airspeed [ft/s]
    g_fps2 : gravity [ft/s^2]
    """
    big_g = turn_rate_rps * vt_fps / g_fps2
    a = 1.0 - big_g * tan(alpha) * sin(beta)
    b = sin(gamma) / cos(beta)
    c = 1.0 + big_g**2 * cos(beta) ** 2
    num = (
        big_g
        * (cos(beta) / cos(alpha))
        * ((a - b**2) + b * tan(alpha) * sqrt(c * (1.0 - b**2) + big_g**2 * sin(beta) ** 2))
    )
    return atan(num / (a**2 - b**2 * (1.0 + c * tan(alpha) ** 2)))


def trim_grid(model: AircraftModel, vt_fps: Sequence[float], alt_ft: Sequence[float], xcg: float,
              **condition_fields) -> list[TrimResult]:  # fmt: skip
    """Trim over an envelope grid, warm-starting each point from its converged neighbour.

    Parameters
    ----------
    model : a backend with ``trim(condition, warm_start)``
    vt_fps : airspeeds [ft/s]
    alt_ft : altitudes [ft]
    xcg : centre of gravity [fraction of cbar]
    **condition_fields : further ``FlightCondition`` fields (gamma_rad, turn_rate_rps, ...)

    Returns
    -------
    list[TrimResult]
        In altitude-major order: ``results[i_alt * len(vt_fps) + i_vt]``.
    """
    results: list[TrimResult] = []
    row_start: TrimResult | None = None
    for alt in alt_ft:
        previous = row_start
        for j, vt in enumerate(vt_fps):
            cond = FlightCondition(vt_fps=float(vt), alt_ft=float(alt), xcg=float(xcg),
                                   **condition_fields)  # fmt: skip
            res = model.trim(cond, warm_start=previous)
            results.append(res)
            if res.converged:
                previous = res
                if j == 0:
                    row_start = res
    return results
