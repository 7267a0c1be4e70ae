"""Nonlinear aircraft models: the CasADi Stevens & Lewis F-16 and JSBSim's F-16.

``get_model(name, aircraft, **kw)`` returns a backend satisfying
``flightval.models.protocol.AircraftModel`` (``.name``, ``.trim(condition, warm_start=None)
-> TrimResult``, ``.linearize(trim) -> Linearization``). Built models, trims and compiled
loops are reused through a ``flightval.models.session.ModelSession`` passed to the functions
that need them. Backends are imported lazily so that importing this package stays cheap.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

from flightval.errors import InputError

if TYPE_CHECKING:
    from flightval.models.session import ModelSession

#: Backend name -> (module, class).
MODEL_BACKENDS: dict[str, tuple[str, str]] = {
    "casadi": ("flightval.models.casadi_f16", "CasadiF16"),
    "jsbsim": ("flightval.models.jsbsim_f16", "JSBSimF16"),
}

#: Backends whose constructor takes the ``session`` keyword (the JSBSim aircraft folder).
_SESSION_BACKENDS: frozenset[str] = frozenset({"jsbsim"})


def get_model(
    name: str, aircraft: str | Path = "f16", *, session: ModelSession | None = None, **kw: Any
) -> Any:
    """Build a model backend by name.

    Parameters
    ----------
    name : 'casadi' or 'jsbsim'
    aircraft : bundled aircraft name or path to an aircraft folder
    session : the session owning the model's files (the JSBSim patched aircraft folder);
        None: the model keeps a private one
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
    if session is not None and name in _SESSION_BACKENDS:
        kw["session"] = session
    return cls(aircraft, **kw)


def cached_model(name: str, aircraft: str | Path = "f16", **kw: Any) -> Any:
    """The backend ``get_model(name, aircraft, **kw)`` from this process's worker session.

    Equivalent to ``flightval.models.session.worker_session().model(name, aircraft, **kw)``:
    built once per worker process (the session's lifetime is the process's) and reused.
    Callers holding a ``ModelSession`` use ``session.model(...)`` instead. A JSBSim FDM is not
    shared between threads: each thread gets its own.
    """
    from flightval.models.session import worker_session

    return worker_session().model(name, aircraft, **kw)


__all__ = ["MODEL_BACKENDS", "cached_model", "get_model"]
