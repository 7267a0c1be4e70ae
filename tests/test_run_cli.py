"""End to end: ``flightval run`` on every bundled scenario, as a user runs it (subprocesses).

Sizes are reduced with ``--set`` (same code path as the full scenarios): shorter runs, fewer
points. Each test checks the exit status, the one JSON object on stdout, the report folder and
the MCAP logs (read back with the standard reader).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from flightval.pipeline.results import RESULTS_FORMAT_VERSION

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"


def flightval(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "flightval", *args],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=cwd,
    )


def run_json(
    scenario: Path, tmp_path: Path, *sets: str, extra: tuple[str, ...] = ()
) -> tuple[int, dict]:
    args = ["run", str(scenario), "--json", "--no-progress", "--log-dir", str(tmp_path), *extra]
    for s in sets:
        args += ["--set", s]
    proc = flightval(*args)
    assert proc.stdout.count("\n") == 1, proc.stdout[-2000:] + proc.stderr[-2000:]
    return proc.returncode, json.loads(proc.stdout)


def assert_report_folder(result: dict) -> None:
    run_dir = Path(result["run_dir"])
    assert (run_dir / "results.json").exists()
    saved = json.loads((run_dir / "results.json").read_text())
    assert saved["passed"] == result["passed"]
    assert saved["format_version"] == result["format_version"] == RESULTS_FORMAT_VERSION == 2
    report = Path(result["report"])
    assert report.exists() and report.stat().st_size > 20_000  # figures are embedded
    html = report.read_text()
    assert "data:image/png;base64," in html and "Requirements not met" in html
    assert "Envelope map" in html and "Requirement verdicts" in html


def assert_logs_readable(result: dict, expected: int) -> None:
    assert len(result["logs"]) == expected
    for path in result["logs"]:
        with open(path, "rb") as f:
            reader = make_reader(f)
            topics = {c.topic for c in reader.get_summary().channels.values()}
            assert {"/aircraft/state", "/controls/surface", "/gust", "/events"} <= topics
            names = {m.name for m in reader.iter_metadata()}
            assert {"run", "scenario", "trim", "controller", "verdicts"} <= names


@pytest.mark.slow
def test_main_job_reduced_grid_both_models(tmp_path):
    code, result = run_json(
        SCENARIOS / "f16_envelope.toml",
        tmp_path,
        "envelope.vt_fps=[450.0, 550.0]",
        "envelope.alt_ft=[0.0]",
        "simulation.points=[0]",
        "simulation.duration_s=3.0",
        "output.geodetic_origin=[37.6, -122.4, 0.0]",
    )
    assert code == 0, result["failures"]
    assert result["passed"] is True
    envelope = [p for p in result["points"] if not p["refinement"]]
    assert [p["label"] for p in envelope] == ["vt450_h0", "vt550_h0"]
    assert all(p["trims"][m]["converged"] for p in envelope for m in ("casadi", "jsbsim"))
    # the lateral pair 450-550 fails both bounds: refinement adds 500 ft/s, a point of the run
    # designed for both recipes (one grid) and trimmed on CasADi only
    added = [p for p in result["points"] if p["refinement"]]
    assert [p["label"] for p in added] == ["vt500_h0"] and set(added[0]["trims"]) == {"casadi"}
    assert set(result["designs"]) == {"pitch_rate_cas", "lateral_ltr"}
    assert all(set(d) == {"vt450_h0", "vt550_h0", "vt500_h0"} for d in result["designs"].values())
    assert [s["recipe"] for s in result["schedules"]] == ["pitch_rate_cas", "lateral_ltr"]
    assert all(s["grid"]["vt_fps"] == [450.0, 500.0, 550.0] for s in result["schedules"])
    sims = result["simulations"]
    assert sorted(s["model"] for s in sims) == ["casadi", "jsbsim"]
    assert not any(s["departed"] for s in sims)
    # With a command in the scenario, the linear-vs-nonlinear RMS comes from a gust-only run.
    assert all(s["linear_rms"]["gust_only"] for s in sims)
    assert all(set(s["linear_rms"]["predicted_rms"]) == {"alpha", "q", "nz"} for s in sims)
    diff = result["model_differences"][0]
    assert diff["point"] == "vt450_h0" and diff["runs"][0]["differences"]
    trims = result["points"][0]["trims"]
    d_alpha = trims["jsbsim"]["state"]["alpha"] - trims["casadi"]["state"]["alpha"]
    assert diff["trim"]["alpha_deg"] == pytest.approx(d_alpha * 180 / 3.141592653589793)
    assert_report_folder(result)
    assert_logs_readable(result, 2)
    for path in result["logs"]:  # a geodetic origin adds the Map panel's LocationFix
        with open(path, "rb") as f:
            channels = make_reader(f).get_summary().channels.values()
            assert "/aircraft/fix" in {c.topic for c in channels}


@pytest.mark.slow
def test_pitch_rate_cas_is_reproducible_and_tracks(tmp_path):
    sets = ("simulation.duration_s=4.0", "simulation.seeds=[3]", "simulation.models=['casadi']")
    code1, first = run_json(SCENARIOS / "pitch_rate_cas.toml", tmp_path / "a", *sets)
    code2, second = run_json(SCENARIOS / "pitch_rate_cas.toml", tmp_path / "b", *sets)
    assert code1 == code2 == 0
    m1, m2 = first["simulations"][0]["metrics"], second["simulations"][0]["metrics"]
    assert m1["tracking"] == m2["tracking"] and m1["signals"] == m2["signals"]
    q = next(t for t in m1["tracking"] if t["channel"] == "q_rps")
    # Type-1 loop (integral of the q error): a 5 deg/s step settles to the command.
    assert q["response_final"] == pytest.approx(q["reference_final"], rel=0.05)
    verdicts = {v["name"]: v for v in first["checks"][0]["verdicts"]}
    assert (
        verdicts["flexible_mode_input"]["passed"] and verdicts["gust_attenuation_q_input"]["passed"]
    )
    assert_report_folder(first)
    assert_logs_readable(first, 1)


def test_recipe_references_match_the_designed_controllers(f16, nominal_trim):
    from flightval.design.recipes import RECIPE_COMMANDS, RECIPE_REFERENCES, RECIPES, design_recipe

    lin = f16.linearize(nominal_trim)
    assert set(RECIPE_REFERENCES) == set(RECIPES) == set(RECIPE_COMMANDS)
    for name, refs in RECIPE_REFERENCES.items():
        design = design_recipe(name, lin)
        if design.estimator is not None:  # not flown: its 'elevator' input is no command
            assert refs == () and RECIPE_COMMANDS[name] == ()
            assert design.estimator.known_inputs == ("elevator",)
        else:
            assert design.controller.references == refs
            assert design.controller.commands == RECIPE_COMMANDS[name]


@pytest.mark.slow
def test_fixed_gains_are_evaluated_not_designed(tmp_path):
    code, result = run_json(
        SCENARIOS / "pitch_rate_cas_fixed_gains.toml", tmp_path, "simulation.enabled=false"
    )
    assert code == 0, result["failures"]
    gains = result["designs"]["pitch_rate_cas"]["vt502_h0"]["gains"]
    assert gains == {"k_alpha": -0.0807, "k_q": -0.475, "k_I": 1.361}


@pytest.mark.slow
def test_lateral_ltr_sweep(tmp_path):
    code, result = run_json(
        SCENARIOS / "lateral_ltr.toml",
        tmp_path,
        "simulation.duration_s=3.0",
        "simulation.models=['casadi']",
    )
    assert code == 0, result["failures"]
    assert set(result["designs"]) == {"pitch_rate_cas", "lateral_ltr#1", "lateral_ltr#2"}
    rf10 = result["designs"]["lateral_ltr#1"]["vt502_h0"]["choice"]
    assert rf10  # the record of the rho sweep and the chosen value
    checks = [c for c in result["checks"] if c["design"] == "lateral_ltr"]
    assert len(checks) == 2
    assert all(
        any(v["name"].startswith("multiplicative_bound") for v in c["verdicts"]) for c in checks
    )


@pytest.mark.slow
def test_aoa_estimator_reports_estimation_error(tmp_path):
    code, result = run_json(
        SCENARIOS / "aoa_estimator.toml",
        tmp_path,
        "simulation.duration_s=6.0",
        "simulation.seeds=[1]",
        "simulation.models=['casadi']",
    )
    assert code == 0, result["failures"]
    est = result["simulations"][0]["estimator"]
    # The Kalman filter's own steady-state prediction bounds the error measured on the
    # nonlinear run; 1.5x is the 95th percentile of the ratio over Monte Carlo runs of the
    # estimator's design model (tests/test_design_recipes.py derives it).
    assert 0 < est["alpha_error_rms_rad"] <= 1.5 * est["predicted_alpha_error_rms_rad"]


@pytest.mark.slow
def test_model_reduction_bound(tmp_path):
    code, result = run_json(SCENARIOS / "model_reduction.toml", tmp_path)
    assert code == 0, result["failures"]
    verdicts = [v for c in result["checks"] for v in c["verdicts"]]
    assert any(v["name"].startswith("reduced_model") and v["passed"] for v in verdicts)
    assert result["simulations"] == []


BASE = """\
[scenario]
name = "bad"

