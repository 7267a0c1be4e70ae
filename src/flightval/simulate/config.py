"""Settings of a closed-loop run: rates, actuators, sensors, departure limits, scheduling."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from flightval.conventions import ACTUATOR_POLE_RPS, DEG2RAD, OUTPUT_NAMES, STATE_NAMES
from flightval.design.controller import LinearController
from flightval.errors import InputError
from flightval.schedule.flown import ControllerSchedule as ControllerSchedule
from flightval.serialize import json_field

#: Signals a controller may measure: the 13 states then the 4 model outputs.
SIGNAL_NAMES: tuple[str, ...] = STATE_NAMES + OUTPUT_NAMES
SURFACES: tuple[str, ...] = ("elevator", "aileron", "rudder")


@dataclass(frozen=True)
class ActuatorSpec:
    """First-order surface actuators 1/(s/bandwidth + 1) with position and rate limits.

    Defaults: Stevens & Lewis App. A.4 (20.2 rad/s; elevator +-25 deg 60 deg/s, aileron
    +-21.5 deg 80 deg/s, rudder +-30 deg 120 deg/s), order elevator, aileron, rudder.
    """

    bandwidth_rps: float = ACTUATOR_POLE_RPS
    limits_deg: tuple[float, float, float] = (25.0, 21.5, 30.0)
    rate_limits_dps: tuple[float, float, float] = (60.0, 80.0, 120.0)


@dataclass(frozen=True)
class SensorSpec:
    """Sensor noise (white, per sample, standard deviation in the signal's units) and delay.

    Attributes
    ----------
    noise_std : {measurement name: standard deviation}, e.g. {'q': 0.001} [rad/s]
    delay_samples : integer sensor delay [controller samples]
    """

    noise_std: dict[str, float] = field(default_factory=dict)
    delay_samples: int = 0


@dataclass(frozen=True)
class DepartureLimits:
    """A run stops (state frozen) when any of these is crossed.

    Defaults: the Stevens & Lewis data range (alpha -10..45 deg, |beta| <= 30 deg), the thrust
    tables' Mach 1.0, 100 ft/s as the lowest speed, and ground contact below ``alt_min_ft``.
    The textbook nominal point flies at 0 ft, so the default ground is 1000 ft below sea level
    (the model's atmosphere is defined there); set ``alt_min_ft=0`` for a ground at sea level.
    """

    alpha_min_rad: float = -10.0 * DEG2RAD
    alpha_max_rad: float = 45.0 * DEG2RAD
    beta_max_rad: float = 30.0 * DEG2RAD
    alt_min_ft: float = -1000.0
    mach_max: float = 1.0
    vt_min_fps: float = 100.0

    def vector(self) -> np.ndarray:
        return np.array(
            [
                self.alpha_min_rad,
                self.alpha_max_rad,
                self.beta_max_rad,
                self.alt_min_ft,
                self.mach_max,
                self.vt_min_fps,
            ]
        )


@dataclass(frozen=True)
class SimConfig:
    """Rates and hardware of a closed-loop run.

    Attributes
    ----------
    duration_s : run length [s]
    dt_s : controller sample period [s] (logs are sampled at this rate)
    plant_substeps : RK4 plant steps per controller period (plant step = dt_s / substeps);
        None (default): ``ceil(dt_s / max_plant_step_s)``, so that the physics does not depend
        on the controller's rate (one step at the default 100 Hz, ten at 10 Hz)
    discretisation : 'zoh' (exact) or 'tustin' for the controller
    actuators, sensors, limits : see their classes
    jit : compile the loop to C (None: when a compiler is found)
    compiler : C compiler executable for CasADi's JIT
    jsbsim_substeps : JSBSim integration steps per controller period; None (default): as
        ``plant_substeps``'s default
    max_plant_step_s : largest plant integration step of the automatic substep counts [s]

    Between its samples the controller's commands (and the gust sample) are held (zero-order
    hold) while the plant is integrated at its own step. The substep counts are resolved when
    the config is built: ``dataclasses.replace(cfg, dt_s=...)`` keeps the old counts unless
    ``plant_substeps=None, jsbsim_substeps=None`` is passed too.
    """

    duration_s: float = 10.0
    dt_s: float = 0.01
    plant_substeps: int | None = None
    discretisation: str = "zoh"
    actuators: ActuatorSpec = field(default_factory=ActuatorSpec)
    sensors: SensorSpec = field(default_factory=SensorSpec)
    limits: DepartureLimits = field(default_factory=DepartureLimits)
    jit: bool | None = json_field(skip=True, default=None)
    compiler: str = json_field(skip=True, default="gcc")
    jsbsim_substeps: int | None = None
    max_plant_step_s: float = json_field(skip=True, default=0.01)

    __json_extra__ = ("plant_step_s", "jsbsim_step_s")

    def __post_init__(self) -> None:
        if not (self.dt_s > 0 and math.isfinite(self.dt_s)):
            raise InputError(f"simulation dt_s {self.dt_s!r}: allowed a finite value > 0 s")
        if not (self.max_plant_step_s > 0 and math.isfinite(self.max_plant_step_s)):
            raise InputError(
                f"simulation max_plant_step_s {self.max_plant_step_s!r}: allowed a finite "
                "value > 0 s"
            )
        auto = max(1, math.ceil(self.dt_s / self.max_plant_step_s - 1e-9))
        plant = auto if self.plant_substeps is None else self.plant_substeps
        jsb = auto if self.jsbsim_substeps is None else self.jsbsim_substeps
        object.__setattr__(self, "plant_substeps", plant)
        object.__setattr__(self, "jsbsim_substeps", jsb)
        if not self.duration_s > 0:
            raise InputError(f"simulation duration_s {self.duration_s!r}: allowed > 0 s")
        if plant < 1 or jsb < 1 or self.sensors.delay_samples < 0:
            raise InputError("plant_substeps and jsbsim_substeps >= 1, delay_samples >= 0")
        if self.discretisation not in ("zoh", "tustin"):
            raise InputError(
                f"discretisation {self.discretisation!r}: allowed 'zoh' (exact) or 'tustin'"
            )

    @property
    def n_steps(self) -> int:
        return round(self.duration_s / self.dt_s)

    @property
    def plant_substep_count(self) -> int:
        """``plant_substeps`` as resolved by the constructor (never None)."""
        if self.plant_substeps is None:  # unreachable: __post_init__ resolves it
            raise AssertionError("plant_substeps unresolved")
        return self.plant_substeps

    @property
    def jsbsim_substep_count(self) -> int:
        """``jsbsim_substeps`` as resolved by the constructor (never None)."""
        if self.jsbsim_substeps is None:  # unreachable: __post_init__ resolves it
            raise AssertionError("jsbsim_substeps unresolved")
        return self.jsbsim_substeps

    @property
    def plant_step_s(self) -> float:
        """The CasADi model's RK4 integration step [s]."""
        return self.dt_s / self.plant_substep_count

    @property
    def jsbsim_step_s(self) -> float:
        """JSBSim's integration step [s] (its FDM's dt)."""
        return self.dt_s / self.jsbsim_substep_count


def discretize_controller(
    ctrl: LinearController, dt_s: float, method: str = "zoh"
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Discrete (Ad, Bd, Cd, Dd) of a continuous controller: exact ZOH or Tustin
    (:func:`flightval.schedule.flown.sampled_controller`, the one sampling law)."""
    from flightval.schedule.flown import sampled_controller

    return sampled_controller(ctrl, dt_s, "zoh" if method == "zoh" else "tustin")


def check_controller(ctrl: LinearController) -> None:
    """Raise InputError when the controller names signals the simulator does not have."""
    bad_m = [m for m in ctrl.measurements if m not in SIGNAL_NAMES]
    bad_c = [c for c in ctrl.commands if c not in ("throttle", *SURFACES)]
    if bad_m or bad_c:
        raise InputError(
            f"controller {ctrl.name!r}: unknown measurements {bad_m} / commands {bad_c}; "
            f"allowed measurements {', '.join(SIGNAL_NAMES)}; commands throttle, "
            + ", ".join(SURFACES)
        )
