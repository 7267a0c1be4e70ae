"""Scenario files: strict TOML validation with file:line errors, defaults filled in.

A scenario is one TOML file that drives the whole chain (see ``SCHEMA`` below and the README
for every key, its unit and its default). Validation happens before any work starts: an
unknown key, a wrong type, a value out of range or a missing required key raises
:class:`flightval.errors.InputError` whose one-line message names the file, the line, the dotted
key, what was given and what is allowed.
"""

from __future__ import annotations

import difflib
import json
import math
import re
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flightval.errors import InputError
from flightval.models import MODEL_BACKENDS

_MISSING = object()


@dataclass(frozen=True)
class Key:
    """One scalar or list key of a scenario table.

    Attributes
    ----------
    kind : 'float', 'int', 'bool', 'str', 'list[float]', 'list[int]', 'list[str]', or 'any'
        ('any' takes a value checked by ``check``)
    default : value used when the key is absent (absent and no default: required)
    choices : allowed values (for 'str' and 'list[str]')
    min, max : inclusive range (for numbers and number lists)
    positive : require > 0 (numbers)
    doc : one line for the README / --help
    check : extra validation; returns an error text or None
    nonempty : (lists) at least one entry
    unique : (lists) no entry twice
    """

    kind: str
    default: Any = _MISSING
    choices: tuple | None = None
    min: float | None = None
    max: float | None = None
    positive: bool = False
    doc: str = ""
    check: Callable[[Any], str | None] | None = None
    nonempty: bool = False
    unique: bool = False


@dataclass(frozen=True)
class Table:
    """A TOML table of known keys; ``many`` for an array of tables ``[[name]]``.

    ``free`` tables accept any keys (validated later by the stage that uses them, e.g. the
    keyword parameters of a design recipe).
    """

    keys: Mapping[str, Key | Table] = field(default_factory=dict)
    many: bool = False
    required: bool = False
    free: bool = False
    doc: str = ""


def _origin_problem(values: list) -> str | None:
    if not values:
        return None
    if len(values) != 3 or not -90 <= values[0] <= 90 or not -180 <= values[1] <= 180:
        return f"{values!r} is not [lat deg (-90..90), lon deg (-180..180), alt m]"
    return None


def _scenario_name_problem(name: str) -> str | None:
    from flightval.paths import ALLOWED_NAME, name_problem

    problem = name_problem(name)
    return f"{problem}; a scenario name is {ALLOWED_NAME}" if problem else None


def _aircraft_problem(name: str) -> str | None:
    from flightval.aircraft import bundled_aircraft, resolve_aircraft_dir

    try:
        resolve_aircraft_dir(name)
    except InputError:
        return (
            f"{name!r} is not a folder and not a bundled aircraft (bundled: "
            f"{', '.join(bundled_aircraft()) or 'none found'}; or a path to a folder of the "
            "same format, relative to the working directory)"
        )
    return None


#: Peak memory of one closed-loop run per controller sample [bytes], roughly: the run's
#: ``SimResult`` arrays (``flightval.simulate.result``: t, 13 states, 4 outputs, 4 commands,
#: 3 surfaces, 6 gust components, controller states, measurements and their noise,
#: references and gains, about 48 float64 columns = 0.4 kB) held while its MCAP log is written
#: and read back for the metrics (about 5.5 kB more; tracemalloc of pitch_rate_cas and
#: lateral_ltr runs at 1 kHz).
SIM_BYTES_PER_SAMPLE = 6000
#: A run whose estimate (duration_s x controller_rate_hz x SIM_BYTES_PER_SAMPLE) is above this
#: is refused before any work starts [bytes].
SIM_MEMORY_LIMIT_BYTES = 4 * 1024**3
_MODELS = tuple(MODEL_BACKENDS)
_GUST_LEVELS = ("none", "light", "moderate", "severe")
#: Requirement groups ``requirements.fail_on`` may name (docs/requirements.md).
REQUIREMENT_GROUPS = (
    "bounds",
    "model_form",
    "margins",
    "disk_margins",
    "fq_level",
    "flying_qualities",
    "command_response",
    "gust_response",
    "schedule",
)

