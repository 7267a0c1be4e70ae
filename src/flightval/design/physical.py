"""Design plants built from plain matrices or by name from a ``Linearization``, and the Dryden
vertical-gust filter.

:func:`from_matrices` wraps plain matrices (no sensor-side block yet); :func:`from_linearization`
picks states, inputs and outputs; :func:`plant_template` and
:func:`physical_plant` rebuild the physical block of a design at another linearisation (schedule
neighbours, JSBSim) by the same names.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from flightval.conventions import ACTUATOR_POLE_RPS, STATE_INDEX, UNITS
from flightval.errors import InputError
from flightval.lti import LinearSystem

if TYPE_CHECKING:
    from flightval.design.plant import DesignPlant

__all__ = [
    "ACTUATOR_SUFFIX",
    "dryden_vertical_filter",
    "from_linearization",
    "from_matrices",
    "physical_plant",
    "plant_template",
]


#: Name suffix of an actuator state appended by ``with_actuators``.
ACTUATOR_SUFFIX = "_actuator"


def _names_index(all_names, wanted, what: str) -> list[int]:
    all_names = list(all_names)
    out = []
    for n in wanted:
        if n not in all_names:
            raise InputError(f"{what} {n!r}: not in the model; allowed: {', '.join(all_names)}")
        out.append(all_names.index(n))
    return out


def from_matrices(
    A, B, C, D=None, G=None, *, states=None, inputs=None, outputs=None, noise=None, units=None
) -> DesignPlant:
    """A design plant from plain matrices (no sensor-side block yet)."""
    from flightval.design.plant import DesignPlant  # plant imports this module

    a = np.atleast_2d(np.asarray(A, float))
    n = a.shape[0]
    b = np.asarray(B, float).reshape(n, -1)
    c = np.asarray(C, float).reshape(-1, n)
    m, p = b.shape[1], c.shape[0]
    d = np.zeros((p, m)) if D is None else np.asarray(D, float).reshape(p, m)
    g = np.zeros((n, 0)) if G is None else np.asarray(G, float).reshape(n, -1)
    states = tuple(states or (f"x{i + 1}" for i in range(n)))
    inputs = tuple(inputs or (f"u{i + 1}" for i in range(m)))
    outputs = tuple(outputs or (f"y{i + 1}" for i in range(p)))
    noise = tuple(noise or (f"w{i + 1}" for i in range(g.shape[1])))
    return DesignPlant(
        Ap=a,
        Bp=b,
        Cp=c,
        Dp=d,
        Gp=g,
        Dgp=np.zeros((p, g.shape[1])),
        phys_states=states,
        commands=inputs,
        raw_outputs=outputs,
        noise=noise,
        Af=np.zeros((0, 0)),
        Bf=np.zeros((0, p)),
        Cf=np.zeros((p, 0)),
        Df=np.eye(p),
        filter_states=(),
        references=(),
        outputs=outputs,
        P=np.eye(m),
        inputs=inputs,
        units=dict(units or {}),
        scales={o: 1.0 for o in outputs},
    )


def dryden_vertical_filter(sigma_fps: float, scale_ft: float, vt_fps: float):
    """Shaping filter of the Dryden vertical gust, driven by unit-intensity white noise.

    Realises Φ_w(ω) = 2 L σ² (1 + 3 L² ω²) / (1 + L² ω²)² with L = scale_ft / vt_fps [s] (the
    MIL-F-8785C form written in time units): H(s) = σ √(2L) (1 + √3 L s) / (1 + L s)², in
    controllable canonical form.

    Parameters
    ----------
    sigma_fps : gust intensity σ [ft/s]
    scale_ft : scale length L_w [ft]
    vt_fps : true airspeed [ft/s]

    Returns
    -------
    (A, B, C) : ndarrays (2, 2), (2, 1), (1, 2); output w_w [ft/s]

    Notes
    -----
    The realisation is ``flightval.turbulence.vertical_filter_ccf`` (one implementation for
    design and simulation); this wrapper checks the arguments. Reference (docs/architecture.md,
    "Dryden turbulence"): σ = 10, L = 1750/502 s gives A = [[0, 1], [-0.0823, -0.5737]] and
    C = [2.1728, 13.1192].
    """
    if not (sigma_fps >= 0 and scale_ft > 0 and vt_fps > 0):
        raise InputError(
            f"dryden filter: need sigma_fps >= 0, scale_ft > 0, vt_fps > 0; got "
            f"{sigma_fps}, {scale_ft}, {vt_fps}"
        )
    from flightval.turbulence import vertical_filter_ccf

    return vertical_filter_ccf(sigma_fps, scale_ft, vt_fps)


def from_linearization(lin, states, inputs, outputs, wind=("u_w", "v_w", "w_w")) -> DesignPlant:
    """Pick states, inputs, outputs (and wind inputs as noise) of a ``Linearization`` by name.

    Dropped states are truncated (their coupling ignored). Units are those of the conventions:
    angles in rad, rates in rad/s, surfaces in deg.
    """
    si = _names_index(lin.states, states, "state")
    ii = _names_index(lin.inputs, inputs, "input")
    oi = _names_index(lin.outputs, outputs, "output")
    wi = _names_index(lin.wind_inputs, wind, "wind input")
    a = np.asarray(lin.A, float)[np.ix_(si, si)]
    b = np.asarray(lin.B, float)[np.ix_(si, ii)]
    c = np.asarray(lin.C, float)[np.ix_(oi, si)]
    d = np.asarray(lin.D, float)[np.ix_(oi, ii)]
    g = np.asarray(lin.Bw, float)[np.ix_(si, wi)]
    dg = np.asarray(lin.Dw, float)[np.ix_(oi, wi)]
    units = {n: UNITS.get(n, "") for n in (*states, *inputs, *outputs, *wind)}
    p = from_matrices(
        a, b, c, d, g, states=states, inputs=inputs, outputs=outputs, noise=wind, units=units
    )
    vt = (
        float(lin.trim.x[STATE_INDEX["vt"]])
        if getattr(lin, "trim", None) is not None
        else float("nan")
    )
    return replace(p, Dgp=dg, vt_fps=vt)


def plant_template(design_plant) -> dict:
    """Names that define a physical plant: airframe states, actuated commands, raw outputs."""
    phys = list(design_plant.phys_states)
    actuated = [s[: -len(ACTUATOR_SUFFIX)] for s in phys if s.endswith(ACTUATOR_SUFFIX)]
    airframe = [s for s in phys if not s.endswith(ACTUATOR_SUFFIX)]
    return {
        "airframe_states": airframe,
        "commands": list(design_plant.commands),
        "actuated": actuated,
        "raw_outputs": list(design_plant.raw_outputs),
    }


def physical_plant(
    lin, template: dict, actuator_pole_rps: float = ACTUATOR_POLE_RPS
) -> LinearSystem:
    """Physical plant at a linearisation, built by name from a template.

    Uses :func:`from_linearization` and ``with_actuators`` (the same assembly the design recipes
    use).

    Returns
    -------
    LinearSystem
        ``DesignPlant.physical``: states the airframe and actuator states, inputs
        ``template["commands"]`` [deg], outputs ``template["raw_outputs"]`` (convention units).
    """
    p = from_linearization(
        lin, template["airframe_states"], template["commands"], template["raw_outputs"]
    )
    if template["actuated"]:
        p = p.with_actuators(template["actuated"], pole_rps=actuator_pole_rps)
    return p.physical
