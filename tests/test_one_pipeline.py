"""One pipeline: each node is designed once, the schedule check runs on the run's designs, the
nodes refinement adds join the run and are flown, and the controller the midpoint check analysed
is the one the flown schedule gives there."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

import flightval.design.recipes as recipes
import flightval.schedule.check as schedule_check
import flightval.schedule.points as schedule_points
from flightval.design.plant import physical_plant
from flightval.models.session import ModelSession
from flightval.pipeline.design_stage import design_all
from flightval.pipeline.progress import RunProgress
from flightval.pipeline.schedule_stage import gain_schedules
from flightval.pipeline.simulate_stage import _sim_schedule
from flightval.pipeline.trim_stage import trim_points
from flightval.scenario import load_scenario
from flightval.schedule.check import exact_check
from flightval.schedule.nodes import trim_and_linearize

SCENARIO = """
[scenario]
name = "one_pipeline"

[envelope]
vt_fps = [400.0, 600.0]
alt_ft = [0.0]

[[design]]
recipe = "lateral_ltr"

[schedule]
enabled = true
refine = true
min_spacing_vt_fps = 50.0

[simulation]
enabled = true
models = ["casadi"]
duration_s = 2.0
"""


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """The stages of a run up to the flown schedule, counting every design made."""
    folder = tmp_path_factory.mktemp("one_pipeline")
    path = folder / "one_pipeline.toml"
    path.write_text(SCENARIO)
    sc = load_scenario(path)
    calls: Counter = Counter()
    real = recipes.design_recipe

    def counted(name, lin, *args, **kwargs):
        c = lin.trim.condition
        calls[(name, c.vt_fps, c.alt_ft)] += 1
        return real(name, lin, *args, **kwargs)

    trims: Counter = Counter()
    real_trim = schedule_check.trim_and_linearize

    def counted_trim(model, vt_fps, alt_ft, *args, **kwargs):
        trims[(vt_fps, alt_ft)] += 1
        return real_trim(model, vt_fps, alt_ft, *args, **kwargs)

    recipes.design_recipe = counted
    schedule_check.trim_and_linearize = counted_trim
    schedule_points.trim_and_linearize = counted_trim
    try:
        with ModelSession() as session, RunProgress(False) as prog:
            trimmed = trim_points(sc, ["casadi"], prog, session)
            designed = design_all(sc, trimmed.points, prog)
            sched = gain_schedules(sc, trimmed.points, designed.designs, folder, 1, prog, session)
    finally:
        recipes.design_recipe = real
        schedule_check.trim_and_linearize = real_trim
        schedule_points.trim_and_linearize = real_trim
    points = (*trimmed.points, *sched.new_points)
    designs = {**designed.designs, **sched.new_designs}
    flown = _sim_schedule(sc, points, designs, 0)
    return sc, points, designs, sched, flown, calls, trims


def test_refinement_adds_nodes_to_the_run(run):
    _, points, designs, sched, _, _, _ = run
    grid = sched.schedules[0]["grid"]
    assert grid["vt_fps"] == [400.0, 450.0, 500.0, 550.0, 600.0]  # two rounds of midpoints
    assert [p.refinement for p in points] == [False, False, True, True, True]
    assert {(0, p.index) for p in points} == set(designs)


def test_every_node_is_designed_exactly_once(run):
    _, points, _, _, _, calls, _ = run
    assert calls == Counter({("lateral_ltr", p.condition.vt_fps, 0.0): 1 for p in points})


def test_the_schedule_trims_each_condition_once_and_never_an_envelope_point(run):
    """The run's trims are reused at the envelope nodes; a midpoint a pair check trimmed is
    reused when refinement makes it a node."""
    _, points, _, _, _, _, trims = run
    assert trims, "the schedule trimmed no midpoint"
    assert max(trims.values()) == 1, trims
    envelope = {(p.condition.vt_fps, p.condition.alt_ft) for p in points if not p.refinement}
    assert not envelope & set(trims)


def test_the_flown_schedule_is_the_checked_grid_with_the_run_designs(run):
    _, points, designs, sched, flown, _, _ = run
    assert flown is not None
    assert list(flown.vt_grid_fps) == sched.schedules[0]["grid"]["vt_fps"]
    by_vt = {p.condition.vt_fps: p for p in points}
    for vt, ctrl in zip(flown.vt_grid_fps, flown.controllers, strict=True):
        assert ctrl is designs[(0, by_vt[vt].index)].controller


def test_the_midpoint_check_analysed_the_flown_controller(run):
    sc, points, designs, sched, flown, _, _ = run
    pair = sched.schedules[0]["pairs"][0]
    vt_i, vt_j = pair["i"]["vt_fps"], pair["j"]["vt_fps"]
    mid = 0.5 * (vt_i + vt_j)
    from flightval.models import get_model
    from flightval.schedule.points import node_from_design

    model = get_model("casadi")
    _, lin_mid, _ = trim_and_linearize(model, mid, 0.0, 0.35, 0.0, None)
    i = next(p for p in points if p.condition.vt_fps == vt_i)
    node = node_from_design(model, 0.35, i.lins["casadi"], designs[(0, i.index)])
    dt_s = 1.0 / sc.config.simulation.controller_rate_hz
    flown_there = flown.controller_at(mid, 0.0, dt_s)
    again = exact_check(physical_plant(lin_mid, node.template), flown_there)
    assert again["max_real"] == pytest.approx(pair["midpoint"]["max_real"], rel=1e-6)
    assert again["disk_margin"] == pytest.approx(pair["midpoint"]["disk_margin"], rel=1e-6)
    # and it is not simply either node's own controller
    own = exact_check(physical_plant(lin_mid, node.template), node.controller)
    assert not math.isclose(own["max_real"], again["max_real"], rel_tol=1e-9)
    assert np.isfinite(again["max_real"])


def test_flown_schedules_share_one_grid(tmp_path):
    """A line one recipe's refinement adds is designed and checked for every flown recipe, so
    both designs fly one schedule over the common grid."""
    path = tmp_path / "two.toml"
    path.write_text(
        SCENARIO.replace(
            'recipe = "lateral_ltr"',
            'recipe = "pitch_rate_cas"\n\n[[design]]\nrecipe = "lateral_ltr"',
        )
    )
    sc = load_scenario(path)
    with ModelSession() as session, RunProgress(False) as prog:
        trimmed = trim_points(sc, ["casadi"], prog, session)
        designed = design_all(sc, trimmed.points, prog)
        sched = gain_schedules(sc, trimmed.points, designed.designs, tmp_path, 1, prog, session)
    grids = [s["grid"]["vt_fps"] for s in sched.schedules]
    assert grids[0] == grids[1] == [400.0, 450.0, 500.0, 550.0, 600.0]
    assert [v.passed for v in sched.verdicts if v.name.startswith("schedule_pairs")] == [True, True]
    points = (*trimmed.points, *sched.new_points)
    designs = {**designed.designs, **sched.new_designs}
    assert {(d, p.index) for d in (0, 1) for p in points} == set(designs)
    flown = _sim_schedule(sc, points, designs, 0)
    assert flown is not None and list(flown.vt_grid_fps) == grids[0]
    assert set(flown.structure.commands) == {"elevator", "aileron", "rudder"}
