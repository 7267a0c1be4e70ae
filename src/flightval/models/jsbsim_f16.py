"""JSBSim's shipped F-16 as the second nonlinear model (bare airframe, our conventions).

The backend gives JSBSim's ``f16`` (jsbsim wheel, ``aircraft/f16/f16.xml``, engine
``F100-PW-229``) the operations of the CasADi model: trim, linearise, step, with states, inputs
and outputs in the names, units and signs of ``flightval.conventions`` (docs/architecture.md).

Bare-airframe driving (what the shipped fly-by-wire does and how we bypass it)
-------------------------------------------------------------------------------
Read from ``f16.xml`` (jsbsim 1.3.3) and checked in ``tests/test_jsbsim.py``:

* Pitch: ``fcs/fbw-override = 1`` makes ``fcs/pitch-scheduler-switch`` pass
  ``fcs/elevator-cmd-limiter`` = clip(``fcs/elevator-cmd-norm`` + ``fcs/pitch-trim-cmd-norm``,
  -1, 0.44) straight to the kinematic actuator (full travel -1..1 in 0.3 s), then
  ``fcs/elevator-pos-rad`` = 0.436 * norm. The clip limits the elevator to [-24.98, +10.99] deg.
  The trim writes its pitch offset to ``fcs/pitch-trim-cmd-norm``; our session folds it into
  ``fcs/elevator-cmd-norm`` and sets the trim input to 0.
* Roll: ``fcs/fbw-override`` only switches the path to ``fcs/left/right-aileron-pos-rad``
  (differential tail, which no aerodynamic coefficient reads). The rolling moment uses
  ``fcs/aileron-pos-rad``, which stays the output of the roll-rate PID
  (0.375 * clip(cmd + PID(cmd - 0.318 p))). So the override does NOT bypass roll.
* Yaw: ``fcs/fbw-override`` is not consulted; the rudder always gets the yaw PID
  (``fcs/yaw-load-pid`` on yaw rate and lateral load). ``fcs/rudder-pos-rad`` is rewritten by
  the FCS every frame before the aerodynamics run, so writing it from outside has no effect.

No property path exists in the shipped file that lets a roll or yaw surface command reach the
surface unchanged. We therefore load a copy of the shipped ``f16.xml`` with two small textual
patches (``_patch_bare_airframe``), both gated by the same ``fcs/fbw-override`` flag:

* after the aileron kinematic actuator, a switch writes 0.375 * ``fcs/left-aileron-pos-norm``
  (the rate-limited ``fcs/aileron-cmd-norm``) to ``fcs/aileron-pos-rad``;
* the rudder kinematic actuator reads ``fcs/rudder-cmd-norm`` instead of the yaw PID sum,
  and the yaw PID no longer also writes its output into ``fcs/rudder-pos-norm`` (the
  actuator's output property: a JSBSim kinematic starts each frame from the value in its
  output property, so the PID's write dragged the "bypassed" rudder to the PID output; its
  output still reaches the rudder through ``fcs/yaw-scheduler`` when the override is off).

Everything else (aerodynamics, engine, mass, automatic leading/trailing-edge flaps) is the
shipped model; engine and systems are read from the wheel's own folders.

Trim
----
Gear up, engine running, fly-by-wire bypassed (above), then:

* level or climbing flight: JSBSim's ``do_trim(1)`` (full trim);
* pull-up: ``do_trim(3)`` with ``ic/targetNlf`` = cos(gamma) + q V / g;
* coordinated turn: JSBSim's ``do_trim(5)`` fails on this bare airframe beyond about 15 deg of
  bank, so after a level trim we solve the turn ourselves (``_turn_trim``): bounded least
  squares on JSBSim's own state derivatives with the Stevens & Lewis turn and rate-of-climb
  constraints, the same formulation as the CasADi trim.

A ``jsbsim.TrimFailureError`` (or a turn residual left above tolerance) becomes
``TrimResult(converged=False)`` whose message names the condition. The cost is the
Stevens & Lewis weighted sum of squared vt', alpha', beta', p', q', r' at the solution.

Mapping to our conventions
--------------------------
* elevator [deg] = ``fcs/elevator-pos-deg`` (same sign: positive trailing edge down,
  nose-down moment), command norm = deg / 24.98.
* aileron [deg] = -``fcs/aileron-pos-rad`` in deg (JSBSim's positive aileron rolls right; ours
  rolls left, Stevens & Lewis), command norm = -deg / 21.49 (0.375 rad full travel).
* rudder [deg] = ``fcs/rudder-pos-deg`` (same sign: positive gives nose-left yaw), command
  norm = deg / 30.02 (0.524 rad full travel).
* throttle: JSBSim's ``fcs/throttle-cmd-norm`` has gain 2 into ``fcs/throttle-pos-norm``
  (0..1 idle..military, 1..2 afterburner, augmethod 2). Our throttle keeps the Stevens & Lewis
  meaning: 0 idle, 0.77 military, 1.0 maximum afterburner; piecewise linear between
  (``throttle_to_jsbsim``).
* power [percent] = 50 * N2norm^2 (+ 50 * afterburner command), N2norm = (N2 - 53)/(100 - 53):
  FGTurbine's thrust is T_idle + (T_mil - T_idle) * N2norm^2 and the afterburner adds
  (T_max - T_mil) * command, so 0, 50, 100 percent are idle, military and maximum thrust as in
  Stevens & Lewis' power state.
* vt, alpha, beta are the inertial ones, as in the CasADi model (flightval's wind convention,
  docs/architecture.md, conventions "Wind"): from ``velocities/u,v,w-fps``, JSBSim's body-axis
  velocity
  relative to the Earth (ECEF) frame (``FGPropagate`` ``vUVW``), vt = |(u, v, w)|,
  alpha = atan2(w, u), beta = asin(v / vt); their rates from ``accelerations/u,v,wdot-ft_sec2``
  (the body-frame derivative of the same vector). The aerodynamics see JSBSim's air-relative
  ``velocities/u,v,w-aero-fps`` = (u, v, w) minus the wind (``aero/alpha-rad``,
  ``aero/beta-rad``, ``velocities/vt-fps`` are those air-relative angles and speed): with
  a body-axis gust w_w the aerodynamic alpha drops by about w_w / V while the state alpha
  stays continuous. With no wind both agree to rounding (tests/test_jsbsim.py).
* psi is wrapped to (-pi, pi] (JSBSim's ``attitude/psi-rad`` is in [0, 2 pi)).
* north/east [ft] from geocentric latitude/longitude relative to the start point times the
  radius to the vehicle; alt = ``position/h-sl-ft``; p, q, r = ``velocities/p,q,r-rad_sec``.
* nz = -``forces/fbz-aero-lbs`` / ``inertia/weight-lbs`` (1 g in level flight),
  ny = ``forces/fby-aero-lbs`` / weight, qbar = ``aero/qbar-psf``, mach = ``velocities/mach``.
* Terrain is set to -5000 ft below sea level so that sea-level points are in free air (the
  shipped ground sits at 0 ft: at alt 0 the gear touches it and the trim fails); the
  atmosphere follows ``alt`` above sea level as in Stevens & Lewis.
* xcg: JSBSim's F-16 takes its centre of gravity from its own mass model (fuel, pilot); it
  cannot be set from a FlightCondition. The condition's xcg is recorded, not applied.

Pitfalls handled: gear up (``gear/gear-cmd-norm = 0``; default is down), engine running
(``propulsion/engine[0]/set-running = 1``; without it a trim succeeds and thrust collapses),
``JSBSIM_DEBUG=0`` before import (the banner goes to stdout), ``jsbsim.TrimFailureError``
turned into a not-converged TrimResult naming the condition, FGLinearization overwriting the IC
(we re-trim afterwards).
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import shutil
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from flightval.conventions import DEG2RAD, INPUT_NAMES, OUTPUT_NAMES, RAD2DEG, STATE_NAMES
from flightval.errors import InputError
from flightval.linearize import Linearization
from flightval.trim import FlightCondition, TrimResult

os.environ.setdefault("JSBSIM_DEBUG", "0")
import jsbsim  # JSBSIM_DEBUG must be set before this import

#: Surface full travel of the shipped f16.xml aerosurface_scale components [deg per norm].
ELEVATOR_DEG_PER_NORM: float = 0.436 * RAD2DEG
AILERON_DEG_PER_NORM: float = 0.375 * RAD2DEG
RUDDER_DEG_PER_NORM: float = 0.524 * RAD2DEG
#: Elevator command limiter of f16.xml (cmd + pitch trim clipped to this) [norm].
ELEVATOR_NORM_LIMITS: tuple[float, float] = (-1.0, 0.44)
#: Our throttle at military power (Stevens & Lewis engine model) [fraction].
THROTTLE_MIL: float = 0.77
#: F100-PW-229 idle and maximum N2 [percent].
N2_IDLE, N2_MAX = 53.0, 100.0
#: Terrain elevation we put under the aircraft [ft]: trims are in free air (no ground contact,
#: no ground effect), also at the Stevens & Lewis sea-level points.
TERRAIN_FT: float = -5000.0
#: Standard gravity used by JSBSim's trim for turn and pull-up targets [ft/s^2].
G0_FPS2: float = 32.174

_STATE_COUNT = len(STATE_NAMES)
_patched_root: tempfile.TemporaryDirectory | None = None


# --------------------------------------------------------------------------- unit mappings
def throttle_to_jsbsim(throttle: float) -> float:
    """Our throttle [0-1, 0.77 = military] to JSBSim ``fcs/throttle-cmd-norm`` [0-1, 0.5 = mil]."""
    if throttle <= THROTTLE_MIL:
        return 0.5 * throttle / THROTTLE_MIL
    return 0.5 + 0.5 * (throttle - THROTTLE_MIL) / (1.0 - THROTTLE_MIL)


def throttle_from_jsbsim(cmd_norm: float) -> float:
    """Inverse of ``throttle_to_jsbsim``."""
    if cmd_norm <= 0.5:
        return THROTTLE_MIL * cmd_norm / 0.5
    return THROTTLE_MIL + (1.0 - THROTTLE_MIL) * (cmd_norm - 0.5) / 0.5


def _throttle_slope(throttle: float) -> float:
    """d(throttle-cmd-norm)/d(our throttle) on the side of the trim point [1/fraction]."""
    return 0.5 / THROTTLE_MIL if throttle < THROTTLE_MIL else 0.5 / (1.0 - THROTTLE_MIL)


def power_from_jsbsim(n2_pct: float, throttle_pos_norm: float) -> float:
    """Stevens & Lewis style power [percent] from JSBSim's N2 and afterburner command."""
    n2n = min(max((n2_pct - N2_IDLE) / (N2_MAX - N2_IDLE), 0.0), 1.0)
    return 50.0 * n2n * n2n + 50.0 * min(max(throttle_pos_norm - 1.0, 0.0), 1.0)