[envelope]
vt_fps = [502.0]
alt_ft = [0.0]

[[design]]
recipe = "pitch_rate_cas"

[simulation]
duration_s = 2.0
"""


@pytest.mark.parametrize(
    ("old", "new", "where", "words"),
    [
        ("duration_s = 2.0", "duraton_s = 2.0", ":12: key 'simulation.duraton_s'", "unknown key"),
        ("duration_s = 2.0", 'duration_s = "2"', ":12: key 'simulation.duration_s'", "a number"),
        ("duration_s = 2.0", "duration_s = -2.0", ":12: key 'simulation.duration_s'", "> 0"),
        ('recipe = "pitch_rate_cas"', 'recipe = "pitch_rate"', ":9: key 'design[0].recipe'",
         "allowed: pitch_rate_cas"),
        ("vt_fps = [502.0]", "vt_fps = [150.0]\nalt_ft = [50000.0]", ":5: key 'envelope",
         "no envelope point can be trimmed"),
        ("duration_s = 2.0", 'duration_s = 2.0\n[[simulation.command]]\nchannel = "phi"',
         ":14: key 'simulation.command[0].channel'", "allowed: q"),
    ],
)  # fmt: skip
def test_bad_scenarios_exit_2_with_file_line(tmp_path, old, new, where, words):
    text = BASE.replace(old, new)
    if "alt_ft = [50000.0]" in text:
        text = text.replace("alt_ft = [0.0]\n", "", 1)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    proc = flightval("run", str(path), "--json", "--no-progress", "--log-dir", str(tmp_path))
    assert proc.returncode == 2, proc.stderr
    error = json.loads(proc.stdout)["error"]
    assert f"{path}{where}" in error and words in error
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("flightval: error:")


@pytest.mark.slow
def test_infeasible_point_in_grid_is_reported_and_the_rest_runs(tmp_path):
    path = tmp_path / "grid.toml"
    grid = "vt_fps = [150.0, 502.0]\nalt_ft = [45000.0, 0.0]"
    text = BASE.replace("vt_fps = [502.0]\nalt_ft = [0.0]", grid)
    path.write_text(text.replace("duration_s = 2.0", "enabled = false"))
    code, result = run_json(path, tmp_path)
    assert code == 1
    trimmed = {p["label"]: p["trims"]["casadi"]["converged"] for p in result["points"]}
    assert trimmed["vt502_h0"] is True and trimmed["vt150_h45000"] is False
    assert any("cannot trim" in f and "vt150_h45000" in f for f in result["failures"])
    assert "vt502_h0" in result["designs"]["pitch_rate_cas"]


@pytest.mark.slow
def test_monte_carlo_on_a_dask_cluster_logs_every_run(tmp_path):
    """--scheduler sends the Monte Carlo runs to a Dask cluster (LocalCluster on loopback);
    every run leaves a readable log, and the records equal a local process-pool run's."""
    from distributed import LocalCluster

    from flightval.simulate.montecarlo import read_records

    sets = (
        "simulation.duration_s=2.0",
        "simulation.monte_carlo_runs=2",
        "simulation.models=['casadi']",
        "simulation.seeds=[1]",
        "simulation.monte_carlo_log='full'",
    )
    with LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=":0"
    ) as cluster:
        code, on_dask = run_json(
            SCENARIOS / "pitch_rate_cas.toml",
            tmp_path / "dask",
            *sets,
            extra=("--scheduler", cluster.scheduler_address),
        )
    code_local, local = run_json(SCENARIOS / "pitch_rate_cas.toml", tmp_path / "local", *sets)
    assert code == code_local == 0, on_dask["failures"]
    mc, mc_local = on_dask["monte_carlo"], local["monte_carlo"]
    assert mc["n_ok"] == mc["n_cases"] == 2
    records, records_local = (
        read_records(mc["records_path"]),
        read_records(mc_local["records_path"]),
    )
    assert [r["rms_deviation"] for r in records] == [r["rms_deviation"] for r in records_local]
    assert mc["statistics"] == mc_local["statistics"]
    for record in records:
        with open(record["log_path"], "rb") as f:
            assert make_reader(f).get_summary().statistics.message_count > 0


@pytest.mark.slow
def test_ctrl_c_mid_run_keeps_every_finished_log(tmp_path):
    """SIGINT while simulations run: exit 130, results.json says the run was aborted and lists
    the logs already written, and each of them opens with the standard MCAP reader."""
    import signal
    import time

    seeds = "simulation.seeds=[" + ", ".join(str(i) for i in range(60)) + "]"
    proc = subprocess.Popen(
        [sys.executable, "-m", "flightval", "run", str(SCENARIOS / "pitch_rate_cas.toml"),
         "--no-progress", "--log-dir", str(tmp_path), "--set", seeds,
         "--set", "simulation.models=['jsbsim']", "--set", "simulation.duration_s=30.0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    # The calm-air log is written first; once a second log appears the first one is complete.
    while len(list(tmp_path.glob("*/logs/*.mcap"))) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-2000:]
    (results,) = tmp_path.glob("*/results.json")
    data = json.loads(results.read_text())
    assert data["aborted"] == "SIGINT" and data["passed"] is False
    assert data["format_version"] == RESULTS_FORMAT_VERSION
    assert 1 <= len(data["logs"]) < 60
    for path in data["logs"]:
        with open(path, "rb") as f:
            assert make_reader(f).get_summary().statistics.message_count > 0
