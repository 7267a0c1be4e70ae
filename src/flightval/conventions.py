"""Names, order and units of states, inputs, wind inputs and outputs (docs/architecture.md,
"Conventions").

Every stage of the chain uses these names. Angles in the state are in rad, surfaces in deg,
throttle is a fraction, power in percent.
"""

from __future__ import annotations

import math

STATE_NAMES: tuple[str, ...] = (
    "vt", "alpha", "beta", "phi", "theta", "psi", "p", "q", "r", "north", "east", "alt", "power",
)  # fmt: skip
STATE_UNITS: dict[str, str] = {
    "vt": "ft/s",
    "alpha": "rad",
    "beta": "rad",
    "phi": "rad",
    "theta": "rad",
    "psi": "rad",
    "p": "rad/s",
    "q": "rad/s",
    "r": "rad/s",
    "north": "ft",
    "east": "ft",
    "alt": "ft",
    "power": "percent",
}

INPUT_NAMES: tuple[str, ...] = ("throttle", "elevator", "aileron", "rudder")
INPUT_UNITS: dict[str, str] = {
    "throttle": "fraction 0-1",
    "elevator": "deg",
    "aileron": "deg",
    "rudder": "deg",
}

#: Body-axis wind: translational (ft/s) and rotational gust rates (rad/s).
WIND_NAMES: tuple[str, ...] = ("u_w", "v_w", "w_w", "p_w", "q_w", "r_w")
WIND_UNITS: dict[str, str] = {
    "u_w": "ft/s",
    "v_w": "ft/s",
    "w_w": "ft/s",
    "p_w": "rad/s",
    "q_w": "rad/s",
    "r_w": "rad/s",
}

#: Outputs of the nonlinear models beyond the state.
OUTPUT_NAMES: tuple[str, ...] = ("nz", "ny", "qbar", "mach")
OUTPUT_UNITS: dict[str, str] = {
    "nz": "g",
    "ny": "g",
    "qbar": "lbf/ft^2",
    "mach": "-",
}

LONGITUDINAL_STATES: tuple[str, ...] = ("vt", "alpha", "theta", "q", "alt", "power")
LATERAL_STATES: tuple[str, ...] = ("beta", "phi", "p", "r", "psi")
LONGITUDINAL_INPUTS: tuple[str, ...] = ("throttle", "elevator")
LATERAL_INPUTS: tuple[str, ...] = ("aileron", "rudder")

UNITS: dict[str, str] = {**STATE_UNITS, **INPUT_UNITS, **WIND_UNITS, **OUTPUT_UNITS}

#: Degrees per radian, as used by the Stevens & Lewis table look-ups.
RAD2DEG: float = 180.0 / math.pi
DEG2RAD: float = math.pi / 180.0

#: Position of each name in its vector (``x[STATE_INDEX["alt"]]`` is the altitude).
STATE_INDEX: dict[str, int] = {n: i for i, n in enumerate(STATE_NAMES)}
INPUT_INDEX: dict[str, int] = {n: i for i, n in enumerate(INPUT_NAMES)}
WIND_INDEX: dict[str, int] = {n: i for i, n in enumerate(WIND_NAMES)}
OUTPUT_INDEX: dict[str, int] = {n: i for i, n in enumerate(OUTPUT_NAMES)}

#: Bandwidth of the first-order surface actuators a/(s + a) [rad/s] (Stevens & Lewis,
#: Aircraft Control and Simulation, App. A: elevator, aileron and rudder servos).
ACTUATOR_POLE_RPS: float = 20.2
