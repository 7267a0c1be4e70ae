"""Reading our states, controls, outputs and derivatives from an FDM, and writing ICs.

Helpers on a ``jsbsim.FGFDMExec`` shared by the trim, the linearisation and the session:
the property list behind the 13-state vector, state/control/output readers, the state
derivative in our states, the Stevens & Lewis trim cost, and IC/control writers used by
the quasi-static evaluations.
"""

from __future__ import annotations

import math
import os

import numpy as np

from flightval.conventions import RAD2DEG, STATE_INDEX
from flightval.models.jsbsim_f16.conversions import (
    _STATE_COUNT,
    AILERON_DEG_PER_NORM,
    ELEVATOR_DEG_PER_NORM,
    RUDDER_DEG_PER_NORM,
    _body_to_ned,
    _wrap_angle,
    power_from_jsbsim,
    throttle_from_jsbsim,
    throttle_to_jsbsim,
)

os.environ.setdefault("JSBSIM_DEBUG", "0")
import jsbsim  # JSBSIM_DEBUG must be set before this import

# --------------------------------------------------------------------------- helpers on an FDM
#: Properties behind the 13-state vector: the Earth-relative body velocity (u, v, w) [ft/s],
#: from which vt, alpha, beta are formed (module docstring), then phi, theta, psi, p, q, r.
_STATE_PROPS = (
    "velocities/u-fps",
    "velocities/v-fps",
    "velocities/w-fps",
    "attitude/phi-rad",
    "attitude/theta-rad",
    "attitude/psi-rad",
    "velocities/p-rad_sec",
    "velocities/q-rad_sec",
    "velocities/r-rad_sec",
)

_I = STATE_INDEX


def _wind_axes(u_fps: float, v_fps: float, w_fps: float) -> tuple[float, float, float]:
    """(vt [ft/s], alpha [rad], beta [rad]) of a body-axis velocity (Stevens & Lewis eq. 2.3-6)."""
    vt = math.sqrt(u_fps * u_fps + v_fps * v_fps + w_fps * w_fps)
    return vt, math.atan2(w_fps, u_fps), math.asin(v_fps / vt)


def _read_state(fdm: jsbsim.FGFDMExec, origin: tuple[float, float]) -> np.ndarray:
    """13-state vector; north/east relative to origin = (lat0, lon0) in geocentric rad."""
    x = np.empty(_STATE_COUNT)
    for i, p in enumerate(_STATE_PROPS):
        x[i] = fdm[p]
    x[:3] = _wind_axes(x[_I["vt"]], x[_I["alpha"]], x[_I["beta"]])
    x[_I["psi"]] = _wrap_angle(x[_I["psi"]])
    radius = fdm["position/radius-to-vehicle-ft"]
    lat = fdm["position/lat-gc-rad"]
    x[_I["north"]] = (lat - origin[0]) * radius
    x[_I["east"]] = (fdm["position/long-gc-rad"] - origin[1]) * radius * math.cos(lat)
    x[_I["alt"]] = fdm["position/h-sl-ft"]
    x[_I["power"]] = power_from_jsbsim(fdm["propulsion/engine/n2"], fdm["fcs/throttle-pos-norm"])
    return x


def _read_controls(fdm: jsbsim.FGFDMExec) -> np.ndarray:
    """Actual throttle [fraction] and surface positions [deg] in our signs."""
    return np.array([
        throttle_from_jsbsim(fdm["fcs/throttle-cmd-norm"]),
        fdm["fcs/elevator-pos-deg"],
        -fdm["fcs/aileron-pos-rad"] * RAD2DEG,
        fdm["fcs/rudder-pos-deg"],
    ])  # fmt: skip


def _read_outputs(fdm: jsbsim.FGFDMExec) -> np.ndarray:
    weight = fdm["inertia/weight-lbs"]
    return np.array([
        -fdm["forces/fbz-aero-lbs"] / weight,
        fdm["forces/fby-aero-lbs"] / weight,
        fdm["aero/qbar-psf"],
        fdm["velocities/mach"],
    ])  # fmt: skip


