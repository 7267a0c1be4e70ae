"""Robustness checks of one design at one envelope point, against the scenario's bounds.

The loop is the design's physical plant (airframe and actuators, ``Design.plant`` Ap..Dp: actuator
commands → measured outputs) closed by its controller (``Design.controller`` from the
measurements; references zero). With the controller written u = K(s) y, the negative-feedback
loop gains are L_out = -G K at the plant output and L_in = -K G at the plant input
(docs/architecture.md,
"Multivariable frequency analysis"). A bound on T uses the output loop when G is square and the
input loop otherwise (a single-input loop is always square at the input).

Bounds (each a :class:`flightval.analysis.verdict.BoundCheck`):

* neglected flexible mode F(s) = ωn²/(s² + 2ζωn s + ωn²), m = |F - 1|: σ_max(T) < 1/m;
* a user-given multiplicative bound m(s) (e.g. (s+2)/20): σ_max(T) < 1/|m(jω)|;
* vertical-gust disturbance attenuation: σ_min(L) ≥ σ_max(C Φ B_w)|H_w| / e_allowed below ω_d,
  with the Dryden vertical filter H_w at the point's airspeed;
* model form: m(ω) = σ_max((G_jsbsim - G_casadi) G_casadi^-1) when G is square, and always the
  exact check: the controller closed around JSBSim's linear plant must be stable;
* reduced-order model: the physical plant reduced by partial fractions to the modes slower
  than a given frequency, m(ω) = σ_max((G - G_r) G_r^-1): σ_max(T) < 1/m (square plants);
* closed-loop stability;
* stability margins (``flightval.requirements.margins``): MIL-F-9490D loop-at-a-time gain and
  phase margins broken at each actuator command and each measured output, and multiloop disk
  margins at the plant input and output, on the design's plant and, where it trimmed, on
  JSBSim's plant rebuilt by name.

Every result is a :class:`flightval.requirements.verdict.RequirementVerdict` whose severity
comes from the scenario's ``[requirements]`` policy (``flightval.requirements.policy``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from flightval.analysis.bounds import (
    Bound,
    check_bound,
    gust_disturbance_bound,
    robust_stability_bound,
)
from flightval.analysis.loops import loop_quantities
from flightval.analysis.model_form import model_form_error
from flightval.analysis.uncertainty import flexible_mode, from_function
from flightval.analysis.verdict import BoundCheck
from flightval.conventions import ACTUATOR_POLE_RPS, LONGITUDINAL_STATES, STATE_INDEX
from flightval.design.plant import physical_plant, plant_template
from flightval.design.result import Design
from flightval.errors import InputError
from flightval.linearize import Linearization
from flightval.lti import LinearSystem, close_loop, loop_transfer
from flightval.requirements.policy import RequirementSettings, apply_policy
from flightval.requirements.verdict import RequirementVerdict, judge

__all__ = ["PointChecks", "bound_settings", "check_design", "design_loop", "physical_plant_at"]

DEFAULT_OMEGA_RPS = np.logspace(-2, 3, 300)


@dataclass(frozen=True)
class PointChecks:
    """The verdicts of one design at one point.

    Attributes
    ----------
    point : label of the envelope point
    design : recipe name
    loop_at : where the T bounds were checked ('input' or 'output')
    verdicts : every requirement judged, in the order run (severity set by the scenario policy)
    figures : σ-plots written (PNG)
    """

    point: str
    design: str
    loop_at: str
    verdicts: tuple[RequirementVerdict, ...]
    figures: tuple[Path, ...] = ()

    @property
    def passed(self) -> bool:
        return not self.failed

    @property
    def failed(self) -> tuple[RequirementVerdict, ...]:
        """Verdicts that fail the run."""
        return tuple(v for v in self.verdicts if v.fails_run)

    @property
    def warned(self) -> tuple[RequirementVerdict, ...]:
        """Verdicts not met that only warn."""
        return tuple(v for v in self.verdicts if not v.passed and v.severity == "warn")

    def to_dict(self) -> dict:
        """Kept: ``flightval.pipeline`` calls it (simulate_stage, results); the fields + passed."""
        return {
            "point": self.point,
            "design": self.design,
            "loop_at": self.loop_at,
            "passed": self.passed,
            "verdicts": [v.to_dict() for v in self.verdicts],
            "figures": [str(f) for f in self.figures],
        }


def bound_verdict(check: BoundCheck, source: str) -> RequirementVerdict:
    """A frequency-domain bound check as a requirement verdict: the worst margin [dB] over the
    grid must be at least 0 dB (the quantity stays on the allowed side of the bound)."""
    where = (
        f" (worst at {check.worst_omega_rps:.3g} rad/s)"
        if math.isfinite(check.worst_omega_rps)
        else ""
    )
    v = judge(
        check.name,
        check.worst_margin_db,
        0.0,
        ">=",
        "dB",
        f"{check.compared} at every frequency checked: worst margin >= 0 dB{where}",
        source,
        details={
            "worst_omega_rps": check.worst_omega_rps,
            "violating_ranges_rps": [list(r) for r in check.violating_ranges_rps],
            **check.details,
        },
    )
    # The bound check decides on its own grid (e.g. bands that do not apply pass).
    return replace(v, passed=bool(check.passed)) if v.passed != check.passed else v


def design_loop(design: Design) -> tuple[LinearSystem, LinearSystem]:
    """The physical plant G and the negative-feedback compensator K (u = -K y) of a design.

    Returns
    -------
    G : actuator commands [deg] → measured outputs (convention units), ``DesignPlant.physical``
    K : measured outputs → actuator commands, sign flipped so that u = -K y
        (:func:`flightval.lti.loop_transfer`)
    """
    p = design.plant
    if tuple(design.controller.measurements) != tuple(p.raw_outputs):
        raise ValueError(
            f"controller measures {design.controller.measurements}, the design plant's outputs "
            f"are {p.raw_outputs}"
        )
    g = p.physical
    _, k = loop_transfer(g, design.controller, "output")
    return g, k


def physical_plant_at(design: Design, lin: Linearization) -> LinearSystem:
    """The design's physical plant rebuilt by name at another linearisation (e.g. JSBSim's)."""
    pole = float(design.parameters.get("actuator_rps", ACTUATOR_POLE_RPS))
    return physical_plant(lin, plant_template(design.plant), actuator_pole_rps=pole)


def _stability_verdict(name: str, g: LinearSystem, design: Design, what: str) -> RequirementVerdict:
    """Closed-loop stability of the design's controller around the plant g
    (:func:`flightval.lti.close_loop`): every closed-loop eigenvalue strictly in the left half
    plane."""
    eig = close_loop(g, design.controller).poles
    worst = float(np.max(eig.real))
    v = judge(
        name,
        worst,
        0.0,
        "<=",
        "1/s",
        f"closed loop {what}: max Re(eigenvalue) < 0",
        "Lyapunov stability of the linear closed loop",
        details={"n_unstable": int(np.sum(eig.real >= 0))},
    )
    return replace(v, passed=worst < 0.0)


def bound_settings(bounds: Mapping[str, Any]) -> dict[str, Any]:
    """The bounds with the scenario's defaults filled in (``[bounds]`` of the scenario schema).

    Raises
    ------
    InputError
        For a key the ``[bounds]`` table does not have (the message lists the allowed keys).
    """
    from flightval.scenario import SCHEMA, Key, Table

    bounds_table = SCHEMA.keys["bounds"]
    assert isinstance(bounds_table, Table)
    spec: dict[str, Key] = {}
    for name, item in bounds_table.keys.items():
        assert isinstance(item, Key), name  # [bounds] has only scalar and list keys
        spec[name] = item
    unknown = sorted(set(bounds) - set(spec))
    if unknown:
        raise InputError(f"bounds {unknown}: unknown; allowed: {', '.join(spec)}")
    return {key: bounds.get(key, field.default) for key, field in spec.items()}


def _t_bound(name: str, omega: np.ndarray, m: np.ndarray, source: str) -> Bound:
    return robust_stability_bound(omega, m, name=name, source=source)


def check_design(
    design: Design,
    lin: Linearization,
    bounds: Mapping[str, Any],
    *,
    point: str = "",
    omega_rps: np.ndarray | None = None,
    jsbsim_lin: Linearization | None = None,
    plot_dir: Path | None = None,
    requirements: Mapping[str, Any] | RequirementSettings | None = None,
    uncertainty: Any = None,
    model: Any = None,
) -> PointChecks:
    """Check a design against the scenario's ``[bounds]`` and ``[requirements]``.

    Parameters
    ----------
    design : the design at this point
    lin : the CasADi linearisation it was designed on
    bounds : keys of the scenario's ``[bounds]`` table (flex_wn_rps, flex_zeta,
        multiplicative_num/den, gust_sigma_fps, gust_scale_ft, gust_output, gust_allowed_error,
        gust_band_rps, model_form, model_form_required, reduced_model_keep_below_rps)
    point : label for messages and plots
    omega_rps : frequency grid [rad/s]
    jsbsim_lin : JSBSim's linearisation at the same point (model-form check), if it trimmed
    plot_dir : where to write the σ-plot of T and L with the bounds (None: no plot)
    requirements : the scenario's ``[requirements]`` table or settings (default: the standards'
        defaults, MIL-F-9490D margins)
    uncertainty : the scenario's ``[uncertainty]`` (``UncertaintyConfig``); with dispersed
        parameters the parameter-box verdicts are added (``flightval.uncertainty.point``)
    model : the ``CasadiF16`` that made ``lin`` (needed with ``uncertainty``)
    """
    bounds = bound_settings(bounds)
    settings = (
        requirements
        if isinstance(requirements, RequirementSettings)
        else RequirementSettings.from_tables(requirements, bounds)
    )
    omega = DEFAULT_OMEGA_RPS if omega_rps is None else np.asarray(omega_rps, float)
    g, k = design_loop(design)
    p_out, m_in = g.n_outputs, g.n_inputs
    at = "output" if p_out == m_in else "input"
    lq = loop_quantities(g, k, omega, at=at)
    verdicts = [_stability_verdict("closed_loop_stability", g, design, "on the design plant")]

    t_bounds: list[Bound] = []
    if bounds.get("flex_wn_rps", 0.0) > 0:
        wn, zeta = float(bounds["flex_wn_rps"]), float(bounds.get("flex_zeta", 0.3))
        t_bounds.append(
            _t_bound(
                "flexible_mode",
                omega,
                flexible_mode(wn, zeta, omega),
                f"neglected flexible mode wn={wn:g} rad/s zeta={zeta:g}",
            )
        )
    num, den = (
        list(bounds.get("multiplicative_num", [])),
        list(bounds.get("multiplicative_den", [])),
    )
    if num and den:
        import control

        m_tf = control.tf(num, den)
        t_bounds.append(
            _t_bound(
                "multiplicative_bound",
                omega,
                from_function(m_tf, omega),
                f"user m(s) = ({num})/({den})",
            )
        )
    reduced = None
    keep_below = float(bounds.get("reduced_model_keep_below_rps", 0.0))
    if keep_below > 0:
        from flightval.analysis.reduction import modal_reduction

        reduced = modal_reduction(g, lambda lam: abs(lam) < keep_below)
        if p_out == m_in:
            m_red = reduced.multiplicative_error(g, omega)
            t_bounds.append(
                _t_bound(
                    "reduced_model",
                    omega,
                    m_red,
                    f"modes above {keep_below:g} rad/s neglected "
                    f"({reduced.system.nstates} of {g.n_states} states kept)",
                )
            )
    l_bounds: list[Bound] = []
    gust_output = str(bounds.get("gust_output", "q"))
    if bounds.get("gust_sigma_fps", 0.0) > 0 and gust_output in design.plant.raw_outputs:
        l_bounds.append(_gust_bound(lin, design, bounds))
    g_j = physical_plant_at(design, jsbsim_lin) if jsbsim_lin is not None else None
    if g_j is not None and bounds.get("model_form", False):
        mf = model_form_error(g, g_j, omega, nonsquare="skip")
        if mf.m is not None:
            t_bounds.append(_t_bound("model_form", omega, mf.m, "JSBSim vs CasADi linearisation"))
    bound_source = "scenario [bounds]"
    verdicts += [bound_verdict(check_bound(b, lq), bound_source) for b in t_bounds + l_bounds]
    if reduced is not None and p_out != m_in:
        verdicts.append(
            judge(
                "reduced_model",
                math.nan,
                0.0,
                ">=",
                "dB",
                f"reduced-model bound needs a square plant; this one is {p_out}x{m_in}",
                "scenario [bounds].reduced_model_keep_below_rps",
                note="not measurable on a non-square plant",
                details={"reduced": reduced.to_dict()},
            )
        )
    if uncertainty is not None and uncertainty.parameter:
        from flightval.uncertainty.point import point_verdicts

        verdicts += point_verdicts(design, lin, uncertainty, model, omega)
    verdicts += stability_margin_verdicts(design, g, k, settings)
    jsbsim_stable = False
    if g_j is not None:
        stab_j = _stability_verdict("closed_loop_stability", g_j, design, "on JSBSim's plant")
        verdicts.append(stab_j.at(model="jsbsim"))
        jsbsim_stable = stab_j.passed
        if stab_j.passed:
            verdicts += [
                v.at(model="jsbsim") for v in stability_margin_verdicts(design, g_j, k, settings)
            ]
    verdicts = [
        apply_policy(v.at(point=point, design=design.name, model=v.model or "casadi"), settings)
        for v in verdicts
    ]
    figures: list[Path] = []
    if plot_dir is not None:
        from flightval.analysis.plots import plot_sensitivities, plot_sigma
        from flightval.analysis.sigma import sigma_response

        plot_dir = Path(plot_dir)
        plot_dir.mkdir(parents=True, exist_ok=True)
        stem = f"{design.name}_{point}".replace(" ", "_").replace("/", "_")
        figures.append(
            plot_sensitivities(
                lq,
                plot_dir / f"{stem}_S_T.png",
                bounds=t_bounds,
                title=f"{design.name} at {point}: S and T at the plant {at}",
            )
        )
        loop = sigma_response(_loop_system(g, k, at), omega)
        figures.append(
            plot_sigma(
                {f"L ({at})": loop},
                plot_dir / f"{stem}_L.png",
                bounds=l_bounds,
                title=f"{design.name} at {point}: loop gain at the plant {at}",
            )
        )
        g_stable = g_j if jsbsim_stable else None
        figures.append(
            _disk_margin_figure(design, point, g, g_stable, k, settings, plot_dir / stem)
        )
    return PointChecks(point, design.name, at, tuple(verdicts), tuple(figures))


def stability_margin_verdicts(
    design: Design,
    g: LinearSystem,
    k: LinearSystem,
    settings: RequirementSettings,
) -> list[RequirementVerdict]:
    """MIL-F-9490D loop-at-a-time margins at each actuator command and measured output, and the
    disk margins at the plant input and output, of the loop G (plant) with K (u = -K y)."""
    from flightval.requirements.margins import (
        disk_margin_verdicts,
        margin_requirements,
        margin_verdicts,
    )

    inputs, outputs = list(design.plant.commands), list(design.plant.raw_outputs)
    req = margin_requirements(
        gain_db=settings.gain_margin_db,
        phase_deg=settings.phase_margin_deg,
        bands=settings.margin_bands,
        structural_mode_hz=settings.structural_mode_hz,
    )
    out = list(margin_verdicts(g, k, inputs, outputs, req))
    out += disk_margin_verdicts(
        g, k, alpha_required=settings.disk_margin_alpha, judged=settings.disk_margin_judged
    )
    return out


def _disk_margin_figure(
    design: Design,
    point: str,
    g: LinearSystem,
    g_j: LinearSystem | None,
    k: LinearSystem,
    settings: RequirementSettings,
    stem: Path,
) -> Path:
    """Disk margins over frequency at the plant input and output, on the CasADi plant and on
    JSBSim's (``g_j``, given only when its loop is stable), by
    ``requirements.plots.plot_disk_margins``."""
    from flightval.requirements.disk_margins import disk_margin_curve
    from flightval.requirements.plots import plot_disk_margins

    plants = {"casadi": g}
    if g_j is not None:
        plants["jsbsim"] = g_j
    curves = {
        f"{model} {at}": disk_margin_curve(plant, k, at)
        for model, plant in plants.items()
        for at in ("input", "output")
    }
    return plot_disk_margins(
        curves,
        settings.disk_margin_alpha,
        stem.with_name(f"{stem.name}_disk.png"),
        f"{design.name} at {point}: disk margins",
    )


def _loop_system(g, k, at: str):
    from flightval.analysis.loops import loop_systems

    return loop_systems(g, k, at).L


def _gust_bound(lin: Linearization, design: Design, bounds: Mapping[str, Any]) -> Bound:
    """Low-frequency bound on σ_min(L) from a Dryden gust through B_w.

    Longitudinal outputs take the vertical gust w_w, lateral ones the side gust v_w; both have
    the Dryden form of MIL-F-8785C with the scenario's σ and scale length.
    """
    from flightval.design.plant import dryden_vertical_filter

    airframe = [s for s in design.plant.phys_states if not s.endswith("_actuator")]
    output = str(bounds.get("gust_output", "q"))
    sub = lin.select(states=airframe, inputs=list(design.plant.commands), outputs=[output])
    gust = "w_w" if output in (*LONGITUDINAL_STATES, "nz") else "v_w"
    w_col = list(sub.wind_inputs).index(gust)
    vt = float(lin.trim.x[STATE_INDEX["vt"]])
    a_w, b_w, c_w = dryden_vertical_filter(
        float(bounds["gust_sigma_fps"]), float(bounds["gust_scale_ft"]), vt
    )
    filt = (a_w, b_w, c_w, np.zeros((1, 1)))
    return gust_disturbance_bound(
        sub.A,
        sub.Bw[:, [w_col]],
        sub.C,
        omega_d_rps=float(bounds.get("gust_band_rps", 1.0)),
        allowed_error=float(bounds.get("gust_allowed_error", 0.05)),
        gust_filter=filt,
        name=f"gust_attenuation_{output}",
    )