SCHEMA = Table(
    {
        "scenario": Table(
            {
                "name": Key(
                    "str",
                    doc="scenario name (used in log and report names)",
                    check=_scenario_name_problem,
                ),
                "description": Key("str", default="", doc="one line shown in the report"),
            },
            required=True,
        ),
        "aircraft": Table(
            {
                "name": Key(
                    "str",
                    default="f16",
                    doc="bundled aircraft or a data folder",
                    check=_aircraft_problem,
                ),
                "xcg": Key("float", default=0.35, min=0.0, max=1.0, doc="c.g. [fraction cbar]"),
            }
        ),
        "envelope": Table(
            {
                "vt_fps": Key(
                    "list[float]",
                    min=100.0,
                    max=1500.0,
                    nonempty=True,
                    unique=True,
                    doc="true airspeeds [ft/s]",
                ),
                "alt_ft": Key(
                    "list[float]",
                    default=[0.0],
                    min=-1000.0,
                    max=60000.0,
                    nonempty=True,
                    unique=True,
                    doc="altitudes [ft]",
                ),
                "gamma_deg": Key(
                    "float", default=0.0, min=-30.0, max=30.0, doc="flight-path angle [deg]"
                ),
                "models": Key(
                    "list[str]",
                    default=["casadi"],
                    choices=_MODELS,
                    nonempty=True,
                    unique=True,
                    doc="models trimmed and linearised at each point",
                ),
            },
            required=True,
        ),
        "design": Table(
            {
                "recipe": Key("str", doc="design recipe (see flightval.design.recipes)"),
                "scheduled": Key(
                    "bool",
                    default=True,
                    doc="gain-schedule this design over the grid (schedule check, simulation)",
                ),
                "params": Table(free=True, doc="keyword parameters of the recipe"),
            },
            many=True,
        ),
        "bounds": Table(
            {
                "gust_sigma_fps": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    max=100.0,
                    doc="gust intensity for the attenuation bound [ft/s] (0: no bound)",
                ),
                "gust_scale_ft": Key(
                    "float", default=1750.0, positive=True, doc="gust scale length [ft]"
                ),
                "flex_wn_rps": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    doc="neglected flexible mode frequency [rad/s] (0: none)",
                ),
                "flex_zeta": Key(
                    "float",
                    default=0.3,
                    min=0.0,
                    max=2.0,
                    doc="neglected flexible mode damping [-]",
                ),
                "multiplicative_num": Key(
                    "list[float]", default=[], doc="m(s) numerator coefficients, e.g. [1, 2]"
                ),
                "multiplicative_den": Key(
                    "list[float]", default=[], doc="m(s) denominator coefficients, e.g. [20]"
                ),
                "model_form": Key(
                    "bool", default=False, doc="also check the CasADi-vs-JSBSim m(w)"
                ),
                "model_form_required": Key(
                    "bool", default=False, doc="a failed model-form check fails the run"
                ),
                "gust_output": Key(
                    "str",
                    default="q",
                    choices=("q", "alpha", "theta", "nz", "beta", "phi", "p", "r"),
                    doc="output whose gust error the attenuation bound limits",
                ),
                "gust_allowed_error": Key(
                    "float",
                    default=0.05,
                    positive=True,
                    doc="allowed gust error of that output [its convention unit]",
                ),
                "gust_band_rps": Key(
                    "float", default=1.0, positive=True, doc="gust band upper end [rad/s]"
                ),
                "reduced_model_keep_below_rps": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    doc="reduced-order model keeps modes slower than this [rad/s] (0: off)",
                ),
            }
        ),
        "requirements": Table(
            {
                "gain_margin_db": Key(
                    "float",
                    default=6.0,
                    positive=True,
                    max=40.0,
                    doc="loop-at-a-time gain margin, up and down, each actuator and sensor "
                    "loop [dB] (MIL-F-9490D)",
                ),
                "phase_margin_deg": Key(
                    "float",
                    default=45.0,
                    positive=True,
                    max=90.0,
                    doc="loop-at-a-time phase margin [deg] (MIL-F-9490D)",
                ),
                "margin_bands": Key(
                    "bool",
                    default=False,
                    doc="MIL-F-9490D frequency bands: 4.5 dB / 30 deg below 0.06 Hz, "
                    "8 dB / 60 deg above the first structural mode",
                ),
                "structural_mode_hz": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    doc="first structural mode for margin_bands [Hz] (0: none)",
                ),
                "disk_margin_alpha": Key(
                    "float",
                    default=0.667,
                    min=0.0,
                    max=2.0,
                    doc="multiloop disk margin at plant input and output [-] "
                    "(0.667 = +-6 dB, +-36.9 deg)",
                ),
                "disk_margin_judged": Key(
                    "str",
                    default="loop_independent",
                    choices=("loop_independent", "full_complex"),
                    doc="disk margin judged (the other is shown beside it)",
                ),
                "flight_phase": Key(
                    "str",
                    default="A",
                    choices=("A", "B", "C"),
                    doc="MIL-F-8785C flight-phase category (class IV)",
                ),
                "combat": Key(
                    "bool",
                    default=False,
                    doc="Category A combat / ground attack (Dutch roll zeta >= 0.4)",
                ),
                "level": Key(
                    "int",
                    default=1,
                    min=1,
                    max=3,
                    doc="required flying-qualities Level (MIL-F-8785C)",
                ),
                "rise_time_max_s": Key(
                    "float",
                    default=1.5,
                    positive=True,
                    doc="calm-air step response: 10-90 % rise time at most [s]",
                ),
                "overshoot_max_pct": Key(
                    "float",
                    default=30.0,
                    min=0.0,
                    doc="calm-air step response: overshoot at most [%]",
                ),
                "settling_time_max_s": Key(
                    "float",
                    default=5.0,
                    positive=True,
                    doc="calm-air step response: 2 % settling time at most [s]",
                ),
                "steady_state_error_max": Key(
                    "float",
                    default=0.05,
                    min=0.0,
                    doc="calm-air step response: final error at most [fraction of the step]",
                ),
                "gust_rms_alpha_max_rad": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    doc="gust-only run: RMS alpha deviation at most [rad] (0: not judged)",
                ),
                "gust_rms_q_max_rps": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    doc="gust-only run: RMS q deviation at most [rad/s] (0: not judged)",
                ),
                "gust_rms_nz_max_g": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    doc="gust-only run: RMS nz deviation at most [g] (0: not judged)",
                ),
                "surface_position_max_frac": Key(
                    "float",
                    default=1.0,
                    positive=True,
                    max=1.0,
                    doc="gust-only run: peak surface deflection at most [fraction of travel]",
                ),
                "surface_rate_max_frac": Key(
                    "float",
                    default=1.0,
                    positive=True,
                    max=1.0,
                    doc="gust-only run: peak surface rate at most [fraction of the rate limit]",
                ),
                "fail_on": Key(
                    "list[str]",
                    default=["bounds", "margins", "disk_margins", "fq_level", "schedule"],
                    choices=REQUIREMENT_GROUPS,
                    doc="requirement groups whose failure fails the run (the rest warn)",
                ),
                "judged_models": Key(
                    "list[str]",
                    default=["casadi"],
                    choices=_MODELS,
                    doc="models whose linear-plant verdicts may fail the run (others warn)",
                ),
            }
        ),
        "schedule": Table(
            {
                "enabled": Key("bool", default=False, doc="run the gain-schedule check"),
                "refine": Key("bool", default=True, doc="add midpoints where a cell fails"),
                "min_spacing_vt_fps": Key(
                    "float",
                    default=25.0,
                    positive=True,
                    doc="refinement stops at this VT spacing [ft/s]",
                ),
                "min_spacing_alt_ft": Key(
                    "float",
                    default=2500.0,
                    positive=True,
                    doc="refinement stops at this altitude spacing [ft]",
                ),
                "xcg": Key(
                    "list[float]",
                    default=[],
                    min=0.0,
                    max=1.0,
                    unique=True,
                    doc="c.g. values, one schedule each [fraction cbar] (empty: aircraft.xcg)",
                ),
                "nonsquare_rule": Key(
                    "str",
                    default="exact",
                    choices=("exact", "additive"),
                    doc="non-square plant: exact closed loops decide, or the additive bound too",
                ),
            }
        ),
        "simulation": Table(
            {
                "enabled": Key("bool", default=True, doc="run nonlinear simulations"),
                "models": Key(
                    "list[str]",
                    default=["casadi"],
                    choices=_MODELS,
                    unique=True,
                    doc="models flown (at least one when enabled)",
                ),
                "duration_s": Key(
                    "float",
                    default=10.0,
                    positive=True,
                    max=3600.0,
                    doc="simulated time per run [s]; duration_s x controller_rate_hz samples x "
                    f"~{SIM_BYTES_PER_SAMPLE / 1000:g} kB must stay within "
                    f"{SIM_MEMORY_LIMIT_BYTES / 1024**3:g} GiB per run",
                ),
                "controller_rate_hz": Key(
                    "float",
                    default=100.0,
                    positive=True,
                    max=2000.0,
                    doc="sample rate of the controller software [Hz] (sampled and held; the "
                    "plant is integrated at 0.01 s or finer whatever this rate)",
                ),
                "gust": Key(
                    "str", default="none", choices=_GUST_LEVELS, doc="Dryden intensity level"
                ),
                "gust_sigma_fps": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    max=100.0,
                    doc="overrides the level's vertical intensity when > 0",
                ),
                "gust_scale_ft": Key(
                    "float",
                    default=0.0,
                    min=0.0,
                    doc="overrides the standard's scale lengths when > 0 [ft]",
                ),
                "seeds": Key(
                    "list[int]",
                    default=[0],
                    min=0,
                    unique=True,
                    doc="one run per seed and point (at least one when enabled)",
                ),
                "sensor_noise": Key("bool", default=False, doc="add sensor noise"),
                "monte_carlo_runs": Key(
                    "int", default=0, min=0, max=100000, doc="extra seeded runs per point (0: none)"
                ),
                "points": Key(
                    "list[int]",
                    default=[],
                    min=0,
                    unique=True,
                    doc="indices of envelope points to simulate (empty: all)",
                ),
                "designs": Key(
                    "list[int]",
                    default=[],
                    min=0,
                    unique=True,
                    doc="indices of [[design]] entries flown together (empty: all controllers)",
                ),
                "scheduled": Key(
                    "bool",
                    default=True,
                    doc="fly the gain schedule over the grid when every point was designed",
                ),
                "command": Table(
                    {
                        "kind": Key(
                            "str",
                            default="step",
                            choices=("step", "doublet", "ramp", "bank_to_bank", "none"),
                            doc="command shape",
                        ),
                        "channel": Key(
                            "str",
                            default="q",
                            choices=("q", "phi", "beta", "nz", "alpha"),
                            doc="controller reference it drives",
                        ),
                        "amplitude": Key(
                            "float", default=0.0, doc="[rad] or [rad/s] or [g] per channel"
                        ),
                        "start_s": Key("float", default=1.0, min=0.0, doc="command start [s]"),
                        "width_s": Key(
                            "float",
                            default=2.0,
                            positive=True,
                            doc="doublet half-width, ramp duration, bank hold time [s]",
                        ),
                    },
                    many=True,
                ),
            }
        ),
        "output": Table(
            {
                "log_dir": Key("str", default="logs", doc="where logs and the report go"),
                "geodetic_origin": Key(
                    "list[float]",
                    default=[],
                    check=_origin_problem,
                    doc="[lat deg, lon deg, alt m] of north = east = 0: logs get a LocationFix",
                ),
                "plots": Key("bool", default=True, doc="write figures (σ-plots, time histories)"),
                "report": Key(
                    "str",
                    default="html",
                    choices=("html", "markdown", "none"),
                    doc="report format in the run folder",
                ),
            }
        ),
    }
)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: every key present (defaults filled in).

    Attributes
    ----------
    path : the file it was read from
    config : nested plain data, as in the file plus defaults
    text : the file's text (stored in every log)
    overrides : the dotted keys set by ``--set`` (their errors say ``FILE (--set)``)
    """

    path: Path
    config: dict
    text: str
    overrides: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return self.config["scenario"]["name"]

    def __getitem__(self, key: str) -> Any:
        return self.config[key]

    def to_dict(self) -> dict:
        return {"path": str(self.path), **self.config}

    def to_json(self) -> str:
        return json.dumps(self.config, sort_keys=True)

    def locate(self, dotted_key: str) -> int | None:
        """Line number (1-based) of a dotted key in the file, if it can be found."""
        return locate_key(self.text, dotted_key)

    def error(self, dotted_key: str, problem: str, allowed: str) -> InputError:
        """The one-line bad-input error for a key of this file (FILE:LINE: key ...; allowed),
        ``FILE (--set): key ...`` when the key's value came from ``--set``."""
        if _overridden(dotted_key, self.overrides):
            return InputError(
                f"{self.path} (--set): key '{dotted_key}': {problem}; allowed: {allowed}"
            )
        return _fail(self.path, self.text, dotted_key, problem, allowed)