def _body_to_ned(phi: float, theta: float, psi: float) -> np.ndarray:
    """Direction cosine matrix from body to local NED axes (Stevens & Lewis eq. 1.3-20)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array([
        [ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
        [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
        [-st, sf * ct, cf * ct],
    ])  # fmt: skip


@contextlib.contextmanager
def quiet_stdout() -> Iterator[None]:
    """Send C/C++ writes to stdout (JSBSim's trim messages, banner) to stderr meanwhile.

    JSBSim prints some trim diagnostics with ``std::cout`` whatever its debug level; the CLI's
    ``--json`` contract needs stdout to hold only the JSON object.
    """
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        _libc_fflush()
        os.dup2(saved, 1)
        os.close(saved)


def _libc_fflush() -> None:
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).fflush(None)


def _wrap_angle(angle_rad: float) -> float:
    """Angle wrapped to (-pi, pi] [rad]."""
    return math.pi - (math.pi - angle_rad) % (2.0 * math.pi)


# --------------------------------------------------------------------------- patched aircraft
_ROLL_ANCHOR = "    <output>fcs/left-aileron-pos-norm</output>\n   </kinematic>\n"
_ROLL_PATCH = """
   <!-- flightval bare-airframe patch: with fcs/fbw-override = 1 the aerodynamic aileron
        follows the rate-limited command instead of the roll-rate PID -->
   <pure_gain name="fcs/flightval-aileron-bare-rad">
    <input>fcs/left-aileron-pos-norm</input>
    <gain>0.375</gain>
   </pure_gain>
   <switch name="fcs/flightval-aileron-select-rad">
    <default value="fcs/aileron-pos-rad"/>
    <test value="fcs/flightval-aileron-bare-rad">
     fcs/fbw-override == 1
    </test>
    <output>fcs/aileron-pos-rad</output>
   </switch>
"""
_YAW_PID_ANCHOR = (
    "    <max>1</max>\n     </clipto>\n     <output>fcs/rudder-pos-norm</output>\n   </pid>\n"
)
_YAW_PID_PATCH = "    <max>1</max>\n     </clipto>\n   </pid>\n"
_YAW_ANCHOR = '   <kinematic name="fcs/rudder-position">\n    <input>fcs/yaw-scheduler</input>\n'
_YAW_PATCH = """   <!-- flightval bare-airframe patch: with fcs/fbw-override = 1 the rudder actuator
        gets the rudder command instead of the yaw PID sum -->
   <switch name="fcs/flightval-yaw-select">
    <default value="fcs/yaw-scheduler"/>
    <test value="fcs/rudder-cmd-norm">
     fcs/fbw-override == 1
    </test>
   </switch>
   <kinematic name="fcs/rudder-position">
    <input>fcs/flightval-yaw-select</input>
"""


def _patch_bare_airframe(xml: str) -> str:
    """Return f16.xml with the roll and yaw override switches added (see module docstring)."""
    for anchor in (_ROLL_ANCHOR, _YAW_PID_ANCHOR, _YAW_ANCHOR):
        if xml.count(anchor) != 1:
            raise RuntimeError(
                "JSBSim f16.xml differs from the jsbsim 1.3.3 file this patch was written for: "
                f"anchor {anchor.strip()[:60]!r} found {xml.count(anchor)} times"
            )
    xml = xml.replace(_ROLL_ANCHOR, _ROLL_ANCHOR + _ROLL_PATCH)
    xml = xml.replace(_YAW_PID_ANCHOR, _YAW_PID_PATCH)
    return xml.replace(_YAW_ANCHOR, _YAW_PATCH)


def patched_aircraft_dir() -> Path:
    """Folder holding ``f16/`` with the bare-airframe patch (built once per process)."""
    global _patched_root
    if _patched_root is None:
        root = tempfile.TemporaryDirectory(prefix="flightval-jsbsim-")
        src = Path(jsbsim.get_default_root_dir()) / "aircraft" / "f16"
        dst = Path(root.name) / "f16"
        shutil.copytree(src, dst)
        xml = (src / "f16.xml").read_text()
        (dst / "f16.xml").write_text(_patch_bare_airframe(xml))
        _patched_root = root
    return Path(_patched_root.name)


def new_fdm(dt_s: float, aircraft: str | Path = "f16") -> jsbsim.FGFDMExec:
    """A fresh FGFDMExec with the patched bare-airframe F-16 loaded, quiet."""
    if Path(str(aircraft)).name != "f16":
        raise InputError(f"--aircraft {aircraft!r}: the JSBSim backend supports: f16")
    with quiet_stdout():
        fdm = jsbsim.FGFDMExec(str(jsbsim.get_default_root_dir()))
        fdm.set_debug_level(0)
        fdm.set_aircraft_path(str(patched_aircraft_dir()))
        loaded = fdm.load_model("f16")
    if not loaded:
        raise RuntimeError("JSBSim could not load the patched f16 model")
    fdm.set_dt(dt_s)
    fdm.disable_output()
    return fdm


# --------------------------------------------------------------------------- the model
class JSBSimF16:
    """JSBSim's F-16 with our states, inputs and signs (see the module docstring).

    Parameters
    ----------
    aircraft : JSBSim aircraft name (only 'f16')
    dt_s : integration step [s]
    """

    name = "jsbsim"

    def __init__(self, aircraft: str | Path = "f16", dt_s: float = 1.0 / 120.0) -> None:
        self.aircraft = "f16"
        if Path(str(aircraft)).name != "f16":
            raise InputError(f"--aircraft {str(aircraft)!r}: the JSBSim backend supports: f16")
        self.dt_s = float(dt_s)
        self.fdm = new_fdm(self.dt_s, aircraft)
        self._last_condition: FlightCondition | None = None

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
        self.fdm = new_fdm(self.dt_s, self.aircraft)
        return self._trim_fdm(self.fdm, c)

    # ---- simulation
    def session(self, trim: TrimResult) -> JSBSimSession:
        """A stepping session on its own FDM, started at the trim point."""
        if not trim.converged:
            raise ValueError(f"cannot start a session from a failed trim: {trim.message}")
        fdm = new_fdm(self.dt_s, self.aircraft)
        ok, message = self._trim_fdm(fdm, trim.condition)
        if not ok:
            raise RuntimeError(message)
        return JSBSimSession(fdm, self.dt_s)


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


def _wind_axes(u_fps: float, v_fps: float, w_fps: float) -> tuple[float, float, float]:
    """(vt [ft/s], alpha [rad], beta [rad]) of a body-axis velocity (Stevens & Lewis eq. 2.3-6)."""
    vt = math.sqrt(u_fps * u_fps + v_fps * v_fps + w_fps * w_fps)
    return vt, math.atan2(w_fps, u_fps), math.asin(v_fps / vt)


def _read_state(fdm: jsbsim.FGFDMExec, origin: tuple[float, float]) -> np.ndarray:
    """13-state vector; north/east relative to origin = (lat0, lon0) in geocentric rad."""
    x = np.empty(_STATE_COUNT)
    for i, p in enumerate(_STATE_PROPS):
        x[i] = fdm[p]
    x[:3] = _wind_axes(x[0], x[1], x[2])
    x[5] = _wrap_angle(x[5])
    radius = fdm["position/radius-to-vehicle-ft"]
    lat = fdm["position/lat-gc-rad"]
    x[9] = (lat - origin[0]) * radius
    x[10] = (fdm["position/long-gc-rad"] - origin[1]) * radius * math.cos(lat)
    x[11] = fdm["position/h-sl-ft"]
    x[12] = power_from_jsbsim(fdm["propulsion/engine/n2"], fdm["fcs/throttle-pos-norm"])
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
        2 * xdot[0] ** 2 + 100 * (xdot[1] ** 2 + xdot[2] ** 2) + 10 * np.sum(xdot[6:9] ** 2)
    )


def _ic_snapshot(fdm: jsbsim.FGFDMExec) -> dict[str, float]:
    return {"lat": fdm["position/lat-geod-rad"], "lon": fdm["position/long-gc-rad"]}


def _apply_ic(fdm: jsbsim.FGFDMExec, x: np.ndarray, ic0: dict[str, float]) -> None:
    """Write a 13-state (power ignored) into the IC: attitude first, then body velocity."""
    vt, alpha, beta = x[0], x[1], x[2]
    fdm["ic/lat-geod-rad"] = ic0["lat"]
    fdm["ic/long-gc-rad"] = ic0["lon"]
    fdm["ic/h-sl-ft"] = x[11]
    fdm["ic/phi-rad"] = x[3]
    fdm["ic/theta-rad"] = x[4]
    fdm["ic/psi-true-rad"] = x[5]
    fdm["ic/u-fps"] = vt * math.cos(alpha) * math.cos(beta)
    fdm["ic/v-fps"] = vt * math.sin(beta)
    fdm["ic/w-fps"] = vt * math.sin(alpha) * math.cos(beta)
    fdm["ic/p-rad_sec"] = x[6]
    fdm["ic/q-rad_sec"] = x[7]
    fdm["ic/r-rad_sec"] = x[8]


def _apply_controls_static(
    fdm: jsbsim.FGFDMExec, u: np.ndarray, wind_body: np.ndarray, x: np.ndarray
) -> None:
    fdm["fcs/throttle-cmd-norm"] = throttle_to_jsbsim(float(u[0]))
    fdm["fcs/pitch-trim-cmd-norm"] = 0.0
    fdm["fcs/elevator-cmd-norm"] = u[1] / ELEVATOR_DEG_PER_NORM
    fdm["fcs/aileron-cmd-norm"] = -u[2] / AILERON_DEG_PER_NORM
    fdm["fcs/rudder-cmd-norm"] = u[3] / RUDDER_DEG_PER_NORM
    ned = _body_to_ned(x[3], x[4], x[5]) @ np.asarray(wind_body, dtype=float)
    fdm["atmosphere/gust-north-fps"] = ned[0]
    fdm["atmosphere/gust-east-fps"] = ned[1]
    fdm["atmosphere/gust-down-fps"] = ned[2]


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
        x[11] = c.alt_ft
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


__all__ = [
    "JSBSimF16",
    "JSBSimSession",
    "new_fdm",
    "patched_aircraft_dir",
    "power_from_jsbsim",
    "throttle_from_jsbsim",
    "throttle_to_jsbsim",
]
