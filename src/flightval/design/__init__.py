"""Controller design per envelope point (LQR, Kalman, LQG, LQG/LTR, LQ output feedback).

Modules: ``plant`` (design-plant assembly from a Linearization), ``lqr``, ``observer``
(pole placement, Kalman), ``lqg``, ``ltr``, ``output_feedback``, ``reduction`` (reduced-order
compensators), ``compensator`` (designs → ``LinearController``), ``recipes`` (F-16 recipes),
``result`` (``Design``), ``controller`` (``LinearController``, the contract with the simulator).
Names below are imported lazily so that ``flightval.design.controller`` stays light.
"""

from __future__ import annotations

import importlib

__all__ = ["RECIPES", "Design", "LinearController", "design_recipe"]

_WHERE = {
    "RECIPES": "recipes",
    "design_recipe": "recipes",
    "Design": "result",
    "LinearController": "controller",
}


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f"flightval.design.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'flightval.design' has no attribute {name!r}")
