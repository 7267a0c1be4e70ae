"""Model access at envelope nodes, shared by the design and the check workers.

The model backends are built once per process (:func:`init_worker` is the
``ProcessPoolExecutor`` initializer; the same cache serves an in-process run). Trims cross
process boundaries as plain data (:func:`trim_to_data`, :func:`trim_from_data`). This module
imports neither :mod:`flightval.schedule.points` nor :mod:`flightval.schedule.check`: both use
it.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from flightval.errors import FlightvalError

__all__ = [
    "MODEL_ERRORS",
    "get_cached_model",
    "init_worker",
    "stability_summary",
    "trim_and_linearize",
    "trim_from_data",
    "trim_to_data",
]

#: What a backend raises for a point it cannot trim or linearise (JSBSim raises the builtins).
MODEL_ERRORS = (FlightvalError, ValueError, RuntimeError, np.linalg.LinAlgError)


def get_cached_model(name: str, aircraft: str = "f16") -> Any:
    """The model backend ``name`` for ``aircraft``, built once per process."""
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    from flightval.models import cached_model

    return cached_model(name, aircraft)


def init_worker(aircraft: str, models: tuple[str, ...] = ("casadi",)) -> None:
    """Executor initializer: build the model backends of this process once."""
    for name in models:
        get_cached_model(name, aircraft)


# ---- trim and linearise ---------------------------------------------------------------------


def trim_and_linearize(
    model: Any, vt_fps: float, alt_ft: float, xcg: float, gamma_rad: float, warm: Any = None
) -> tuple[Any, Any, str]:
    """Trim (wings level at γ) and linearise; returns (TrimResult, Linearization or None, msg).

    Parameters
    ----------
    model : model backend (``flightval.models``)
    vt_fps : airspeed [ft/s]
    alt_ft : altitude [ft]
    xcg : c.g. [fraction cbar]
    gamma_rad : flight-path angle [rad]
    warm : a TrimResult to start from, or None
    """
    from flightval.trim import FlightCondition

    cond = FlightCondition(
        vt_fps=float(vt_fps), alt_ft=float(alt_ft), xcg=float(xcg), gamma_rad=float(gamma_rad)
    )
    try:
        trim = model.trim(cond, warm_start=warm)
    except MODEL_ERRORS as exc:
        return None, None, f"trim failed: {exc}"
    if not trim.converged:
        return trim, None, f"trim did not converge: {trim.message or 'no reason given'}"
    try:
        lin = model.linearize(trim)
    except MODEL_ERRORS as exc:
        return trim, None, f"linearisation failed: {exc}"
    return trim, lin, ""


def trim_from_data(data: dict | None, model_name: str) -> Any:
    """A TrimResult usable as a warm start, rebuilt from plain data (or None)."""
    if not data:
        return None
    from flightval.trim import FlightCondition, TrimResult

    cond = FlightCondition(**data["condition"])
    return TrimResult(
        converged=True,
        cost=0.0,
        x=np.asarray(data["x"], float),
        u=np.asarray(data["u"], float),
        condition=cond,
        model=model_name,
    )


def trim_to_data(trim: Any) -> dict:
    """A TrimResult as plain data: 'x', 'u', 'cost' and 'condition' (vt_fps [ft/s], alt_ft
    [ft], xcg [fraction cbar], gamma_rad [rad])."""
    c = trim.condition
    return {
        "x": np.asarray(trim.x, float),
        "u": np.asarray(trim.u, float),
        "cost": float(trim.cost),
        "condition": {
            "vt_fps": c.vt_fps,
            "alt_ft": c.alt_ft,
            "xcg": c.xcg,
            "gamma_rad": c.gamma_rad,
        },
    }


# ---- plants -------------------------------------------------------------------------------


def stability_summary(a_cl: np.ndarray) -> dict:
    """Largest real part of the closed-loop eigenvalues [1/s] and whether all are < 0."""
    eig = np.linalg.eigvals(a_cl) if a_cl.size else np.zeros(0)
    worst = float(np.max(eig.real)) if eig.size else -math.inf
    return {
        "stable": bool(worst < 0.0),
        "max_real": worst,
        "eigenvalues": [[float(v.real), float(v.imag)] for v in eig],
    }
