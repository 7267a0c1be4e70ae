"""Settings of a closed-loop run: rates, actuators, sensors, departure limits, scheduling."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from flightval.conventions import ACTUATOR_POLE_RPS, DEG2RAD, OUTPUT_NAMES, STATE_NAMES
from flightval.design.controller import LinearController
from flightval.errors import InputError
from flightval.schedule.flown import ControllerSchedule as ControllerSchedule
from flightval.serialize import json_field

#: Signals a controller may measure: the 13 states then the 4 model outputs.
SIGNAL_NAMES: tuple[str, ...] = STATE_NAMES + OUTPUT_NAMES
SURFACES: tuple[str, ...] = ("elevator", "aileron", "rudder")


def _delay_steps(delay_s: float, dt_s: float) -> int:
    """A delay [s] in whole controller periods of ``dt_s`` [s], rounded to the nearest."""
    return math.floor(delay_s / dt_s + 0.5 + 1e-9)


@dataclass(frozen=True)
class ActuatorSpec:
    """First-order surface actuators 1/(s/bandwidth + 1) with position and rate limits, after
    a transport delay of the surface commands.

    Defaults: Stevens & Lewis App. A.4 (20.2 rad/s; elevator +-25 deg 60 deg/s, aileron
    +-21.5 deg 80 deg/s, rudder +-30 deg 120 deg/s), order elevator, aileron, rudder.

    Attributes
    ----------
    bandwidth_rps : actuator pole [rad/s] (a runtime input of the compiled loop)
    limits_deg, rate_limits_dps : position [deg] and rate [deg/s] limits
    delay_s : transport delay of the surface commands [s] before the actuators, quantised to
        whole controller periods (rounded to the nearest; at 100 Hz a resolution of 10 ms):
        the command computed at t_k drives the actuator from t_(k+n), n = round(delay_s / dt)
    max_delay_s : the longest delay [s] one compiled loop must fly (the capacity of its delay
        line, part of the loop's structure); None: ``delay_s``. A Monte Carlo or a search
        over ``actuator_delay_s`` sets it to the box's upper bound, so that every sample uses
        the same compiled loop.
    """

    bandwidth_rps: float = ACTUATOR_POLE_RPS
    limits_deg: tuple[float, float, float] = (25.0, 21.5, 30.0)
    rate_limits_dps: tuple[float, float, float] = (60.0, 80.0, 120.0)
    delay_s: float = 0.0
    max_delay_s: float | None = None

    def __post_init__(self) -> None:
        for key in ("delay_s", "max_delay_s"):
            v = getattr(self, key)
            if v is not None and not (math.isfinite(v) and v >= 0.0):
                raise InputError(f"actuator {key} {v!r}: allowed a finite value >= 0 s")
        if not (math.isfinite(self.bandwidth_rps) and self.bandwidth_rps > 0.0):
            raise InputError(
                f"actuator bandwidth_rps {self.bandwidth_rps!r}: allowed a finite value > 0"
            )


@dataclass(frozen=True)
class SensorSpec:
    """Sensor noise (white, per sample, standard deviation in the signal's units), bias and
    delay.

    Attributes
    ----------
    noise_std : {measurement name: standard deviation}, e.g. {'q': 0.001} [rad/s]
    delay_samples : integer sensor delay [controller samples]
    bias : {measurement name: constant bias} [the signal's convention unit, e.g. rad/s]
    common_bias : constant bias added to every measured signal [its convention unit] (the
        ``sensor_bias`` parameter, ``flightval.models.parameters``)
    noise_scale : multiplier of every ``noise_std`` [-] (the ``sensor_noise`` parameter)
    """

    noise_std: dict[str, float] = field(default_factory=dict)
    delay_samples: int = 0
    bias: dict[str, float] = field(default_factory=dict)
    common_bias: float = 0.0
    noise_scale: float = 1.0

    def bias_vector(self, names: tuple[str, ...]) -> np.ndarray:
        """The bias of each measured signal, ``common_bias + bias.get(name, 0)``, shape
        (len(names),) [their units].

        Raises
        ------
        InputError
            When ``bias`` names a signal that is not measured.
        """
        unknown = sorted(set(self.bias) - set(names))
        if unknown:
            raise InputError(
                f"sensor bias for {unknown}: not measured by the controller; allowed: "
                f"{', '.join(names)}"
            )
        return np.array([self.common_bias + float(self.bias.get(n, 0.0)) for n in names])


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
    def command_delay_steps(self) -> int:
        """The surface-command delay flown, in controller periods (``ActuatorSpec.delay_s``
        rounded to the nearest period)."""
        return _delay_steps(self.actuators.delay_s, self.dt_s)

    @property
    def command_delay_capacity(self) -> int:
        """Capacity of the compiled loop's command delay line [controller periods]: the delay
        flown or ``ActuatorSpec.max_delay_s``, whichever is longer."""
        top = self.actuators.max_delay_s
        cap = 0 if top is None else _delay_steps(top, self.dt_s)
        return max(cap, self.command_delay_steps)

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


def with_simulation_parameters(cfg: SimConfig, values: Mapping[str, float]) -> SimConfig:
    """``cfg`` with simulation-side parameters applied (``SIMULATION_PARAMETERS`` of
    ``flightval.models.parameters``, docs/uncertainty.md, "Nonlinear runs").

    Parameters
    ----------
    cfg : the run settings the values act on
    values : name -> value: ``actuator_bandwidth`` [-] multiplies ``bandwidth_rps``;
        ``actuator_delay_s`` [s] is added to ``ActuatorSpec.delay_s`` (the sum clipped at 0, a
        delay cannot be negative; flown in whole controller periods); ``sensor_bias``
        [measurement unit] is added to ``SensorSpec.common_bias`` (every measured signal, in
        its convention unit); ``sensor_noise`` [-] multiplies ``SensorSpec.noise_scale``

    Every value acts through a runtime input of the compiled loop (bandwidth, biases, delay
    selection) or the noise sequence, so no model or loop is rebuilt, as long as the delay
    stays within ``ActuatorSpec.max_delay_s``.

    Raises
    ------
    InputError
        For a name that is not a simulation-side parameter, or a multiplier <= 0.
    """
    from flightval.models.parameters import SIMULATION_PARAMETERS

    allowed = tuple(p.name for p in SIMULATION_PARAMETERS)
    bad = sorted(set(values) - set(allowed))
    if bad:
        raise InputError(
            f"simulation parameters {bad}: unknown or not simulation-side; allowed: "
            + ", ".join(allowed)
        )
    a, s = cfg.actuators, cfg.sensors
    for name in ("actuator_bandwidth", "sensor_noise"):
        if name in values and not float(values[name]) > 0.0:
            raise InputError(f"parameter {name} = {values[name]!r}: allowed a multiplier > 0")
    if "actuator_bandwidth" in values:
        a = replace(a, bandwidth_rps=a.bandwidth_rps * float(values["actuator_bandwidth"]))
    if "actuator_delay_s" in values:
        a = replace(a, delay_s=max(0.0, a.delay_s + float(values["actuator_delay_s"])))
    if "sensor_bias" in values:
        s = replace(s, common_bias=s.common_bias + float(values["sensor_bias"]))
    if "sensor_noise" in values:
        s = replace(s, noise_scale=s.noise_scale * float(values["sensor_noise"]))
    return replace(cfg, actuators=a, sensors=s)


def with_delay_capacity(cfg: SimConfig, extra_delay_s: float) -> SimConfig:
    """``cfg`` with ``ActuatorSpec.max_delay_s`` [s] raised to the longest delay a dispersed
    ``actuator_delay_s`` of at most ``extra_delay_s`` [s] makes (``delay_s`` + it), set once,
    so that one compiled loop flies every sample or evaluation of a sweep or search."""
    a = cfg.actuators
    need = max(0.0, a.delay_s + float(extra_delay_s), a.max_delay_s or 0.0)
    return replace(cfg, actuators=replace(a, max_delay_s=need))
