"""The ``[uncertainty]`` scenario section, the parameter-box verdicts of a design at a point,
and the mass/c.g. dispersion on JSBSim (issue #18, linear part)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time

import numpy as np
import pytest

from flightval.checks import check_design
from flightval.design.recipes import design_recipe
from flightval.errors import InputError
from flightval.scenario import load_scenario
from flightval.serialize import to_jsonable
from flightval.trim import FlightCondition
from flightval.uncertainty import dispersions, validate_uncertainty

BOOK_GAINS = (-0.0807, -0.475, 1.361)

SCENARIO = """\
[scenario]
name = "unc"

[envelope]
vt_fps = [502.0]

[[design]]
recipe = "pitch_rate_cas"

[simulation]
enabled = false

[uncertainty]
coverage_sigma = 3.0

[[uncertainty.parameter]]
name = "cm_static"
half_width = 0.1

[[uncertainty.parameter]]
name = "mass"
distribution = "gaussian"
sigma = 0.02
"""


def write(tmp_path, text):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_uncertainty_section_parses_with_defaults(tmp_path):
    sc = load_scenario(write(tmp_path, SCENARIO))
    cfg = sc.config.uncertainty
    assert cfg.enabled and cfg.coverage_sigma == 3.0
    assert [p.name for p in cfg.parameter] == ["cm_static", "mass"]
    assert cfg.parameter[0].distribution == "uniform" and cfg.parameter[1].sigma == 0.02
    validate_uncertainty(sc)
    d = dispersions(cfg)
    assert d[0].box_half_width(3.0) == 0.1
    assert d[1].box_half_width(3.0) == pytest.approx(0.06)
    assert d[1].value_bounds(3.0) == pytest.approx((0.94, 1.06))
    plain = load_scenario(write(tmp_path, SCENARIO.split("[uncertainty]")[0]))
    assert not plain.config.uncertainty.enabled


@pytest.mark.parametrize(
    ("old", "new", "line", "key", "words"),
    [
        ('name = "mass"', 'name = "weight"', 21, "uncertainty.parameter[1].name", "not an allowed"),
        ("half_width = 0.1", "half_width = -0.1", 18, "uncertainty.parameter[0].half_width",
         "below the minimum"),
        ("coverage_sigma = 3.0", "coverage_sigma = 0.0", 14, "uncertainty.coverage_sigma",
         "must be > 0"),
        ('distribution = "gaussian"', 'distribution = "normal"', 22,
         "uncertainty.parameter[1].distribution", "uniform | gaussian"),
        ("half_width = 0.1", "halfwidth = 0.1", 18, "uncertainty.parameter[0].halfwidth",
         "did you mean"),
    ],
)  # fmt: skip
def test_schema_errors_name_file_line_key_and_allowed(tmp_path, old, new, line, key, words):
    path = write(tmp_path, SCENARIO.replace(old, new))
    with pytest.raises(InputError) as exc:
        load_scenario(path)
    msg = str(exc.value)
    assert msg.startswith(f"{path}:{line}: key '{key}'"), msg
    assert words in msg and "allowed:" in msg


@pytest.mark.parametrize(
    ("old", "new", "line", "key", "words"),
    [
        ("half_width = 0.1", "sigma = 0.1", 16, "uncertainty.parameter[0].half_width",
         "needs half_width > 0"),
        ("sigma = 0.02", "sigma = 0.02\nhalf_width = 0.1", 24,
         "uncertainty.parameter[1].half_width", "not used by a gaussian"),
        ('name = "mass"', 'name = "cm_static"', 21, "uncertainty.parameter[1].name",
         "dispersed twice"),
        ("sigma = 0.02", "sigma = 0.4", 23, "uncertainty.parameter[1].sigma",
         "comes within 0.1 of 0"),
        # 3 x 0.31 = 0.93: the box keeps mass > 0, but the covered-scale search would stop at
        # 0.9 / 0.93 < 1, a verdict that could not pass
        ("sigma = 0.02", "sigma = 0.31", 23, "uncertainty.parameter[1].sigma", "at most 0.9"),
    ],
)  # fmt: skip
def test_cross_key_errors_name_file_line_key_and_allowed(tmp_path, old, new, line, key, words):
    path = write(tmp_path, SCENARIO.replace(old, new))
    sc = load_scenario(path)
    with pytest.raises(InputError) as exc:
        validate_uncertainty(sc)
    msg = str(exc.value)
    assert msg.startswith(f"{path}:{line}: key '{key}'"), msg
    assert words in msg and "allowed:" in msg


def test_run_refuses_a_bad_uncertainty_section_with_exit_2(tmp_path):
    path = write(tmp_path, SCENARIO.replace("half_width = 0.1", "sigma = 0.1"))
    proc = subprocess.run(
        [sys.executable, "-m", "flightval", "run", str(path), "--json"],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert "uncertainty.parameter[0].half_width" in proc.stderr + proc.stdout


@pytest.fixture(scope="module")
def lin(f16, nominal_trim):
    return f16.linearize(nominal_trim)


def test_check_design_adds_parameter_box_verdicts(f16, lin, tmp_path):
    sc = load_scenario(write(tmp_path, SCENARIO))
    design = design_recipe("pitch_rate_cas", lin, gains=BOOK_GAINS)
    plain = check_design(design, lin, {})
    t0 = time.perf_counter()
    pc = check_design(design, lin, {}, uncertainty=sc.config.uncertainty, model=f16)
    elapsed = time.perf_counter() - t0
    names = [v.name for v in pc.verdicts]
    box = [v for v in pc.verdicts if v.name.startswith("parameter_box")]
    assert len(pc.verdicts) == len(plain.verdicts) + len(box)
    # pitch CAS: one elevator, two measurements (alpha, q): the additive form
    wanted = {"parameter_box_first_order", "parameter_box_exact"}
    wanted |= {"parameter_box_scale_first_order", "parameter_box_scale_exact"}
    assert wanted <= set(names)
    scale = next(v for v in box if v.name == "parameter_box_scale_first_order")
    assert scale.source.startswith("robustness to parameter dispersions")
    assert "the stated dispersions are covered" in scale.requirement
    per = scale.details["per_parameter"]
    assert set(per) == {"cm_static", "mass"} and per["mass"]["half_width"] == pytest.approx(0.06)
    # the joint scale is at most each parameter's own
    assert scale.measured <= min(p["scale_first_order"] for p in per.values()) + 1e-12
    # the first-order verdict passes exactly when the first-order scale is >= 1
    first = next(v for v in box if v.name == "parameter_box_first_order")
    assert first.passed == (scale.measured >= 1.0)
    json.dumps(to_jsonable(pc.to_dict()))
    assert elapsed < 5.0  # about 0.1 s on an idle core


def test_box_on_a_square_loop_has_the_segment_test(f16, lin):
    from flightval.uncertainty.dispersions import Dispersion
    from flightval.uncertainty.point import parameter_box, parameter_box_verdicts

    design = design_recipe("lateral_ltr", lin)
    disp = [Dispersion("damping_roll", "uniform", 0.1), Dispersion("cn_static", "uniform", 0.1)]
    bb, loops = parameter_box(design, lin, disp, f16)
    assert bb.kind == "multiplicative" and bb.n_vertices_exact == 4
    names = {v.name for v in parameter_box_verdicts(bb, loops)}
    assert {"parameter_box_segment_first_order", "parameter_box_segment_exact"} <= names
    # first order: m scales with s, so the scale is 1 / peak
    assert bb.scale_first_order == pytest.approx(min(bb.scale_max, 1 / bb.peak_first_order))
    assert math.isfinite(bb.scale_exact)


def test_jsbsim_mass_and_cg_dispersions_change_its_trim():
    from flightval.models.jsbsim_f16 import JSBSimF16
    from flightval.models.jsbsim_f16.parameters import JSBSIM_PARAMETERS, mass_properties
    from flightval.models.parameters import PARAMETER_NAMES

    assert set(JSBSIM_PARAMETERS) == set(PARAMETER_NAMES)
    cond = FlightCondition(vt_fps=500.0, alt_ft=10000.0)
    out = {}
    for key, pars in (("nominal", {}), ("heavy", {"mass": 1.1}), ("aft", {"xcg_shift": 0.02})):
        model = JSBSimF16(parameters=pars)
        trim = model.trim(cond)
        assert trim.converged, trim.message
        out[key] = (trim, mass_properties(model.fdm))
    (t0, m0), (t1, m1), (t2, m2) = out["nominal"], out["heavy"], out["aft"]
    assert m1["inertia/weight-lbs"] == pytest.approx(1.1 * m0["inertia/weight-lbs"], rel=1e-9)
    assert m1["inertia/cg-x-in"] == pytest.approx(m0["inertia/cg-x-in"], abs=1e-6)
    cbar_in = 11.32 * 12.0
    assert m2["inertia/cg-x-in"] - m0["inertia/cg-x-in"] == pytest.approx(0.02 * cbar_in, rel=1e-6)
    assert m2["inertia/weight-lbs"] == pytest.approx(m0["inertia/weight-lbs"], rel=1e-12)
    assert t1.x[1] > t0.x[1] + np.radians(0.3)  # 10 % heavier: about 0.5 deg more alpha
    assert t2.u[1] > t0.u[1] + 0.3  # c.g. aft: less nose-up elevator (about +0.7 deg)
