"""Closed-loop stepping session on JSBSim's F-16 (``JSBSimSession``).

Steps an FDM with our controls and reads our state, outputs and surface positions through
cached property nodes (fast per-step access).
"""

from __future__ import annotations

import math
import os

import numpy as np

from flightval.conventions import RAD2DEG
from flightval.models.jsbsim_f16.conversions import (
    AILERON_DEG_PER_NORM,
    ELEVATOR_DEG_PER_NORM,
    N2_IDLE,
    N2_MAX,
    RUDDER_DEG_PER_NORM,
    THROTTLE_MIL,
    _body_to_ned,
)
from flightval.models.jsbsim_f16.fdm_io import _STATE_PROPS, _read_controls

os.environ.setdefault("JSBSIM_DEBUG", "0")
import jsbsim  # JSBSIM_DEBUG must be set before this import


# --------------------------------------------------------------------------- stepping session
class JSBSimSession:
    """Step JSBSim's F-16 with our controls and read our state (property nodes for speed).

    Attributes
    ----------
    dt_s : integration step [s]
    """

    def __init__(self, fdm: jsbsim.FGFDMExec, dt_s: float) -> None:
        self.fdm = fdm
        self.dt_s = float(dt_s)
        pm = fdm.get_property_manager()

        def node(path: str):
            n = pm.get_node(path)
            if n is None:
                raise RuntimeError(f"JSBSim property {path} not found")
            return n

        self._get = [node(p).get_double_value for p in _STATE_PROPS]
        self._lat = node("position/lat-gc-rad").get_double_value
        self._lon = node("position/long-gc-rad").get_double_value
        self._radius = node("position/radius-to-vehicle-ft").get_double_value
        self._alt = node("position/h-sl-ft").get_double_value
        self._n2 = node("propulsion/engine/n2").get_double_value
        self._thr_pos = node("fcs/throttle-pos-norm").get_double_value
        self._set_thr = node("fcs/throttle-cmd-norm").set_double_value
        self._set_el = node("fcs/elevator-cmd-norm").set_double_value
        self._set_ail = node("fcs/aileron-cmd-norm").set_double_value
        self._set_rud = node("fcs/rudder-cmd-norm").set_double_value
        self._gust = [node(f"atmosphere/gust-{d}-fps").set_double_value
                      for d in ("north", "east", "down")]  # fmt: skip
        self._out = [node(p).get_double_value for p in (
            "forces/fbz-aero-lbs", "forces/fby-aero-lbs", "inertia/weight-lbs",
            "aero/qbar-psf", "velocities/mach")]  # fmt: skip
        self._surf = [node(p).get_double_value for p in (
            "fcs/elevator-pos-deg", "fcs/aileron-pos-rad", "fcs/rudder-pos-deg")]  # fmt: skip
        self._run = fdm.run
        # fold the trim's pitch offset into the elevator command (one elevator input)
        el_norm = fdm["fcs/elevator-cmd-norm"] + fdm["fcs/pitch-trim-cmd-norm"]
        fdm["fcs/pitch-trim-cmd-norm"] = 0.0
        fdm["fcs/elevator-cmd-norm"] = el_norm
        self._lat0, self._lon0 = self._lat(), self._lon()
        self.trim_controls = _read_controls(fdm)

    def set_controls(self, u: np.ndarray) -> None:
        """Command throttle [fraction 0-1] and elevator, aileron, rudder [deg] (our signs).

        The elevator command is clipped by JSBSim to [-24.98, +10.99] deg, aileron to
        +-21.49 deg, rudder to +-30.02 deg; surfaces move at most full travel per 0.3 s
        (rudder 0.4 s).
        """
        t, el, ail, rud = u.tolist() if isinstance(u, np.ndarray) else u
        self._set_thr(
            0.5 * t / THROTTLE_MIL if t <= THROTTLE_MIL
            else 0.5 + 0.5 * (t - THROTTLE_MIL) / (1.0 - THROTTLE_MIL)
        )  # fmt: skip
        self._set_el(el / ELEVATOR_DEG_PER_NORM)
        self._set_ail(-ail / AILERON_DEG_PER_NORM)
        self._set_rud(rud / RUDDER_DEG_PER_NORM)

    def set_gust_body_fps(self, u_w: float, v_w: float, w_w: float) -> None:
        """Body-axis wind (air-mass velocity) [ft/s], written as JSBSim's NED gust at the
        current attitude."""
        g = self._get
        ned = _body_to_ned(g[3](), g[4](), g[5]()) @ np.array([u_w, v_w, w_w], dtype=float)
        for setter, value in zip(self._gust, ned, strict=True):
            setter(float(value))

    def enable_turbulence(self, severity: int = 3, windspeed_20ft_fps: float = 0.0,
                          seed: int = 1) -> None:  # fmt: skip
        """Switch on JSBSim's own MIL-spec Dryden turbulence (turb-type 3) for cross-checks.

        Parameters
        ----------
        severity : probability-of-exceedance index (3 light, 4 moderate, 6 severe)
        windspeed_20ft_fps : wind at 20 ft for the low-altitude model [ft/s]
        seed : random seed (``simulation/randomseed``; JSBSim's default seed is fixed)
        """
        fdm = self.fdm
        fdm["simulation/randomseed"] = float(seed)
        fdm["atmosphere/turb-type"] = 3.0
        fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = float(windspeed_20ft_fps)
        fdm["atmosphere/turbulence/milspec/severity"] = float(severity)

    def step(self, n: int = 1) -> None:
        """Advance n integration steps of dt_s."""
        if n == 1:
            self._run()
            return
        run = self._run
        for _ in range(n):
            run()

    def state(self) -> np.ndarray:
        """The 13-state vector in our conventions (north/east from the session start).

        vt, alpha, beta are the inertial ones (from the Earth-relative body velocity), not the
        air-relative ``aero/alpha-rad`` etc.: a gust changes them only through the
        aerodynamic forces, as in the CasADi model. psi is in (-pi, pi].
        """
        g0, g1, g2, g3, g4, g5, g6, g7, g8 = self._get
        u, v, w = g0(), g1(), g2()
        vt = math.sqrt(u * u + v * v + w * w)
        radius = self._radius()
        lat = self._lat()
        n2n = (self._n2() - N2_IDLE) / (N2_MAX - N2_IDLE)
        n2n = 0.0 if n2n < 0.0 else (1.0 if n2n > 1.0 else n2n)
        ab = self._thr_pos() - 1.0
        power = 50.0 * n2n * n2n + ((50.0 if ab > 1.0 else 50.0 * ab) if ab > 0.0 else 0.0)
        psi = g5()
        if psi > math.pi:
            psi -= 2.0 * math.pi
        elif psi <= -math.pi:
            psi += 2.0 * math.pi
        return np.array((
            vt, math.atan2(w, u), math.asin(v / vt), g3(), g4(), psi, g6(), g7(), g8(),
            (lat - self._lat0) * radius,
            (self._lon() - self._lon0) * radius * math.cos(lat),
            self._alt(),
            power,
        ))  # fmt: skip

    def outputs(self) -> np.ndarray:
        """(nz [g], ny [g], qbar [lbf/ft^2], mach [-]); nz = 1 in level flight."""
        fz, fy, weight, qbar, mach = (g() for g in self._out)
        return np.array([-fz / weight, fy / weight, qbar, mach])

    def surfaces_deg(self) -> np.ndarray:
        """Actual (elevator, aileron, rudder) positions [deg] in our signs."""
        el, ail_rad, rud = (g() for g in self._surf)
        return np.array([el, -ail_rad * RAD2DEG, rud])

    @property
    def time_s(self) -> float:
        """Simulation time [s]."""
        return float(self.fdm.get_sim_time())
