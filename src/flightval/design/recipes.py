"""F-16 design recipes, each runnable at any envelope point from a ``Linearization``: the
registry (``RECIPES``), parameter validation and ``design_recipe``; the pitch CAS lives here,
the other recipes in :mod:`flightval.design.lateral_ltr` and
:mod:`flightval.design.aoa_estimator`, the parameter specifications in
:mod:`flightval.design.recipe_params`.

* ``pitch_rate_cas``: pitch-rate command augmentation by LQ output feedback (Stevens & Lewis,
  *Aircraft Control and Simulation*, sec. 5.5, the F-16 pitch-rate tracker): states α, q,
  elevator actuator, filtered α, integral of the pitch-rate error; y = [α_F deg, q deg/s, ε];
  u = -K y with K = [k_α, k_q, k_I].
* ``lateral_ltr``: bank-angle tracking with sideslip held at zero; lateral airframe, aileron and
  rudder actuators (commanded directly), integrators on φ and β errors; LQG/LTR with recovery
  at the plant input (target loop from the LQR), the recovery parameter chosen for the
  stability margins at the plant input and output.
* ``aoa_estimator``: Kalman filter for α and the vertical gust from nz and q, with the Dryden
  vertical-gust shaping filter in the state (and the horizontal gust and an nz bias; α̂ is the
  inertial α of the model state, the air-relative α is an extra output).

Every recipe returns a ``Design`` whose controller takes the measured outputs by their
``Linearization`` names (convention units, deviations from trim) and references, and outputs
surface commands in deg; the actuators are not in the controller.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from flightval.conventions import ACTUATOR_POLE_RPS, DEG2RAD
from flightval.design.aoa_estimator import aoa_estimator
from flightval.design.compensator import (
    design_closed_loop,
    static_controller,
    static_feedback,
)
from flightval.design.lateral_ltr import (
    lateral_ltr,
)
from flightval.design.output_feedback import lq_output_feedback
from flightval.design.plant import from_linearization
from flightval.design.recipe_params import (
    RECIPE_PARAMS,
    RecipeParameterError,
    check_param,
    describe_param,
)
from flightval.design.result import Design
from flightval.errors import CheckFailed, InputError
from flightval.serialize import to_jsonable

__all__ = [
    "RECIPES",
    "RECIPE_COMMANDS",
    "RECIPE_REFERENCES",
    "aoa_estimator",
    "design_recipe",
    "lateral_ltr",
    "pitch_rate_cas",
    "pitch_rate_plant",
    "validate_recipe",
    "validate_scenario_designs",
]


def pitch_rate_plant(
    lin, *, actuator_rps: float = ACTUATOR_POLE_RPS, alpha_filter_rps: float = 10.0
):
    """The pitch-rate CAS design plant: x = [α, q, δe_act, α_F, ε], y = [α_F, q, ε] (deg)."""
    return (
        from_linearization(lin, ["alpha", "q"], ["elevator"], ["alpha", "q"])
        .with_actuators(pole_rps=actuator_rps)
        .in_degrees(["alpha", "q"])
        .with_filter("alpha", alpha_filter_rps)
        .with_integrator("q")
        .with_outputs(["alpha_filter", "q", "q_error_integral"])
    )


def pitch_rate_cas(
    lin,
    *,
    gains=None,
    Q=None,
    R: float = 2.0,
    time_weight: int = 3,
    step_deg_s: float = 1.0,
    actuator_rps: float = ACTUATOR_POLE_RPS,
    alpha_filter_rps: float = 10.0,
    K0=None,
) -> Design:
    """Pitch-rate CAS by LQ output feedback (or evaluation of given gains).

    Parameters
    ----------
    lin : Linearization at the envelope point
    gains : (k_alpha, k_q, k_I) to evaluate instead of designing (u = -K y, y in deg, deg/s, deg·s)
    Q : (5, 5) state weight; default the squared pitch-rate error (deg/s)², HᵀH with H = C_q
    R : control weight [1/deg²]
    time_weight : k in the time-weighted index ½∫(t^k x̃ᵀQx̃ + ũᵀRũ)dt

    The defaults (R = 2, k = 3) were chosen against the default requirements
    (docs/requirements.md) over 400-600 ft/s and 0-10 000 ft: the pitch-rate LOES of the
    closed loop then has ωsp 3.7-5.5 rad/s, ζsp 0.92-0.94, CAP 1.3-1.8 g⁻¹s⁻² and τe 0.05 s
    (MIL-F-8785C Category A Level 1, near the middle of the ζ and CAP bands), with a phase
    margin of 57-61° at the elevator and at q. With k = 2 and R = 1 the loop is faster than
    Level 1 allows (CAP 4.0-4.9, Level 2); larger R alone overdamps it (ζsp > 1.3).
    step_deg_s : the step pitch-rate command the index is evaluated for [deg/s]
    K0 : starting gain for the design (default: the Stevens & Lewis gains below)
    """
    plant = pitch_rate_plant(lin, actuator_rps=actuator_rps, alpha_filter_rps=alpha_filter_rps)
    a, b, c = plant.A, plant.B, plant.C
    h = c[[plant.output_index("q")]]
    q = h.T @ h if Q is None else np.asarray(Q, float)
    r_step = np.array([step_deg_s * DEG2RAD])
    params = {
        "Q": q,
        "R": R,
        "time_weight": time_weight,
        "step_deg_s": step_deg_s,
        "actuator_rps": actuator_rps,
        "alpha_filter_rps": alpha_filter_rps,
    }
    if gains is not None:
        k = np.asarray(gains, float).reshape(1, 3)
        method = "fixed-gain"
        choice: dict[str, Any] = {"how": "gains given by the user"}
    else:
        k0 = np.array([[-0.0807, -0.475, 1.361]]) if K0 is None else np.reshape(K0, (1, 3))
        res = lq_output_feedback(
            a, b, c, q, np.atleast_2d(R), K0=k0, Br=plant.Br, r=r_step, time_weight=time_weight
        )
        if not res.converged:
            raise CheckFailed(
                f"pitch_rate_cas: output-feedback iteration did not converge "
                f"(gradient norm {res.grad_norm:.3g})",
                to_jsonable(res),
            )
        k = res.K
        method = "lq-output-feedback"
        choice = {
            "how": "LQ output feedback, tracker form, time-weighted",
            "J": res.J,
            "J0": res.J0,
            "K0": res.K0,
            "grad_norm": res.grad_norm,
            "iterations": res.iterations,
        }
    named = {"k_alpha": float(k[0, 0]), "k_q": float(k[0, 1]), "k_I": float(k[0, 2])}
    design = Design(
        name="pitch_rate_cas",
        method=method,
        plant=plant,
        gains={"K": k},
        controller=static_controller(
            plant, k, name="pitch-rate CAS, LQ output feedback", gains=named
        ),
        closed_loop=design_closed_loop(plant, static_feedback(plant, k)),
        parameters=params,
        choice=choice,
    )
    return design


RECIPES: dict[str, Callable[..., Design]] = {
    "pitch_rate_cas": pitch_rate_cas,
    "lateral_ltr": lateral_ltr,
    "aoa_estimator": aoa_estimator,
}

#: The references each recipe's controller takes (what a simulation may command), checked
#: against the designed controllers by the tests.
RECIPE_REFERENCES: dict[str, tuple[str, ...]] = {
    "pitch_rate_cas": ("q",),
    "lateral_ltr": ("phi", "beta"),
    "aoa_estimator": (),
}
#: The surfaces each recipe's controller commands (two controllers flown together must command
#: different ones), checked against the designed controllers by the tests.
RECIPE_COMMANDS: dict[str, tuple[str, ...]] = {
    "pitch_rate_cas": ("elevator",),
    "lateral_ltr": ("aileron", "rudder"),
    "aoa_estimator": (),
}


def check_recipe_params(name: str, params: Mapping[str, Any]) -> None:
    """Check the type, shape and values of every given parameter of a (known) recipe.

    Raises
    ------
    RecipeParameterError
        For the first parameter in error: its name, what is wrong and what is allowed.
    """
    specs = RECIPE_PARAMS.get(name, {})
    defaults = {
        k: p.default for k, p in inspect.signature(RECIPES[name]).parameters.items()
    } if name in RECIPES else {}  # fmt: skip
    for param, value in params.items():
        spec = specs.get(param)
        if spec is None or (value is None and defaults.get(param) is None):
            continue
        problem = check_param(spec, value)
        if problem:
            raise RecipeParameterError(name, param, problem, describe_param(spec))


def validate_recipe(name: str, params: Mapping[str, Any]) -> None:
    """Raise InputError for an unknown recipe or recipe parameter (before any work starts)."""
    if name not in RECIPES:
        raise InputError(f"design recipe {name!r}: unknown; allowed: {', '.join(RECIPES)}")
    allowed = [p for p in inspect.signature(RECIPES[name]).parameters if p != "lin"]
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise InputError(
            f"design recipe {name!r}: unknown parameter(s) {', '.join(unknown)}; "
            f"allowed: {', '.join(allowed)}"
        )
    check_recipe_params(name, params)


def validate_scenario_designs(scenario) -> None:
    """Check every ``[[design]]`` of a loaded scenario before any work starts.

    Raises
    ------
    InputError
        ``FILE:LINE: key 'design[i].recipe'`` (unknown recipe) or ``FILE:LINE: key
        'design[i].params.NAME'`` at the line of the first unknown parameter NAME: what is
        wrong; allowed: ...
    """
    import re

    def param_line(index: int, name: str) -> int | None:
        """Line of parameter ``name`` of the ``index``-th ``[[design]]``: under its
        ``[design.params]`` header, in an inline ``params = {...}``, or ``params.NAME = ...``."""
        key = rf"[\"']?{re.escape(name)}[\"']?\s*="
        entry, in_entry, in_params = -1, False, False
        for lineno, line in enumerate(scenario.text.splitlines(), start=1):
            code = line.split("#", 1)[0].strip()
            header = re.fullmatch(r"(\[\[?)\s*([A-Za-z_\"'][\w\-.\"' ]*?)\s*\]\]?", code)
            if header:
                names = [s.strip().strip("\"'") for s in header.group(2).split(".")]
                if header.group(1) == "[[" and names == ["design"]:
                    entry += 1
                    in_entry, in_params = entry == index, False
                else:
                    in_params = in_entry and names == ["design", "params"]
                    in_entry = in_entry and names[0] == "design"
                continue
            if not in_entry:
                continue
            if in_params and re.match(key, code):
                return lineno
            if not in_params and (
                re.match(r"params\s*\.\s*" + key, code)
                or (re.match(r"params\s*=\s*\{", code) and re.search(r"[{,]\s*" + key, code))
            ):
                return lineno
        return None

    for i, spec in enumerate(scenario["design"]):
        try:
            validate_recipe(spec["recipe"], spec["params"])
        except RecipeParameterError as exc:  # wrong type, shape or value
            raise scenario.error(
                f"design[{i}].params.{exc.param}", exc.problem, exc.allowed
            ) from None
        except InputError as exc:
            problem, _, allowed = str(exc).partition("; allowed: ")
            key, line = f"design[{i}].recipe", None
            if spec["recipe"] in RECIPES:
                known = inspect.signature(RECIPES[spec["recipe"]]).parameters
                unknown = [p for p in spec["params"] if p not in known or p == "lin"]
                if unknown:
                    key = f"design[{i}].params.{unknown[0]}"
                    line = param_line(i, unknown[0])
            if line is None:
                raise scenario.error(key, problem, allowed) from None
            raise InputError(
                f"{scenario.path}:{line}: key '{key}': {problem}; allowed: {allowed}"
            ) from None


def design_recipe(name: str, lin, **params) -> Design:
    """Run a named recipe at the envelope point of ``lin``.

    Raises
    ------
    InputError : unknown recipe name or parameter
    """
    validate_recipe(name, params)
    return RECIPES[name](lin, **params)
