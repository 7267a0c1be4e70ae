"""``CasadiTrimmer``: the exact-derivative trim of a CasADi model (``CasadiF16.trim``).

The formulation (free variables, constraints, weighted residuals, bounded Newton with a
least-squares fallback) is described in ``flightval.trim`` and docs/architecture.md, "Trim
constraints"; the result types are ``flightval.trim.FlightCondition`` and ``TrimResult``.
"""

from __future__ import annotations

import math

import numpy as np

from flightval.conventions import STATE_INDEX
from flightval.trim import (
    _RESIDUAL_STATE_INDEX,
    COST_WEIGHTS,
    FREE_NAMES,
    FREE_UNITS,
    RESIDUAL_NAMES,
    RESIDUAL_UNITS,
    FlightCondition,
    TrimResult,
    coordinated_turn_phi,
    data_range_warnings,
    rate_of_climb_theta,
    validate_condition,
)


class CasadiTrimmer:
    """Exact-derivative trim of a CasADi model with the interface of ``CasadiF16``.

    The residual and Jacobian functions are built once (one for steady wings-level/turning
    flight, one for the pull-up) and reused for every flight condition.

    Parameters
    ----------
    model : an object with ``function`` (casadi 'f16' Function), ``power_command`` (throttle ->
        power), ``constants`` (with 'g_fps2') and ``limits_deg``; when it also has
        ``function_p`` and ``p_nominal`` (``CasadiF16``), the trim takes a parameter vector
        (``solve(..., p=...)``)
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
        # vt, alt, xcg, gamma, turn rate, pull-up rate, then the model parameters (if any)
        p_nom = getattr(model, "p_nominal", None)
        self._p_nominal = np.zeros(0) if p_nom is None else np.asarray(p_nom, float)
        n_mp = self._p_nominal.size
        par = ca.SX.sym("p", 6 + n_mp)
        thtl, el, ail, rdr, alpha, beta = ca.vertsplit(z)
        vt, alt, xcg, gamma, turn_rate, pull_rate = ca.vertsplit(par[:6])
        trig = {"sin": ca.sin, "cos": ca.cos, "sqrt": ca.sqrt, "atan": ca.atan}
        power = model.power_command(thtl)
        u = ca.vertcat(thtl, el, ail, rdr)
        self._functions: dict = {}
        self._residuals: dict = {}
        self._implicit: dict = {}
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
            if n_mp:
                xdot, y = model.function_p(x, u, ca.DM.zeros(6), xcg, par[6:])
            else:
                xdot, y = model.function(x, u, ca.DM.zeros(6), xcg)
            res = ca.vertcat(*[xdot[i] for i in _RESIDUAL_STATE_INDEX]) * self._sqrt_w
            self._residuals[kind] = ca.Function(
                f"trim_residual_{kind.replace('-', '_')}", [z, par], [res], ["z", "p"], ["r"]
            )
            self._functions[kind] = ca.Function(
                f"trim_{kind.replace('-', '_')}", [z, par], [res, ca.jacobian(res, z), x, xdot, y],
                ["z", "p"], ["r", "J", "x", "xdot", "y"],
            )  # fmt: skip
            self._implicit[kind] = ca.Function(
                f"trim_ift_{kind.replace('-', '_')}", [z, par],
                [ca.jacobian(res, z), ca.jacobian(res, par[6:]), ca.jacobian(x, z)],
                ["z", "p"], ["r_z", "r_p", "x_z"],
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
            starts.append(
                np.r_[
                    warm_start.u,
                    warm_start.x[STATE_INDEX["alpha"]],
                    warm_start.x[STATE_INDEX["beta"]],
                ]
            )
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

    def solve(
        self, condition: FlightCondition, warm_start: TrimResult | None = None, p=None
    ) -> TrimResult:
        """Trim the model at a flight condition.

        Parameters
        ----------
        condition : the flight condition (speed, altitude, c.g., gamma, turn or pull-up rate)
        warm_start : a converged trim at a nearby condition to start from, or None
        p : the model's parameter vector (``flightval.models.parameters.CASADI_PARAMETERS``
            order); None: nominal. The trim holds for the model at these parameters (e.g. a
            dispersed mass); linearise it with the same ``p``.

        Returns
        -------
        TrimResult
            ``converged`` is True only when every weighted residual is below ``tol``; otherwise
            ``message`` names the largest residual, its value and the limits that are active.
        """
        validate_condition(condition)
        kind = "pull-up" if condition.kind == "pull-up" else "steady"
        f = self._functions[kind]
        if p is not None and np.asarray(p).shape != self._p_nominal.shape:
            raise ValueError(f"p has shape {np.shape(p)}, the model's {self._p_nominal.shape}")
        par = np.r_[condition.vt_fps, condition.alt_ft, condition.xcg, condition.gamma_rad,
                    condition.turn_rate_rps, condition.pull_up_rate_rps,
                    self._p_nominal if p is None else np.asarray(p, float)]  # fmt: skip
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

    def trim_derivatives(self, trim: TrimResult, p=None) -> tuple[np.ndarray, np.ndarray]:
        """dx0/dp and du0/dp of a converged trim, by the implicit function theorem.

        The trim solves r(z, c, p) = 0 for z = (throttle, elevator, aileron, rudder, alpha,
        beta) at the condition c, so dz/dp = -(∂r/∂z)^-1 ∂r/∂p; the trim state x0(z, c) and
        controls u0 = z[:4] follow. Valid where ∂r/∂z is regular and no bound is active.

        Parameters
        ----------
        trim : a converged trim of this model at parameters ``p``
        p : its parameter vector (None: nominal)

        Returns
        -------
        (dx0_dp (13, n_p), du0_dp (4, n_p)) : [state unit, control unit per parameter unit]
        """
        c = trim.condition
        kind = "pull-up" if c.kind == "pull-up" else "steady"
        z = np.r_[trim.u, trim.x[STATE_INDEX["alpha"]], trim.x[STATE_INDEX["beta"]]]
        pv = self._p_nominal if p is None else np.asarray(p, float)
        par = np.r_[c.vt_fps, c.alt_ft, c.xcg, c.gamma_rad, c.turn_rate_rps,
                    c.pull_up_rate_rps, pv]  # fmt: skip
        r_z, r_p, x_z = (np.asarray(m) for m in self._implicit[kind](z, par))
        dz = -np.linalg.solve(r_z, r_p)
        return x_z @ dz, dz[:4]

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
