"""What a gain schedule is asked to do: :class:`ScheduleSettings`, read from a scenario.

A scenario's ``[[design]]`` entries become one :class:`ScheduleSettings` per recipe and c.g.
(:func:`settings_from_scenario`); :func:`scheduled_settings` keeps those marked ``scheduled``
whose recipe is a feedback controller (:func:`is_controller_recipe`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from flightval.design.recipes import RECIPE_COMMANDS
from flightval.errors import InputError
from flightval.scenario.config import to_plain

if TYPE_CHECKING:
    from flightval.scenario.config import ScenarioConfig

__all__ = [
    "ScheduleSettings",
    "default_omega",
    "is_controller_recipe",
    "scheduled_settings",
    "settings_from_scenario",
]


def default_omega(n: int = 80) -> np.ndarray:
    """Default frequency grid: n points log-spaced from 0.01 to 1000 rad/s."""
    return np.logspace(-2.0, 3.0, n)


@dataclass(frozen=True)
class ScheduleSettings:
    """What to schedule and check.

    Attributes
    ----------
    vt_fps, alt_ft : initial grid [ft/s], [ft]
    recipe, params : design recipe and its keyword parameters
    xcg : c.g. [fraction cbar];  gamma_rad : flight-path angle [rad]
    aircraft : bundled aircraft name or folder
    refine : add midpoints where a pair fails
    min_spacing_vt_fps, min_spacing_alt_ft : refinement never makes a spacing smaller [ft/s], [ft]
    model_form : also check CasADi vs JSBSim at every node
    omega_rps : frequency grid of the bounds [rad/s]
    max_rounds : refinement rounds at most
    name : label of this schedule, used as the stem of its output files (default
        'schedule_<recipe>')
    nonsquare_rule : verdict of a pair whose plant is non-square (or G_i singular on the grid):
        'exact' (the exact closed-loop checks decide; the additive bound is reported) or
        'additive' (the additive small-gain bound must pass as well)
    controller_dt_s, discretisation : controller period [s] and sampling law of the flown
        schedule; the midpoint check analyses the controller the simulator flies there
        (:meth:`flightval.schedule.flown.ControllerSchedule.controller_at`)
    design_index : the scenario's ``[[design]]`` entry this schedule belongs to (-1: none)
    """

    vt_fps: tuple[float, ...]
    alt_ft: tuple[float, ...]
    recipe: str
    params: dict = field(default_factory=dict)
    xcg: float = 0.35
    gamma_rad: float = 0.0
    aircraft: str = "f16"
    refine: bool = True
    min_spacing_vt_fps: float = 25.0
    min_spacing_alt_ft: float = 2500.0
    model_form: bool = False
    omega_rps: tuple[float, ...] = tuple(default_omega())
    max_rounds: int = 8
    nonsquare_rule: str = "exact"
    name: str = ""
    controller_dt_s: float = 0.01
    discretisation: Literal["zoh", "tustin"] = "zoh"
    design_index: int = -1

    @property
    def label(self) -> str:
        """Stem of this schedule's output files: ``name``, else 'schedule_<recipe>'."""
        return self.name or f"schedule_{self.recipe}"

    def __post_init__(self) -> None:
        if self.nonsquare_rule not in ("exact", "additive"):
            raise InputError(
                f"nonsquare_rule {self.nonsquare_rule!r}: unknown; allowed: exact, additive"
            )
        if not self.vt_fps or not self.alt_ft:
            raise InputError("schedule: vt_fps and alt_ft need at least one value each")

    def to_dict(self) -> dict:
        """Kept: the frequency grid as its size and range, ``name`` as the label."""
        return {
            "vt_fps": list(self.vt_fps),
            "alt_ft": list(self.alt_ft),
            "recipe": self.recipe,
            "params": dict(self.params),
            "xcg": self.xcg,
            "gamma_rad": self.gamma_rad,
            "aircraft": self.aircraft,
            "refine": self.refine,
            "min_spacing_vt_fps": self.min_spacing_vt_fps,
            "min_spacing_alt_ft": self.min_spacing_alt_ft,
            "model_form": self.model_form,
            "n_omega": len(self.omega_rps),
            "omega_min_rps": min(self.omega_rps),
            "omega_max_rps": max(self.omega_rps),
            "max_rounds": self.max_rounds,
            "nonsquare_rule": self.nonsquare_rule,
            "name": self.label,
            "controller_dt_s": self.controller_dt_s,
            "discretisation": self.discretisation,
        }


def settings_from_scenario(
    scenario: Any, omega_rps: Iterable[float] | None = None
) -> list[ScheduleSettings]:
    """One :class:`ScheduleSettings` per ``[[design]]`` entry and c.g. of a loaded scenario.

    The c.g. values are ``schedule.xcg`` (one schedule each, files named
    ``schedule_<recipe>_xcg<value>``), or ``aircraft.xcg`` when that list is empty.

    Raises
    ------
    InputError
        When the scenario has no ``[[design]]`` entry (naming the file).
    """
    cfg: ScenarioConfig = scenario.config
    env, sch = cfg.envelope, cfg.schedule
    if not cfg.design:
        raise InputError(
            f"{scenario.path}: key 'design': a schedule needs at least one [[design]] table; "
            "allowed: [[design]] with recipe = 'pitch_rate_cas' | 'lateral_ltr' | ..."
        )
    w = tuple(float(x) for x in (default_omega() if omega_rps is None else omega_rps))
    xcgs = [float(x) for x in sch.xcg or (cfg.aircraft.xcg,)]
    out: list[ScheduleSettings] = []
    for di, d, xcg in ((i, d, x) for i, d in enumerate(cfg.design) for x in xcgs):
        out.append(
            ScheduleSettings(
                vt_fps=tuple(sorted(set(env.vt_fps))),
                alt_ft=tuple(sorted(set(env.alt_ft))),
                recipe=d.recipe,
                params=to_plain(d.params),
                xcg=xcg,
                name=f"schedule_{d.recipe}" + (f"_xcg{xcg:g}" if len(xcgs) > 1 else ""),
                gamma_rad=math.radians(env.gamma_deg),
                aircraft=cfg.aircraft.name,
                refine=bool(sch.refine),
                min_spacing_vt_fps=float(sch.min_spacing_vt_fps),
                min_spacing_alt_ft=float(sch.min_spacing_alt_ft),
                model_form=bool(cfg.bounds.model_form) or "jsbsim" in env.models,
                omega_rps=w,
                nonsquare_rule=sch.nonsquare_rule,
                controller_dt_s=1.0 / float(cfg.simulation.controller_rate_hz),
                design_index=di,
            )
        )
    return out


def is_controller_recipe(recipe: str) -> bool:
    """Whether a design recipe's controller commands plant surfaces (a loop to check).

    Decided from the recipe registry: a recipe whose ``RECIPE_COMMANDS`` entry is empty (an
    estimator) commands nothing. An unknown name counts as a controller, so that the schedule
    run reports it as unknown.
    """
    return bool(RECIPE_COMMANDS.get(recipe, (recipe,)))


def scheduled_settings(
    scenario: Any, omega_rps: Iterable[float] | None = None
) -> list[ScheduleSettings]:
    """The schedules a scenario asks to check: its ``[[design]]`` entries with
    ``scheduled = true`` that are controllers (an estimator has no loop), one per c.g."""
    settings = settings_from_scenario(scenario, omega_rps)
    designs = scenario.config.design
    per_design = len(settings) // len(designs)
    return [
        s
        for i, s in enumerate(settings)
        if designs[i // per_design].scheduled
        and is_controller_recipe(designs[i // per_design].recipe)
    ]