def _state_derivative(fdm: jsbsim.FGFDMExec) -> np.ndarray:
    """xdot in our 13 states from JSBSim's body accelerations (Stevens & Lewis eq. 2.3-10).

    vt', alpha', beta' are the rates of the inertial vt, alpha, beta (Earth-relative body
    velocity and its body-frame derivative), the states of ``_read_state``.
    """
    u, v, w = fdm["velocities/u-fps"], fdm["velocities/v-fps"], fdm["velocities/w-fps"]
    ud, vd, wd = (fdm["accelerations/udot-ft_sec2"], fdm["accelerations/vdot-ft_sec2"],
                  fdm["accelerations/wdot-ft_sec2"])  # fmt: skip
    vt = math.sqrt(u * u + v * v + w * w)
    vtd = (u * ud + v * vd + w * wd) / vt
    alphad = (u * wd - w * ud) / (u * u + w * w)
    betad = (vt * vd - v * vtd) / (vt * math.sqrt(u * u + w * w))
    phi, theta = fdm["attitude/phi-rad"], fdm["attitude/theta-rad"]
    p, q, r = fdm["velocities/p-rad_sec"], fdm["velocities/q-rad_sec"], fdm["velocities/r-rad_sec"]
    cf, sf, ct, tt = math.cos(phi), math.sin(phi), math.cos(theta), math.tan(theta)
    return np.array([
        vtd, alphad, betad,
        p + tt * (q * sf + r * cf), q * cf - r * sf, (q * sf + r * cf) / ct,
        fdm["accelerations/pdot-rad_sec2"], fdm["accelerations/qdot-rad_sec2"],
        fdm["accelerations/rdot-rad_sec2"],
        fdm["velocities/v-north-fps"], fdm["velocities/v-east-fps"], -fdm["velocities/v-down-fps"],
        0.0,
    ])  # fmt: skip


def _trim_cost(xdot: np.ndarray) -> float:
    """Stevens & Lewis trim cost 2 vt'^2 + 100 (alpha'^2 + beta'^2) + 10 (p'^2 + q'^2 + r'^2)."""
    return float(
        2 * xdot[_I["vt"]] ** 2
        + 100 * (xdot[_I["alpha"]] ** 2 + xdot[_I["beta"]] ** 2)
        + 10 * np.sum(xdot[6:9] ** 2)
    )


def _ic_snapshot(fdm: jsbsim.FGFDMExec) -> dict[str, float]:
    return {"lat": fdm["position/lat-geod-rad"], "lon": fdm["position/long-gc-rad"]}


def _apply_ic(fdm: jsbsim.FGFDMExec, x: np.ndarray, ic0: dict[str, float]) -> None:
    """Write a 13-state (power ignored) into the IC: attitude first, then body velocity."""
    vt, alpha, beta = x[_I["vt"]], x[_I["alpha"]], x[_I["beta"]]
    fdm["ic/lat-geod-rad"] = ic0["lat"]
    fdm["ic/long-gc-rad"] = ic0["lon"]
    fdm["ic/h-sl-ft"] = x[_I["alt"]]
    fdm["ic/phi-rad"] = x[_I["phi"]]
    fdm["ic/theta-rad"] = x[_I["theta"]]
    fdm["ic/psi-true-rad"] = x[_I["psi"]]
    fdm["ic/u-fps"] = vt * math.cos(alpha) * math.cos(beta)
    fdm["ic/v-fps"] = vt * math.sin(beta)
    fdm["ic/w-fps"] = vt * math.sin(alpha) * math.cos(beta)
    fdm["ic/p-rad_sec"] = x[_I["p"]]
    fdm["ic/q-rad_sec"] = x[_I["q"]]
    fdm["ic/r-rad_sec"] = x[_I["r"]]


def _apply_controls_static(
    fdm: jsbsim.FGFDMExec, u: np.ndarray, wind_body: np.ndarray, x: np.ndarray
) -> None:
    fdm["fcs/throttle-cmd-norm"] = throttle_to_jsbsim(float(u[0]))
    fdm["fcs/pitch-trim-cmd-norm"] = 0.0
    fdm["fcs/elevator-cmd-norm"] = u[1] / ELEVATOR_DEG_PER_NORM
    fdm["fcs/aileron-cmd-norm"] = -u[2] / AILERON_DEG_PER_NORM
    fdm["fcs/rudder-cmd-norm"] = u[3] / RUDDER_DEG_PER_NORM
    attitude = x[_I["phi"]], x[_I["theta"]], x[_I["psi"]]
    ned = _body_to_ned(*attitude) @ np.asarray(wind_body, dtype=float)
    fdm["atmosphere/gust-north-fps"] = ned[0]
    fdm["atmosphere/gust-east-fps"] = ned[1]
    fdm["atmosphere/gust-down-fps"] = ned[2]
