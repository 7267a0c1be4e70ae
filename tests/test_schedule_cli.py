"""``flightval schedule`` through real subprocesses: JSON on stdout, exit codes 0 / 1 / 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

SCENARIO = """
[scenario]
name = "{name}"

[envelope]
vt_fps = [{vts}]
alt_ft = [0.0]

[[design]]
recipe = "{recipe}"

[schedule]
enabled = true
refine = {refine}
nonsquare_rule = "{rule}"
"""


def _write(tmp_path: Path, name="sched", vts="500.0, 700.0", recipe="pitch_rate_cas",
           refine="false", rule="exact", extra="") -> Path:  # fmt: skip
    path = tmp_path / f"{name}.toml"
    text = SCENARIO.format(name=name, vts=vts, recipe=recipe, refine=refine, rule=rule)
    path.write_text(text + extra, encoding="utf-8")
    return path


def _run(*args: str | Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "flightval", "schedule", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.mark.slow
def test_passing_schedule_exits_0_with_one_json_object(tmp_path):
    out = tmp_path / "out"
    proc = _run(_write(tmp_path), "--json", "--out", out)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)  # exactly one JSON object
    assert data["passed"] is True
    (sched,) = data["schedules"]
    assert sched["recipe"] == "pitch_rate_cas" and sched["n_pairs"] == 2
    assert (out / "schedule_pitch_rate_cas_margins.png").is_file()
    assert (out / "schedule_pitch_rate_cas.json").is_file()


@pytest.mark.slow
def test_failing_check_exits_1_and_prints_the_pair_table(tmp_path):
    # the additive bound must pass too, and VT 500-700 is too coarse for it without refinement
    proc = _run(_write(tmp_path, rule="additive"), "--out", tmp_path / "o", "--workers", "1")
    assert proc.returncode == 1, proc.stderr
    assert "pitch_rate_cas (xcg 0.35): FAIL" in proc.stdout
    assert "plant VT/alt" in proc.stdout and "unresolved: VT 500-700 ft/s" in proc.stdout
    result = json.loads((tmp_path / "o" / "schedule_pitch_rate_cas_result.json").read_text())
    assert result["passed"] is False and result["n_pairs_failed"] >= 1


@pytest.mark.parametrize(
    ("kwargs", "args", "needle"),
    [
        ({"recipe": "no_such_recipe"}, (), "no_such_recipe"),
        ({"rule": "sometimes"}, (), "nonsquare_rule"),
        ({}, ("--workers", "0"), "--workers"),
        ({"extra": "\n[design.params]\nbogus = 1\n"}, (), "bogus"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, kwargs, args, needle):
    path = _write(tmp_path, **kwargs)
    proc = _run(path, "--json", *args)
    assert proc.returncode == 2, proc.stderr
    assert needle in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert json.loads(proc.stdout)["exit_code"] == 2


def test_missing_scenario_file_exits_2(tmp_path):
    proc = _run(tmp_path / "nope.toml", "--json")
    assert proc.returncode == 2
    assert "nope.toml" in proc.stderr


@pytest.mark.slow
def test_unscheduled_designs_are_not_schedule_checked(tmp_path):
    """A [[design]] with scheduled = false (flown per point) is left out, as in flightval run;
    a scenario with nothing to schedule is bad input."""
    extra = '\n[[design]]\nrecipe = "lateral_ltr"\nscheduled = false\n'
    proc = _run(_write(tmp_path, extra=extra), "--json", "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    assert [s["recipe"] for s in json.loads(proc.stdout)["schedules"]] == ["pitch_rate_cas"]
    only_lateral = tmp_path / "lateral_only.toml"
    text = SCENARIO.format(
        name="lat", vts="500.0", recipe="lateral_ltr", refine="false", rule="exact"
    )
    only_lateral.write_text(text.replace('"lateral_ltr"', '"lateral_ltr"\nscheduled = false'))
    proc = _run(only_lateral, "--json")
    assert proc.returncode == 2 and "no [[design]] to schedule" in json.loads(proc.stdout)["error"]


def test_set_overrides_scenario_keys_like_run(tmp_path):
    """``flightval schedule`` takes ``--set`` as ``flightval run`` does (one CLI convention)."""
    path = _write(tmp_path)
    r = _run(path, "--set", "envelope.vt_fps=[450.0, 550.0]", "--out", tmp_path / "o", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["schedules"][0]["grid"]["vt_fps"] == [450.0, 550.0]


def test_set_with_an_unknown_key_is_refused_before_work(tmp_path):
    path = _write(tmp_path)
    r = _run(path, "--set", "schedule.nope=1", "--out", tmp_path / "o", "--json")
    assert r.returncode == 2
    err = json.loads(r.stdout)["error"]
    assert "(--set)" in err and "schedule.nope" in err and "allowed:" in err
    assert not (tmp_path / "o").exists()
