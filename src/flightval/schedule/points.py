"""Design work at envelope points, in picklable data so that it crosses process boundaries.

:func:`design_batch` returns one :class:`NodeResult` per point: a frozen dataclass of floats,
strings, dicts, numpy arrays and frozen linear systems (``LinearController``, ``LinearSystem``;
no ``control.StateSpace``, no CasADi expressions: neither pickles), so it travels back from a
worker process. The model backends come from the per-process cache of
:mod:`flightval.schedule.nodes`.

The plant a controller is closed around is the *physical block* of the design plant
(``flightval.design.plant.DesignPlant``): airframe states picked from the linearisation plus the
first-order actuators, from actuator commands [deg] to the raw measured outputs [convention
units], deviations from trim. It is rebuilt by name at any other flight condition, so the
controller of point i can be closed around the plant at j or at the midpoint.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flightval.design.controller import LinearController
from flightval.design.plant import physical_plant, plant_template
from flightval.lti import LinearSystem
from flightval.schedule.check import exact_check
from flightval.schedule.nodes import (
    MODEL_ERRORS,
    get_cached_model,
    init_worker,
    trim_and_linearize,
    trim_from_data,
    trim_to_data,
)

__all__ = [
    "NOT_A_CONTROLLER",
    "NodeResult",
    "NodeStatus",
    "design_batch",
    "design_point",
    "get_cached_model",
    "init_worker",
    "node_from_design",
    "scalar_gains",
    "trim_and_linearize",
]


#: Message prefix of a design whose "controller" drives no plant input (an estimator).
NOT_A_CONTROLLER = "not a feedback controller"


class NodeStatus(enum.Enum):
    """How far the work at one node got."""

    #: trimmed, linearised and designed, with a stable nominal closed loop
    OK = "ok"
    #: the trim or the linearisation failed
    NOT_TRIMMED = "not_trimmed"
    #: the recipe failed, or its controller does not fit the design plant
    DESIGN_FAILED = "design_failed"
    #: the design's outputs are not plant inputs (an estimator): there is no loop to check
    NOT_A_CONTROLLER = "not_a_controller"
    #: designed, but the nominal closed loop is unstable
    UNSTABLE = "unstable"


@dataclass(frozen=True, eq=False)
class NodeResult:
    """The work done at one envelope node (picklable plain data; compared by identity, as it
    holds arrays).

    Attributes
    ----------
    vt_fps, alt_ft : the node [ft/s], [ft]
    status : how far the work got (:class:`NodeStatus`)
    message : why the node is not designed, or ''
    trim : trim as plain data (:func:`flightval.schedule.nodes.trim_to_data`), None when not
        trimmed and linearised
    qbar_psf, mach : dynamic pressure [lbf/ft^2] and Mach number [-] at the trim (NaN when not
        trimmed)
    gains : scheduled gains by name (empty before the design)
    controller : the design's controller (a frozen ``LinearController``: pickles), or None
    template : the design plant's template (``flightval.design.plant.plant_template``), or None
    plant : the physical plant at the node (``flightval.design.plant.physical_plant``: actuator
        commands [deg] to raw measured outputs), or None
    nominal : the nominal closed-loop check (``flightval.schedule.check.exact_check``), or None
    lin, design : the node's CasADi ``Linearization`` (its trim in ``lin.trim``) and the
        ``Design`` (None before they exist), so that a node designed here joins the run's
        points and is checked and flown like them
    jsbsim_lin : the run's JSBSim linearisation at the node, when it has one (the model-form
        check uses it instead of trimming JSBSim again)
    """

    vt_fps: float
    alt_ft: float
    status: NodeStatus
    message: str = ""
    trim: dict | None = None
    qbar_psf: float = math.nan
    mach: float = math.nan
    gains: dict[str, float] = field(default_factory=dict)
    controller: LinearController | None = None
    template: dict | None = None
    plant: LinearSystem | None = None
    nominal: dict | None = None
    lin: Any = None
    design: Any = None
    jsbsim_lin: Any = None

    @property
    def ok(self) -> bool:
        """Trimmed, linearised and designed with a stable nominal loop."""
        return self.status is NodeStatus.OK

    @property
    def key(self) -> tuple[float, float]:
        """The node (vt_fps [ft/s], alt_ft [ft])."""
        return (self.vt_fps, self.alt_ft)

    def point_data(self) -> dict[str, Any]:
        """The node as the plain dict the checks of :mod:`flightval.schedule.check` read
        ('vt_fps', 'alt_ft', 'ok', 'message', and 'trim', 'plant', 'controller', ... when
        known)."""
        out: dict[str, Any] = {
            "vt_fps": self.vt_fps,
            "alt_ft": self.alt_ft,
            "ok": self.ok,
            "message": self.message,
        }
        if self.trim is not None:
            out["trim"] = self.trim
            out["qbar_psf"], out["mach"] = self.qbar_psf, self.mach
        if self.jsbsim_lin is not None:
            out["jsbsim_lin"] = self.jsbsim_lin
        if self.controller is not None:
            out.update(
                gains=self.gains,
                controller=self.controller,
                template=self.template,
                plant=self.plant,
                nominal=self.nominal,
            )
        return out


# ---- design at a batch of points ------------------------------------------------------------


def scalar_gains(design: Any) -> dict[str, float]:
    """Named scalar gains of a design: the controller's ``gains``, else every entry of the
    design's gain matrices as 'K[i,j]'."""
    if design.controller.gains:
        return {str(k): float(v) for k, v in design.controller.gains.items()}
    out = {}
    for name, value in (getattr(design, "gains", None) or {}).items():
        arr = np.atleast_2d(np.asarray(value, float))
        for (i, j), v in np.ndenumerate(arr):
            out[f"{name}[{i},{j}]"] = float(v)
    return out