def load_scenario(path: str | Path, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Read and validate a scenario file.

    Parameters
    ----------
    path : the TOML file
    overrides : dotted keys to set after reading (e.g. {'simulation.duration_s': 2.0}),
        validated like the file's own keys

    Raises
    ------
    InputError
        One line: ``FILE:LINE: key 'a.b': <what is wrong>; allowed: <...>``.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: scenario file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read scenario file: {exc}") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML: {exc}") from None
    for dotted, value in (overrides or {}).items():
        _set_dotted(raw, dotted, value, path)
    try:
        config = _validate_table(SCHEMA, raw, "", path, text)
    except InputError as exc:
        message = str(exc)
        named = re.search(r": key '([^']*)'", message)
        if named and _overridden(named.group(1), tuple(overrides or {})):
            where = re.escape(str(path)) + r"(:\d+)?: "
            raise InputError(re.sub(where, f"{path} (--set): ", message, count=1)) from None
        raise
    return Scenario(path=path, config=config, text=text, overrides=tuple(overrides or {}))


def _overridden(dotted: str, overrides: tuple[str, ...]) -> bool:
    """Whether the value of key ``dotted`` came from one of the ``--set`` keys: the key itself,
    a key inside a value set (``simulation.command[0].kind`` of ``simulation.command``), or
    the table a set key was aimed into (``simulation.foo`` of ``simulation.foo.x``)."""
    for o in overrides:
        if o == dotted or o.startswith((f"{dotted}.", f"{dotted}[")):
            return True
        if dotted.startswith((f"{o}.", f"{o}[")):
            return True
    return False


