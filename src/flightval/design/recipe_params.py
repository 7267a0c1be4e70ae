"""Declarative specifications of every design recipe's parameters (type, shape, range,
finiteness, symmetry and definiteness of weights) and the one checker that applies them,
before any work starts (``flightval.design.recipes.validate_recipe``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from flightval.errors import InputError

__all__ = ["RECIPE_PARAMS", "ParamSpec", "RecipeParameterError", "check_param", "describe_param"]


@dataclass(frozen=True)
class ParamSpec:
    """What one recipe parameter accepts (checked by ``check_recipe_params`` before any work).

    Attributes
    ----------
    kind : 'float' (a number), 'int' (an integer), 'bool', or 'array' (a number, a list of
        numbers or a list of lists of numbers, read as a float array)
    shape : for 'array', the allowed shapes; ``None`` in a shape is any length >= 1
    min, max : inclusive range of the number or of every array entry
    positive : the number, or every array entry, > 0
    psd : a weight: a square matrix symmetric positive semidefinite, diagonal values >= 0
    pd : a weight: a square matrix symmetric positive definite, diagonal values > 0
    doc : what it is (shown after the allowed values)

    Every number must be finite (no NaN, no inf); a parameter whose recipe default is None
    also accepts None (Python API; TOML has no null).
    """

    kind: str
    shape: tuple[tuple[int | None, ...], ...] = ()
    min: float | None = None
    max: float | None = None
    positive: bool = False
    psd: bool = False
    pd: bool = False
    doc: str = ""


_GAINS3 = ((3,), (1, 3))
#: Every parameter of every recipe (the names are the recipe's keyword parameters, checked by
#: the tests), with what it accepts.
RECIPE_PARAMS: dict[str, dict[str, ParamSpec]] = {
    "pitch_rate_cas": {
        "gains": ParamSpec("array", _GAINS3, doc="(k_alpha, k_q, k_I) evaluated, not designed"),
        "Q": ParamSpec(
            "array", ((5, 5),), psd=True,
            doc="state weight over [alpha, q, elevator actuator, alpha filter, q error integral]",
        ),
        "R": ParamSpec("float", positive=True, doc="control weight [1/deg^2]"),
        "time_weight": ParamSpec("int", min=0, doc="k of the time weight t^k"),
        "step_deg_s": ParamSpec("float", positive=True, doc="step command of the index [deg/s]"),
        "actuator_rps": ParamSpec("float", positive=True, doc="actuator pole [rad/s]"),
        "alpha_filter_rps": ParamSpec("float", positive=True, doc="alpha filter pole [rad/s]"),
        "K0": ParamSpec("array", _GAINS3, doc="starting gain (k_alpha, k_q, k_I) of the design"),
    },
    "lateral_ltr": {
        "r_f": ParamSpec("float", positive=True, doc="measurement-noise intensity of the filter"),
        "rhos": ParamSpec("array", ((None,),), positive=True, doc="recovery parameters to try"),
        "Q": ParamSpec(
            "array", ((8, 8),), psd=True,
            doc="LQR state weight over [beta, phi, p, r, aileron act, rudder act, "
            "phi error integral, beta error integral]",
        ),
        "R": ParamSpec(
            "array", ((2, 2), (2,), ()), pd=True,
            doc="LQR control weight [1/deg^2], aileron and rudder",
        ),
        "M0": ParamSpec("array", ((8, 8),), psd=True, doc="nominal process noise of the filter"),
        "omega_rps": ParamSpec(
            "array", ((None,),), positive=True, doc="frequency grid of the recovery error [rad/s]"
        ),
        "max_error": ParamSpec("float", positive=True, doc="bound on the recovery error"),
        "gain_margin_db": ParamSpec("float", positive=True, doc="required gain margin [dB]"),
        "phase_margin_deg": ParamSpec(
            "float", positive=True, max=180.0, doc="required phase margin [deg]"
        ),
        "disk_margin_alpha": ParamSpec(
            "float", positive=True, max=2.0, doc="required disk margin alpha [-]"
        ),
        "actuator_rps": ParamSpec("float", positive=True, doc="actuator pole [rad/s]"),
    },
    "aoa_estimator": {
        "sigma_fps": ParamSpec("float", min=0.0, doc="Dryden gust intensity [ft/s]"),
        "scale_ft": ParamSpec("float", positive=True, doc="Dryden scale length [ft]"),
        "nz_noise_g": ParamSpec("float", positive=True, doc="nz measurement-noise intensity [g]"),
        "q_noise_rps": ParamSpec(
            "float", positive=True, doc="q measurement-noise intensity [rad/s]"
        ),
        "actuator_rps": ParamSpec("float", positive=True, doc="actuator pole [rad/s]"),
        "nz_bias_walk_g": ParamSpec(
            "float", min=0.0, doc="nz bias random-walk intensity [g/sqrt(s)] (0: no bias state)"
        ),
        "horizontal_gust": ParamSpec("bool", doc="model the horizontal gust too"),
    },
}  # fmt: skip


class RecipeParameterError(InputError):
    """A recipe parameter of the wrong type, shape or value (``param`` names it)."""

    def __init__(self, recipe: str, param: str, problem: str, allowed: str) -> None:
        super().__init__(
            f"design recipe {recipe!r}: parameter {param}: {problem}; allowed: {allowed}"
        )
        self.recipe, self.param, self.problem, self.allowed = recipe, param, problem, allowed


def _shape_text(shape: tuple[int | None, ...]) -> str:
    if shape == ():
        return "a number"
    if len(shape) == 1:
        return (
            "a non-empty list of numbers" if shape[0] is None else f"a list of {shape[0]} numbers"
        )
    n, m = shape
    rows = "one list" if n == 1 else f"{n} lists"
    return f"a {n} x {m} matrix (a list of {rows} of {m} numbers)"


def describe_param(spec: ParamSpec) -> str:
    """The allowed values of a recipe parameter in words."""
    if spec.kind == "array":
        parts = [" or ".join(_shape_text(s) for s in spec.shape)]
    else:
        parts = [{"float": "a number", "int": "an integer", "bool": "true or false"}[spec.kind]]
    if spec.kind in ("float", "array"):
        parts.append("finite")
    if spec.min is not None:
        parts.append(f">= {spec.min:g}")
    if spec.positive:
        parts.append("> 0" if spec.kind != "array" else "every entry > 0")
    if spec.max is not None:
        parts.append(f"<= {spec.max:g}")
    if spec.psd or spec.pd:
        which = "semidefinite" if spec.psd else "definite"
        parts.append(f"a matrix symmetric positive {which}")
        if any(len(s) < 2 for s in spec.shape):
            parts.append(f"numbers: the diagonal, each {'>= 0' if spec.psd else '> 0'}")
    return ", ".join(parts) + (f" ({spec.doc})" if spec.doc else "")


def _short(value: Any) -> str:
    text = repr(value.tolist() if isinstance(value, np.ndarray) else value)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(
        v, (bool, np.bool_)
    )


def _non_numbers(value: Any) -> list:
    """Entries of a (nested) list that are not numbers (bools, strings, tables...)."""
    if isinstance(value, np.ndarray):
        return [] if value.dtype.kind in "iuf" else [value.dtype]
    if isinstance(value, (list, tuple)):
        return [bad for v in value for bad in _non_numbers(v)]
    return [] if _is_number(value) else [value]


def check_param(spec: ParamSpec, value: Any) -> str | None:
    """What is wrong with ``value`` for a parameter of spec ``spec`` (None: nothing)."""
    if spec.kind == "bool":
        if isinstance(value, (bool, np.bool_)):
            return None
        return f"expected true or false, got {_short(value)}"
    if spec.kind == "int":
        if not isinstance(value, (int, np.integer)) or isinstance(value, (bool, np.bool_)):
            return f"expected an integer, got {_short(value)}"
        arr = np.array(float(value))
    elif spec.kind == "float":
        if not _is_number(value):
            return f"expected a number, got {_short(value)}"
        arr = np.array(float(value))
    else:
        bad = _non_numbers(value)
        if bad:
            return f"expected numbers, got {_short(bad[0])} in {_short(value)}"
        try:
            arr = np.asarray(value, dtype=float)
        except ValueError:
            return f"rows of different lengths in {_short(value)}"
        fits = [
            s
            for s in spec.shape
            if len(s) == arr.ndim
            and all(n is None or n == k for n, k in zip(s, arr.shape, strict=True))
        ]
        if not fits or arr.size == 0:
            return f"shape {arr.shape} given ({_short(value)})"
    if not np.all(np.isfinite(arr)):
        return f"not finite: {_short(value)}"
    entries = "every entry " if spec.kind == "array" else ""
    if spec.min is not None and np.any(arr < spec.min):
        return f"{_short(value)} is below the minimum ({entries}>= {spec.min:g})"
    if spec.max is not None and np.any(arr > spec.max):
        return f"{_short(value)} is above the maximum ({entries}<= {spec.max:g})"
    if spec.positive and not np.all(arr > 0):
        return f"{_short(value)}: {entries}must be > 0" if entries else f"{value!r} must be > 0"
    if (spec.psd or spec.pd) and arr.ndim < 2 and not np.all(arr >= 0 if spec.psd else arr > 0):
        return f"{_short(value)}: diagonal weights must be {'>= 0' if spec.psd else '> 0'}"
    if (spec.psd or spec.pd) and arr.ndim == 2:
        scale = max(1.0, float(np.max(np.abs(arr))))
        if not np.allclose(arr, arr.T, rtol=1e-9, atol=1e-12 * scale):
            return f"not symmetric: {_short(value)}"
        low = float(np.min(np.linalg.eigvalsh(arr)))
        if spec.psd and low < -1e-10 * scale:
            return f"not positive semidefinite (smallest eigenvalue {low:.3g}): {_short(value)}"
        if spec.pd and not low > 1e-12 * scale:
            return f"not positive definite (smallest eigenvalue {low:.3g}): {_short(value)}"
    return None
