"""Monte Carlo flies what the deterministic runs fly: the same schedule, sensor noise, rate and
gusts from the run's trims (no trim in a case), so a record with the deterministic run's seed
equals that run; and each model's gust-only run is compared with its own linear prediction."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from flightval.flightlog import read_log
from flightval.models.casadi_f16 import CasadiF16
from flightval.models.jsbsim_f16 import JSBSimF16
from flightval.models.session import ModelSession
from flightval.pipeline.design_stage import design_all
from flightval.pipeline.montecarlo_stage import monte_carlo_cases
from flightval.pipeline.progress import RunProgress
from flightval.pipeline.simulate_stage import simulate
from flightval.pipeline.trim_stage import trim_points
from flightval.replay import analyze_log
from flightval.scenario import load_scenario
from flightval.schedule.flown import ControllerSchedule
from flightval.simulate.montecarlo import run_monte_carlo

SEED = 3
SCENARIO = f"""
[scenario]
name = "mc_flies_deterministic"

[aircraft]
xcg = 0.35

[envelope]
vt_fps = [450.0, 550.0]
alt_ft = [0.0]
models = ["casadi", "jsbsim"]

[[design]]
recipe = "pitch_rate_cas"

[simulation]
models = ["casadi", "jsbsim"]
duration_s = 2.0
controller_rate_hz = 100.0
gust = "moderate"
seeds = [{SEED}]
sensor_noise = true
monte_carlo_runs = 2
points = [0]

[[simulation.command]]
kind = "step"
channel = "q"
amplitude = 0.05
start_s = 0.5
"""


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """Trims, designs and the deterministic runs of a scheduled scenario with sensor noise."""
    folder = tmp_path_factory.mktemp("mc_flies_deterministic")
    path = folder / "mc.toml"
    path.write_text(SCENARIO)
    sc = load_scenario(path)
    with ModelSession() as session, RunProgress(False) as prog:
        trimmed = trim_points(sc, ["casadi", "jsbsim"], prog, session)
        designed = design_all(sc, trimmed.points, prog)
        sims = simulate(sc, trimmed.points, designed.designs, [], folder, prog, session)
        yield sc, trimmed.points, designed.designs, sims, folder, session


#: Replay fields that name the log rather than the flight (file, seed label, run record).
_LOG_NAMES = ("path", "label", "run")


def _metrics(log_path) -> dict:
    """Replay metrics of a log without the fields that name the log."""
    out = analyze_log(read_log(log_path)).to_dict()
    return {k: v for k, v in out.items() if k not in _LOG_NAMES}


@pytest.fixture(scope="module")
def cases(run):
    sc, points, designs, _, folder, _ = run
    return monte_carlo_cases(sc, points, designs, [], folder)


def test_cases_carry_the_schedule_the_settings_and_the_trim(run, cases):
    _, points, _, _, _, _ = run
    assert [c.model for c in cases] == ["casadi", "casadi", "jsbsim", "jsbsim"]
    for c in cases:
        assert isinstance(c.controller, ControllerSchedule)
        assert c.trim is points[0].trims[c.model]
        assert c.config.sensors.noise_std  # the scenario's sensor noise
        assert c.config.dt_s == pytest.approx(0.01)
    assert cases[0].controller is cases[2].controller  # one schedule object for the point


@pytest.mark.parametrize("model", ["casadi", "jsbsim"])
def test_record_equals_the_deterministic_run_without_a_trim(run, cases, model, monkeypatch):
    """A case with the deterministic run's seed flies that run: the same log (replay metrics),
    RMS, surface peaks, final state and departure; no trim is computed for it."""
    _, _, _, sims, folder, _ = run
    (det,) = [r for r in sims.runs if r.model == model]
    case = next(c for c in cases if c.model == model)
    # Monte Carlo logs are summaries by default (simulation.monte_carlo_log): a full one here
    assert case.log_mode == "summary"
    case = replace(case, seed=SEED, log_path=str(folder / f"mc-{model}.mcap"), log_mode="full")
    counted: list[str] = []
    for cls in (CasadiF16, JSBSimF16):
        real = cls.trim

        def counting(self, condition, *a, _real=real, **kw):
            counted.append(self.name)
            return _real(self, condition, *a, **kw)

        monkeypatch.setattr(cls, "trim", counting)
    res = run_monte_carlo([case], workers=0, progress=False, session=ModelSession())
    (rec,) = res.records
    assert rec.ok, rec.error
    assert counted == []  # flown from the case's trim: no trim in the worker
    assert rec.departed == det.departed and rec.departure_reason == det.departure_reason
    ref = _metrics(det.log_path)
    assert ref == {k: v for k, v in det.metrics.items() if k not in _LOG_NAMES}
    assert _metrics(rec.log_path) == ref
    # every logged signal of the two runs, sample by sample
    mlog, dlog = read_log(rec.log_path), read_log(det.log_path)
    assert mlog.topics.keys() == dlog.topics.keys()
    for topic, fields in dlog.topics.items():
        assert mlog.topics[topic].keys() == fields.keys(), topic
        for name, values in fields.items():
            np.testing.assert_array_equal(mlog.topics[topic][name], values, err_msg=topic)
    assert rec.rms_deviation and rec.max_abs_surface_deg and rec.final_state


def test_jsbsim_runs_are_compared_with_the_jsbsim_linearisation(run):
    _, points, _, sims, _, _ = run
    by_model = {r.model: r.linear_rms for r in sims.runs}
    assert by_model["casadi"]["linear_model"] == "casadi"
    assert by_model["jsbsim"]["linear_model"] == "jsbsim", by_model["jsbsim"]
    assert "predicted_rms" in by_model["jsbsim"], by_model["jsbsim"]
    assert by_model["jsbsim"]["gust_channels"] == ["u_w", "w_w"]  # what JSBSim receives
    assert by_model["jsbsim"]["predicted_rms"] != by_model["casadi"]["predicted_rms"]
    assert "q_w" not in points[0].lins["jsbsim"].wind_inputs
