"""Every bad input is a one-line exit-2 error before any work starts (the hardening issue).

Each CLI case runs ``python -m flightval`` in a real subprocess on real files in tmp_path and
checks: exit status 2, the dotted key (or flag) and where it came from (``FILE:LINE`` or
``FILE (--set)``) in stderr, no traceback, and no run folder in the log folder. The recipe
parameter checker and the aircraft data readers are also tested directly.
"""

from __future__ import annotations

import inspect
import math
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flightval.aircraft import check_aircraft_data, resolve_aircraft_dir
from flightval.design.recipe_params import RECIPE_PARAMS, RecipeParameterError
from flightval.design.recipes import RECIPES, check_recipe_params, validate_recipe
from flightval.errors import InputError
from flightval.run import check_scheduler
from flightval.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
PITCH = ROOT / "scenarios" / "pitch_rate_cas.toml"


def flightval(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "flightval", *args],
        capture_output=True,
        text=True,
        cwd=cwd or ROOT,
        timeout=120,
    )


def assert_bad_input(proc, log_dir: Path | None, *needles: str) -> str:
    """Exit 2, one line naming every needle, no traceback, nothing written to ``log_dir``."""
    err = proc.stderr
    assert proc.returncode == 2, (proc.returncode, err[-2000:])
    assert "Traceback" not in err, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("flightval: error: "), err
    for needle in needles:
        assert needle in last, (needle, last)
    if log_dir is not None:
        assert not log_dir.exists() or not any(log_dir.iterdir()), list(log_dir.iterdir())
    return last


def run_set(tmp_path: Path, *sets: str, scenario: Path = PITCH, extra=()):
    args = ["run", str(scenario), "--no-progress", "--log-dir", str(tmp_path / "logs")]
    for s in sets:
        args += ["--set", s]
    return flightval(*args, *extra)


def line_of(text: str, fragment: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if fragment in line)


def edited(tmp_path: Path, old: str, new: str, source: Path = PITCH) -> tuple[Path, int]:
    """A copy of a scenario with one line replaced; returns it and the new line's number."""
    text = source.read_text()
    assert old in text, old
    text = text.replace(old, new, 1)
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    return path, line_of(text, new.splitlines()[0])


# -- 1. empty and duplicated lists --------------------------------------------------------------


@pytest.mark.parametrize(
    ("setting", "key", "words"),
    [
        ("envelope.vt_fps=[]", "envelope.vt_fps", "empty list"),
        ("envelope.models=[]", "envelope.models", "empty list"),
        ("simulation.models=[]", "simulation.models", "empty list"),
        ("simulation.seeds=[]", "simulation.seeds", "empty list"),
        ("simulation.seeds=[1, 1]", "simulation.seeds", "more than once"),
        ("simulation.points=[0, 0]", "simulation.points", "more than once"),
        ("envelope.alt_ft=[0.0, 0]", "envelope.alt_ft", "more than once"),
    ],
)
def test_empty_or_duplicated_list_via_set(tmp_path, setting, key, words):
    proc = run_set(tmp_path, setting)
    assert_bad_input(proc, tmp_path / "logs", f"{PITCH} (--set): key '{key}'", words)


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("vt_fps = [502.0]", "vt_fps = []", "envelope.vt_fps"),
        ("vt_fps = [502.0]", "vt_fps = [502.0, 502]", "envelope.vt_fps"),
        ('models = ["casadi", "jsbsim"]\n', 'models = ["casadi", "casadi"]\n', "envelope.models"),
        ("seeds = [1, 2]", "seeds = [2, 1, 2]", "simulation.seeds"),
        ("[[design]]", "[[design]]\nrecipe = 'pitch_rate_cas'\n[[design]]", "simulation.designs"),
    ],
)
def test_empty_or_duplicated_list_in_file(tmp_path, old, new, key):
    if key == "simulation.designs":  # two designs, flown together twice
        path, _ = edited(tmp_path, old, new)
        text = path.read_text().replace("seeds = [1, 2]", "seeds = [1]\ndesigns = [1, 1]")
        path.write_text(text)
        line = line_of(text, "designs = [1, 1]")
    else:
        path, line = edited(tmp_path, old, new)
    proc = run_set(tmp_path, scenario=path)
    assert_bad_input(proc, tmp_path / "logs", f"{path}:{line}: key '{key}'")


