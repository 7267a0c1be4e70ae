"""The worst-case search flies the dispersed aircraft: a model parameter moves the nonlinear
margin of a fixed case (flightval.worstcase.problem, docs/worst_case.md)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from flightval.models.parameters import casadi_index
from flightval.models.session import ModelSession
from flightval.scenario import load_scenario
from flightval.worstcase.setup import build_problem

#: One envelope point, the pitch CAS, an upward 20 ft/s 1-cosine pulse of 1600 ft (fixed) and
#: the mass searched over +-10 %: the gust dips the state's (inertial) alpha, the binding
#: requirement is alpha_min (0.5 deg). A heavier aircraft trims at a higher alpha and is
#: pushed around less by the same gust, so its alpha dip stays higher: the alpha_min margin
#: must grow with the mass.
SCENARIO = """
[scenario]
name = "wc_mass"
[aircraft]
name = "f16"
xcg = 0.35
[envelope]
vt_fps = [500.0]
alt_ft = [5000.0]
models = ["casadi"]
[[design]]
recipe = "pitch_rate_cas"
[simulation]
models = ["casadi"]
duration_s = 5.0
[simulation.limits]
alpha_min_deg = 0.5
alpha_max_deg = 45.0
nz_min_g = -20.0
nz_max_g = 20.0
[[simulation.command]]
kind = "none"
[uncertainty]
[[uncertainty.parameter]]
name = "mass"
half_width = 0.1
[worst_case]
seed = 3
maxiter = 1
popsize = 4
dryden = "none"
discrete_gust_fps = [20.0, 20.0]
discrete_gust_length_ft = [1600.0, 1600.0]
discrete_gust_onset_s = [1.0, 1.0]
discrete_gust_direction_deg = [180.0, 180.0]
discrete_gust_shape = "pulse"
[output]
log_dir = "logs"
"""


@pytest.fixture(scope="module")
def mass_problem(tmp_path_factory):
    path = tmp_path_factory.mktemp("wc") / "wc_mass.toml"
    path.write_text(SCENARIO)
    sc = load_scenario(path)
    with ModelSession() as session:
        yield build_problem(sc, session), session


def test_mass_moves_the_nonlinear_alpha_margin_monotonically(mass_problem):
    problem, session = mass_problem
    assert problem.space.names == ("param:mass",)
    masses = (0.9, 0.95, 1.0, 1.05, 1.1)
    cases = [problem.space.decode([m]) for m in masses]
    runs = [problem.run(c, session) for c in cases]
    assert all(not ev.failed for ev, _, _ in runs), [ev.failure for ev, _, _ in runs]
    margin = np.array([ev.margins["worst_case_alpha_min"] for ev, _, _ in runs])
    alpha0 = np.array([res.x[0, 1] for _, res, _ in runs])
    # the run starts from the dispersed aircraft's own trim and flies it with the same p
    assert np.all(np.diff(alpha0) > 0)
    assert [res.info["parameters"][casadi_index("mass")] for _, res, _ in runs] == pytest.approx(
        list(masses)
    )
    # heavier: higher alpha_min margin, strictly, by a clear amount (measured: trim alpha
    # 2.30 .. 3.13 deg, margins -0.14 .. 0.80 deg against the 0.5 deg limit)
    assert np.all(np.diff(margin) > 0), margin
    assert margin[-1] - margin[0] > 0.1, margin
    # the nominal mass flies the nominal aircraft (p = nominal, same as no parameters)
    nominal = problem.space.decode([1.0])
    res_p = problem.fly(nominal, session)
    res_0 = problem.fly(replace(nominal, parameters={}), session)
    np.testing.assert_array_equal(res_p.x, res_0.x)
    # one compiled loop for every case
    assert len([k for k in session._cached if k[0] == "casadi_loop"]) == 1


def test_simulation_side_parameters_are_searched_through_the_run_settings(tmp_path):
    """``actuator_delay_s`` dispersed: a dimension ``param:actuator_delay_s`` over its box,
    applied by ``with_simulation_parameters`` (the delay line sized once for the box's
    longest delay, so every case flies the one compiled loop); it leaves the linearisation
    (and so the trim) alone and delays the surfaces."""
    text = SCENARIO.replace(
        "[worst_case]",
        '[[uncertainty.parameter]]\nname = "actuator_delay_s"\nhalf_width = 0.03\n\n[worst_case]',
    )
    path = tmp_path / "wc_delay.toml"
    path.write_text(text)
    with ModelSession() as session:
        problem = build_problem(load_scenario(path), session)
        assert problem.space.names == ("param:mass", "param:actuator_delay_s")
        assert problem.config.actuators.max_delay_s == pytest.approx(0.03)
        calm, late = (problem.space.decode([1.0, d]) for d in (0.0, 0.03))
        assert problem.case_config(late).command_delay_steps == 3
        assert problem.parameter_vector(late) is not None  # the mass only
        r0, r3 = problem.fly(calm, session), problem.fly(late, session)
        np.testing.assert_array_equal(r0.x[0], r3.x[0])  # same trim
        assert not np.allclose(r0.surfaces_deg, r3.surfaces_deg)
        assert len([k for k in session._cached if k[0] == "casadi_loop"]) == 1


def test_sensor_noise_is_not_a_searched_dimension(tmp_path):
    """The search flies calm sensors: a ``sensor_noise`` dispersion would be a dimension that
    cannot move the objective, so it is left out of the box (the other dispersions stay)."""
    from flightval.worstcase.setup import parameter_dimensions

    text = SCENARIO.replace(
        "[worst_case]",
        '[[uncertainty.parameter]]\nname = "sensor_noise"\nhalf_width = 0.5\n\n[worst_case]',
    )
    path = tmp_path / "wc_noise.toml"
    path.write_text(text)
    assert [d.name for d in parameter_dimensions(load_scenario(path))] == ["param:mass"]
