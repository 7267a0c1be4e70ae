"""The augmented aircraft whose flying qualities are judged: the flown controllers closed around
the rigid-body airframe of one model's linearisation.

The plant is the linearisation's airframe states ``vt alpha theta q beta phi p r`` (altitude,
heading, position and engine states left out: they do not enter the classical modes, MIL-F-8785C
3.2-3.3), the surfaces the controllers command behind first-order actuators (the same assembly
as the design plants, ``flightval.design.plant.physical_plant``), throttle held. The outputs are
the controllers' measurements and the response variables the requirements use. Closing uses
:func:`flightval.lti.close_loop`, so the loop is the one the simulations fly.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from flightval.conventions import ACTUATOR_POLE_RPS, STATE_INDEX
from flightval.design.controller import LinearController
from flightval.design.plant import physical_plant
from flightval.linearize import Linearization
from flightval.lti import close_loop
from flightval.requirements.policy import RequirementSettings
from flightval.requirements.verdict import RequirementVerdict
from flightval.serialize import to_jsonable

if TYPE_CHECKING:
    from flightval.requirements.flying_qualities import (
        FlyingModes,
        FlyingQualities,
        PitchLoesFit,
    )

__all__ = [
    "AIRFRAME_STATES",
    "AugmentedAircraft",
    "PointFlyingQualities",
    "augmented_aircraft",
    "point_flying_qualities",
]

#: Airframe states of the flying-qualities plant (those the model has).
AIRFRAME_STATES = ("vt", "alpha", "theta", "q", "beta", "phi", "p", "r")
_RESPONSES = ("alpha", "q", "theta", "nz", "beta", "phi", "p", "r")


@dataclass(frozen=True)
class AugmentedAircraft:
    """Closed loop x' = A x + B r, y = C x + D r of the airframe with the flown controllers.

    Attributes
    ----------
    A, B, C, D : closed-loop matrices (deviation variables, convention units)
    states : airframe states, actuator states, controller states
    references : the controllers' references (pilot commands, e.g. 'q' [rad/s], 'phi' [rad])
    outputs : plant outputs (controller measurements and response variables)
    n_alpha_g_per_rad : normal-load-factor sensitivity to angle of attack n/α = ∂nz/∂α of the
        linearisation [g/rad] (for CAP = ωsp² / (n/α))
    vt_fps : true airspeed at the trim [ft/s]
    axes : axes the controllers close: 'longitudinal' when a surface of the pitch axis
        (elevator) is commanded, 'lateral' when aileron or rudder is
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...]
    references: tuple[str, ...]
    outputs: tuple[str, ...]
    n_alpha_g_per_rad: float
    vt_fps: float
    axes: tuple[str, ...]

    def response(self, output: str, reference: str, omega_rps: np.ndarray) -> np.ndarray:
        """Frequency response y_output / r_reference at ω [output unit per reference unit]."""
        i, j = self.outputs.index(output), self.references.index(reference)
        c, b = self.C[i], self.B[:, j]
        n = self.A.shape[0]
        out = np.empty(len(omega_rps), complex)
        for k, w in enumerate(np.asarray(omega_rps, float)):
            out[k] = c @ np.linalg.solve(1j * w * np.eye(n) - self.A, b) + self.D[i, j]
        return out


def augmented_aircraft(
    lin: Linearization, controller: LinearController, actuator_rps: float = ACTUATOR_POLE_RPS
) -> AugmentedAircraft:
    """The controllers closed around the airframe of ``lin`` (module docstring).

    Parameters
    ----------
    lin : a model's linearisation at the point (CasADi or JSBSim, by state names)
    controller : the controllers flown there, side by side (``combine_controllers``)
    actuator_rps : first-order actuator bandwidth of the commanded surfaces [rad/s]
    """
    airframe = [s for s in AIRFRAME_STATES if s in lin.states]
    outputs = list(dict.fromkeys([*controller.measurements, *_RESPONSES]))
    outputs = [o for o in outputs if o in lin.outputs]
    template = {
        "airframe_states": airframe,
        "commands": list(controller.commands),
        "actuated": list(controller.commands),
        "raw_outputs": outputs,
    }
    plant = physical_plant(lin, template, actuator_pole_rps=actuator_rps)
    a, b, c, d = close_loop(plant, controller).matrices()
    ia, inz = list(lin.states).index("alpha"), list(lin.outputs).index("nz")
    axes = []
    if "elevator" in controller.commands:
        axes.append("longitudinal")
    if {"aileron", "rudder"} & set(controller.commands):
        axes.append("lateral")
    return AugmentedAircraft(
        A=a,
        B=b,
        C=c,
        D=d,
        states=(*plant.states, *controller.state_names),
        references=tuple(controller.references),
        outputs=tuple(outputs),
        n_alpha_g_per_rad=float(lin.C[inz, ia]),
        vt_fps=float(lin.trim.x[STATE_INDEX["vt"]]),
        axes=tuple(axes),
    )


