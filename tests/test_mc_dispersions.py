"""Monte Carlo over the [uncertainty] dispersions (docs/uncertainty.md, "Monte Carlo"): every
case carries its own parameter sample drawn from its seed, so a dispersed sweep is the same on
any number of workers; a sample changes the flight (the dispersed aircraft is trimmed and
flown); a dispersed aircraft that cannot be trimmed is a failed case; and the run's
side-by-side of the linear parameter box and the nonlinear runs states what its numbers say."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from flightval.abort import RunAborted, install_abort_handlers
from flightval.models.session import ModelSession
from flightval.simulate import Doublet, SimConfig
from flightval.simulate.handmade import pitch_rate_pi
from flightval.simulate.mc_records import (
    PARAMETER_SEED_CHILD,
    MonteCarloCase,
    case_parameters,
    sweep_config,
)
from flightval.simulate.mc_statistics import MetricLimit, clopper_pearson
from flightval.simulate.montecarlo import make_cases, read_records, run_case, run_monte_carlo
from flightval.trim import FlightCondition
from flightval.turbulence import child_seed
from flightval.uncertainty import Dispersion

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = FlightCondition(vt_fps=502.0, alt_ft=0.0, xcg=0.35)
DISPERSIONS = (
    Dispersion("mass", "gaussian", sigma=0.03),
    Dispersion("cm_static", "uniform", half_width=0.1),
    Dispersion("actuator_delay_s", "uniform", half_width=0.02),
    Dispersion("sensor_bias", "uniform", half_width=0.001),
)
LIMITS = (
    MetricLimit("alpha_max_deg", "alpha_max_deg", 4.0, "<=", "deg", "simulation.limits.x"),
    MetricLimit("nz_max_g", "nz_max_g", 1.1, "<=", "g", "simulation.limits.y"),
)


def _cases():
    return make_cases(
        [NOMINAL, NOMINAL.with_(alt_ft=5000.0)],
        pitch_rate_pi(),
        n_seeds=3,
        root_seed=11,
        config=SimConfig(duration_s=2.0),
        commands=(Doublet("q", 0.03, 0.5, 0.5),),
        turbulence="moderate",
        dispersions=DISPERSIONS,
    )


def test_case_samples_come_from_the_case_seed_and_size_the_delay_line_once():
    cases = _cases()
    # each case's sample is the one of its own seed (its child 2, not the gust's or noise's)
    for c in cases:
        assert c.parameters == case_parameters(DISPERSIONS, c.seed)
        assert list(c.parameters) == [d.name for d in DISPERSIONS]
    assert PARAMETER_SEED_CHILD not in (0, 1)
    assert len({c.parameters["mass"] for c in cases}) == len(cases)
    assert case_parameters(DISPERSIONS, child_seed(11, 0)) == cases[0].parameters
    # one delay line for the box's longest delay (0 + 0.02 s) in every case's settings
    assert [c.config.actuators.max_delay_s for c in cases] == [pytest.approx(0.02)] * len(cases)
    assert sweep_config(SimConfig(), DISPERSIONS[:2]) == SimConfig()


@pytest.mark.slow
def test_dispersed_sweep_is_the_same_in_process_on_two_workers_and_on_dask(tmp_path):
    import distributed

    runs = {}
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0"
    ) as cluster:
        executors = (
            ("one", {"workers": 0}),
            ("two", {"workers": 2, "batch_size": 1}),
            ("dask", {"scheduler": cluster.scheduler_address, "batch_size": 2}),
        )
        for name, kw in executors:
            path = tmp_path / f"{name}.jsonl"
            res = run_monte_carlo(_cases(), progress=False, records_path=path, limits=LIMITS, **kw)
            records = read_records(path)
            for r in records:
                r.pop("wall_time_s", None)
            runs[name] = (res, records)
    (one, rec_one), (two, rec_two), (dask, rec_dask) = runs["one"], runs["two"], runs["dask"]
    assert dask.executor.startswith("dask")
    assert one.n_ok == two.n_ok == dask.n_ok == 6
    assert rec_one == rec_two == rec_dask
    stats = json.dumps(one.statistics.to_dict())
    assert stats == json.dumps(two.statistics.to_dict()) == json.dumps(dask.statistics.to_dict())
    # the records keep the samples; the statistics say the dispersions were applied
    assert [r["parameters"] for r in rec_one] == [c.parameters for c in _cases()]
    g = one.statistics.groups[0].to_dict()["dispersions"]
    assert g == {
        "applied": True,
        "n_runs": 3,
        "parameters": [d.name for d in DISPERSIONS],
        "not_applied": [],
    }


def test_a_mass_sample_changes_the_trim_flown(tmp_path):
    with ModelSession() as session:
        model = session.model("casadi")
        nominal = model.trim(NOMINAL)
        cfg = SimConfig(duration_s=1.0)

        def fly(params):
            case = MonteCarloCase(
                "m", NOMINAL, pitch_rate_pi(), 3, config=cfg, trim=nominal, parameters=params
            )
            return run_case(case, session=session)

        recs = [fly({"mass": m}) for m in (0.9, 1.0, 1.1)]
        plain = fly({})
    assert all(r.ok for r in recs), [r.error for r in recs]
    alpha = [r.to_dict()["trim_point"]["alpha_deg"] for r in recs]
    assert alpha[0] < alpha[1] < alpha[2]  # heavier: higher trim alpha
    assert alpha[1] == pytest.approx(math.degrees(nominal.x[1]), abs=1e-6)
    assert recs[2].to_dict()["parameters"] == {"mass": 1.1}
    # the nominal sample flies the nominal aircraft
    assert recs[1].final_state == pytest.approx(plain.final_state, rel=1e-9, abs=1e-9)
    assert recs[2].final_state != pytest.approx(plain.final_state, rel=1e-6)
    assert "trim_point" not in plain.to_dict()  # undispersed records keep their shape


def test_an_untrimmable_sample_is_a_failed_case_with_its_sample():
    case = MonteCarloCase(
        "t", NOMINAL, pitch_rate_pi(), 1, config=SimConfig(duration_s=0.5),
        parameters={"thrust": 0.05},
    )  # fmt: skip
    rec = run_case(case)
    assert not rec.ok
    assert "trim of the dispersed aircraft (thrust = 0.05) did not converge" in rec.error
    assert rec.to_dict()["parameters"] == {"thrust": 0.05}


def test_a_case_that_fails_after_a_stop_was_interrupted_not_failed():
    """A signal can land in a call that turns it into an ordinary error (a C callback); once
    the process was told to stop, such a case is an interrupted run (RunAborted), never a
    failed record that would count as a flown case in the aborted statistics."""
    case = MonteCarloCase(
        "t", NOMINAL, pitch_rate_pi(), 1, config=SimConfig(duration_s=0.5),
        parameters={"thrust": 0.05},
    )  # fmt: skip
    restore = install_abort_handlers()
    try:
        with pytest.raises(RunAborted):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5.0)  # the handler raises at the next bytecode
        with pytest.raises(RunAborted) as info:
            run_case(case)
        assert "did not converge" in str(info.value.__cause__)
    finally:
        restore()
        install_abort_handlers()()  # forget the signal: later tests start unsignalled
    assert not run_case(case).ok  # unsignalled, the same case is a failed run


def test_jsbsim_applies_mass_and_lists_what_it_does_not_take():
    cfg = SimConfig(duration_s=0.5)
    recs = [
        run_case(
            MonteCarloCase(
                "j", NOMINAL, pitch_rate_pi(), 1, model="jsbsim", config=cfg, parameters=params
            )
        )
        for params in ({"mass": 1.0, "cm_static": 1.05}, {"mass": 1.1, "cm_static": 1.05})
    ]
    assert all(r.ok for r in recs), [r.error for r in recs]
    assert recs[0].parameters_not_applied == ("cm_static",)
    assert recs[1].trim_point["alpha_deg"] > recs[0].trim_point["alpha_deg"] + 0.2


def _nl(n_ok, k, per=None, departed=0, failed=0):
    lo, hi = clopper_pearson(k, n_ok)
    return {"n_ok": n_ok, "k_beyond": k, "ci95": [lo, hi], "n_failed": failed,
            "n_departed": departed, "per_limit": per or {}}  # fmt: skip


def test_agreement_statements_say_what_the_numbers_say():
    from flightval.pipeline.robustness import agreement

    covered = {"covered": True, "scale": 1.8}
    verdict, line = agreement(covered, _nl(200, 0))
    hi = clopper_pearson(0, 200)[1]
    assert verdict == "agree"
    assert line == (
        f"agree: linear says covered (scale 1.8), nonlinear: 0 of 200 runs beyond a limit, "
        f"P ≤ {hi:.2g} (95 %)"
    )
    verdict, line = agreement(covered, _nl(200, 3, {"alpha_max_deg": {"k": 3}}))
    assert verdict == "disagree" and "3 of 200 runs" in line and "alpha_max_deg 3" in line
    # the bound is sufficient, not necessary: not covered while the runs are fine
    verdict, line = agreement({"covered": False, "scale": 0.06}, _nl(100, 0, failed=2))
    assert verdict == "disagree" and "sufficient, not necessary" in line
    assert "linear says not covered (scale 0.06)" in line and "2 not flown" in line
    assert agreement({"covered": False, "scale": 0.5}, _nl(10, 10))[0] == "agree"
    assert agreement(None, _nl(10, 0))[0] == "nonlinear only"
    assert agreement(covered, _nl(0, 0))[0] == "no runs"


def test_side_by_side_counts_the_records(tmp_path):
    from flightval.pipeline.robustness import robustness

    path = tmp_path / "records.jsonl"
    rows = [
        {"ok": True, "departed": False, "metrics": {"alpha_max_deg": 3.0, "nz_max_g": 1.0}},
        {"ok": True, "departed": False, "metrics": {"alpha_max_deg": 5.0, "nz_max_g": 1.2}},
        {"ok": True, "departed": True, "metrics": {"alpha_max_deg": 3.5, "nz_max_g": 1.0}},
        {"ok": False, "error": "trim"},
    ]
    with path.open("w") as f:
        for i, r in enumerate(rows):
            r = {"index": i, "case_id": f"c{i}", "point": "p0", "model": "casadi", **r}
            f.write(json.dumps(r) + "\n")

    def v(name, passed, measured):
        return SimpleNamespace(name=name, passed=passed, measured=measured, details={})

    checks = [SimpleNamespace(point="p0", design="cas", verdicts=(
        v("parameter_box_first_order", True, 3.0), v("parameter_box_exact", True, 2.0),
        v("parameter_box_scale_first_order", True, 2.5),
        v("parameter_box_scale_exact", True, 1.8),
    ))]  # fmt: skip
    out = robustness(checks, path, LIMITS, ["mass"], 3.0)
    (row,) = out["rows"]
    nl = row["nonlinear"]
    # run 1 beyond both limits, run 2 departed: 2 of the 3 that flew; 1 failed
    assert (nl["n_ok"], nl["k_beyond"], nl["n_departed"], nl["n_failed"]) == (3, 2, 1, 1)
    assert nl["per_limit"]["alpha_max_deg"]["k"] == 1 and nl["per_limit"]["nz_max_g"]["k"] == 1
    assert nl["ci95"] == pytest.approx(list(clopper_pearson(2, 3)))
    assert nl["worst"]["case_id"] == "c1" and nl["worst"]["limit"] == "alpha_max_deg"
    assert row["linear"]["scale"] == 1.8 and row["linear"]["covered"]
    assert row["agreement"] == "disagree"
    assert row["statement"].startswith("disagree: linear says covered (scale 1.8), ")
    assert "2 of 3 runs beyond a limit" in row["statement"]


SCENARIO = """
[scenario]
name = "mc_unc"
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
duration_s = 2.0
gust = "moderate"
monte_carlo_runs = 6
monte_carlo_log = "none"
[[simulation.command]]
kind = "step"
channel = "q"
amplitude = 0.03
start_s = 0.5
[uncertainty]
[[uncertainty.parameter]]
name = "mass"
distribution = "gaussian"
sigma = 0.03
[[uncertainty.parameter]]
name = "cm_static"
half_width = 0.05
[[uncertainty.parameter]]
name = "actuator_delay_s"
half_width = 0.02
[output]
log_dir = "logs"
"""


@pytest.mark.slow
def test_run_puts_the_linear_box_beside_the_dispersed_monte_carlo(tmp_path):
    scenario = tmp_path / "mc_unc.toml"
    scenario.write_text(SCENARIO)
    proc = subprocess.run(
        [sys.executable, "-m", "flightval", "run", str(scenario), "--json", "--no-progress",
         "--log-dir", str(tmp_path / "logs")],
        capture_output=True, text=True, timeout=600, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode in (0, 1), proc.stderr[-3000:]
    result = json.loads(proc.stdout)
    mc = result["monte_carlo"]
    records = read_records(mc["records_path"])
    assert len(records) == 6 and all(r["ok"] for r in records)
    assert {tuple(r["parameters"]) for r in records} == {("mass", "cm_static", "actuator_delay_s")}
    assert len({r["trim_point"]["alpha_deg"] for r in records}) == 6  # each its own trim
    rob = mc["robustness"]
    assert rob["dispersions"] == ["mass", "cm_static", "actuator_delay_s"]
    (row,) = rob["rows"]
    assert (row["point"], row["design"], row["model"]) == (
        "vt500_h5000",
        "pitch_rate_cas",
        "casadi",
    )
    lin, nl = row["linear"], row["nonlinear"]
    box = {
        v["name"]: v
        for c in result["checks"]
        for v in c["verdicts"]
        if v["name"].startswith("parameter_box_scale")
    }
    assert lin["scale_exact"] == pytest.approx(box["parameter_box_scale_exact"]["measured"])
    assert lin["covered"] == (lin["scale"] >= 1.0)
    assert nl["n_ok"] == 6
    # the statement is the numbers'
    head = "covered" if lin["covered"] else "not covered"
    assert lin["not_in_box"] == ["actuator_delay_s"]  # simulation side: the runs only
    box_text = f"(scale {lin['scale']:.3g}; box without actuator_delay_s)"
    assert f"linear says {head} {box_text}" in row["statement"]
    assert f"{nl['k_beyond']} of 6 runs beyond a limit" in row["statement"]
    fine = nl["k_beyond"] == 0
    assert row["agreement"] == ("agree" if fine == lin["covered"] else "disagree")
    group = mc["statistics"]["groups"][0]
    assert group["dispersions"]["applied"] and group["dispersions"]["n_runs"] == 6
    html = Path(result["report"]).read_text()
    assert "Linear parameter box vs nonlinear Monte Carlo" in html
    assert row["statement"].split(",")[0] in html