def _set_dotted(data: dict, dotted: str, value: Any, path: Path | None = None) -> None:
    """Set ``a.b.c`` (tables) or ``design[0].params.gains`` (an entry of an array of tables).

    Raises
    ------
    InputError
        ``FILE (--set): key ...`` when an index names an entry the array of tables does not
        have, or a part of the key is a value (``simulation.duration_s.x``) or an array of
        tables without an index (``design.recipe``) rather than a table.
    """

    def bad(problem: str, allowed: str) -> InputError:
        where = f"{path} (--set)" if path is not None else "--set"
        return InputError(f"{where}: key '{dotted}': {problem}; allowed: {allowed}")

    *parents, last = dotted.split(".")
    spec: Key | Table | None = SCHEMA
    done: list[str] = []
    for part in parents:
        m = re.fullmatch(r"([A-Za-z_][A-Za-z0-9_]*)\[(\d+)\]", part)
        name = part if m is None else m.group(1)
        prefix = ".".join([*done, name])
        spec = spec.keys.get(name) if isinstance(spec, Table) and not spec.free else None
        if isinstance(spec, Key):
            raise bad(
                f"'{prefix}' is a {spec.kind} value, not a table of keys",
                f"--set {prefix}=VALUE with VALUE {_describe(spec)}",
            )
        if m is None:
            if name not in data and isinstance(spec, Table) and spec.many:
                data[name] = []
            current = data.setdefault(name, {})
            if isinstance(current, list) and all(isinstance(e, dict) for e in current):
                n = len(current)
                raise bad(
                    f"'{prefix}' is an array of tables [[{prefix}]]; an entry needs an index",
                    f"{name}[0]..{name}[{n - 1}]" if n else f"no [[{prefix}]] entries exist",
                )
            if not isinstance(current, dict):
                raise bad(f"'{prefix}' is {current!r}, not a table", f"--set {prefix}=VALUE")
            data = current
            done.append(name)
            continue
        index = int(m.group(2))
        entries = data.get(name)
        if not isinstance(entries, list) or index >= len(entries):
            n = len(entries) if isinstance(entries, list) else 0
            allowed = f"{name}[0]..{name}[{n - 1}]" if n else f"no [[{name}]] entries exist"
            raise bad(f"no entry {part}", allowed)
        if not isinstance(entries[index], dict):
            raise bad(
                f"'{prefix}[{index}]' is {entries[index]!r}, not a table",
                f"--set {prefix}=[...]",
            )
        data = entries[index]
        done.append(part)
    data[last] = value