@dataclass(frozen=True)
class PointFlyingQualities:
    """Flying qualities of the augmented aircraft at one point on one model's airframe.

    Attributes
    ----------
    point, model : where
    axes : axes the flown controllers close ('longitudinal', 'lateral')
    augmented : assessment of the modes of the closed axes (its ``fq_level`` is the Level
        judged against the required Level)
    open_axes : assessment of the bare-airframe modes of the axes no controller closes
        (reported as WARN when not met; they take no part in ``fq_level``), or None
    verdicts : every verdict, with point and model filled in
    """

    point: str
    model: str
    axes: tuple[str, ...]
    augmented: Any
    open_axes: Any
    verdicts: tuple[RequirementVerdict, ...]

    @property
    def level(self) -> int | None:
        return self.augmented.level

    def with_verdicts(self, verdicts: tuple[RequirementVerdict, ...]) -> PointFlyingQualities:
        return replace(self, verdicts=verdicts)

    def to_dict(self) -> dict:
        """Not the fields: modes and LOES of the augmented loop, the open axes' modes, the level."""
        return to_jsonable(
            {
                "point": self.point,
                "model": self.model,
                "axes": list(self.axes),
                "level": self.level,
                "modes": self.augmented.modes,
                "loes": self.augmented.loes,
                "open_axes_modes": self.open_axes.modes if self.open_axes else None,
                "verdicts": list(self.verdicts),
            }
        )


_AXIS_MODES = {
    "longitudinal": ("short_period", "phugoid"),
    "lateral": ("dutch_roll", "roll", "spiral"),
}


def _without_modes(modes: FlyingModes, names: set[str]) -> FlyingModes:
    """``modes`` with the flying modes in ``names`` (FlyingModes field names) set to None."""
    return replace(
        modes,
        short_period=None if "short_period" in names else modes.short_period,
        phugoid=None if "phugoid" in names else modes.phugoid,
        dutch_roll=None if "dutch_roll" in names else modes.dutch_roll,
        roll=None if "roll" in names else modes.roll,
        spiral=None if "spiral" in names else modes.spiral,
    )


def point_flying_qualities(
    lin: Linearization,
    controller: LinearController,
    settings: RequirementSettings,
    *,
    point: str = "",
    model: str = "",
    actuator_rps: float = ACTUATOR_POLE_RPS,
) -> PointFlyingQualities:
    """MIL-F-8785C flying qualities of the controllers flown at a point, on ``lin``'s airframe.

    Modes are identified in the closed loop by eigenvector participation of the airframe
    states (``identify_flying_modes``). When a controller takes a pitch-rate command ``q``, the
    short period and the equivalent delay are those of a low-order equivalent system fitted to
    q/q_cmd over 0.1-10 rad/s (MIL-HDBK-1797), so that the Level is that of the response the
    pilot feels; CAP = ωsp² / (n/α) with n/α = ∂nz/∂α of the linearisation. The LOES zero
    1/Tθ2 is fitted free: in a proportional-integral rate-command loop the integrator's
    closed-loop pole settles on the airframe's 1/Tθ2 zero and cancels it, and the fit then
    drives 1/Tθ2 to its upper bound (a pure second-order response); holding it at the
    airframe value instead gives mismatches far above MIL-HDBK-1797's M ≤ 10. Modes of an axis no
    controller closes are reported separately and only warn.
    """
    from flightval.requirements.flying_qualities import (
        assess_flying_qualities,
        check_required_level,
        fit_pitch_loes,
        identify_flying_modes,
        loes_omega_grid,
    )

    ac = augmented_aircraft(lin, controller, actuator_rps=actuator_rps)
    modes = identify_flying_modes(ac.A, ac.states)
    loes = None
    if "longitudinal" in ac.axes and "q" in ac.references:
        w = loes_omega_grid()
        sp = modes.short_period
        loes = fit_pitch_loes(
            w,
            ac.response("q", "q", w),
            wn_guess_rps=sp.wn_rps if sp is not None and np.isfinite(sp.wn_rps) else None,
            zeta_guess=sp.zeta if sp is not None and np.isfinite(sp.zeta) else None,
        )
    closed = {m for axis in ac.axes for m in _AXIS_MODES[axis]}
    opened = {m for modes_ in _AXIS_MODES.values() for m in modes_} - closed

    def assess(judged: FlyingModes, loes_fit: PitchLoesFit | None = None) -> FlyingQualities:
        return assess_flying_qualities(
            judged,
            loes=loes_fit,
            n_alpha_g_per_rad=ac.n_alpha_g_per_rad,
            category=settings.flight_phase,
            required_level=check_required_level(settings.level),
            combat=settings.combat,
        )

    augmented = assess(_without_modes(modes, opened), loes)
    open_fq = None
    verdicts = [v.at(point=point, model=model) for v in augmented.verdicts]
    present_open = [m for m in opened if getattr(modes, m) is not None]
    if present_open:
        open_fq = assess(_without_modes(modes, closed))
        note = "bare-airframe mode: no flown controller closes this axis (reported, not judged)"
        verdicts += [
            replace(v.at(point=point, model=model), severity="warn", note=note)
            for v in open_fq.verdicts
            if v.name != "fq_level"
        ]
    return PointFlyingQualities(point, model, ac.axes, augmented, open_fq, tuple(verdicts))
