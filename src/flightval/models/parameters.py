"""Named uncertain parameters of the aircraft model (docs/uncertainty.md).

``PARAMETERS`` lists every parameter a scenario's ``[uncertainty]`` section may disperse, with
its nominal value, unit, kind and where it acts:

* ``where = "casadi"``: an entry of the symbolic parameter vector ``p`` of
  :class:`flightval.models.casadi_f16.CasadiF16` (``function_p``, ``jacobians_p``), in the
  order of ``CASADI_PARAMETERS``. Multipliers have nominal 1; ``xcg_shift`` is an additive
  shift of the c.g. [fraction of cbar], nominal 0.
* ``where = "simulation"``: applied by the closed-loop simulator (actuator bandwidth and time
  delay, sensor bias and noise), not part of the CasADi model.

Aerodynamic groups (Stevens & Lewis, *Aircraft Control and Simulation*, 3rd ed., App. A):
the ``*_static`` multipliers scale the static part of each total coefficient, the table value
at zero control deflection (Cx(α, 0), Cy_β β, Cz0(α)(1 − (β/57.3)²), Cl0(α, β), Cm(α, 0),
Cn0(α, β)); the ``damping_*`` multipliers scale the rate derivatives (pitch: CXq, CZq, Cmq;
roll: CYp, Clp, Cnp; yaw: CYr, Clr, Cnr); the ``*_effectiveness`` multipliers scale the control
increments (elevator: Cx(α, δe) − Cx(α, 0), Cz_δe δe, Cm(α, δe) − Cm(α, 0); aileron: CY_δa,
Cl_δa, Cn_δa; rudder: CY_δr, Cl_δr, Cn_δr). The moment-transfer terms of the c.g. offset use the
dispersed totals.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

from flightval.errors import InputError

__all__ = [
    "CASADI_PARAMETERS",
    "PARAMETERS",
    "PARAMETER_NAMES",
    "SIMULATION_PARAMETERS",
    "ModelParameter",
    "casadi_index",
    "nominal_vector",
    "parameter",
    "parameter_vector",
]

Where = Literal["casadi", "simulation"]
Kind = Literal["multiplier", "additive"]


@dataclass(frozen=True)
class ModelParameter:
    """One named uncertain parameter.

    Attributes
    ----------
    name : the name used in scenarios and results
    nominal : nominal value [unit]
    unit : unit of the value (``"-"`` for a multiplier)
    kind : ``"multiplier"`` (value multiplies a model quantity; dispersions are relative, e.g.
        half_width 0.1 = ±10 %) or ``"additive"`` (value is added; dispersions are absolute,
        in ``unit``)
    where : ``"casadi"`` (symbolic parameter of the CasADi model) or ``"simulation"`` (applied
        by the closed-loop simulator)
    doc : what it acts on
    """

    name: str
    nominal: float
    unit: str
    kind: Kind
    where: Where
    doc: str

    @property
    def dispersion_unit(self) -> str:
        """Unit of a half-width or sigma given for this parameter."""
        return "fraction of nominal" if self.kind == "multiplier" else self.unit


def _m(name: str, doc: str) -> ModelParameter:
    return ModelParameter(name, 1.0, "-", "multiplier", "casadi", doc)


PARAMETERS: tuple[ModelParameter, ...] = (
    _m("cx_static", "Cx(alpha, el = 0): axial-force table at zero elevator"),
    _m("cy_static", "CY_beta beta: side-force sideslip term"),
    _m("cz_static", "CZ0(alpha)(1 - (beta/57.3)^2): normal-force term"),
    _m("cl_static", "Cl0(alpha, beta): rolling-moment table"),
    _m("cm_static", "Cm(alpha, el = 0): pitching-moment table at zero elevator"),
    _m("cn_static", "Cn0(alpha, beta): yawing-moment table"),
    _m("damping_pitch", "CXq, CZq, Cmq (pitch-rate damping derivatives)"),
    _m("damping_roll", "CYp, Clp, Cnp (roll-rate damping derivatives)"),
    _m("damping_yaw", "CYr, Clr, Cnr (yaw-rate damping derivatives)"),
    _m("elevator_effectiveness", "Cx(a, el) - Cx(a, 0), CZ_el el, Cm(a, el) - Cm(a, 0)"),
    _m("aileron_effectiveness", "CY_ail, Cl_ail, Cn_ail increments"),
    _m("rudder_effectiveness", "CY_rdr, Cl_rdr, Cn_rdr increments"),
    _m("thrust", "engine thrust (all power settings)"),
    _m("mass", "mass (forces; nz = -Z/(m g) uses the dispersed mass)"),
    _m("jxx", "roll inertia Jxx (C1..C9 scaled by their exact ratio)"),
    _m("jyy", "pitch inertia Jyy (C5..C7)"),
    _m("jzz", "yaw inertia Jzz"),
    _m("jxz", "product of inertia Jxz"),
    ModelParameter(
        "xcg_shift",
        0.0,
        "fraction of cbar",
        "additive",
        "casadi",
        "c.g. shift added to the flight condition's xcg (positive aft)",
    ),
    ModelParameter(
        "actuator_bandwidth",
        1.0,
        "-",
        "multiplier",
        "simulation",
        "surface actuator pole (first-order lag bandwidth)",
    ),
    ModelParameter(
        "actuator_delay_s",
        0.0,
        "s",
        "additive",
        "simulation",
        "pure time delay added between command and actuator",
    ),
    ModelParameter(
        "sensor_bias",
        0.0,
        "measurement unit",
        "additive",
        "simulation",
        "constant bias added to every measured output (its convention unit)",
    ),
    ModelParameter(
        "sensor_noise",
        1.0,
        "-",
        "multiplier",
        "simulation",
        "scale on the sensor noise intensities",
    ),
)

#: Every parameter name, in ``PARAMETERS`` order (the scenario's allowed names).
PARAMETER_NAMES: tuple[str, ...] = tuple(p.name for p in PARAMETERS)
#: The CasADi parameter vector ``p``, in order.
CASADI_PARAMETERS: tuple[ModelParameter, ...] = tuple(p for p in PARAMETERS if p.where == "casadi")
#: Parameters applied by the closed-loop simulator.
SIMULATION_PARAMETERS: tuple[ModelParameter, ...] = tuple(
    p for p in PARAMETERS if p.where == "simulation"
)


def parameter(name: str) -> ModelParameter:
    """The parameter of this name.

    Raises
    ------
    InputError
        For an unknown name (the message lists the allowed names).
    """
    for p in PARAMETERS:
        if p.name == name:
            return p
    raise InputError(f"parameter {name!r}: unknown; allowed: {', '.join(PARAMETER_NAMES)}")


def casadi_index(name: str) -> int:
    """Index of a CasADi parameter in ``p``.

    Raises
    ------
    InputError
        When the name is not a CasADi parameter (simulation-side or unknown).
    """
    for i, p in enumerate(CASADI_PARAMETERS):
        if p.name == name:
            return i
    where = parameter(name).where
    raise InputError(
        f"parameter {name!r} acts in the {where}, not in the CasADi model; allowed: "
        + ", ".join(p.name for p in CASADI_PARAMETERS)
    )


def nominal_vector() -> np.ndarray:
    """The nominal CasADi parameter vector (multipliers 1, ``xcg_shift`` 0), shape (n_p,)."""
    return np.array([p.nominal for p in CASADI_PARAMETERS], float)


def parameter_vector(values: Mapping[str, float] | None = None) -> np.ndarray:
    """The CasADi parameter vector with some entries set by name (others nominal).

    Parameters
    ----------
    values : parameter name -> value [its unit] (multipliers: the multiplier itself, e.g.
        1.1 for +10 %; ``xcg_shift`` [fraction of cbar])
    """
    p = nominal_vector()
    for name, v in (values or {}).items():
        p[casadi_index(name)] = float(v)
    return p
