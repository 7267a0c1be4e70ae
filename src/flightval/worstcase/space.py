"""The search space of the worst-case search: bounded dimensions and the case they decode to.

A :class:`SearchSpace` is a tuple of :class:`Dimension` (the searched ones, each with bounds,
a unit and whether it is an integer) plus the values held fixed. A point ``x`` of the box
decodes to a :class:`WorstCase` (:meth:`SearchSpace.decode`): the flight condition, the
random (Dryden) and discrete (1-cosine) gusts, the commands' amplitude scales and start times,
and the uncertain model parameters. The blocks, in order:

1. flight condition: ``vt_fps`` [ft/s], ``alt_ft`` [ft], ``xcg`` [fraction cbar];
2. gusts: ``gust_sigma_scale`` [-], ``gust_seed`` (integer), ``discrete_gust_fps`` [ft/s],
   ``discrete_gust_length_ft`` [ft], ``discrete_gust_onset_s`` [s],
   ``discrete_gust_direction_deg`` [deg];
3. commands: ``command<i>_scale`` [-], ``command<i>_start_s`` [s] per ``[[simulation.command]]``
   entry i that is flown;
4. model parameters: ``param:<name>`` in its unit (``flightval.models.parameters``), from the
   scenario's ``[uncertainty]`` table (:func:`flightval.worstcase.setup.parameter_dimensions`).

A dimension whose bounds coincide is not searched: its value is in ``fixed``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from flightval.errors import InputError

__all__ = ["BLOCKS", "Block", "Dimension", "SearchSpace", "WorstCase"]

#: The block a dimension belongs to (module docstring).
Block = Literal["condition", "gust", "command", "parameter"]
BLOCKS: tuple[Block, ...] = ("condition", "gust", "command", "parameter")


@dataclass(frozen=True)
class Dimension:
    """One searched quantity.

    Attributes
    ----------
    name : its name in the case (e.g. 'vt_fps', 'command0_scale', 'param:cm_static')
    lower, upper : bounds [unit], lower < upper
    unit : unit of the value
    block : the block it belongs to
    integer : an integer quantity (searched with ``integrality``)
    """

    name: str
    lower: float
    upper: float
    unit: str
    block: Block
    integer: bool = False

    def __post_init__(self) -> None:
        if not self.lower < self.upper:
            raise InputError(
                f"worst-case dimension {self.name!r}: bounds [{self.lower:g}, {self.upper:g}] "
                "need lower < upper (equal bounds fix the value)"
            )


@dataclass(frozen=True)
class WorstCase:
    """One case of the search, decoded from a point of the box.

    Attributes
    ----------
    vt_fps, alt_ft, xcg : flight condition [ft/s], [ft], [fraction cbar]
    gust_sigma_scale : multiplier of the Dryden intensities [-] (0: no random gust)
    gust_seed : seed of the Dryden record [-]
    discrete_gust_fps, discrete_gust_length_ft, discrete_gust_onset_s,
    discrete_gust_direction_deg : the 1-cosine gust [ft/s], [ft], [s], [deg]
    command_scales : amplitude multiplier of each scenario command [-]
    command_starts_s : start time of each scenario command [s]
    parameters : uncertain model parameters {name: value [its unit]}
    """

    vt_fps: float
    alt_ft: float
    xcg: float
    gust_sigma_scale: float = 0.0
    gust_seed: int = 0
    discrete_gust_fps: float = 0.0
    discrete_gust_length_ft: float = 500.0
    discrete_gust_onset_s: float = 1.0
    discrete_gust_direction_deg: float = 0.0
    command_scales: tuple[float, ...] = ()
    command_starts_s: tuple[float, ...] = ()
    parameters: Mapping[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """Plain data (``worst_case.json``, ``--json``), units in the names."""
        return {
            "vt_fps": self.vt_fps,
            "alt_ft": self.alt_ft,
            "xcg": self.xcg,
            "gust_sigma_scale": self.gust_sigma_scale,
            "gust_seed": self.gust_seed,
            "discrete_gust_fps": self.discrete_gust_fps,
            "discrete_gust_length_ft": self.discrete_gust_length_ft,
            "discrete_gust_onset_s": self.discrete_gust_onset_s,
            "discrete_gust_direction_deg": self.discrete_gust_direction_deg,
            "command_scales": list(self.command_scales),
            "command_starts_s": list(self.command_starts_s),
            "parameters": dict(self.parameters),
        }


_SCALAR_FIELDS = (
    "vt_fps",
    "alt_ft",
    "xcg",
    "gust_sigma_scale",
    "gust_seed",
    "discrete_gust_fps",
    "discrete_gust_length_ft",
    "discrete_gust_onset_s",
    "discrete_gust_direction_deg",
)


@dataclass(frozen=True)
class SearchSpace:
    """The searched dimensions and the fixed values of every other case quantity.

    Attributes
    ----------
    dimensions : the searched dimensions, in block order
    fixed : the values held fixed, by the dimension names of the module docstring
    command_ids : the ``[[simulation.command]]`` indices i of the commands flown (their
        ``command<i>_*`` names; 'none' and zero-amplitude entries are not flown)
    """

    dimensions: tuple[Dimension, ...]
    fixed: Mapping[str, float]
    command_ids: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        names = [d.name for d in self.dimensions]
        twice = sorted({n for n in names if names.count(n) > 1} | (set(names) & set(self.fixed)))
        if twice:
            raise InputError(f"worst-case dimensions named twice: {', '.join(twice)}")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.dimensions)

    @property
    def bounds(self) -> list[tuple[float, float]]:
        """(lower, upper) of each dimension, as ``differential_evolution`` takes them."""
        return [(d.lower, d.upper) for d in self.dimensions]

    @property
    def integrality(self) -> np.ndarray:
        """Whether each dimension is an integer (``differential_evolution(integrality=)``)."""
        return np.array([d.integer for d in self.dimensions], bool)

    def values(self, x: Sequence[float]) -> dict[str, float]:
        """Every quantity by name: the point's (integers rounded) and the fixed ones."""
        point = np.asarray(x, float)
        if point.shape != (len(self.dimensions),):
            raise ValueError(f"point of shape {point.shape}; the space has {len(self.dimensions)}")
        out = dict(self.fixed)
        for d, v in zip(self.dimensions, point, strict=True):
            v = float(np.clip(v, d.lower, d.upper))
            out[d.name] = float(round(v)) if d.integer else v
        return out

    def decode(self, x: Sequence[float]) -> WorstCase:
        """The case at point ``x`` of the box."""
        v = self.values(x)
        scalars = {k: v[k] for k in _SCALAR_FIELDS}
        scalars["gust_seed"] = int(scalars["gust_seed"])
        return WorstCase(
            **scalars,  # type: ignore[arg-type]
            command_scales=tuple(v[f"command{i}_scale"] for i in self.command_ids),
            command_starts_s=tuple(v[f"command{i}_start_s"] for i in self.command_ids),
            parameters={k[6:]: val for k, val in v.items() if k.startswith("param:")},
        )

    def uniform_samples(self, n: int, seed: int | np.random.SeedSequence) -> np.ndarray:
        """``n`` uniform points of the box (integers uniform over their values), shape
        (n, dimensions), from a ``numpy.random.SeedSequence`` (an int: ``SeedSequence(seed)``):
        the same points whatever runs them."""
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        rng = np.random.default_rng(ss)
        lo = np.array([d.lower for d in self.dimensions], float)
        hi = np.array([d.upper for d in self.dimensions], float)
        out = lo + (hi - lo) * rng.random((int(n), len(self.dimensions)))
        ints = self.integrality
        if ints.any():
            # every integer in [lower, upper] equally likely
            span = np.floor(hi[ints]) - np.ceil(lo[ints]) + 1.0
            out[:, ints] = np.ceil(lo[ints]) + np.floor(
                rng.random((int(n), int(ints.sum()))) * span
            )
        return out

    def describe(self) -> list[dict]:
        """The searched dimensions as plain data (name, bounds, unit, block, integer)."""
        return [
            {
                "name": d.name,
                "lower": d.lower,
                "upper": d.upper,
                "unit": d.unit,
                "block": d.block,
                "integer": d.integer,
            }
            for d in self.dimensions
        ]
