"""The transition flight as part of ``flightval run``: its scenario keys validated strictly
(FILE:LINE errors), its limits judged as 'transition' verdicts per ``requirements.fail_on``,
and, end to end in a subprocess, a shortened ``scenarios/envelope_transition.toml`` whose
results.json carries the limits, the verdicts and the flown path of both models and whose logs
exist.

The shortened flight: a 1 x 2 grid (400 ft/s at 0 and 3000 ft), from 400 ft/s at 1000 ft, +20
ft/s and +500 ft in 10 s of a 12 s run, moderate gusts. Its stated limits: no departure, alpha
-5 .. 25 deg, nz -3 .. 9 g, no saturation, tracking max |r - y| within 1.0 and RMS within 0.5
of each commanded change (a 10 s manoeuvre leaves the PI altitude hold a lag of about 130 ft
at 50 ft/s: the full scenario's 0.10 / 0.05 are for its 60 s transition).
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from flightval.errors import InputError
from flightval.pipeline.transition_stage import transition_verdicts
from flightval.pipeline.validate import validate_before_work
from flightval.requirements.policy import RequirementSettings, apply_policy, group_of
from flightval.scenario import load_scenario
from flightval.simulate.monitor import LimitReport, TrackingError

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "envelope_transition.toml"

SHORT = (
    "envelope.vt_fps=[400.0]",
    "envelope.alt_ft=[0.0, 3000.0]",
    "schedule.enabled=false",
    "simulation.duration_s=12.0",
    "simulation.limits.tracking_max_fraction=1.0",
    "simulation.limits.tracking_rms_fraction=0.5",
    'simulation.command=[{kind="transition", channel="vt", amplitude=20.0, start_s=1.0, '
    'width_s=10.0}, {kind="transition", channel="alt", amplitude=500.0, start_s=1.0, '
    "width_s=10.0}]",
)


def _report(**kw) -> LimitReport:
    base = dict(
        departed=False,
        departure_reason=None,
        departure_time_s=None,
        alpha_min_rad=math.radians(1.0),
        alpha_max_rad=math.radians(8.0),
        nz_min_g=0.5,
        nz_max_g=2.0,
        alpha_exceed_s=0.0,
        nz_exceed_s=0.0,
        position_saturation_s={"elevator": 0.0, "aileron": 0.0, "rudder": 0.0},
        rate_saturation_s={"elevator": 0.0, "aileron": 0.0, "rudder": 0.0},
        throttle_saturation_s=0.0,
        tracking=(TrackingError("vt", 2.0, 5.0), TrackingError("alt", 100.0, 300.0)),
        duration_s=70.0,
    )
    base.update(kw)
    return LimitReport(**base)  # type: ignore[arg-type]


def test_bundled_scenario_is_a_transition_flight():
    sc = load_scenario(SCENARIO)
    validate_before_work(sc)
    sim = sc.config.simulation
    assert sim.transition and (sim.start_vt_fps, sim.start_alt_ft) == (400.0, 1000.0)
    assert sim.autopilot.enabled and sim.jsbsim_node_trims == "own"
    assert [c.kind for c in sim.command] == ["transition", "transition"]
    assert "transition" in sc.config.requirements.fail_on
    assert "#NEW" not in SCENARIO.read_text()


@pytest.mark.parametrize(
    ("sets", "key", "words"),
    [
        ({"simulation.start_vt_fps": 700.0}, "simulation.start_vt_fps", "outside the schedule"),
        ({"simulation.start_alt_ft": -50.0}, "simulation.start_alt_ft", "outside the schedule"),
        ({"simulation.points": [0]}, "simulation.points", "start condition"),
        ({"simulation.monte_carlo_runs": 2}, "simulation.monte_carlo_runs", "Monte Carlo"),
        ({"simulation.scheduled": False}, "simulation.scheduled", "gain schedule"),
        ({"simulation.limits.alpha_max_deg": -6.0}, "simulation.limits.alpha_max_deg", "above"),
        ({"simulation.limits.nz_max_g": -4.0}, "simulation.limits.nz_max_g", "above"),
        ({"simulation.autopilot.altitude_hold": False}, "simulation.command[1].channel", "'alt'"),
        ({"simulation.autopilot.enabled": False}, "simulation.command[0].channel", "'vt'"),
        ({"simulation.start_vt_fps": 0.0}, "simulation.autopilot.enabled", "without a transition"),
        ({"simulation.command[0].blend_s": 40.0}, "simulation.command[0].blend_s", "half"),
    ],
)
def test_transition_keys_are_validated_with_the_key_named(sets, key, words):
    sc = load_scenario(SCENARIO, sets)
    with pytest.raises(InputError) as err:
        validate_before_work(sc)
    msg = str(err.value)
    assert f"key '{key}'" in msg and words in msg and "allowed:" in msg, msg


def test_transition_keys_out_of_range_stop_at_their_line(tmp_path):
    text = SCENARIO.read_text()
    for old, new, key in (
        ("gamma_bandwidth = 0.5", "gamma_bandwidth = 3.0", "simulation.autopilot.gamma_bandwidth"),
        ('jsbsim_node_trims = "own"', 'jsbsim_node_trims = "mine"', "simulation.jsbsim_node_trims"),
        ('channel = "vt"', 'channel = "speed"', "simulation.command[0].channel"),
    ):
        bad = tmp_path / "bad.toml"
        bad.write_text(text.replace(old, new))
        line = next(i for i, t in enumerate(text.splitlines(), 1) if old in t)
        with pytest.raises(InputError, match=rf"bad.toml:{line}: key '{re.escape(key)}'"):
            validate_before_work(load_scenario(bad))


def test_other_scenarios_keep_their_behaviour():
    """No bundled scenario but the transition one asks for a transition flight (the defaults
    leave the point runs as they were)."""
    for path in sorted((ROOT / "scenarios").glob("*.toml")):
        sim = load_scenario(path).config.simulation
        if path != SCENARIO:
            assert not sim.transition and not sim.autopilot.enabled, path
            assert all(c.kind != "transition" and c.blend_s == 0.0 for c in sim.command)


def test_limit_verdicts_name_their_limit_and_follow_fail_on():
    sc = load_scenario(SCENARIO)
    changes = {"vt": 200.0, "alt": 8000.0}
    ok = transition_verdicts(_report(), changes, sc)
    names = {v.name for v in ok}
    assert {"transition_departure_s", "transition_alpha_max_deg", "transition_nz_min_g",
            "transition_rate_saturation_s_elevator", "transition_throttle_saturation_s",
            "transition_tracking_max_alt", "transition_tracking_rms_vt"} <= names  # fmt: skip
    assert all(v.passed for v in ok)
    assert all(group_of(v.name) == "transition" for v in ok)
    assert all(
        v.source.startswith("simulation.limits.") or v.name == "transition_departure_s" for v in ok
    )
    track = next(v for v in ok if v.name == "transition_tracking_max_alt")
    assert track.required == pytest.approx(0.10 * 8000.0) and track.unit == "ft"
    # breaches: alpha above 25 deg, a departure, the rudder at its rate limit for 0.1 s
    bad = _report(
        alpha_max_rad=math.radians(26.0),
        departed=True,
        departure_reason="alpha out of the data range",
        departure_time_s=30.0,
        rate_saturation_s={"elevator": 0.0, "aileron": 0.0, "rudder": 0.1},
    )
    failed = {v.name: v for v in transition_verdicts(bad, changes, sc) if not v.passed}
    assert set(failed) == {
        "transition_alpha_max_deg",
        "transition_departure_s",
        "transition_rate_saturation_s_rudder",
    }
    assert failed["transition_alpha_max_deg"].margin == pytest.approx(-1.0)
    # per fail_on: FAIL with 'transition' in it (on every model), WARN without
    v = failed["transition_alpha_max_deg"].at(point="p", model="jsbsim")
    strict = RequirementSettings(fail_on=("transition",))
    assert apply_policy(v, strict).status == "FAIL"
    relaxed = apply_policy(v, RequirementSettings())
    assert relaxed.status == "WARN" and "fail_on" in relaxed.note


def test_run_flies_the_transition_on_both_models(tmp_path):
    args = ["run", str(SCENARIO), "--json", "--no-progress", "--log-dir", str(tmp_path)]
    for s in SHORT:
        args += ["--set", s]
    proc = subprocess.run(
        [sys.executable, "-m", "flightval", *args], capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    result = json.loads(proc.stdout)
    assert result["passed"]
    sims = result["simulations"]
    assert [s["model"] for s in sims] == ["casadi", "jsbsim"]
    for s in sims:
        assert s["point"] == "transition_from_vt400_h1000" and not s["departed"]
        lim = s["limits"]
        assert lim["within_limits"] and lim["changes"] == {"vt": 20.0, "alt": 500.0}
        assert {t["channel"] for t in lim["tracking"]} == {"vt", "alt"}
        path = lim["path"]
        assert len(path["vt_fps"]) == len(path["alt_ft"]) == len(path["t_s"]) == 24
        assert path["alt_ft"][0] == pytest.approx(1000.0, abs=5.0)
        assert path["alt_ft"][-1] > 1300.0  # climbed
        names = {v["name"] for v in s["limit_verdicts"]}
        assert {"transition_departure_s", "transition_tracking_max_alt"} <= names
        assert all(v["status"] == "PASS" for v in s["limit_verdicts"])
        assert Path(s["log_path"]).exists() and s["log_path"] in result["logs"]
    judged = [v for v in result["verdicts"] if v["name"].startswith("transition_")]
    assert {v["model"] for v in judged} == {"casadi", "jsbsim"}
    assert all(v["source"] for v in judged)
    # the report draws the path over each model's envelope map
    run_dir = Path(result["run_dir"])
    for model in ("casadi", "jsbsim"):
        assert (run_dir / "figures" / f"envelope_map_{model}.png").exists()
    assert "Transition flights" in Path(result["report"]).read_text()
