"""The linear prediction of a calm-air command response against the nonlinear CasADi run.

At a small command (0.01 rad/s pitch-rate step, 0.02 rad bank doublet) the nonlinear closed
loop stays close to its linearisation, so the sampled linear loop
(``flightval.simulate.linear_check.linear_command_response``) must reproduce the nonlinear
response's deviations from trim to a few per cent of their peak: an independent computation of
the same closed loop (the compiled CasADi loop integrates the nonlinear equations with RK4).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from flightval.models.session import ModelSession
from flightval.pipeline.common import scenario_commands, sim_config, sim_controller
from flightval.pipeline.design_stage import design_all
from flightval.pipeline.progress import RunProgress
from flightval.pipeline.trim_stage import trim_points
from flightval.scenario import load_scenario
from flightval.simulate.config import SensorSpec
from flightval.simulate.linear_check import linear_command_response
from flightval.simulate.runner import simulate_casadi

SCENARIO = """
[scenario]
name = "linear_command"

[envelope]
vt_fps = [500.0]
alt_ft = [0.0]

[[design]]
recipe = "pitch_rate_cas"

[[design]]
recipe = "lateral_ltr"

[simulation]
models = ["casadi"]
duration_s = 6.0

[[simulation.command]]
kind = "step"
channel = "q"
amplitude = 0.01
start_s = 0.5

[[simulation.command]]
kind = "doublet"
channel = "phi"
amplitude = 0.02
start_s = 1.0
width_s = 2.0
"""

#: Largest deviation difference allowed, as a fraction of the nonlinear deviation's peak.
TOLERANCE = {"q": 0.01, "phi": 0.01, "alpha": 0.02, "nz": 0.05, "beta": 0.10}
#: Log field of each predicted signal.
FIELD = {"q": "q_rps", "alpha": "alpha_rad", "phi": "phi_rad", "beta": "beta_rad"}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    path = tmp_path_factory.mktemp("linear_command") / "s.toml"
    path.write_text(SCENARIO)
    sc = load_scenario(path)
    with ModelSession() as session, RunProgress(False) as prog:
        point = trim_points(sc, ["casadi"], prog, session).points[0]
        designs = design_all(sc, [point], prog).designs
        ctrl = sim_controller(sc, designs, 0)
        cfg = replace(sim_config(sc, ctrl.measurements), sensors=SensorSpec())
        commands = scenario_commands(sc)
        linear = linear_command_response(point.lins["casadi"], ctrl, cfg, commands)
        model = session.model("casadi", sc.config.aircraft.name)
        res = simulate_casadi(
            model, point.trims["casadi"], ctrl, cfg, commands=commands, session=session
        )
    channels = res.channels()
    nonlinear = {s: channels["/aircraft/state"][f] for s, f in FIELD.items()}
    nonlinear["nz"] = channels["/aircraft/outputs"]["nz_g"]
    return linear, nonlinear, cfg


def test_prediction_starts_at_the_trim_and_has_every_sample(runs) -> None:
    linear, nonlinear, cfg = runs
    assert set(linear) == set(TOLERANCE)
    for name, pred in linear.items():
        assert pred.shape == (cfg.n_steps,)
        assert pred[0] == pytest.approx(nonlinear[name][0], abs=1e-9)


@pytest.mark.parametrize("name", sorted(TOLERANCE))
def test_linear_prediction_follows_the_nonlinear_run(runs, name) -> None:
    linear, nonlinear, _ = runs
    dev_nl = nonlinear[name] - nonlinear[name][0]
    dev_lin = linear[name] - linear[name][0]
    peak = float(np.max(np.abs(dev_nl)))
    assert peak > 0.0
    assert float(np.max(np.abs(dev_nl - dev_lin))) <= TOLERANCE[name] * peak
