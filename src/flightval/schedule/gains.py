"""Gain schedules: designed gains tabulated over (VT, altitude) with linear interpolation.

The table is a tensor grid ``vt_fps × alt_ft``; each named gain has one value per grid node
(NaN where a point could not be trimmed or designed). Between nodes the gains are interpolated
bilinearly, the usual rule for tabulated gain schedules (Stevens, Lewis & Johnson, *Aircraft
Control and Simulation*, 3rd ed., Wiley 2016, on gain scheduling).

Edge rule: a query outside the envelope is clamped to the nearest edge of the grid (the gains of
the edge are held, never extrapolated) and the answer is flagged ``clamped_vt`` / ``clamped_alt``.
A query whose cell has a missing corner takes the gains of the nearest designed node (distance
measured in grid-cell units; ties go to the lower VT, then the lower altitude) and is flagged
``missing_corner``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flightval.errors import InputError

__all__ = ["SCHEDULE_FORMAT", "GainSchedule", "ScheduledGains"]

#: Format tag written into schedule files (bumped only on an incompatible change).
SCHEDULE_FORMAT = "flightval-gain-schedule/1"


@dataclass(frozen=True)
class ScheduledGains:
    """Gains looked up in a schedule at one flight condition.

    Attributes
    ----------
    vt_fps, alt_ft : the condition asked for [ft/s], [ft]
    gains : interpolated gains by name
    flags : why the answer is not a plain interpolation ('clamped_vt', 'clamped_alt',
        'missing_corner'); empty inside the envelope
    """

    vt_fps: float
    alt_ft: float
    gains: dict[str, float]
    flags: tuple[str, ...] = ()


@dataclass(frozen=True)
class GainSchedule:
    """Named gains on a tensor grid of true airspeed and altitude.

    Attributes
    ----------
    recipe : design recipe that produced the gains (e.g. 'pitch_rate_cas')
    vt_fps : ascending grid of true airspeed, shape (n_vt,) [ft/s]
    alt_ft : ascending grid of altitude, shape (n_alt,) [ft]
    gains : gain name -> array of shape (n_vt, n_alt); NaN where no design exists
    xcg : centre of gravity the designs were made at [fraction of cbar]
    units : gain name -> unit text (as the recipe defines the gains)
    params : the recipe's keyword parameters
    qbar_psf, mach : dynamic pressure [lbf/ft^2] and Mach number [-] at each node, shape
        (n_vt, n_alt) (NaN where not trimmed), for schedules on (qbar, Mach); informative, the
        interpolation is in (vt_fps, alt_ft)
    """

    recipe: str
    vt_fps: np.ndarray
    alt_ft: np.ndarray
    gains: dict[str, np.ndarray]
    xcg: float = 0.35
    units: dict[str, str] = field(default_factory=dict)
    params: dict = field(default_factory=dict)
    qbar_psf: np.ndarray | None = None
    mach: np.ndarray | None = None

    def __post_init__(self) -> None:
        vt = np.asarray(self.vt_fps, dtype=float).ravel()
        alt = np.asarray(self.alt_ft, dtype=float).ravel()
        if vt.size == 0 or alt.size == 0:
            raise InputError("gain schedule: vt_fps and alt_ft need at least one value each")
        if np.any(np.diff(vt) <= 0) or np.any(np.diff(alt) <= 0):
            raise InputError("gain schedule: vt_fps and alt_ft must be strictly ascending")
        table = {}
        for name, values in self.gains.items():
            arr = np.asarray(values, dtype=float)
            if arr.shape != (vt.size, alt.size):
                raise InputError(
                    f"gain schedule: gain {name!r} has shape {arr.shape}, "
                    f"need (n_vt, n_alt) = {(vt.size, alt.size)}"
                )
            table[str(name)] = arr
        for name in ("qbar_psf", "mach"):
            arr = getattr(self, name)
            if arr is not None:
                arr = np.asarray(arr, dtype=float)
                if arr.shape != (vt.size, alt.size):
                    raise InputError(f"gain schedule: {name} has shape {arr.shape}")
                object.__setattr__(self, name, arr)
        object.__setattr__(self, "vt_fps", vt)
        object.__setattr__(self, "alt_ft", alt)
        object.__setattr__(self, "gains", table)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.gains)

    @property
    def designed(self) -> np.ndarray:
        """Boolean (n_vt, n_alt): nodes where every gain is finite."""
        if not self.gains:
            return np.zeros((self.vt_fps.size, self.alt_ft.size), dtype=bool)
        return np.logical_and.reduce([np.isfinite(v) for v in self.gains.values()])

    def lookup(self, vt_fps: float, alt_ft: float) -> ScheduledGains:
        """Interpolated gains at a flight condition (bilinear; edge rule in the module doc).

        Parameters
        ----------
        vt_fps : true airspeed [ft/s]
        alt_ft : altitude [ft]
        """
        flags: list[str] = []
        iv, tv, clamped = _locate(self.vt_fps, float(vt_fps))
        if clamped:
            flags.append("clamped_vt")
        ia, ta, clamped = _locate(self.alt_ft, float(alt_ft))
        if clamped:
            flags.append("clamped_alt")
        iv1 = min(iv + 1, self.vt_fps.size - 1)
        ia1 = min(ia + 1, self.alt_ft.size - 1)
        corners = [
            (iv, ia, (1 - tv) * (1 - ta)),
            (iv1, ia, tv * (1 - ta)),
            (iv, ia1, (1 - tv) * ta),
            (iv1, ia1, tv * ta),
        ]
        ok = self.designed
        needed = [(i, j, w) for i, j, w in corners if w > 0.0]
        if all(ok[i, j] for i, j, _ in needed):
            gains = {
                n: float(sum(w * v[i, j] for i, j, w in needed)) for n, v in self.gains.items()
            }
        else:
            flags.append("missing_corner")
            i, j = self._nearest_designed(iv + tv, ia + ta)
            gains = {n: float(v[i, j]) for n, v in self.gains.items()}
        return ScheduledGains(float(vt_fps), float(alt_ft), gains, tuple(flags))

    def _nearest_designed(self, fi: float, fj: float) -> tuple[int, int]:
        idx = np.argwhere(self.designed)
        if idx.size == 0:
            raise InputError("gain schedule: no designed point in the table")
        d2 = (idx[:, 0] - fi) ** 2 + (idx[:, 1] - fj) ** 2
        i, j = idx[int(np.argmin(d2))]
        return int(i), int(j)

    def to_dict(self) -> dict:
        """Kept: the schedule file format (format tag, interpolation rule), read by from_dict."""

        def clean(arr: np.ndarray) -> list:
            return [[float(x) if math.isfinite(x) else None for x in row] for row in arr]

        return {
            "format": SCHEDULE_FORMAT,
            "recipe": self.recipe,
            "xcg": float(self.xcg),
            "interpolation": "bilinear in (vt_fps, alt_ft)",
            "edge_rule": "clamp to the grid edge and flag; missing corner: nearest designed node",
            "vt_fps": self.vt_fps.tolist(),
            "alt_ft": self.alt_ft.tolist(),
            "gains": {n: clean(v) for n, v in self.gains.items()},
            "units": dict(self.units),
            "params": dict(self.params),
            "qbar_psf": None if self.qbar_psf is None else clean(self.qbar_psf),
            "mach": None if self.mach is None else clean(self.mach),
        }

    @classmethod
    def from_dict(cls, data: dict, source: str = "gain schedule") -> GainSchedule:
        """Inverse of :meth:`to_dict` (``None`` entries become NaN)."""
        given = data.get("format") if isinstance(data, dict) else None
        if given != SCHEDULE_FORMAT:
            raise InputError(f"{source}: key 'format' is {given!r}; allowed: {SCHEDULE_FORMAT!r}")

        def table(v):
            return np.array([[np.nan if x is None else x for x in row] for row in v], dtype=float)

        try:
            gains = {n: table(v) for n, v in data["gains"].items()}
            extra = {k: table(data[k]) for k in ("qbar_psf", "mach") if data.get(k) is not None}
            return cls(
                recipe=str(data["recipe"]),
                vt_fps=np.asarray(data["vt_fps"], dtype=float),
                alt_ft=np.asarray(data["alt_ft"], dtype=float),
                gains=gains,
                xcg=float(data.get("xcg", 0.35)),
                units=dict(data.get("units", {})),
                params=dict(data.get("params", {})),
                **extra,
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"{source}: malformed gain schedule ({exc})") from None

    def to_file(self, path: str | Path) -> Path:
        """Write the schedule as JSON (see :meth:`to_dict`); returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")
        return path

    @classmethod
    def from_file(cls, path: str | Path) -> GainSchedule:
        """Read a schedule written by :meth:`to_file`."""
        path = Path(path)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise InputError(f"{path}: gain schedule file not found") from None
        except (OSError, json.JSONDecodeError) as exc:
            raise InputError(f"{path}: not a JSON gain schedule ({exc})") from None
        return cls.from_dict(data, source=str(path))


def _locate(grid: np.ndarray, value: float) -> tuple[int, float, bool]:
    """Cell index i and fraction t in [0, 1] with value = grid[i] + t (grid[i+1] - grid[i]).

    Values outside the grid are clamped to its ends (third return value True).
    """
    if grid.size == 1:
        return 0, 0.0, value != grid[0]
    if value <= grid[0]:
        return 0, 0.0, value < grid[0]
    if value >= grid[-1]:
        return grid.size - 2, 1.0, value > grid[-1]
    i = int(np.searchsorted(grid, value, side="right") - 1)
    t = (value - grid[i]) / (grid[i + 1] - grid[i])
    return i, float(t), False
