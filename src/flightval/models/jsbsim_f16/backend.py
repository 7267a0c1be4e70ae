"""The JSBSim F-16 model class ``JSBSimF16``: trim, linearise, start sessions.

Gives JSBSim's F-16 (patched bare airframe, ``airframe``) the operations of the CasADi
model in our conventions; see the package docstring of ``flightval.models.jsbsim_f16``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from flightval.conventions import INPUT_NAMES, OUTPUT_NAMES, STATE_NAMES
from flightval.errors import InputError
from flightval.linearize import Linearization
from flightval.models.jsbsim_f16.airframe import new_fdm
from flightval.models.jsbsim_f16.conversions import (
    AILERON_DEG_PER_NORM,
    ELEVATOR_DEG_PER_NORM,
    G0_FPS2,
    RUDDER_DEG_PER_NORM,
    TERRAIN_FT,
    _throttle_slope,
    quiet_stdout,
)
from flightval.models.jsbsim_f16.fdm_io import (
    _apply_controls_static,
    _apply_ic,
    _ic_snapshot,
    _read_controls,
    _read_outputs,
    _read_state,
    _state_derivative,
    _trim_cost,
)
from flightval.models.jsbsim_f16.session import JSBSimSession
from flightval.models.jsbsim_f16.trimming import _cannot_trim, _modes, _turn_trim, _validate
from flightval.models.session import ModelSession
from flightval.trim import FlightCondition, TrimResult

os.environ.setdefault("JSBSIM_DEBUG", "0")
import jsbsim  # JSBSIM_DEBUG must be set before this import


# --------------------------------------------------------------------------- the model
class JSBSimF16:
    """JSBSim's F-16 with our states, inputs and signs (see the module docstring).

    Parameters
    ----------
    aircraft : JSBSim aircraft name (only 'f16')
    dt_s : integration step [s]
    session : the session owning the patched aircraft folder every FDM of this model is loaded
        from (None: a private session owned by this model, its folder removed with the model)
    parameters : dispersed model parameters by name (``flightval.models.parameters``); JSBSim
        takes ``mass`` and ``xcg_shift`` (``flightval.models.jsbsim_f16.parameters``), applied
        to every FDM before its trim; None or empty: the nominal aircraft
    """

    name = "jsbsim"

    def __init__(
        self,
        aircraft: str | Path = "f16",
        dt_s: float = 1.0 / 120.0,
        *,
        session: ModelSession | None = None,
        parameters: Mapping[str, float] | None = None,
    ) -> None:
        self.aircraft = "f16"
        if Path(str(aircraft)).name != "f16":
            raise InputError(f"--aircraft {str(aircraft)!r}: the JSBSim backend supports: f16")
        self.dt_s = float(dt_s)
        self._session = ModelSession() if session is None else session
        self.fdm = new_fdm(self.dt_s, aircraft, session=self._session)
        self._last_condition: FlightCondition | None = None
        self.parameters = dict(parameters or {})

    # ---- trim
    def _set_condition(self, fdm: jsbsim.FGFDMExec, c: FlightCondition) -> int:
        """Write the IC of a condition; return JSBSim's trim mode (1 full, 5 turn, 3 pull-up)."""
        _validate(c)
        fdm.reset_to_initial_conditions(0)
        props = {
            "ic/terrain-elevation-ft": TERRAIN_FT,
            "ic/h-sl-ft": c.alt_ft,
            "ic/vt-fps": c.vt_fps,
            "ic/gamma-rad": c.gamma_rad,
            "ic/beta-rad": 0.0,
            "ic/phi-rad": 0.0,
            "ic/psi-true-rad": 0.0,
            "ic/p-rad_sec": 0.0,
            "ic/q-rad_sec": 0.0,
            "ic/r-rad_sec": 0.0,
            "ic/lat-geod-rad": 0.0,
            "ic/long-gc-rad": 0.0,
            "ic/targetNlf": 1.0,
            "gear/gear-cmd-norm": 0.0,
            "fcs/fbw-override": 1.0,
            "fcs/elevator-cmd-norm": 0.0,
            "fcs/pitch-trim-cmd-norm": 0.0,
            "fcs/aileron-cmd-norm": 0.0,
            "fcs/rudder-cmd-norm": 0.0,
            "propulsion/engine[0]/set-running": 1.0,
            "atmosphere/gust-north-fps": 0.0,
            "atmosphere/gust-east-fps": 0.0,
            "atmosphere/gust-down-fps": 0.0,
            "atmosphere/turb-type": 0.0,
        }
        mode = 1
        if c.kind == "turn":
            mode = 5  # level trim first, then _turn_trim
        elif c.kind == "pull-up":
            # Pull-up trim takes the load factor: n = cos(gamma) + q V / g.
            props["ic/targetNlf"] = math.cos(c.gamma_rad) + c.pull_up_rate_rps * c.vt_fps / G0_FPS2
            mode = 3
        for key, value in props.items():
            fdm[key] = value
        fdm.run_ic()
        return mode

    def _trim_fdm(self, fdm: jsbsim.FGFDMExec, c: FlightCondition) -> tuple[bool, str]:
        if fdm is self.fdm:
            self._last_condition = c
        with quiet_stdout():
            if self.parameters:
                from flightval.models.jsbsim_f16.parameters import apply_parameters

                apply_parameters(fdm, self.parameters)
            mode = self._set_condition(fdm, c)
            try:
                fdm.do_trim(1 if mode == 5 else mode)
                if mode == 5:
                    ok, detail = _turn_trim(fdm, c)
                    if not ok:
                        return False, _cannot_trim(c, mode, detail)
            except jsbsim.TrimFailureError as exc:
                return False, _cannot_trim(
                    c, mode, f"trim mode {mode} failed: {str(exc).strip() or 'no solution'}"
                )
        return True, ""

    def trim(self, condition: FlightCondition, warm_start: TrimResult | None = None) -> TrimResult:
        """Trim JSBSim's F-16 (bare airframe) at a flight condition.

        Parameters
        ----------
        condition : the flight condition (level/climb: do_trim 1, turn: 5, pull-up: 3)
        warm_start : ignored (JSBSim's trim starts from its own initial guess)

        Returns
        -------
        TrimResult with model='jsbsim'; converged=False and a message naming the condition when
        JSBSim raises TrimFailureError.
        """
        del warm_start
        ok, message = self._trim_fresh(condition)
        x0 = _read_state(self.fdm, origin=(0.0, 0.0))
        u0 = _read_controls(self.fdm)
        xdot = _state_derivative(self.fdm)
        return TrimResult(
            converged=ok,
            cost=_trim_cost(xdot),
            x=x0,
            u=u0,
            condition=condition,
            model=self.name,
            message=message,
            xdot=xdot,
            y=_read_outputs(self.fdm),
        )

    # ---- linearisation
    def linearize(self, trim: TrimResult) -> Linearization:
        """Linear model about a trim point, in our names and units.

        A and B come from ``jsbsim.FGLinearization`` (quasi-static central differences:
        actuators and engine spool settle, so ``power`` is not a state). The 12 JSBSim states
        are mapped to (vt, alpha, beta, phi, theta, psi, p, q, r, north, east, alt); latitude
        and longitude become north/east in ft. B columns are per throttle fraction and per
        degree of surface (chain rule of the mappings above). C has the 12 states plus nz,
        ny, qbar, mach (own central differences); Bw (per ft/s of body-axis wind u_w, v_w,
        w_w) by own central differences through ``atmosphere/gust-*-fps``
        (``central_differences``). In turns A and B also come from ``central_differences``
        (FGLinearization does not return in a 57 deg banked turn; both agree to 1 % at level
        trim, tests/test_jsbsim.py). The FDM is re-trimmed afterwards, because
        FGLinearization overwrites the IC.
        """
        if not trim.converged:
            raise ValueError(f"cannot linearise a trim that did not converge: {trim.message}")
        ok, message = self._trim_fresh(trim.condition)
        if not ok:
            raise RuntimeError(message)
        fd = self.central_differences()
        if trim.condition.kind == "turn":
            # FGLinearization does not return in steep turns (seen at 57 deg of bank)
            a, b = fd["A"], fd["B"]
        else:
            a, b = self._fg_linearization(trim)
        states = tuple(STATE_NAMES[:12])
        return Linearization(
            trim=trim,
            A=a,
            B=b,
            C=np.vstack([np.eye(12), fd["C"]]),
            D=np.vstack([np.zeros((12, 4)), fd["D"]]),
            Bw=fd["Bw"],
            Dw=np.vstack([np.zeros((12, 3)), fd["Dw"]]),
            states=states,
            inputs=tuple(INPUT_NAMES),
            outputs=(*states, *OUTPUT_NAMES),
            wind_inputs=("u_w", "v_w", "w_w"),
            modes=_modes(a, states),
        )

    def _fg_linearization(self, trim: TrimResult) -> tuple[np.ndarray, np.ndarray]:
        """A, B of ``jsbsim.FGLinearization`` at the trimmed FDM, in our states and units."""
        fdm = self.fdm
        with quiet_stdout():
            lin = jsbsim.FGLinearization(fdm)
        jnames = list(lin.x_names)
        order = ["Vt", "Alpha", "Beta", "Phi", "Theta", "Psi", "P", "Q", "R",
                 "Latitude", "Longitude", "Alt"]  # fmt: skip
        idx = [jnames.index(n) for n in order]
        a_j = np.asarray(lin.system_matrix)[np.ix_(idx, idx)]
        b_j = np.asarray(lin.input_matrix)[idx, :]
        self._trim_fresh(trim.condition)  # FGLinearization moved the IC: restore
        fdm = self.fdm
        radius_ft = fdm["position/radius-to-vehicle-ft"]
        lat0 = fdm["position/lat-gc-rad"]
        # x_ours = S x_jsbsim: latitude/longitude [rad] -> north/east [ft]
        scale = np.ones(12)
        scale[9] = radius_ft
        scale[10] = radius_ft * math.cos(lat0)
        a = (scale[:, None] * a_j) / scale[None, :]
        unames = list(lin.u_names)
        cols = [unames.index(n) for n in ("ThtlCmd", "DeCmd", "DaCmd", "DrCmd")]
        per_ours = np.array([
            _throttle_slope(float(trim.u[0])),
            1.0 / ELEVATOR_DEG_PER_NORM,
            -1.0 / AILERON_DEG_PER_NORM,
            1.0 / RUDDER_DEG_PER_NORM,
        ])  # fmt: skip
        return a, scale[:, None] * b_j[:, cols] * per_ours[None, :]

    def central_differences(self) -> dict[str, np.ndarray]:
        """Our own central differences about the current (trimmed) state of the FDM.

        Each evaluation writes the state into the IC (attitude, body velocity, rates,
        altitude), the controls and the body wind, and runs ``run_ic`` with the trim flag on
        (kinematic actuators follow their input) and the engine at steady state: the same
        quasi-static model as FGLinearization. North/east columns are zero (nothing depends on
        horizontal position). The FDM is re-trimmed afterwards.

        Returns
        -------
        dict with 'A' (12x12), 'B' (12x4), 'C' (4x12: nz, ny, qbar, mach), 'D' (4x4),
        'Bw' (12x3) and 'Dw' (4x3), in our units (per deg of surface, per throttle fraction,
        per ft/s of body-axis wind).
        """
        fdm = self.fdm
        x0, u0 = _read_state(fdm, origin=(0.0, 0.0)), _read_controls(fdm)
        ic0 = _ic_snapshot(fdm)
        prop = fdm.get_propulsion()
        zero_w = np.zeros(3)

        def evaluate(x: np.ndarray, u: np.ndarray, wind: np.ndarray) -> np.ndarray:
            _apply_ic(fdm, x, ic0)
            _apply_controls_static(fdm, u, wind, x)
            fdm.set_trim_status(True)  # kinematic actuators pass their input through
            fdm.run_ic()
            prop.get_steady_state()
            fdm.run_ic()
            fdm.set_trim_status(False)
            return np.concatenate([_state_derivative(fdm)[:12], _read_outputs(fdm)])

        steps_x = np.array([0.5, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 0.0, 0.0, 10.0])
        jx = np.zeros((16, 12))
        for ix in np.flatnonzero(steps_x):
            xp, xm = x0.copy(), x0.copy()
            xp[ix] += steps_x[ix]
            xm[ix] -= steps_x[ix]
            jx[:, ix] = (evaluate(xp, u0, zero_w) - evaluate(xm, u0, zero_w)) / (2 * steps_x[ix])
        ju = np.zeros((16, 4))
        for j, h in enumerate((0.005, 0.1, 0.1, 0.1)):
            up, um = u0.copy(), u0.copy()
            up[j] += h
            um[j] -= h
            ju[:, j] = (evaluate(x0, up, zero_w) - evaluate(x0, um, zero_w)) / (2 * h)
        jw = np.zeros((16, 3))
        for j in range(3):
            wp = np.zeros(3)
            wp[j] = 1.0
            jw[:, j] = (evaluate(x0, u0, wp) - evaluate(x0, u0, -wp)) / 2.0
        self._retrim_current()
        return {"A": jx[:12], "B": ju[:12], "C": jx[12:], "D": ju[12:], "Bw": jw[:12],
                "Dw": jw[12:]}  # fmt: skip

    def _retrim_current(self) -> None:
        if self._last_condition is not None:
            self._trim_fresh(self._last_condition)

    def _trim_fresh(self, c: FlightCondition) -> tuple[bool, str]:
        """Trim on a newly loaded FDM (about 5 ms): JSBSim's IC and FCS keep values from
        earlier trims and perturbations, which would make a trim depend on its history."""
        self.fdm = new_fdm(self.dt_s, self.aircraft, session=self._session)
        return self._trim_fdm(self.fdm, c)

    # ---- simulation
    def session(self, trim: TrimResult) -> JSBSimSession:
        """A stepping session on its own FDM, started at the trim point."""
        if not trim.converged:
            raise ValueError(f"cannot start a session from a failed trim: {trim.message}")
        fdm = new_fdm(self.dt_s, self.aircraft, session=self._session)
        ok, message = self._trim_fdm(fdm, trim.condition)
        if not ok:
            raise RuntimeError(message)
        return JSBSimSession(fdm, self.dt_s)
