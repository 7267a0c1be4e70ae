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
least-squares fallback that reports the residual and the active limit when no trim exists.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from flightval.conventions import (
    INPUT_NAMES,
    INPUT_UNITS,
    OUTPUT_NAMES,
    OUTPUT_UNITS,
    STATE_NAMES,
    STATE_UNITS,
)
from flightval.errors import InputError
from flightval.serialize import finite_or_none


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
_RESIDUAL_STATE_INDEX = (0, 1, 2, 6, 7, 8)
#: Breakpoint names of the aircraft tables -> (what, unit, its value at a trim from x, u, y).
_TABLE_AXES = {
    "mach": ("Mach", "", lambda x, u, y: y[3]),
    "alt_ft": ("altitude", " ft", lambda x, u, y: x[11]),
    "alpha_deg": ("alpha", " deg", lambda x, u, y: math.degrees(x[1])),
    "beta_deg": ("beta", " deg", lambda x, u, y: math.degrees(x[2])),
    "el_deg": ("elevator", " deg", lambda x, u, y: u[1]),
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


class CasadiTrimmer:
    """Exact-derivative trim of a CasADi model with the interface of ``CasadiF16``.

    The residual and Jacobian functions are built once (one for steady wings-level/turning
    flight, one for the pull-up) and reused for every flight condition.

    Parameters
    ----------
    model : an object with ``function`` (casadi 'f16' Function), ``power_command`` (throttle ->
        power), ``constants`` (with 'g_fps2') and ``limits_deg``
    tol : convergence tolerance on the largest weighted residual (sqrt of the cost weights
        times VT-dot [ft/s^2], alpha-dot, beta-dot [rad/s], P-, Q-, R-dot [rad/s^2])
    max_iter : Newton iterations per starting point
    """

    def __init__(self, model, tol: float = 1e-9, max_iter: int = 40) -> None:
        import casadi as ca

        self.model = model
        self.name = getattr(model, "name", "casadi")
        self.tol = tol
        self.max_iter = max_iter
        self._sqrt_w = np.sqrt(np.array(COST_WEIGHTS))
        g = float(model.constants["g_fps2"])
        z = ca.SX.sym("z", 6)
        par = ca.SX.sym("p", 6)  # vt, alt, xcg, gamma, turn rate, pull-up rate
        thtl, el, ail, rdr, alpha, beta = ca.vertsplit(z)
        vt, alt, xcg, gamma, turn_rate, pull_rate = ca.vertsplit(par)
        trig = {"sin": ca.sin, "cos": ca.cos, "sqrt": ca.sqrt, "atan": ca.atan}
        power = model.power_command(thtl)
        u = ca.vertcat(thtl, el, ail, rdr)
        self._functions: dict = {}
        self._residuals: dict = {}
        for kind in ("steady", "pull-up"):
            if kind == "steady":
                phi = coordinated_turn_phi(alpha, beta, gamma, turn_rate, vt, g, tan=ca.tan,
                                           **trig)  # fmt: skip
                theta = rate_of_climb_theta(alpha, beta, phi, gamma, **trig)
                p = -turn_rate * ca.sin(theta)
                q = turn_rate * ca.cos(theta) * ca.sin(phi)
                r = turn_rate * ca.cos(theta) * ca.cos(phi)
            else:
                phi = ca.SX(0)
                theta = alpha + gamma
                p, q, r = ca.SX(0), pull_rate, ca.SX(0)
            x = ca.vertcat(vt, alpha, beta, phi, theta, 0, p, q, r, 0, 0, alt, power)
            xdot, y = model.function(x, u, ca.DM.zeros(6), xcg)
            res = ca.vertcat(*[xdot[i] for i in _RESIDUAL_STATE_INDEX]) * self._sqrt_w
            self._residuals[kind] = ca.Function(
                f"trim_residual_{kind.replace('-', '_')}", [z, par], [res], ["z", "p"], ["r"]
            )
            self._functions[kind] = ca.Function(
                f"trim_{kind.replace('-', '_')}", [z, par], [res, ca.jacobian(res, z), x, xdot, y],
                ["z", "p"], ["r", "J", "x", "xdot", "y"],
            )  # fmt: skip

    # -- helpers ------------------------------------------------------------------------------

    def bounds(self, condition: FlightCondition) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the free variables (FREE_NAMES order and units)."""
        lim = self.model.limits_deg
        thr_hi = np.inf if condition.allow_throttle_above_one else 1.0
        lo = np.array([0.0, -lim["elevator"], -lim["aileron"], -lim["rudder"],
                       math.radians(-20.0), math.radians(-30.0)])  # fmt: skip
        hi = np.array([thr_hi, lim["elevator"], lim["aileron"], lim["rudder"],
                       math.radians(90.0), math.radians(30.0)])  # fmt: skip
        return lo, hi

    def _starts(self, condition: FlightCondition, warm_start: TrimResult | None) -> list:
        starts = []
        if warm_start is not None and np.all(np.isfinite(warm_start.u)):
            starts.append(np.r_[warm_start.u, warm_start.x[1], warm_start.x[2]])
        # cold start: alpha from a lift-curve estimate CL = 0.1 + 0.063/deg (CZ0 slope near 0)
        c = self.model.constants
        tfac = 1.0 - c["tfac_slope_per_ft"] * condition.alt_ft
        rho = c["rho0_slugft3"] * max(tfac, 0.05) ** c["rho_exponent"]
        n_load = 1.0 + (condition.turn_rate_rps * condition.vt_fps / c["g_fps2"]) ** 2
        cl = math.sqrt(n_load) * c["mass_slug"] * c["g_fps2"] / (
            0.5 * rho * condition.vt_fps**2 * c["s_ft2"])  # fmt: skip
        alpha0_deg = float(np.clip((cl - 0.1) / 0.063, -5.0, 40.0))
        for a_deg in (alpha0_deg, 45.0, 10.0, 25.0):
            starts.append(np.array([0.5, 0.0, 0.0, 0.0, math.radians(a_deg), 0.0]))
        return starts

    def _newton(self, kind: str, z, par, lo, hi) -> tuple[np.ndarray, np.ndarray, int]:
        """Newton steps with the exact Jacobian, projected on the bounds, with backtracking on
        the cost; stops when converged or when the cost stops decreasing."""
        f, res = self._functions[kind], self._residuals[kind]
        r = np.asarray(res(z, par)).ravel()
        it = 0
        for it in range(1, self.max_iter + 1):
            if np.max(np.abs(r)) < self.tol:
                return z, r, it
            jac = np.asarray(f(z, par)[1])
            try:
                step = np.linalg.solve(jac, -r)
            except np.linalg.LinAlgError:
                step = np.linalg.lstsq(jac, -r, rcond=None)[0]
            cost = r @ r
            t = 1.0
            while t > 1e-4:
                z_new = np.clip(z + t * step, lo, hi)
                r_new = np.asarray(res(z_new, par)).ravel()
                if r_new @ r_new < cost * (1.0 - 1e-4 * t):
                    break
                t *= 0.5
            else:
                break
            if r_new @ r_new > 0.999 * cost and np.any((z_new == lo) | (z_new == hi)):
                z, r = z_new, r_new
                break  # stalled against a bound: leave it to the bounded least squares
            z, r = z_new, r_new
        return z, r, it

    def _least_squares(self, kind: str, z, par, lo, hi) -> tuple[np.ndarray, np.ndarray, int]:
        from scipy.optimize import least_squares

        f, res = self._functions[kind], self._residuals[kind]

        def fun(zz):
            return np.asarray(res(zz, par)).ravel()

        def jac(zz):
            return np.asarray(f(zz, par)[1])

        sol = least_squares(fun, np.clip(z, lo, hi), jac=jac, bounds=(lo, hi), method="trf",
                            xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=100)  # fmt: skip
        return sol.x, sol.fun, int(sol.nfev)

    # -- the solve -----------------------------------------------------------------------------

    def solve(self, condition: FlightCondition, warm_start: TrimResult | None = None) -> TrimResult:
        """Trim the model at a flight condition.

        Parameters
        ----------
        condition : the flight condition (speed, altitude, c.g., gamma, turn or pull-up rate)
        warm_start : a converged trim at a nearby condition to start from, or None

        Returns
        -------
        TrimResult
            ``converged`` is True only when every weighted residual is below ``tol``; otherwise
            ``message`` names the largest residual, its value and the limits that are active.
        """
        validate_condition(condition)
        kind = "pull-up" if condition.kind == "pull-up" else "steady"
        f = self._functions[kind]
        par = np.array([condition.vt_fps, condition.alt_ft, condition.xcg, condition.gamma_rad,
                        condition.turn_rate_rps, condition.pull_up_rate_rps])  # fmt: skip
        lo, hi = self.bounds(condition)
        best: tuple[np.ndarray, np.ndarray] | None = None
        total_iter = 0
        for z0 in self._starts(condition, warm_start):
            z, r, it = self._newton(kind, np.clip(z0, lo, hi), par, lo, hi)
            total_iter += it
            if best is None or r @ r < best[1] @ best[1]:
                best = (z, r)
            if np.max(np.abs(r)) < self.tol:
                break
        assert best is not None  # _starts always yields the cold starts
        z, r = best
        if np.max(np.abs(r)) >= self.tol:
            z_ls, r_ls, nfev = self._least_squares(kind, z, par, lo, hi)
            total_iter += nfev
            if r_ls @ r_ls < r @ r:
                z, r = z_ls, r_ls
        converged = bool(np.max(np.abs(r)) < self.tol)
        _, _, x, xdot, y = (np.asarray(v).ravel() + 0.0 for v in f(z, par))  # + 0.0: no -0.0
        message = "" if converged else self._failure_message(condition, z, r, lo, hi)
        warnings = data_range_warnings(getattr(self.model, "tables", {}), x, z[:4], y)
        return TrimResult(
            converged=converged, cost=float(r @ r), x=x, u=z[:4].copy(), condition=condition,
            model=self.name, message=message, xdot=xdot, y=y, iterations=total_iter,
            warnings=warnings,
        )  # fmt: skip

    def _failure_message(self, condition, z, r, lo, hi) -> str:
        raw = r / self._sqrt_w
        k = int(np.argmax(np.abs(r)))
        parts = [
            f"trim not converged ({condition.kind}, vt {condition.vt_fps:g} ft/s, "
            f"alt {condition.alt_ft:g} ft, xcg {condition.xcg:g}): largest residual "
            f"{RESIDUAL_NAMES[k]} = {raw[k]:.3g} {RESIDUAL_UNITS[k]} (cost {r @ r:.3g}, "
            f"tolerance {self.tol:g} on weighted residuals)"
        ]
        active = []
        for i, name in enumerate(FREE_NAMES):
            span = max(1.0, abs(lo[i]), abs(hi[i]) if np.isfinite(hi[i]) else 1.0)
            for side, bound in (("lower", lo[i]), ("upper", hi[i])):
                if np.isfinite(bound) and abs(z[i] - bound) <= 1e-7 * span:
                    shown = math.degrees(bound) if FREE_UNITS[i] == "rad" else bound
                    unit = "deg" if FREE_UNITS[i] in ("rad", "deg") else ""
                    active.append(
                        f"{name} at its {side} limit {shown:g}{(' ' + unit) if unit else ''}"
                    )
        if active:
            hint = ""
            if any(a.startswith("throttle at its upper") for a in active):
                hint = " (allow_throttle_above_one / --allow-throttle-above-one lifts it)"
            parts.append("; " + ", ".join(active) + hint)
        else:
            parts.append("; no limit active (no steady solution found near the start points)")
        return "".join(parts)


def trim_grid(model, vt_fps: Sequence[float], alt_ft: Sequence[float], xcg: float,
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
