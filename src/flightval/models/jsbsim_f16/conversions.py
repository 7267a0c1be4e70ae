"""Constants and unit mappings of the JSBSim F-16 backend, plus small shared helpers.

Surface travels, throttle and power mappings between JSBSim's properties and our
conventions, the body-to-NED rotation, angle wrapping and ``quiet_stdout`` (see the
package docstring of ``flightval.models.jsbsim_f16`` for the mapping rationale).
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import sys
from collections.abc import Iterator

import numpy as np

from flightval.conventions import RAD2DEG, STATE_NAMES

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
