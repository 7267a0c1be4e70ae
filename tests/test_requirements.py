"""Requirements and verdicts: the verdict contract, the scenario policy, the calm-air command
response, and whole runs that must say no (subprocesses, real models)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flightval.requirements.policy import RequirementSettings, apply_policy, group_of
from flightval.requirements.response import (
    command_response_verdicts,
    gust_response_verdicts,
    surface_peaks,
)
from flightval.requirements.verdict import judge

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
VERDICT_FIELDS = {
    "name",
    "passed",
    "required",
    "measured",
    "unit",
    "margin",
    "requirement",
    "source",
    "severity",
}


def test_judge_margin_sign_nan_and_inf():
    at_least = judge("x", 50.0, 45.0, ">=", "deg", "pm >= 45", "src")
    assert at_least.passed and at_least.margin == pytest.approx(5.0)
    at_most = judge("y", 0.12, 0.10, "<=", "s", "tau <= 0.1", "src")
    assert not at_most.passed and at_most.margin == pytest.approx(-0.02)
    assert at_most.status == "FAIL" and at_most.fails_run
    edge = judge("z", 0.10, 0.10, "<=", "s", "tau <= 0.1", "src")
    assert edge.passed and edge.margin == 0.0
    nothing = judge("n", math.nan, 1.0, ">=", "-", "r", "s")
    assert not nothing.passed and math.isnan(nothing.margin)
    infinite = judge("g", math.inf, 6.0, ">=", "dB", "gm", "s")
    d = infinite.to_dict()
    assert infinite.passed and d["measured"] is None and d["measured_text"] == "inf"
    assert VERDICT_FIELDS <= set(d)
    with pytest.raises(ValueError):
        judge("bad", 1.0, 1.0, ">", "-", "r", "s")  # type: ignore[arg-type]


def test_policy_groups_and_severities():
    s = RequirementSettings()
    assert group_of("margin_phase_input_elevator") == "margins"
    assert group_of("disk_margin_output_gain") == "disk_margins"
    assert group_of("fq_level") == "fq_level" and group_of("fq_cap") == "flying_qualities"
    assert group_of("flexible_mode_output") == "bounds"
    assert group_of("model_form_output") == "model_form"
    bad_pm = judge("margin_phase_input_elevator", 30.0, 45.0, ">=", "deg", "r", "s")
    assert apply_policy(bad_pm.at(model="casadi"), s).severity == "fail"
    on_jsbsim = apply_policy(bad_pm.at(model="jsbsim"), s)
    assert on_jsbsim.severity == "warn" and on_jsbsim.status == "WARN"
    assert "judged_models" in on_jsbsim.note
    bad_cap = judge("fq_cap", 5.0, 3.6, "<=", "g^-1 s^-2", "r", "s").at(model="casadi")
    warned = apply_policy(bad_cap, s)
    assert warned.severity == "warn" and "fail_on" in warned.note
    strict = RequirementSettings(fail_on=("flying_qualities",))
    assert apply_policy(bad_cap, strict).severity == "fail"
    unstable = judge("closed_loop_stability", 0.3, 0.0, "<=", "1/s", "r", "s")
    assert apply_policy(unstable, RequirementSettings(fail_on=())).severity == "fail"
    mf = judge("model_form_output", -3.0, 0.0, ">=", "dB", "r", "s")
    assert apply_policy(mf, s).severity == "warn"
    assert apply_policy(mf, RequirementSettings(model_form_required=True)).severity == "fail"


def test_command_response_verdicts_from_step_metrics():
    tracking = [
        {
            "channel": "q_rps",
            "reference_initial": 0.0,
            "reference_final": 0.1,
            "rise_time_s": 0.6,
            "overshoot_pct": 40.0,
            "settling_time_s": None,
            "steady_state_error": 0.002,
        },
        {"channel": "phi_rad", "rise_time_s": None},
    ]
    vs = {v.name: v for v in command_response_verdicts(tracking, ["q_rps"], RequirementSettings())}
    assert set(vs) == {
        "command_rise_time_s_q_rps",
        "command_overshoot_pct_q_rps",
        "command_settling_time_s_q_rps",
        "command_steady_state_error_q_rps",
    }
    assert vs["command_rise_time_s_q_rps"].passed
    assert not vs["command_overshoot_pct_q_rps"].passed
    assert vs["command_overshoot_pct_q_rps"].margin == pytest.approx(30.0 - 40.0)
    assert not vs["command_settling_time_s_q_rps"].passed  # never settled: nan fails
    assert vs["command_steady_state_error_q_rps"].measured == pytest.approx(0.02)


def test_gust_response_peaks_against_actuator_limits():
    t = np.arange(0.0, 1.0, 0.01)
    elevator = 5.0 * np.sin(2 * np.pi * t)  # peak 5 deg, peak rate 2π·5 ≈ 31.4 deg/s
    peaks = surface_peaks(t, {"elevator": elevator})
    assert peaks["elevator"][0] == pytest.approx(5.0, rel=1e-3)
    assert peaks["elevator"][1] == pytest.approx(2 * np.pi * 5.0, rel=2e-3)
    s = RequirementSettings(surface_rate_max_frac=0.5, gust_rms_q_max_rps=0.01)
    vs = {
        v.name: v
        for v in gust_response_verdicts(
            {"q_rps": 0.02}, peaks, {"elevator": 25.0}, {"elevator": 60.0}, s
        )
    }
    assert vs["gust_response_peak_elevator"].passed
    assert not vs["gust_response_peak_rate_elevator"].passed  # 31.4 > 0.5 * 60
    assert not vs["gust_response_rms_q_rps"].passed
    assert "gust_response_rms_alpha_rad" not in vs  # no limit set: not judged


# ------------------------------------------------------------------------------------------
# Whole runs (subprocesses)
# ------------------------------------------------------------------------------------------


def run(scenario: Path, tmp_path: Path, *sets: str) -> tuple[int, dict]:
    args = [sys.executable, "-m", "flightval", "run", str(scenario), "--json", "--no-progress"]
    args += ["--log-dir", str(tmp_path)]
    for s in sets:
        args += ["--set", s]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert proc.stdout.count("\n") == 1, proc.stdout[-2000:] + proc.stderr[-2000:]
    return proc.returncode, json.loads(proc.stdout)


def _check_verdict_shape(result: dict) -> None:
    assert result["verdicts"], "a run judges requirements"
    for v in result["verdicts"]:
        assert VERDICT_FIELDS <= set(v), v
        assert v["severity"] in ("fail", "warn")
        assert v["status"] == ("PASS" if v["passed"] else v["severity"].upper())
        if v["margin"] is not None:
            assert (v["margin"] >= 0) == v["passed"], v
    saved = json.loads((Path(result["run_dir"]) / "results.json").read_text())
    assert len(saved["verdicts"]) == len(result["verdicts"])


@pytest.mark.slow
def test_a_poor_pitch_cas_fails_with_the_requirements_named(tmp_path):
    """The issue's gains (k_α, k_q, k_I) = (-0.0807, -0.15, 2.5): about 14° of phase margin at
    the elevator and ~70 % calm-air overshoot. The run must say no and say why."""
    code, res = run(
        SCENARIOS / "pitch_rate_cas_fixed_gains.toml",
        tmp_path,
        "design[0].params.gains=[-0.0807, -0.15, 2.5]",
        "simulation.models=['casadi']",
        "simulation.seeds=[1]",
        "simulation.duration_s=10.0",
    )
    assert code == 1 and not res["passed"]
    _check_verdict_shape(res)
    failed = {(v["name"], v["model"]) for v in res["failed_requirements"]}
    assert ("margin_phase_input_elevator", "casadi") in failed
    assert ("disk_margin_input_phase", "casadi") in failed
    assert ("fq_level", "casadi") in failed
    pm = next(
        v
        for v in res["verdicts"]
        if v["name"] == "margin_phase_input_elevator" and v["model"] == "casadi"
    )
    assert 10.0 < pm["measured"] < 17.0 and pm["margin"] < -25.0
    assert "MIL-F-9490D" in pm["source"]
    assert any("margin_phase_input_elevator" in f for f in res["failures"])
    calm = res["simulations"][0]["command_response"]
    assert calm["overshoot_pct"] > 50.0  # the calm-air step is the controller's, not the gust's
    over = next(v for v in res["verdicts"] if v["name"] == "command_overshoot_pct_q_rps")
    assert over["status"] == "WARN" and over["measured"] == pytest.approx(calm["overshoot_pct"])


@pytest.mark.slow
def test_book_gains_report_margins_levels_and_poles(tmp_path):
    """Stevens & Lewis's gains: closed-loop poles -3.26 ± 2.83j, -1.02, -10.67, -14.09
    (the book's Example 5.5-x) are reported, with their margins and Level."""
    code, res = run(
        SCENARIOS / "pitch_rate_cas_fixed_gains.toml",
        tmp_path,
        "simulation.seeds=[1]",
        "simulation.duration_s=5.0",
    )
    assert code == 0, res["failures"]
    _check_verdict_shape(res)
    (design,) = res["designs"]["pitch_rate_cas"].values()

    def order(z: complex) -> tuple[float, float]:
        return (z.real, z.imag)

    got = sorted((complex(p["real"], p["imag"]) for p in design["poles"]), key=order)
    want = sorted([-3.26 + 2.83j, -3.26 - 2.83j, -1.02, -10.67, -14.09], key=order)
    assert np.allclose(got, want, atol=0.02)
    names = {v["name"] for v in res["verdicts"]}
    assert {"margin_gain_input_elevator", "margin_phase_output_q", "disk_margin_output_gain"} <= (
        names
    )
    levels = {v["model"]: v["measured"] for v in res["verdicts"] if v["name"] == "fq_level"}
    assert levels["casadi"] == 1
    fq = next(f for f in res["flying_qualities"] if f["model"] == "casadi")
    assert fq["loes"]["mismatch"] < 10.0 and fq["loes"]["good_fit"]
    # LOES of the book's loop: its dominant pair (ωn 4.32 rad/s, ζ 0.755) within 10 %.
    assert fq["loes"]["wn_rps"] == pytest.approx(4.32, rel=0.1)
    assert fq["loes"]["zeta"] == pytest.approx(0.755, rel=0.1)
    report = Path(res["report"]).read_text()
    assert "Envelope map" in report and "-3.26 ± 2.83j" in report


def test_bad_requirement_values_are_file_line_errors(tmp_path):
    text = (SCENARIOS / "pitch_rate_cas.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text + '\n[requirements]\nflight_phase = "D"\n')
    proc = subprocess.run(
        [sys.executable, "-m", "flightval", "run", str(bad), "--log-dir", str(tmp_path / "l")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "bad.toml:" in proc.stderr and "requirements.flight_phase" in proc.stderr
    assert "A, B, C" in proc.stderr or "A | B | C" in proc.stderr or "'A'" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "l").exists()


@pytest.mark.slow
def test_a_poor_turn_coordinator_fails_with_the_requirements_named(tmp_path):
    """The LTR recipe's own margin gate relaxed and a poor recovery (ρ = 1) forced: the run's
    requirement check must still say no at the actuators and at the sensors."""
    code, res = run(
        SCENARIOS / "model_reduction.toml",
        tmp_path,
        "design[0].params.rhos=[1.0]",
        "design[0].params.max_error=10.0",
        "design[0].params.gain_margin_db=0.5",
        "design[0].params.phase_margin_deg=5.0",
        "design[0].params.disk_margin_alpha=0.05",
    )
    assert code == 1 and not res["passed"]
    _check_verdict_shape(res)
    failed = {v["name"] for v in res["failed_requirements"] if v["model"] == "casadi"}
    assert {"margin_phase_input_aileron", "margin_phase_output_phi"} <= failed
    assert {"disk_margin_input_gain", "disk_margin_output_gain"} <= failed
    # The bundled design (the recipe's defaults) meets the same requirements.
    code_ok, ok = run(SCENARIOS / "model_reduction.toml", tmp_path)
    assert code_ok == 0 and not ok["failed_requirements"], ok["failures"]