# -- 2. --set aimed below a value ---------------------------------------------------------------


@pytest.mark.parametrize(
    ("setting", "key", "words"),
    [
        ("simulation.duration_s.x=1", "simulation.duration_s.x", "not a table"),
        ("scenario.name.a=1", "scenario.name.a", "not a table"),
        ("design.recipe='lateral_ltr'", "design.recipe", "needs an index"),
        ("design[4].params.R=1.0", "design[4].params.R", "no entry design[4]"),
    ],
)
def test_set_below_a_scalar_names_the_key(tmp_path, setting, key, words):
    proc = run_set(tmp_path, setting)
    assert_bad_input(proc, tmp_path / "logs", f"{PITCH} (--set): key '{key}'", words)


def test_set_with_an_index_still_sets_a_design_parameter():
    sc = load_scenario(PITCH, {"design[0].params.gains": [-0.08, -0.5, 1.4]})
    assert sc["design"][0]["params"]["gains"] == [-0.08, -0.5, 1.4]
    assert sc.overrides == ("design[0].params.gains",)


# -- 3. recipe parameters -----------------------------------------------------------------------

RECIPE_SCENARIO = """\
[scenario]
name = "hardening"

[envelope]
vt_fps = [502.0]

[[design]]
recipe = "{recipe}"
[design.params]
{line}

[simulation]
enabled = false
"""


@pytest.mark.parametrize(
    ("recipe", "line", "words"),
    [
        ("pitch_rate_cas", "gains = [-0.08, -0.47]", "shape (2,)"),
        ("pitch_rate_cas", 'R = "two"', "expected a number"),
        ("lateral_ltr", "rhos = []", "shape (0,)"),
        ("lateral_ltr", "R = [[1.0, 0.0], [0.0, -1.0]]", "not positive definite"),
        ("lateral_ltr", "max_error = nan", "not finite"),
        ("aoa_estimator", "nz_noise_g = 0.0", "must be > 0"),
        ("aoa_estimator", "horizontal_gust = 1", "expected true or false"),
    ],
)
def test_bad_recipe_parameter_in_file(tmp_path, recipe, line, words):
    path = tmp_path / "scenario.toml"
    path.write_text(RECIPE_SCENARIO.format(recipe=recipe, line=line))
    name = line.split(" =")[0]
    proc = run_set(tmp_path, scenario=path)
    assert_bad_input(proc, tmp_path / "logs", f"{path}:10: key 'design[0].params.{name}'", words)


def test_bad_recipe_parameter_via_set(tmp_path):
    proc = run_set(tmp_path, "design[0].params.K0=[1.0, 2.0, inf]")
    assert_bad_input(proc, tmp_path / "logs", f"{PITCH} (--set): key 'design[0].params.K0'")


# -- 4. malformed aircraft tables ---------------------------------------------------------------


def _corrupt(folder: Path, file: str, old: str, new: str, count: int = 1) -> None:
    path = folder / file
    text = path.read_text()
    assert old in text, (file, old)
    path.write_text(text.replace(old, new, count))


#: (file, old text, new text, words of the message): one corruption each.
CORRUPTIONS = {
    "text_row_label": ("cl0.csv", "\n-20,", "\nm20,", ["cl0.csv:5:", "row 'm20'", "column 1"]),
    "duplicate_row": ("cm.csv", "\n-12,", "\n-24,", ["cm.csv:", "row '-24'", "duplicate row"]),
    "nan_cell": ("cx.csv", "-24,-0.099,", "-24,nan,", ["cx.csv:3:", "row '-24'", "column '-10'"]),
    "zero_mass": ("constants.csv", "mass_slug,636.94268,", "mass_slug,0,",
                  ["constants.csv:3:", "row 'mass_slug'", "column 2", "> 0"]),
    "negative_inertia": ("constants.csv", "jyy_slugft2,55814,", "jyy_slugft2,-55814,",
                         ["constants.csv:", "row 'jyy_slugft2'", "> 0"]),
}  # fmt: skip


@pytest.fixture
def aircraft_copy(tmp_path) -> Path:
    folder = tmp_path / "myjet"
    shutil.copytree(resolve_aircraft_dir("f16"), folder)
    return folder