def design_point(
    model: Any, spec: dict, vt_fps: float, alt_ft: float, warm: Any, lin: Any = None
) -> tuple[NodeResult, Any]:
    """Trim, linearise and design at one point; returns (node result, TrimResult or None).

    Parameters
    ----------
    model : model backend
    spec : 'recipe', 'params', 'xcg' [fraction cbar], 'gamma_rad' [rad]
    vt_fps, alt_ft : the node [ft/s], [ft]
    warm : TrimResult to start the trim from, or None
    lin : the node's linearisation when it is already known (a pair check trimmed this
        midpoint): used as it is, not trimmed again
    """
    from flightval.design.recipes import design_recipe

    node: dict[str, Any] = {"vt_fps": float(vt_fps), "alt_ft": float(alt_ft)}
    if lin is not None:
        trim, msg = lin.trim, ""
    else:
        trim, lin, msg = trim_and_linearize(
            model, vt_fps, alt_ft, spec["xcg"], spec["gamma_rad"], warm
        )
    if lin is None:
        return NodeResult(**node, status=NodeStatus.NOT_TRIMMED, message=msg), None
    try:
        design = design_recipe(spec["recipe"], lin, **spec["params"])
    except (*MODEL_ERRORS, ArithmeticError) as exc:
        failed = NodeResult(
            **_trimmed(model, spec["xcg"], node, lin),
            status=NodeStatus.DESIGN_FAILED,
            message=f"design failed: {exc}",
        )
        return failed, trim
    return node_from_design(model, spec["xcg"], lin, design), trim


def _trimmed(model: Any, xcg: float, node: dict[str, Any], lin: Any) -> dict[str, Any]:
    trim = lin.trim
    _, y = model.evaluate(trim.x, trim.u, xcg=xcg)
    return {
        **node,
        "trim": trim_to_data(trim),
        "qbar_psf": float(y[2]),
        "mach": float(y[3]),
        "lin": lin,
    }


def node_from_design(model: Any, xcg: float, lin: Any, design: Any) -> NodeResult:
    """The node result of a design made at a trimmed, linearised point (the one way a node's
    plant, template, gains and nominal check are formed, whoever designed it).

    Parameters
    ----------
    model : the CasADi model (for dynamic pressure and Mach number at the trim)
    xcg : c.g. [fraction cbar]
    lin : the CasADi linearisation at the node (its trim in ``lin.trim``)
    design : the ``Design`` made on ``lin``
    """
    cond = lin.trim.condition
    node: dict[str, Any] = {"vt_fps": float(cond.vt_fps), "alt_ft": float(cond.alt_ft)}
    trimmed = {**_trimmed(model, xcg, node, lin), "design": design}
    ctrl = design.controller
    if getattr(design, "estimator", None) is not None or not set(ctrl.commands) <= set(lin.inputs):
        msg = (
            f"{NOT_A_CONTROLLER}: outputs {list(ctrl.commands)} are not plant inputs "
            f"({', '.join(lin.inputs)}); there is no loop to check"
        )
        return NodeResult(**trimmed, status=NodeStatus.NOT_A_CONTROLLER, message=msg)
    plant_obj = getattr(design, "plant", None)
    if plant_obj is None or not hasattr(plant_obj, "phys_states"):
        msg = "design failed: the design does not expose its DesignPlant"
        return NodeResult(**trimmed, status=NodeStatus.DESIGN_FAILED, message=msg)
    template = plant_template(plant_obj)
    plant = physical_plant(lin, template)
    if (
        list(ctrl.measurements) != template["raw_outputs"]
        or list(ctrl.commands) != template["commands"]
    ):
        msg = (
            f"design failed: controller measurements {list(ctrl.measurements)} / commands "
            f"{list(ctrl.commands)} differ from the design plant's raw outputs "
            f"{template['raw_outputs']} / commands {template['commands']}"
        )
        return NodeResult(**trimmed, status=NodeStatus.DESIGN_FAILED, message=msg)
    nominal = exact_check(plant, ctrl)
    status, msg = NodeStatus.OK, ""
    if not nominal["stable"]:
        status = NodeStatus.UNSTABLE
        msg = f"design failed: nominal closed loop unstable (max Re λ = {nominal['max_real']:.4g})"
    return NodeResult(
        **trimmed,
        status=status,
        message=msg,
        gains=scalar_gains(design),
        controller=ctrl,
        template=template,
        plant=plant,
        nominal=nominal,
    )


def design_batch(spec: dict) -> list[NodeResult]:
    """Design at a list of points in order, each trim warm-started from the previous one.

    Parameters
    ----------
    spec : dict with 'aircraft', 'recipe', 'params', 'xcg' [fraction cbar], 'gamma_rad' [rad],
        'points' (list of (vt_fps [ft/s], alt_ft [ft])), 'warm' (plain trim data or None),
        'lins' (optional: linearisations already made at some of the points, by (vt, alt))
    """
    model = get_cached_model("casadi", spec["aircraft"])
    warm = trim_from_data(spec.get("warm"), "casadi")
    known = spec.get("lins") or {}
    results = []
    for vt, alt in spec["points"]:
        res, trim = design_point(model, spec, vt, alt, warm, known.get((vt, alt)))
        if trim is not None and trim.converged:
            warm = trim
        results.append(res)
    return results
