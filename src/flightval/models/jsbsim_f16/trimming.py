"""Trim helpers of the JSBSim F-16 backend: the coordinated-turn trim and checks.

``_turn_trim`` (bounded least squares on JSBSim's own derivatives, used because
``do_trim(5)`` fails on the bare airframe in steep turns), the not-converged message
``_cannot_trim``, condition validation and mode naming.
"""

from __future__ import annotations

import math
import os

import numpy as np

from flightval.conventions import DEG2RAD, RAD2DEG, STATE_INDEX
from flightval.errors import InputError
from flightval.models.jsbsim_f16.conversions import _STATE_COUNT
from flightval.models.jsbsim_f16.fdm_io import _apply_ic, _state_derivative
from flightval.trim import FlightCondition

os.environ.setdefault("JSBSIM_DEBUG", "0")
import jsbsim  # JSBSIM_DEBUG must be set before this import


def _cannot_trim(c: FlightCondition, mode: int, detail: str) -> str:
    where = f"vt={c.vt_fps:g} ft/s, alt={c.alt_ft:g} ft, gamma={c.gamma_rad * RAD2DEG:g} deg"
    if c.kind == "turn":
        where += f", turn rate={c.turn_rate_rps * RAD2DEG:g} deg/s"
    elif c.kind == "pull-up":
        where += f", pull-up rate={c.pull_up_rate_rps * RAD2DEG:g} deg/s"
    return (
        f"JSBSim cannot trim {c.kind} flight at {where} ({detail}; outside the JSBSim F-16 "
        "envelope or beyond its control limits)"
    )


#: Bounds of the turn-trim unknowns: throttle-cmd, elevator, aileron, rudder [norm],
#: alpha, beta [rad].
_TURN_LO = np.array([0.0, -1.0, -1.0, -1.0, -10.0 * DEG2RAD, -30.0 * DEG2RAD])
_TURN_HI = np.array([1.0, 0.44, 1.0, 1.0, 45.0 * DEG2RAD, 30.0 * DEG2RAD])
_TURN_WEIGHTS = np.sqrt(np.array([2.0, 100.0, 100.0, 10.0, 10.0, 10.0]))


def _turn_trim(fdm: jsbsim.FGFDMExec, c: FlightCondition) -> tuple[bool, str]:
    """Steady coordinated turn by least squares on JSBSim's own derivatives.

    JSBSim's ``do_trim(5)`` fails on this bare airframe above about 15 deg of bank, so the turn
    is trimmed like the CasADi model: unknowns (throttle, elevator, aileron, rudder, alpha,
    beta), bank from the coordinated-turn constraint (Stevens & Lewis eq. 3.6-5), pitch from
    the rate-of-climb constraint (eq. 3.6-4), body rates from psi-dot; residuals vt', alpha',
    beta', p', q', r' weighted as the Stevens & Lewis cost. Start: the level trim in ``fdm``.
    """
    from scipy.optimize import least_squares

    from flightval.trim import coordinated_turn_phi, rate_of_climb_theta

    g = fdm["accelerations/gravity-ft_sec2"]
    lat, lon = fdm["position/lat-geod-rad"], fdm["position/long-gc-rad"]
    prop = fdm.get_propulsion()
    z0 = np.array([
        fdm["fcs/throttle-cmd-norm"],
        fdm["fcs/elevator-cmd-norm"] + fdm["fcs/pitch-trim-cmd-norm"],
        0.0, 0.0, math.atan2(fdm["velocities/w-fps"], fdm["velocities/u-fps"]), 0.0,
    ])  # fmt: skip
    fdm["fcs/pitch-trim-cmd-norm"] = 0.0
    w = c.turn_rate_rps

    def apply(z: np.ndarray) -> np.ndarray:
        alpha, beta = z[4], z[5]
        phi = coordinated_turn_phi(alpha, beta, c.gamma_rad, w, c.vt_fps, g)
        theta = rate_of_climb_theta(alpha, beta, phi, c.gamma_rad)
        x = np.zeros(_STATE_COUNT)
        x[:6] = (c.vt_fps, alpha, beta, phi, theta, 0.0)
        x[6:9] = (-w * math.sin(theta), w * math.sin(phi) * math.cos(theta),
                  w * math.cos(phi) * math.cos(theta))  # fmt: skip
        x[STATE_INDEX["alt"]] = c.alt_ft
        _apply_ic(fdm, x, {"lat": lat, "lon": lon})
        fdm["fcs/throttle-cmd-norm"] = z[0]
        fdm["fcs/elevator-cmd-norm"] = z[1]
        fdm["fcs/aileron-cmd-norm"] = z[2]
        fdm["fcs/rudder-cmd-norm"] = z[3]
        fdm.set_trim_status(True)  # kinematic actuators follow their input at dt = 0
        fdm.run_ic()
        prop.get_steady_state()
        fdm.run_ic()
        fdm.set_trim_status(False)
        return _state_derivative(fdm)[[0, 1, 2, 6, 7, 8]] * _TURN_WEIGHTS

    sol = least_squares(apply, np.clip(z0, _TURN_LO, _TURN_HI), bounds=(_TURN_LO, _TURN_HI),
                        diff_step=1e-6, xtol=1e-12, ftol=1e-14, gtol=1e-12,
                        max_nfev=400)  # fmt: skip
    res = apply(sol.x)
    cost = float(res @ res)
    if cost > 1e-8:
        at = [n for n, v, lo, hi in zip(("throttle", "elevator", "aileron", "rudder", "alpha",
                                         "beta"), sol.x, _TURN_LO, _TURN_HI, strict=True)
              if min(v - lo, hi - v) < 1e-6]  # fmt: skip
        return False, (f"turn trim residual cost {cost:.3g} > 1e-8"
                       + (f", at limit: {', '.join(at)}" if at else ""))  # fmt: skip
    return True, ""


def _validate(c: FlightCondition) -> None:
    try:
        from flightval.trim import validate_condition
    except ImportError:
        if not (c.vt_fps > 0 and math.isfinite(c.vt_fps) and math.isfinite(c.alt_ft)):
            raise InputError(f"flight condition vt_fps={c.vt_fps}: allowed > 0 ft/s") from None
        return
    validate_condition(c)


def _modes(a: np.ndarray, states: tuple[str, ...]) -> tuple:
    try:
        from flightval.linearize import identify_modes
    except ImportError:  # the CasADi helper's mode naming has not landed yet
        return ()
    return tuple(identify_modes(a, states))