@pytest.mark.parametrize("case", ["text_row_label", "duplicate_row", "nan_cell", "zero_mass"])
def test_malformed_aircraft_trim(aircraft_copy, case):
    file, old, new, words = CORRUPTIONS[case]
    _corrupt(aircraft_copy, file, old, new)
    proc = flightval(
        "trim", "--aircraft", str(aircraft_copy), "--vt", "500", "--alt", "0", "--xcg", "0.35"
    )
    assert_bad_input(proc, None, str(aircraft_copy), *words)


@pytest.mark.parametrize("case", ["duplicate_row", "nan_cell", "negative_inertia"])
def test_malformed_aircraft_in_scenario(tmp_path, aircraft_copy, case):
    file, old, new, words = CORRUPTIONS[case]
    _corrupt(aircraft_copy, file, old, new)
    path, line = edited(
        tmp_path, "[aircraft]\n", f'[aircraft]\nname = "{aircraft_copy.as_posix()}"\n'
    )
    path.write_text(
        path.read_text().replace('models = ["casadi", "jsbsim"]', 'models = ["casadi"]')
    )
    proc = run_set(tmp_path, scenario=path)
    assert_bad_input(proc, tmp_path / "logs", f"{path}:{line + 1}: key 'aircraft.name'", *words)


@pytest.mark.parametrize(
    ("file", "old", "new", "words"),
    [
        ("cz.csv", ",-0.1,", ",inf,", ["cz.csv:3:", "row 'CZ0'", "not finite"]),
        ("damp.csv", "\nCYr,", "\nCXq,", ["damp.csv:4:", "row 'CXq'", "duplicate row"]),
        ("dlda.csv", "\n-10,", "\n-40,", ["dlda.csv:", "row '-40'", "must increase"]),
        ("thrust_mil.csv", "\n0.2,", "\n0.2,abc", ["row '0.2'", "is not a number"]),
        ("constants.csv", "s_ft2,300,", "s_ft2,-300,", ["row 's_ft2'", "> 0"]),
        ("constants.csv", "g_fps2,32.17,", "g_fps2,nan,", ["row 'g_fps2'", "not finite"]),
        ("constants.csv", "b_ft,30,", "cbar_ft,30,", ["row 'cbar_ft'", "duplicate constant"]),
        ("constants.csv", "rtod,57.29578,", "xrtod,57.29578,", ["rtod", "missing"]),
    ],
)
def test_malformed_aircraft_files_are_input_errors(aircraft_copy, file, old, new, words):
    check_aircraft_data(aircraft_copy)  # the copy as bundled is fine
    _corrupt(aircraft_copy, file, old, new)
    with pytest.raises(InputError) as err:
        check_aircraft_data(aircraft_copy)
    message = str(err.value)
    assert str(aircraft_copy / file) in message and "\n" not in message
    for w in words:
        assert w in message, (w, message)


def test_jsbsim_with_an_aircraft_folder_is_refused_before_work(tmp_path, aircraft_copy):
    path, _ = edited(tmp_path, "[aircraft]\n", f'[aircraft]\nname = "{aircraft_copy.as_posix()}"\n')
    proc = run_set(tmp_path, scenario=path)
    assert_bad_input(proc, tmp_path / "logs", "key 'envelope.models'", "JSBSim")


# -- 5. settings the machine cannot meet --------------------------------------------------------


def test_run_too_large_for_memory_via_set(tmp_path):
    proc = run_set(tmp_path, "simulation.duration_s=3600", "simulation.controller_rate_hz=2000")
    last = assert_bad_input(
        proc, tmp_path / "logs", f"{PITCH} (--set): key 'simulation.duration_s'", "7,200,000"
    )
    assert "43.2 GB" in last and "controller_rate_hz" in last


