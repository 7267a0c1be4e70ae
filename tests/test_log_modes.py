"""``simulation.log`` / ``simulation.monte_carlo_log``: what a run writes (full, summary, none)
never changes what it measures (metrics, verdicts, Monte Carlo statistics)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from flightval.scenario import load_scenario

PITCH = Path(__file__).resolve().parents[1] / "scenarios" / "pitch_rate_cas.toml"


def _run(tmp_path: Path, mode: str):
    from flightval.pipeline.run import run_scenario

    sc = load_scenario(
        PITCH,
        {
            "simulation.duration_s": 3.0,
            "simulation.models": ["casadi"],
            "simulation.log": mode,
            "simulation.monte_carlo_runs": 2,
            "simulation.monte_carlo_log": mode,
            "output.report": "none",
            "output.plots": False,
        },
    )
    return run_scenario(sc, log_dir=tmp_path / mode, progress=False, workers=0)


def _measured(res) -> str:
    sims = []
    for s in res.simulations:
        d = s.to_dict()
        d.pop("log_path")
        d.pop("wall_time_s")
        d["metrics"].pop("path")
        if d["command_response"]:
            d["command_response"].pop("log")
        sims.append(d)
    mc = dict(res.monte_carlo)
    return json.dumps(
        {
            "sims": sims,
            "verdicts": [v.to_dict() for v in res.verdicts],
            "mc": mc["statistics"],
            "failures": list(res.failures),
        },
        sort_keys=True,
    )


def test_log_keys_default_per_kind_of_run():
    sim = load_scenario(PITCH).config.simulation
    assert (sim.log, sim.monte_carlo_log) == ("full", "summary")


@pytest.mark.slow
def test_metrics_do_not_depend_on_the_log_mode(tmp_path):
    from flightval.flightlog import read_log
    from flightval.replay import analyze_log
    from flightval.simulate.montecarlo import read_records

    runs = {mode: _run(tmp_path, mode) for mode in ("full", "summary", "none")}
    measured = {mode: _measured(res) for mode, res in runs.items()}
    assert measured["summary"] == measured["full"]
    assert measured["none"] == measured["full"]
    # full: the metrics from the run in memory are those of its log read back
    for s in runs["full"].simulations:
        assert s.log_path is not None
        back = analyze_log(read_log(s.log_path)).to_dict()
        assert back == s.metrics
    # none: no log file at all, the runs and records say so
    none = runs["none"]
    assert all(s.log_path is None for s in none.simulations)
    assert not list(Path(none.run_dir).glob("logs/**/*.mcap"))
    records = read_records(none.monte_carlo["records_path"])
    assert len(records) == none.monte_carlo["n_cases"] and all(
        r["log_path"] is None for r in records
    )
    # summary: Monte Carlo logs written, smaller than full ones
    full_mc = sorted(Path(runs["full"].run_dir).glob("logs/montecarlo/*.mcap"))
    summary_mc = sorted(Path(runs["summary"].run_dir).glob("logs/montecarlo/*.mcap"))
    assert len(full_mc) == len(summary_mc) == runs["full"].monte_carlo["n_cases"]
    assert sum(p.stat().st_size for p in summary_mc) < sum(p.stat().st_size for p in full_mc)
