"""The schedule flown is the schedule checked: ``ControllerSchedule.controller_at`` is the
continuous controller whose sampling is exactly what the simulators blend at that VT and altitude.
"""

from __future__ import annotations

import numpy as np
import pytest

from flightval.design.recipes import design_recipe
from flightval.lti import LinearSystem, continuous, discretize
from flightval.models import get_model
from flightval.schedule.flown import (
    ControllerSchedule,
    blend_controllers,
    grid_weights,
    hat_weights,
    sampled_controller,
)
from flightval.simulate.stations import build_stations
from flightval.trim import FlightCondition

VTS = (400.0, 500.0)
ALTS = (0.0, 10000.0)
DT_S = 0.01


@pytest.fixture(scope="module")
def nodes():
    f16 = get_model("casadi")
    out = {}
    for vt in VTS:
        for alt in ALTS:
            trim = f16.trim(FlightCondition(vt_fps=vt, alt_ft=alt, xcg=0.35))
            lin = f16.linearize(trim)
            out[(vt, alt)] = (trim, lin)
    return f16, out


def _schedule(nodes, recipe: str) -> ControllerSchedule:
    _, data = nodes
    keys = [(v, a) for v in VTS for a in ALTS]
    return ControllerSchedule(
        VTS,
        ALTS,
        tuple(design_recipe(recipe, data[k][1]).controller for k in keys),
        tuple(data[k][0] for k in keys),
    )


@pytest.mark.parametrize("recipe", ["pitch_rate_cas", "lateral_ltr"])
@pytest.mark.parametrize("where", [(450.0, 0.0), (500.0, 5000.0), (430.0, 7000.0)])
def test_controller_checked_at_a_midpoint_is_the_controller_flown_there(nodes, recipe, where):
    sched = _schedule(nodes, recipe)
    stations = build_stations(sched, [(t, np.zeros(4)) for t in sched.trims], DT_S, "zoh")
    w = stations.weights(*where)
    np.testing.assert_array_equal(w, sched.weights(*where))
    flown = stations.blend(w)[:4]
    checked = sched.controller_at(*where, DT_S)
    sampled = sampled_controller(checked, DT_S)
    for got, want in zip(sampled, flown, strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-11 * max(1.0, np.abs(want).max()))
    assert checked.inputs == sched.structure.inputs
    assert checked.outputs == sched.structure.outputs


def test_at_a_node_the_schedule_gives_the_node_controller(nodes):
    sched = _schedule(nodes, "pitch_rate_cas")
    for k, (vt, alt) in enumerate((v, a) for v in VTS for a in ALTS):
        assert sched.controller_at(vt, alt, DT_S) is sched.controllers[k]


def test_static_gain_blend_is_the_blend_of_gains():
    from flightval.design.controller import LinearController

    def k(g):
        return LinearController(
            A=np.zeros((0, 0)), B=np.zeros((0, 2)), C=np.zeros((1, 0)), D=[[g, 2 * g]],
            measurements=("q", "alpha"), commands=("elevator",), gains={"k": g},
        )  # fmt: skip

    out = blend_controllers([k(1.0), k(3.0)], [0.25, 0.75], DT_S)
    np.testing.assert_allclose(out.D, [[2.5, 5.0]])
    assert out.gains == {"k": 2.5}


@pytest.mark.parametrize("method", ["zoh", "tustin"])
def test_continuous_inverts_discretize(method):
    rng = np.random.default_rng(3)
    a = rng.normal(size=(6, 6)) * 5 - 20 * np.eye(6)
    sys = LinearSystem(a, rng.normal(size=(6, 2)), rng.normal(size=(3, 6)), rng.normal(size=(3, 2)))
    back = continuous(discretize(sys, DT_S, method), method)
    for x, y in zip(back.matrices(), sys.matrices(), strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-9)


def test_a_pole_too_fast_for_the_sample_time_has_no_continuous_equivalent():
    ad = np.array([[-0.5]])  # a real negative discrete pole: no real logarithm
    with pytest.raises(ValueError, match="negative real axis"):
        continuous(LinearSystem(ad, [[1.0]], [[1.0]], [[0.0]], dt=DT_S))


def test_hat_weights_interpolate_and_clamp():
    g = (400.0, 500.0, 600.0)
    np.testing.assert_allclose(hat_weights(g, 450.0), [0.5, 0.5, 0.0])
    np.testing.assert_allclose(hat_weights(g, 350.0), [1.0, 0.0, 0.0])
    np.testing.assert_allclose(hat_weights(g, 700.0), [0.0, 0.0, 1.0])
    w = grid_weights(g, (0.0, 10000.0), 425.0, 2500.0)
    assert w.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(w.reshape(3, 2), np.outer([0.75, 0.25, 0], [0.75, 0.25]))