def _fail(path: Path, text: str, dotted: str, problem: str, allowed: str) -> InputError:
    line = locate_key(text, dotted)
    where = f"{path}:{line}" if line else f"{path}"
    return InputError(f"{where}: key '{dotted}': {problem}; allowed: {allowed}")


def _validate_table(spec: Table, raw: Any, prefix: str, path: Path, text: str) -> dict:
    if not isinstance(raw, dict):
        raise _fail(path, text, prefix, f"expected a table, got {raw!r}", "a TOML table")
    if spec.free:
        return dict(raw)
    out: dict[str, Any] = {}
    for key in raw:
        if key not in spec.keys:
            dotted = f"{prefix}.{key}" if prefix else key
            close = difflib.get_close_matches(key, list(spec.keys), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise _fail(path, text, dotted, f"unknown key{hint}", ", ".join(spec.keys))
    for key, sub in spec.keys.items():
        dotted = f"{prefix}.{key}" if prefix else key
        if isinstance(sub, Table):
            if key not in raw:
                if sub.required:
                    raise _fail(path, text, dotted, "missing required table", f"[{dotted}]")
                out[key] = [] if sub.many else _validate_table(sub, {}, dotted, path, text)
            elif sub.many:
                items = raw[key] if isinstance(raw[key], list) else [raw[key]]
                out[key] = [
                    _validate_table(sub, item, f"{dotted}[{i}]", path, text)
                    for i, item in enumerate(items)
                ]
            else:
                out[key] = _validate_table(sub, raw[key], dotted, path, text)
            continue
        if key not in raw:
            if sub.default is _MISSING:
                raise _fail(path, text, dotted, "missing required key", _describe(sub))
            out[key] = sub.default
            continue
        out[key] = _validate_value(sub, raw[key], dotted, path, text)
    return out


def _describe(spec: Key) -> str:
    parts = [" | ".join(map(str, spec.choices))] if spec.choices else [spec.kind]
    if spec.min is not None or spec.max is not None or spec.positive:
        lo = (
            "(0"
            if spec.positive and spec.min is None
            else ("(-inf" if spec.min is None else f"[{spec.min:g}")
        )
        hi = "inf)" if spec.max is None else f"{spec.max:g}]"
        parts.append(f"in {lo}, {hi}")
    parts += [w for w, on in (("non-empty", spec.nonempty), ("unique", spec.unique)) if on]
    if spec.doc:
        parts.append(f"({spec.doc})")
    return " ".join(parts)


def _validate_value(spec: Key, value: Any, dotted: str, path: Path, text: str) -> Any:
    def bad(problem: str) -> InputError:
        return _fail(path, text, dotted, problem, _describe(spec))

    if spec.kind == "any":
        checked = value
    elif spec.kind.startswith("list["):
        item_kind = spec.kind[5:-1]
        if not isinstance(value, list):
            raise bad(f"expected a list of {item_kind}, got {value!r}")
        checked = [_scalar(item_kind, v, bad) for v in value]
        if spec.nonempty and not checked:
            raise bad("empty list (nothing would run)")
        if spec.unique:
            repeated = [v for i, v in enumerate(checked) if v in checked[:i]]
            if repeated:
                raise bad(f"{repeated[0]!r} given more than once in {value!r}")
    else:
        checked = _scalar(spec.kind, value, bad)
    for v in checked if isinstance(checked, list) else [checked]:
        if spec.choices is not None and v not in spec.choices:
            raise bad(f"{v!r} is not an allowed value")
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            if spec.min is not None and v < spec.min:
                raise bad(f"{v!r} is below the minimum")
            if spec.max is not None and v > spec.max:
                raise bad(f"{v!r} is above the maximum")
            if spec.positive and not v > 0:
                raise bad(f"{v!r} must be > 0")
    if spec.check is not None:
        problem = spec.check(checked)
        if problem:
            raise bad(problem)
    return checked


def _scalar(kind: str, value: Any, bad: Callable[[str], InputError]) -> Any:
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad(f"expected a number, got {value!r}")
        if not math.isfinite(value):
            raise bad(f"expected a finite number, got {value!r}")
        return float(value)
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad(f"expected an integer, got {value!r}")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise bad(f"expected true or false, got {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise bad(f"expected a string, got {value!r}")
        return value
    raise AssertionError(f"unknown schema kind {kind}")


_HEADER = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.\-\s\"']+?)\s*\]\]?\s*(#.*)?$")
_ASSIGN = re.compile(r"^\s*([A-Za-z0-9_\-.\"' ]+?)\s*=")


def locate_key(text: str, dotted: str) -> int | None:
    """Best-effort line number of a dotted key (``a.b[1].c``) in TOML text.

    Finds the key's own line, else the line of its nearest enclosing table header or key.
    """
    target = re.sub(r"\[(\d+)\]", r".#\1", dotted).split(".") if dotted else []
    best: tuple[int, int] | None = None  # (matched parts, line)
    table: list[str] = []
    counts: dict[str, int] = {}
    for lineno, line in enumerate(text.splitlines(), start=1):
        header = _HEADER.match(line)
        if header:
            names = [p.strip().strip("\"'") for p in header.group(2).split(".")]
            if header.group(1) == "[[":
                name = ".".join(names)
                index = counts.get(name, -1) + 1
                counts[name] = index
                table = [*names, f"#{index}"]
            else:  # [a.b] after [[a]] is a sub-table of the last entry of a
                table = []
                for i, part in enumerate(names):
                    table.append(part)
                    if i < len(names) - 1 and ".".join(names[: i + 1]) in counts:
                        table.append(f"#{counts['.'.join(names[: i + 1])]}")
            path = table
        else:
            assign = _ASSIGN.match(line)
            if not assign:
                continue
            path = table + [p.strip().strip("\"'") for p in assign.group(1).split(".")]
        matched = 0
        for a, b in zip(path, target, strict=False):
            if a != b:
                break
            matched += 1
        if matched == len(path) and matched > 0 and (best is None or matched > best[0]):
            best = (matched, lineno)
            if matched == len(target):
                return lineno
    return best[1] if best else None


def schema_markdown(spec: Table = SCHEMA, prefix: str = "") -> str:
    """Every scenario key as a Markdown table (the README's scenario reference)."""
    rows = [] if prefix else ["| key | allowed | default | meaning |", "|---|---|---|---|"]
    for key, sub in spec.keys.items():
        dotted = f"{prefix}.{key}" if prefix else key
        if isinstance(sub, Table):
            if sub.free:
                rows.append(f"| `{dotted}.*` | any | | {sub.doc} |")
            else:
                rows.append(schema_markdown(sub, f"{dotted}[]" if sub.many else dotted))
            continue
        default = "required" if sub.default is _MISSING else f"`{json.dumps(sub.default)}`"
        allowed = " \\| ".join(map(str, sub.choices)) if sub.choices else sub.kind
        limits = [f">= {sub.min:g}" if sub.min is not None else "", "> 0" if sub.positive else "",
                  f"<= {sub.max:g}" if sub.max is not None else ""]  # fmt: skip
        limits += ["non-empty" if sub.nonempty else "", "unique" if sub.unique else ""]
        allowed = " ".join([allowed, *(x for x in limits if x)])
        rows.append(f"| `{dotted}` | {allowed} | {default} | {sub.doc} |")
    return "\n".join(rows)
