"""The segment test of a schedule pair: ρ(T_i Δ) < 1 keeps every plant between two nodes stable
with node i's controller, where the σ bound is too conservative for an ill-conditioned plant."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

import flightval as fv
from flightval.lti import LinearSystem, close_loop
from flightval.schedule.check import bound_check
from flightval.schedule.points import node_from_design

W = np.logspace(-2, 3, 80)


@pytest.fixture(scope="module")
def lateral_nodes():
    f16 = fv.get_model("casadi")
    out = {}
    for vt in (400.0, 450.0):
        trim = f16.trim(fv.FlightCondition(vt_fps=vt, alt_ft=0.0, xcg=0.35))
        lin = f16.linearize(trim)
        out[vt] = node_from_design(f16, 0.35, lin, fv.design_recipe("lateral_ltr", lin))
    return out


def _segment_plant(gi: LinearSystem, gj: LinearSystem, t: float) -> LinearSystem:
    """(1 - t) G_i + t G_j as one state-space system (the plants the pair interpolates)."""
    return LinearSystem(
        scipy.linalg.block_diag(gi.A, gj.A),
        np.vstack([gi.B, gj.B]),
        np.hstack([(1 - t) * gi.C, t * gj.C]),
        (1 - t) * gi.D + t * gj.D,
        (*gi.states, *(f"{s}_j" for s in gj.states)),
        gi.inputs,
        gi.outputs,
    )


def test_lateral_pair_fails_the_sigma_bound_and_passes_the_segment_test(lateral_nodes):
    a, b = lateral_nodes[400.0], lateral_nodes[450.0]
    res = bound_check(a.plant, a.controller, b.plant, W)
    assert res["kind"] == "multiplicative"
    assert not res["exact"]["passed"]  # σ_max(T) m > 1 at low frequency (ill-conditioned G)
    assert res["segment_exact"]["passed"] and res["segment_first_order"]["passed"]
    assert res["segment_exact"]["worst_margin_db"] > 3.0


def test_every_plant_of_the_segment_is_stable_with_the_node_controller(lateral_nodes):
    """Brute force over the segment, independent of the test's algebra."""
    a, b = lateral_nodes[400.0], lateral_nodes[450.0]
    for t in np.linspace(0.0, 1.0, 21):
        loop = close_loop(_segment_plant(a.plant, b.plant, float(t)), a.controller)
        assert loop.stable, t


def test_segment_spectral_radius_never_exceeds_the_sigma_product(lateral_nodes):
    a, b = lateral_nodes[400.0], lateral_nodes[450.0]
    res = bound_check(a.plant, a.controller, b.plant, W)
    sigma = res["exact"]["worst_margin_db"]
    rho = res["segment_exact"]["worst_margin_db"]
    assert rho >= sigma
