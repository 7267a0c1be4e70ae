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

Package layout
--------------
* ``conversions``: constants, unit mappings, ``quiet_stdout`` and small shared helpers;
* ``airframe``: the patched bare-airframe ``f16/`` folder (``write_patched_aircraft``,
  ``patched_aircraft_dir``) and ``new_fdm``;
* ``fdm_io``: reading states, controls, outputs and derivatives from an FDM, writing ICs;
* ``trimming``: the coordinated-turn trim and trim checks;
* ``session``: ``JSBSimSession``, the stepping session;
* ``backend``: ``JSBSimF16``, the model class (trim, linearise, session).

Every name of the former single module is re-exported here. There is no module-level cache:
the patched folder belongs to a ``flightval.models.session.ModelSession`` (the model's, or a
private one per model when none is given).
"""

from __future__ import annotations

import os

os.environ.setdefault("JSBSIM_DEBUG", "0")  # before any submodule imports jsbsim

from flightval.models.jsbsim_f16.airframe import _ROLL_ANCHOR as _ROLL_ANCHOR
from flightval.models.jsbsim_f16.airframe import _ROLL_PATCH as _ROLL_PATCH
from flightval.models.jsbsim_f16.airframe import _YAW_ANCHOR as _YAW_ANCHOR
from flightval.models.jsbsim_f16.airframe import _YAW_PATCH as _YAW_PATCH
from flightval.models.jsbsim_f16.airframe import _YAW_PID_ANCHOR as _YAW_PID_ANCHOR
from flightval.models.jsbsim_f16.airframe import _YAW_PID_PATCH as _YAW_PID_PATCH
from flightval.models.jsbsim_f16.airframe import _patch_bare_airframe as _patch_bare_airframe
from flightval.models.jsbsim_f16.airframe import (
    new_fdm,
    patched_aircraft_dir,
    write_patched_aircraft,
)
from flightval.models.jsbsim_f16.backend import JSBSimF16
from flightval.models.jsbsim_f16.conversions import _STATE_COUNT as _STATE_COUNT
from flightval.models.jsbsim_f16.conversions import AILERON_DEG_PER_NORM as AILERON_DEG_PER_NORM
from flightval.models.jsbsim_f16.conversions import ELEVATOR_DEG_PER_NORM as ELEVATOR_DEG_PER_NORM
from flightval.models.jsbsim_f16.conversions import ELEVATOR_NORM_LIMITS as ELEVATOR_NORM_LIMITS
from flightval.models.jsbsim_f16.conversions import G0_FPS2 as G0_FPS2
from flightval.models.jsbsim_f16.conversions import N2_IDLE as N2_IDLE
from flightval.models.jsbsim_f16.conversions import N2_MAX as N2_MAX
from flightval.models.jsbsim_f16.conversions import RUDDER_DEG_PER_NORM as RUDDER_DEG_PER_NORM
from flightval.models.jsbsim_f16.conversions import TERRAIN_FT as TERRAIN_FT
from flightval.models.jsbsim_f16.conversions import THROTTLE_MIL as THROTTLE_MIL
from flightval.models.jsbsim_f16.conversions import _body_to_ned as _body_to_ned
from flightval.models.jsbsim_f16.conversions import _libc_fflush as _libc_fflush
from flightval.models.jsbsim_f16.conversions import _throttle_slope as _throttle_slope
from flightval.models.jsbsim_f16.conversions import _wrap_angle as _wrap_angle
from flightval.models.jsbsim_f16.conversions import (
    power_from_jsbsim,
    throttle_from_jsbsim,
    throttle_to_jsbsim,
)
from flightval.models.jsbsim_f16.conversions import quiet_stdout as quiet_stdout
from flightval.models.jsbsim_f16.fdm_io import _STATE_PROPS as _STATE_PROPS
from flightval.models.jsbsim_f16.fdm_io import _apply_controls_static as _apply_controls_static
from flightval.models.jsbsim_f16.fdm_io import _apply_ic as _apply_ic
from flightval.models.jsbsim_f16.fdm_io import _ic_snapshot as _ic_snapshot
from flightval.models.jsbsim_f16.fdm_io import _read_controls as _read_controls
from flightval.models.jsbsim_f16.fdm_io import _read_outputs as _read_outputs
from flightval.models.jsbsim_f16.fdm_io import _read_state as _read_state
from flightval.models.jsbsim_f16.fdm_io import _state_derivative as _state_derivative
from flightval.models.jsbsim_f16.fdm_io import _trim_cost as _trim_cost
from flightval.models.jsbsim_f16.fdm_io import _wind_axes as _wind_axes
from flightval.models.jsbsim_f16.session import JSBSimSession
from flightval.models.jsbsim_f16.trimming import _TURN_HI as _TURN_HI
from flightval.models.jsbsim_f16.trimming import _TURN_LO as _TURN_LO
from flightval.models.jsbsim_f16.trimming import _TURN_WEIGHTS as _TURN_WEIGHTS
from flightval.models.jsbsim_f16.trimming import _cannot_trim as _cannot_trim
from flightval.models.jsbsim_f16.trimming import _modes as _modes
from flightval.models.jsbsim_f16.trimming import _turn_trim as _turn_trim
from flightval.models.jsbsim_f16.trimming import _validate as _validate

__all__ = [
    "JSBSimF16",
    "JSBSimSession",
    "new_fdm",
    "patched_aircraft_dir",
    "power_from_jsbsim",
    "throttle_from_jsbsim",
    "throttle_to_jsbsim",
    "write_patched_aircraft",
]