def test_run_too_large_for_memory_in_file_names_the_rate_set(tmp_path):
    path, line = edited(tmp_path, "duration_s = 10.0", "duration_s = 3600.0")
    load_scenario(path)  # 3600 s at 100 Hz: 360 000 samples, about 2.2 GB, within the limit
    path.write_text(path.read_text().replace("rate_hz = 100.0", "rate_hz = 2000.0"))
    proc = run_set(tmp_path, scenario=path)
    assert_bad_input(proc, tmp_path / "logs", f"{path}:{line}: key 'simulation.duration_s'")
    path.write_text(path.read_text().replace("rate_hz = 2000.0", "rate_hz = 100.0"))
    proc = run_set(tmp_path, "simulation.controller_rate_hz=1000", scenario=path)
    assert_bad_input(
        proc, tmp_path / "logs", f"{path} (--set): key 'simulation.controller_rate_hz'"
    )


# -- 6. an unreachable Dask scheduler -----------------------------------------------------------


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("address", ["closed", "tcp://127.0.0.1:notaport"])
def test_unreachable_scheduler_is_refused_before_work(tmp_path, address):
    if address == "closed":
        address = f"tcp://127.0.0.1:{_closed_port()}"
    proc = run_set(tmp_path, "simulation.monte_carlo_runs=2", extra=["--scheduler", address])
    assert_bad_input(proc, tmp_path / "logs", "--scheduler", address)


def test_scheduler_is_contacted_only_when_monte_carlo_runs():
    address = f"tcp://127.0.0.1:{_closed_port()}"
    check_scheduler(load_scenario(PITCH), address)  # monte_carlo_runs = 0: not contacted
    check_scheduler(load_scenario(PITCH, {"simulation.monte_carlo_runs": 1}), None)
    with pytest.raises(InputError, match="--scheduler"):
        check_scheduler(load_scenario(PITCH, {"simulation.monte_carlo_runs": 1}), address)


# -- 7. a --set value of the wrong type ---------------------------------------------------------


@pytest.mark.parametrize(
    ("setting", "key"),
    [
        ('simulation.duration_s="long"', "simulation.duration_s"),
        ("simulation.seeds=[1, 2.5]", "simulation.seeds"),
        ("envelope.vt_fps=502", "envelope.vt_fps"),
    ],
)
def test_set_value_of_the_wrong_type(tmp_path, setting, key):
    proc = run_set(tmp_path, setting)
    assert_bad_input(proc, tmp_path / "logs", f"{PITCH} (--set): key '{key}'", "expected")


# -- the recipe-parameter checker ---------------------------------------------------------------


@pytest.mark.parametrize("recipe", sorted(RECIPES))
def test_every_recipe_parameter_has_a_spec(recipe):
    names = [p for p in inspect.signature(RECIPES[recipe]).parameters if p != "lin"]
    assert set(RECIPE_PARAMS[recipe]) == set(names)


@pytest.mark.parametrize("recipe", sorted(RECIPES))
def test_recipe_defaults_pass_the_checker(recipe):
    params = inspect.signature(RECIPES[recipe]).parameters
    check_recipe_params(recipe, {k: p.default for k, p in params.items() if k != "lin"})


GOOD = {
    "pitch_rate_cas": {
        "gains": [-0.0807, -0.475, 1.361],
        "Q": np.diag([0.0, 1.0, 0.0, 0.0, 0.5]).tolist(),
        "R": 2,
        "time_weight": 3,
        "K0": np.array([[-0.08, -0.5, 1.4]]),
    },
    "lateral_ltr": {
        "rhos": [1.0, 0.1, 1e-3],
        "Q": np.eye(8),
        "R": [10.0, 1.0],
        "M0": (np.eye(8) + np.ones((8, 8))).tolist(),
        "omega_rps": [0.01, 1.0, 10.0],
        "r_f": 1,
    },
    "aoa_estimator": {"sigma_fps": 0.0, "nz_bias_walk_g": 0, "horizontal_gust": False},
}


@pytest.mark.parametrize("recipe", sorted(GOOD))
def test_good_recipe_parameters_pass(recipe):
    validate_recipe(recipe, GOOD[recipe])
    validate_recipe("lateral_ltr", {"R": [[10.0, 0.5], [0.5, 1.0]]})
    validate_recipe("lateral_ltr", {"R": 3.0})


NOT_SYMMETRIC = np.eye(5)
NOT_SYMMETRIC[0, 1] = 1.0
NOT_PSD_8 = np.eye(8)
NOT_PSD_8[3, 3] = -1e-3


