"""Closing the design plant and turning designs into ``LinearController`` realisations.

Static output feedback u = -K y and observer-based feedback u = -K x̂ (LQG) on a
``DesignPlant``: :func:`static_feedback` and :func:`observer_feedback` write them as controller
systems on the design plant (``DesignPlant.system``), :func:`design_closed_loop` closes them with
:func:`flightval.lti.close_loop` (the design's ``closed_loop``). The controller the simulator
runs takes v = [raw measured outputs; references]
(convention units, deviations from trim) and contains the sensor-side block of the plant
(prefilters, integrators, washouts, unit scalings) and the observer; it outputs the actuator
commands P u [deg].
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from flightval.design.controller import LinearController
from flightval.design.plant import DesignPlant
from flightval.errors import InputError
from flightval.lti import LinearSystem, close_loop, reference_name

__all__ = [
    "design_closed_loop",
    "observer_controller",
    "observer_feedback",
    "static_controller",
    "static_feedback",
]


def _cmd_names(plant: DesignPlant) -> tuple[str, ...]:
    return plant.commands


def static_feedback(plant: DesignPlant, K) -> LinearSystem:
    """u = -K y on the design plant, as the controller system (design outputs → design inputs).

    No states; ``D = -K`` (the one sign convention: the output is the design input it names).
    """
    k = np.atleast_2d(np.asarray(K, float))
    return LinearSystem(
        np.zeros((0, 0)),
        np.zeros((0, k.shape[1])),
        np.zeros((k.shape[0], 0)),
        -k,
        (),
        plant.outputs,
        plant.inputs,
    )


def observer_feedback(plant: DesignPlant, K, L) -> LinearSystem:
    """Observer-based u = -K x̂ on the design plant, as the controller system.

    x̂' = A x̂ + B u + Br r + L (y - C x̂ - D u - Dr r), u = -K x̂, i.e.
    ``Ak = A - BK - LC + LDK``, ``Bk = [L, Br - L Dr]`` (inputs y, then 'ref:<r>'),
    ``Ck = -K``, ``Dk = 0``; states ``<state>_hat``. Closed around the design plant its eigenvalues
    are eig(A - BK) ∪ eig(A - LC) (separation).
    """
    k = np.atleast_2d(np.asarray(K, float))
    ell = np.atleast_2d(np.asarray(L, float))
    a, b, c, d, br, dr = plant.A, plant.B, plant.C, plant.D, plant.Br, plant.Dr
    return LinearSystem(
        a - b @ k - ell @ c + ell @ d @ k,
        np.hstack([ell, br - ell @ dr]),
        -k,
        np.zeros((k.shape[0], ell.shape[1] + br.shape[1])),
        tuple(f"{s}_hat" for s in plant.states),
        plant.outputs + tuple(map(reference_name, plant.references)),
        plant.inputs,
    )


def design_closed_loop(plant: DesignPlant, compensator: LinearSystem) -> LinearSystem:
    """The design plant closed by a design-plant compensator (:func:`flightval.lti.close_loop`).

    Returns
    -------
    LinearSystem
        x' = A x + B r, y = C x + D r: states the design-plant states then the compensator's,
        inputs the references (by their plain names, as ``Design.closed_loop`` records them),
        outputs the design outputs then the design inputs u.
    """
    cl = close_loop(plant.system, compensator, commands_as_outputs=True)
    return replace(cl, inputs=plant.references)


def static_controller(plant: DesignPlant, K, name: str = "", gains=None) -> LinearController:
    """The LinearController of u = -K y: sensor-side block followed by the gain and P."""
    k = np.atleast_2d(np.asarray(K, float))
    if plant.D.any():
        # The measured raw outputs already contain D u; an algebraic loop would need solving.
        raise InputError(
            "static_controller: the design outputs have a direct feedthrough (D != 0) from u; "
            "allowed: outputs without feedthrough (e.g. filtered or integrated signals)"
        )
    pk = plant.P @ k
    return LinearController(
        A=plant.Af.copy(),
        B=plant.Bf.copy(),
        C=-pk @ plant.Cf,
        D=-pk @ plant.Df,
        measurements=plant.raw_outputs,
        references=plant.references,
        commands=_cmd_names(plant),
        state_names=plant.filter_states,
        name=name,
        gains=dict(gains or {}),
    )


def observer_controller(plant: DesignPlant, K, L, name: str = "", gains=None) -> LinearController:
    """LinearController of the observer-based law (LQG), states [sensor-side xf; x̂]."""
    k = np.atleast_2d(np.asarray(K, float))
    ell = np.atleast_2d(np.asarray(L, float))
    a, b, c, d, br, dr = plant.A, plant.B, plant.C, plant.D, plant.Br, plant.Dr
    n, nf = a.shape[0], plant.Af.shape[0]
    nv = plant.Bf.shape[1]
    ny = len(plant.raw_outputs)
    sr = np.zeros((len(plant.references), nv))
    sr[:, ny:] = np.eye(len(plant.references))
    ahat = a - b @ k - ell @ c + ell @ d @ k
    ac = np.block([[plant.Af, np.zeros((nf, n))], [ell @ plant.Cf, ahat]])
    bc = np.vstack([plant.Bf, ell @ plant.Df + (br - ell @ dr) @ sr])
    cc = np.hstack([np.zeros((b.shape[1], nf)), -k])
    pc = plant.P @ cc
    hat = tuple(f"{s}_hat" for s in plant.states)
    return LinearController(
        A=ac,
        B=bc,
        C=pc,
        D=np.zeros((pc.shape[0], nv)),
        measurements=plant.raw_outputs,
        references=plant.references,
        commands=_cmd_names(plant),
        state_names=plant.filter_states + hat,
        name=name,
        gains=dict(gains or {}),
    )
