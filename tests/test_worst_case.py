"""The worst-case search's parts: the 1-cosine gust, the search space, the optimiser on a
constructed problem whose worst case is known analytically, reproducibility from the seed
(1 and 2 workers), and the [worst_case] table's validation."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from flightval.errors import InputError
from flightval.executors import open_executor
from flightval.turbulence import DiscreteGust, discrete_gust_history
from flightval.worstcase import (
    Dimension,
    ExecutorMap,
    SearchSpace,
    differential_evolution_search,
)
from flightval.worstcase.search import de_evaluations

ROOT = Path(__file__).resolve().parents[1]


class Bowl:
    """A constructed margin with a known worst case: min at x0 = 0.3, seed 7 (integer), with
    the worst margin -1 (picklable, for the process pool)."""

    def __call__(self, x) -> float:
        return -1.0 + (x[0] - 0.3) ** 2 + 0.01 * (x[1] - 7.0) ** 2


def _space() -> SearchSpace:
    return SearchSpace(
        (
            Dimension("gust_sigma_scale", 0.0, 2.0, "-", "gust"),
            Dimension("gust_seed", 0, 20, "-", "gust", integer=True),
        ),
        {},
    )


def test_discrete_gust_shapes_follow_mil_f_8785c():
    g = DiscreteGust(10.0, 500.0, onset_s=1.0, shape="mil_8785c")
    t = np.array([0.5, 1.0, 1.5, 2.0, 3.0, 9.0])
    v = g.velocity(t, 500.0)  # x = 500 (t - 1): d_m reached at t = 2 s
    assert v[0] == 0.0 and v[1] == 0.0
    assert v[2] == pytest.approx(5.0)  # half-way: (v_m / 2)(1 - cos(pi / 2))
    assert v[3] == pytest.approx(10.0) and v[4] == 10.0 and v[5] == 10.0  # then held
    p = DiscreteGust(10.0, 500.0, onset_s=1.0, shape="pulse")
    assert p.velocity(np.array([2.0, 3.0, 3.5]), 500.0) == pytest.approx([10.0, 0.0, 0.0])
    assert p.frequency_rps(500.0) == pytest.approx(math.pi)
    rec = discrete_gust_history(DiscreteGust(10.0, 500.0, 0.0, 90.0, "pulse"), 500.0, 0.01, 300)
    assert np.max(rec.column("v_w")) == pytest.approx(10.0)
    assert np.max(np.abs(rec.column("w_w"))) < 1e-12  # lateral only
    up = discrete_gust_history(DiscreteGust(10.0, 500.0, 0.0, 180.0, "pulse"), 500.0, 0.01, 300)
    assert np.min(up.column("w_w")) == pytest.approx(-10.0)  # upward: raises alpha
    with pytest.raises(InputError, match="length_ft"):
        DiscreteGust(10.0, 0.0)


def test_space_decodes_rounds_integers_and_samples_reproducibly():
    space = SearchSpace(
        (
            Dimension("vt_fps", 400.0, 600.0, "ft/s", "condition"),
            Dimension("gust_seed", 0, 9, "-", "gust", integer=True),
            Dimension("command0_scale", 0.5, 2.0, "-", "command"),
        ),
        {
            "alt_ft": 5000.0,
            "xcg": 0.35,
            "gust_sigma_scale": 1.0,
            "discrete_gust_fps": 0.0,
            "discrete_gust_length_ft": 500.0,
            "discrete_gust_onset_s": 1.0,
            "discrete_gust_direction_deg": 0.0,
            "command0_start_s": 1.0,
        },
        (0,),
    )
    case = space.decode([450.0, 3.6, 1.5])
    assert case.vt_fps == 450.0 and case.gust_seed == 4 and case.alt_ft == 5000.0
    assert case.command_scales == (1.5,) and case.command_starts_s == (1.0,)
    a = space.uniform_samples(200, np.random.SeedSequence(3, spawn_key=(1,)))
    b = space.uniform_samples(200, np.random.SeedSequence(3, spawn_key=(1,)))
    assert np.array_equal(a, b) and a.shape == (200, 3)
    assert set(np.unique(a[:, 1])) <= set(range(10)) and len(np.unique(a[:, 1])) == 10
    assert np.all((a[:, 0] >= 400.0) & (a[:, 0] <= 600.0))
    with pytest.raises(InputError, match="lower < upper"):
        Dimension("vt_fps", 500.0, 500.0, "ft/s", "condition")


def test_search_finds_the_known_worst_case_of_a_constructed_problem():
    space = _space()
    mapper = ExecutorMap(None)
    out = differential_evolution_search(Bowl(), space, mapper, seed=5, maxiter=40, popsize=10)
    assert out.x[0] == pytest.approx(0.3, abs=0.02)
    assert out.x[1] == 7.0  # the integer dimension exactly
    assert out.margin == pytest.approx(-1.0, abs=1e-3)
    assert out.evaluations == mapper.count == de_evaluations(2, 10, 40)
    assert out.generations == 40 and len(out.history) == 40
    assert list(out.history) == sorted(out.history, reverse=True)  # best never gets worse


def test_search_is_reproducible_from_its_seed_on_one_and_two_workers():
    space = _space()
    kw = {"seed": 11, "maxiter": 6, "popsize": 6}
    one = differential_evolution_search(Bowl(), space, ExecutorMap(None), **kw)
    again = differential_evolution_search(Bowl(), space, ExecutorMap(None), **kw)
    with open_executor(2) as choice:
        two = differential_evolution_search(
            Bowl(), space, ExecutorMap(choice.executor, choice.n_workers), **kw
        )
    assert one == again
    assert two.x == one.x and two.margin == one.margin and two.history == one.history
    assert two.evaluations == one.evaluations
    other = differential_evolution_search(Bowl(), space, ExecutorMap(None), **{**kw, "seed": 12})
    assert other.x != one.x


def _write(tmp_path: Path, text: str) -> Path:
    """The bundled scenario with the line ``text`` in [worst_case] (replacing its key)."""
    import re

    base = (ROOT / "scenarios" / "worst_case.toml").read_text()
    key = text.split("=")[0].strip()
    base = re.sub(rf"^{re.escape(key)} = .*\n", "", base, flags=re.M)
    p = tmp_path / "wc.toml"
    p.write_text(base.replace("[worst_case]\n", "[worst_case]\n" + text, 1))
    return p


@pytest.mark.parametrize(
    ("extra", "key", "allowed"),
    [
        ('optimizer = "simplex"\n', "worst_case.optimizer", "differential_evolution | random"),
        ("gust_seed_x = 1\n", "worst_case.gust_seed_x", "optimizer"),
        ("maxiter = 0\n", "worst_case.maxiter", "int in [1, 1000]"),
    ],
)
def test_bad_worst_case_keys_name_file_line_key_and_allowed(tmp_path, extra, key, allowed):
    from flightval.scenario import load_scenario

    path = _write(tmp_path, extra)
    with pytest.raises(InputError) as err:
        load_scenario(path)
    msg = str(err.value)
    line = next(i for i, t in enumerate(path.read_text().splitlines(), 1) if t == extra.strip())
    assert msg.startswith(f"{path}:{line}: key '{key}'") and allowed in msg


def test_worst_case_box_outside_the_envelope_is_refused_before_work(tmp_path):
    from flightval.scenario import load_scenario
    from flightval.worstcase.setup import search_space, validate_worst_case

    sc = load_scenario(ROOT / "scenarios" / "worst_case.toml", {"worst_case.vt_fps": [300, 600]})
    with pytest.raises(InputError, match=r"\(--set\): key 'worst_case.vt_fps'.*\[400, 600\]"):
        validate_worst_case(sc)
    with pytest.raises(InputError, match="lo <= hi"):
        load_scenario(_write(tmp_path, "xcg = [0.4, 0.3]\n"))
    space = search_space(load_scenario(ROOT / "scenarios" / "worst_case.toml"))
    assert "vt_fps" in space.names and "gust_seed" in space.names
    assert space.integrality[space.names.index("gust_seed")]
    assert space.command_ids == (0, 1)


def test_uncertain_parameters_are_one_more_block_of_dimensions(tmp_path):
    import re

    from flightval.scenario import load_scenario
    from flightval.worstcase.setup import search_space

    text = (ROOT / "scenarios" / "worst_case.toml").read_text()
    # the bundled [uncertainty] section replaced by this test's own
    text = re.sub(r"\n\[uncertainty\]\n.*?(?=\n\[worst_case\])", "\n", text, flags=re.S)
    assert "[[uncertainty.parameter]]" not in text
    text += (
        '\n[[uncertainty.parameter]]\nname = "cm_static"\nhalf_width = 0.2\n'
        '\n[[uncertainty.parameter]]\nname = "mass"\ndistribution = "gaussian"\nsigma = 0.02\n'
        '\n[[uncertainty.parameter]]\nname = "actuator_bandwidth"\nhalf_width = 0.2\n'
    )
    path = tmp_path / "unc.toml"
    path.write_text(text)
    space = search_space(load_scenario(path))
    params = [d for d in space.dimensions if d.block == "parameter"]
    # CasADi and simulation-side parameters (the actuator bandwidth acts through the run
    # settings, with_simulation_parameters), over their boxes
    assert [(d.name, d.lower, d.upper) for d in params] == [
        ("param:cm_static", pytest.approx(0.8), pytest.approx(1.2)),
        ("param:mass", pytest.approx(0.94), pytest.approx(1.06)),
        ("param:actuator_bandwidth", pytest.approx(0.8), pytest.approx(1.2)),
    ]
    case = space.decode([(d.lower + d.upper) / 2 for d in space.dimensions])
    assert case.parameters == {
        "cm_static": pytest.approx(1.0),
        "mass": pytest.approx(1.0),
        "actuator_bandwidth": pytest.approx(1.0),
    }