@pytest.mark.parametrize(
    ("recipe", "param", "value", "words"),
    [
        ("pitch_rate_cas", "gains", [1.0, 2.0, 3.0, 4.0], "shape (4,)"),
        ("pitch_rate_cas", "gains", [1.0, True, 3.0], "expected numbers"),
        ("pitch_rate_cas", "gains", [1.0, math.nan, 3.0], "not finite"),
        ("pitch_rate_cas", "Q", NOT_SYMMETRIC, "not symmetric"),
        ("pitch_rate_cas", "Q", -np.eye(5), "not positive semidefinite"),
        ("pitch_rate_cas", "Q", [[1.0] * 5] * 4 + [[1.0] * 4], "different lengths"),
        ("pitch_rate_cas", "R", 0.0, "must be > 0"),
        ("pitch_rate_cas", "R", math.inf, "not finite"),
        ("pitch_rate_cas", "time_weight", -1, "below the minimum"),
        ("pitch_rate_cas", "step_deg_s", "1", "expected a number"),
        ("pitch_rate_cas", "actuator_rps", -20.2, "must be > 0"),
        ("pitch_rate_cas", "alpha_filter_rps", 0, "must be > 0"),
        ("pitch_rate_cas", "K0", [[1.0], [2.0], [3.0]], "shape (3, 1)"),
        ("lateral_ltr", "r_f", -1.0, "must be > 0"),
        ("lateral_ltr", "rhos", [1.0, 0.0], "every entry must be > 0"),
        ("lateral_ltr", "rhos", 1.0, "shape ()"),
        ("lateral_ltr", "Q", np.eye(5), "shape (5, 5)"),
        ("lateral_ltr", "R", [1.0, 0.0], "diagonal weights must be > 0"),
        ("lateral_ltr", "R", [[1.0, 2.0], [2.0, 1.0]], "not positive definite"),
        ("lateral_ltr", "R", [1.0, 2.0, 3.0], "shape (3,)"),
        ("lateral_ltr", "M0", NOT_PSD_8, "not positive semidefinite"),
        ("lateral_ltr", "omega_rps", [], "shape (0,)"),
        ("lateral_ltr", "max_error", 0.0, "must be > 0"),
        ("lateral_ltr", "gain_margin_db", -6.0, "must be > 0"),
        ("lateral_ltr", "phase_margin_deg", 0.0, "must be > 0"),
        ("lateral_ltr", "disk_margin_alpha", "big", "expected a number"),
        ("lateral_ltr", "actuator_rps", math.nan, "not finite"),
        ("aoa_estimator", "sigma_fps", -1.0, "below the minimum"),
        ("aoa_estimator", "scale_ft", 0.0, "must be > 0"),
        ("aoa_estimator", "nz_noise_g", -0.01, "must be > 0"),
        ("aoa_estimator", "q_noise_rps", 0.0, "must be > 0"),
        ("aoa_estimator", "actuator_rps", [20.2], "expected a number"),
        ("aoa_estimator", "nz_bias_walk_g", -0.03, "below the minimum"),
        ("aoa_estimator", "horizontal_gust", "yes", "expected true or false"),
    ],
)
def test_bad_recipe_parameter_is_named(recipe, param, value, words):
    with pytest.raises(RecipeParameterError) as err:
        validate_recipe(recipe, {**GOOD.get(recipe, {}), param: value})
    assert err.value.param == param
    message = str(err.value)
    assert message.startswith(f"design recipe {recipe!r}: parameter {param}: ")
    assert words in err.value.problem, message
    assert "; allowed: " in message and "\n" not in message
    assert isinstance(err.value, InputError)


def test_two_flown_designs_on_one_surface_are_refused_before_work(tmp_path):
    """Found by the fuzz test: two pitch CASs flown together both command the elevator."""
    import subprocess
    import sys
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "scenarios" / "pitch_rate_cas.toml").read_text()
    bad = tmp_path / "two.toml"
    bad.write_text(text + '\n[[design]]\nrecipe = "pitch_rate_cas"\n')
    logs = tmp_path / "logs"
    proc = subprocess.run(
        [sys.executable, "-m", "flightval", "run", str(bad), "--log-dir", str(logs)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "two.toml:" in proc.stderr and "simulation.designs" in proc.stderr
    assert "elevator" in proc.stderr and not logs.exists()
