"""Closing a loop: ``flightval.lti.close_loop`` vs python-control on the same named systems.

Loops: the main job's pitch-rate CAS (LQ output feedback) and lateral turn coordinator
(LQG/LTR), designed with ``flightval.design.recipes.design_recipe`` at 500 ft/s, sea level
(CasADi F-16 trimmed wings level, x_cg = 0.35), each controller closed around the physical plant
the checks use (``flightval.checks.physical_plant_at``: airframe states and first-order
actuators, actuator commands [deg] to raw measured outputs). Each loop is closed N times with
:func:`flightval.lti.close_loop` and with ``control.interconnect`` (signals connected by name,
``LinearSystem.ss()``); the two closed loops must agree: the largest difference of their
frequency responses over 0.01..100 rad/s is printed. ``control.feedback`` (commands to
measurements around the controller's measurement block: the same closed-loop poles, no
references or gusts) is timed too. Times are per call, the best of several repetitions;
BLAS threads are pinned to one.

Run: python benchmarks/bench_lti.py [N]   (last line: RESULT speedup=... ours_us=...
interconnect_ms=...)
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from typing import Any  # noqa: E402

import control  # noqa: E402
import numpy as np  # noqa: E402

from flightval.analysis.sigma import freqresp  # noqa: E402
from flightval.checks import physical_plant_at  # noqa: E402
from flightval.design.controller import LinearController  # noqa: E402
from flightval.design.recipes import design_recipe  # noqa: E402
from flightval.lti import LinearSystem, close_loop  # noqa: E402
from flightval.models import get_model  # noqa: E402
from flightval.trim import FlightCondition  # noqa: E402

VT_FPS, ALT_FT, XCG = 500.0, 0.0, 0.35
RECIPES = ("pitch_rate_cas", "lateral_ltr")
OMEGA = np.logspace(-2.0, 2.0, 200)
REPEATS = 5


def per_call(fn: Callable[[], Any], n: int) -> tuple[float, Any]:
    """Best (over REPEATS) mean wall time of one call [s] over n calls, and the last result."""
    best, out = float("inf"), None
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        for _ in range(n):
            out = fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best, out


def loops() -> dict[str, tuple[LinearSystem, LinearController]]:
    """(physical plant, controller) of each recipe at the benchmark point."""
    model = get_model("casadi")
    trim = model.trim(FlightCondition(vt_fps=VT_FPS, alt_ft=ALT_FT, xcg=XCG))
    assert trim.converged, trim.message
    lin = model.linearize(trim)
    out: dict[str, tuple[LinearSystem, LinearController]] = {}
    for recipe in RECIPES:
        design = design_recipe(recipe, lin)
        out[recipe] = (physical_plant_at(design, lin), design.controller)
    return out


def response(sys: Any) -> np.ndarray:
    return np.moveaxis(sys.frequency_response(OMEGA).complex, -1, 0)


def main(n: int) -> None:
    print(f"machine: {platform.machine()} {platform.processor() or ''}".rstrip())
    print(f"os.cpu_count() = {os.cpu_count()}, python {platform.python_version()}, "
          f"numpy {np.__version__}, control {control.__version__}; single-threaded "
          "(BLAS threads 1, one process)")  # fmt: skip
    ours_total = ic_total = 0.0
    for recipe, (plant, ctrl) in loops().items():
        cl = close_loop(plant, ctrl)
        p_ss, k_ss = plant.ss(), ctrl.ss()

        def ours(plant: LinearSystem = plant, ctrl: LinearController = ctrl) -> LinearSystem:
            return close_loop(plant, ctrl)

        def ic(p_ss: Any = p_ss, k_ss: Any = k_ss, cl: LinearSystem = cl) -> Any:
            return control.interconnect(
                [p_ss, k_ss], inplist=list(cl.inputs), outlist=list(cl.outputs)
            )

        p_fb = plant.select(inputs=ctrl.commands, outputs=ctrl.measurements).ss()
        k_fb = ctrl.select(inputs=ctrl.measurements).ss()

        def fb(p_fb: Any = p_fb, k_fb: Any = k_fb) -> Any:
            return control.feedback(p_fb, k_fb, sign=1)

        t_ours, got = per_call(ours, n)
        t_ic, ref = per_call(ic, max(1, n // 10))
        t_fb, fbl = per_call(fb, max(1, n // 10))
        diff = float(np.max(np.abs(freqresp(got, OMEGA) - response(ref))))
        scale = float(np.max(np.abs(response(ref))))
        poles_fb = np.sort_complex(np.linalg.eigvals(fbl.A))
        dpole = float(np.max(np.abs(np.sort_complex(got.poles) - poles_fb)))
        print(
            f"{recipe}: plant {plant.n_states} states {plant.n_inputs} in {plant.n_outputs} out, "
            f"controller {ctrl.n_states} states; closed loop {got.n_states} states, inputs "
            f"{list(got.inputs)}"
        )
        print(
            f"  max |ΔG(jω)| over 0.01..100 rad/s (ours vs interconnect) = {diff:.3e} "
            f"(max |G| {scale:.3g}); max |Δpole| vs feedback = {dpole:.3e}"
        )
        print(
            f"  close_loop {t_ours * 1e6:.1f} us, interconnect {t_ic * 1e3:.3f} ms, "
            f"feedback {t_fb * 1e3:.3f} ms per loop (n = {n})"
        )
        if diff > 1e-9 * max(1.0, scale) or dpole > 1e-8:
            raise SystemExit(f"{recipe}: close_loop and python-control disagree")
        ours_total += t_ours
        ic_total += t_ic
    print(
        f"RESULT speedup={ic_total / ours_total:.1f} ours_us={ours_total * 1e6:.1f} "
        f"interconnect_ms={ic_total * 1e3:.3f}"
    )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 500)
