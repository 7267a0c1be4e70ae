"""``flightval trim`` and ``flightval linearize`` through real subprocesses (docs/architecture.md
contract)."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys

import numpy as np
import pytest

from flightval.aircraft import resolve_aircraft_dir

NOMINAL = ["--aircraft", "f16", "--model", "casadi", "--vt", "502", "--alt", "0", "--xcg", "0.35"]


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "flightval", *args], capture_output=True,
                          text=True, timeout=120)  # fmt: skip


def test_trim_json():
    proc = run("trim", *NOMINAL, "--json")
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)  # exactly one JSON object on stdout
    assert d["converged"] is True
    assert set(d["controls"]) == {"throttle", "elevator", "aileron", "rudder"}
    assert list(d["state"])[:3] == ["vt", "alpha", "beta"]
    assert d["units"]["alpha"] == "rad" and d["units"]["elevator"] == "deg"
    # Table 3.6-3, xcg 0.35: throttle 0.1385, elevator -0.7588 deg, alpha 0.03691 rad
    assert d["controls"]["throttle"] == pytest.approx(0.1385, abs=5e-5)
    assert d["controls"]["elevator"] == pytest.approx(-0.7588, abs=5e-5)
    assert d["state"]["alpha"] == pytest.approx(0.03691, abs=5e-6)
    assert d["condition"]["kind"] == "level"


def test_linearize_json():
    proc = run("linearize", *NOMINAL, "--json")
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    assert d["converged"] is True and "nz" in d["outputs"]
    a = np.array(d["A"])
    assert a.shape == (13, 13) and np.array(d["B"]).shape == (13, 4)
    assert np.array(d["C"]).shape == (17, 13) and np.array(d["D"]).shape == (17, 4)
    assert np.array(d["wind_inputs"]["Bw"]).shape == (13, 6)
    idx = [d["states"].index(s) for s in ("vt", "alpha", "theta", "q")]
    # published A row 1 at the nominal point (5 significant digits)
    np.testing.assert_allclose(a[0, idx], [-1.9311e-2, 8.8158, -32.17, -0.57499], rtol=1e-4)
    names = {m["name"] for m in d["modes"]}
    assert {"short period", "phugoid", "roll", "spiral", "dutch roll"} <= names


def test_linearize_human_table():
    proc = run("linearize", *NOMINAL)
    assert proc.returncode == 0, proc.stderr
    assert "short period" in proc.stdout and "dutch roll" in proc.stdout
    assert "throttle" in proc.stdout and "converged: True" in proc.stdout


def test_turn_and_pull_up_flags():
    proc = run("trim", "--vt", "502", "--alt", "0", "--xcg", "0.30", "--turn-rate",
               str(math.degrees(0.3)), "--json")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    assert d["state"]["phi"] == pytest.approx(1.367, abs=5e-4)  # Table 3.6-3 turn
    pull = ["trim", "--vt", "502", "--alt", "0", "--xcg", "0.30", "--pull-up-rate",
            str(math.degrees(0.3)), "--json"]  # fmt: skip
    capped = run(*pull)
    assert capped.returncode == 1
    d = json.loads(capped.stdout)
    assert d["converged"] is False and "throttle at its upper limit" in d["reason"]
    lifted = run(*pull, "--allow-throttle-above-one")
    assert lifted.returncode == 0, lifted.stderr
    assert json.loads(lifted.stdout)["controls"]["throttle"] == pytest.approx(1.023, abs=5e-4)


def test_infeasible_trim_exits_1():
    proc = run("linearize", "--vt", "100", "--alt", "0", "--xcg", "0.35", "--json")
    assert proc.returncode == 1
    d = json.loads(proc.stdout)
    assert d["converged"] is False
    assert "largest residual" in d["reason"] and "elevator at its upper limit" in d["reason"]
    assert "A" not in d
    assert "trim not converged" in proc.stderr


@pytest.mark.parametrize(("args", "needle"), [
    (["--vt", "-5", "--alt", "0"], "--vt"),
    (["--vt", "502", "--alt", "0", "--xcg", "1.5"], "--xcg"),
    (["--vt", "abc", "--alt", "0"], "--vt"),
    (["--vt", "502", "--alt", "0", "--model", "xplane"], "casadi, jsbsim"),
    (["--vt", "502", "--alt", "0", "--aircraft", "no-such-jet"], "no-such-jet"),
    (["--vt", "502", "--alt", "0", "--turn-rate", "5", "--pull-up-rate", "5"], "not allowed"),
])  # fmt: skip
def test_bad_input_exits_2(args, needle):
    proc = run("trim", *args, "--json")
    assert proc.returncode == 2
    err_lines = proc.stderr.strip().splitlines()
    assert len(err_lines) == 1 and needle in err_lines[0]
    assert "error" in json.loads(proc.stdout)


def test_aircraft_folder_by_path(tmp_path):
    folder = tmp_path / "f16copy"
    shutil.copytree(resolve_aircraft_dir("f16"), folder)
    proc = run("trim", "--aircraft", str(folder), "--vt", "502", "--alt", "0", "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["controls"]["throttle"] == pytest.approx(0.1385, abs=5e-5)
