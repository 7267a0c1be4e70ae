"""Nonlinear aircraft models: the CasADi Stevens & Lewis F-16 and JSBSim's F-16.

``get_model(name, aircraft, **kw)`` returns a backend object with ``.name``,
``.trim(condition, warm_start=None) -> TrimResult`` and ``.linearize(trim) -> Linearization``.
Backends are imported lazily so that importing this package stays cheap.
"""

from __future__ import annotations

import importlib
import threading
from pathlib import Path

from flightval.errors import InputError

#: Backend name -> (module, class).
MODEL_BACKENDS: dict[str, tuple[str, str]] = {
    "casadi": ("flightval.models.casadi_f16", "CasadiF16"),
    "jsbsim": ("flightval.models.jsbsim_f16", "JSBSimF16"),
}


def get_model(name: str, aircraft: str | Path = "f16", **kw):
    """Build a model backend by name.

    Parameters
    ----------
    name : 'casadi' or 'jsbsim'
    aircraft : bundled aircraft name or path to an aircraft folder
    **kw : passed to the backend constructor (e.g. constant overrides such as ``mass_slug``)

    Raises
    ------
    InputError
        For an unknown backend name (the message lists the allowed names).
    """
    try:
        module_name, class_name = MODEL_BACKENDS[name]
    except KeyError:
        raise InputError(
            f"--model {name!r}: unknown model; allowed: {', '.join(MODEL_BACKENDS)}"
        ) from None
    cls = getattr(importlib.import_module(module_name), class_name)
    return cls(aircraft, **kw)


_CACHE: dict[tuple, object] = {}
_CACHE_LOCK = threading.Lock()


def cached_model(name: str, aircraft: str | Path = "f16", **kw):
    """The backend ``get_model(name, aircraft, **kw)``, built once per process and reused.

    Worker processes (schedule, Monte Carlo) and the simulation stage call this so that CasADi
    functions are compiled and JSBSim data loaded once. A JSBSim FDM is not shared between
    threads: each thread gets its own.
    """
    key: tuple[object, ...] = (name, str(aircraft), tuple(sorted(kw.items())))
    if name == "jsbsim":
        key += (threading.get_ident(),)
    with _CACHE_LOCK:
        model = _CACHE.get(key)
        if model is None:
            model = _CACHE[key] = get_model(name, aircraft, **kw)
    return model


__all__ = ["MODEL_BACKENDS", "cached_model", "get_model"]
