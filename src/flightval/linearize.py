"""Linear models at a trim point (shared by every model backend).

``Linearization`` is the contract between the model backends and the design/analysis stages:
field names may be added to, never renamed. Units: those of ``flightval.conventions``
(states in ft/s, rad, rad/s, ft, percent; inputs throttle fraction and surfaces in deg; wind in
ft/s and rad/s).

``linearize_casadi`` evaluates exact Jacobians of a CasADi model (compiled once per model);
``identify_modes`` names the eigenvalues of any A by the eigenvector participation of
longitudinal and lateral states (Stevens, Lewis & Johnson, 3rd ed., Sec. 4.2-4.4 for the modes;
participation factors after Perez-Arriaga, Verghese & Schweppe, 1982).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from flightval.conventions import (
    INPUT_NAMES,
    LATERAL_INPUTS,
    LATERAL_STATES,
    LONGITUDINAL_INPUTS,
    LONGITUDINAL_STATES,
    OUTPUT_NAMES,
    STATE_NAMES,
    UNITS,
    WIND_NAMES,
)
from flightval.errors import InputError
from flightval.serialize import finite_or_none
from flightval.trim import TrimResult


@dataclass(frozen=True)
class Mode:
    """One mode of a linear model: an eigenvalue (pair) with its name.

    Attributes
    ----------
    name : 'short period', 'phugoid', 'roll', 'spiral', 'dutch roll', or another label
    real, imag : eigenvalue [1/s] (imag >= 0 for a complex pair)
    wn : natural frequency [rad/s]
    zeta : damping ratio [-]
    """

    name: str
    real: float
    imag: float
    wn: float
    zeta: float

    def to_dict(self) -> dict:
        """Kept: ``flightval.pipeline.results`` calls it; shape: the fields, non-finite -> None."""
        return {
            "name": self.name,
            **{k: finite_or_none(getattr(self, k)) for k in ("real", "imag", "wn", "zeta")},
        }

    @property
    def eigenvalue(self) -> complex:
        return complex(self.real, self.imag)


@dataclass(frozen=True)
class Linearization:
    """x' = A x + B u + Bw w,  y = C x + D u + Dw w about a trim point (deviation variables).

    Attributes
    ----------
    trim : the trim point
    A, B, C, D : the linear model, rows/columns named by ``states``, ``inputs``, ``outputs``
    Bw, Dw : wind input matrices, columns named by ``wind_inputs``
    states, inputs, outputs, wind_inputs : names (see ``flightval.conventions``)
    modes : the modes of A, named
    """

    trim: TrimResult
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Bw: np.ndarray
    Dw: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    wind_inputs: tuple[str, ...]
    modes: tuple[Mode, ...] = ()

    def ss(self):
        """The plant ``x' = A x + B u, y = C x + D u`` as a named ``control.StateSpace``."""
        import control

        return control.StateSpace(
            self.A, self.B, self.C, self.D,
            states=list(self.states), inputs=list(self.inputs), outputs=list(self.outputs),
        )  # fmt: skip

    def wind_ss(self):
        """The wind path ``x' = A x + Bw w, y = C x + Dw w`` as a named ``control.StateSpace``."""
        import control

        return control.StateSpace(
            self.A, self.Bw, self.C, self.Dw,
            states=list(self.states), inputs=list(self.wind_inputs), outputs=list(self.outputs),
        )  # fmt: skip

    def select(
        self,
        states: Sequence[str] | None = None,
        inputs: Sequence[str] | None = None,
        outputs: Sequence[str] | None = None,
    ) -> Linearization:
        """Sub-model by names.

        Selecting states keeps only the rows and columns of those states: the couplings to the
        other states are dropped (that is what the longitudinal/lateral split means). By default
        the outputs are the kept states that are outputs plus every output that is not a state.

        Raises
        ------
        InputError
            For a name that is not in this model (the message lists the allowed names).
        """
        st = tuple(self.states if states is None else states)
        inp = tuple(self.inputs if inputs is None else inputs)
        if outputs is None:
            out = tuple(o for o in self.outputs if o not in self.states or o in st)
        else:
            out = tuple(outputs)
        si = _indices(st, self.states, "state")
        ii = _indices(inp, self.inputs, "input")
        oi = _indices(out, self.outputs, "output")
        a = self.A[np.ix_(si, si)]
        return replace(
            self,
            A=a,
            B=self.B[np.ix_(si, ii)],
            C=self.C[np.ix_(oi, si)],
            D=self.D[np.ix_(oi, ii)],
            Bw=self.Bw[si, :],
            Dw=self.Dw[oi, :],
            states=st,
            inputs=inp,
            outputs=out,
            modes=identify_modes(a, st),
        )

    def longitudinal(self, outputs: Sequence[str] | None = None) -> Linearization:
        """Longitudinal sub-model: states vt, alpha, theta, q, alt, power (those present), inputs
        throttle and elevator."""
        st = [s for s in LONGITUDINAL_STATES if s in self.states]
        inp = [i for i in LONGITUDINAL_INPUTS if i in self.inputs]
        return self.select(st, inp, outputs)

    def lateral(self, outputs: Sequence[str] | None = None) -> Linearization:
        """Lateral-directional sub-model: states beta, phi, p, r, psi (those present), inputs
        aileron and rudder."""
        st = [s for s in LATERAL_STATES if s in self.states]
        inp = [i for i in LATERAL_INPUTS if i in self.inputs]
        return self.select(st, inp, outputs)

    def mode(self, name: str) -> Mode:
        """The first mode with this name (e.g. 'short period')."""
        for m in self.modes:
            if m.name == name:
                return m
        raise KeyError(f"no mode {name!r}; modes: {', '.join(m.name for m in self.modes)}")

    def to_dict(self) -> dict:
        """The linearize object of the CLI contract (docs/architecture.md): the trim plus the
        model."""

        def rows(m):
            return [[float(v) for v in row] for row in np.asarray(m)]

        trim = self.trim.to_dict()
        return {
            **trim,
            # the trim's output values by name; "outputs" below names the rows of C and D
            "trim_outputs": trim.get("outputs"),
            "states": list(self.states),
            "inputs": list(self.inputs),
            "outputs": list(self.outputs),
            "units": {n: UNITS.get(n, "") for n in (*self.states, *self.inputs, *self.outputs)},
            "A": rows(self.A),
            "B": rows(self.B),
            "C": rows(self.C),
            "D": rows(self.D),
            "wind_inputs": {
                "names": list(self.wind_inputs),
                "units": {n: UNITS.get(n, "") for n in self.wind_inputs},
                "Bw": rows(self.Bw),
                "Dw": rows(self.Dw),
            },
            "modes": [m.to_dict() for m in self.modes],
        }


def _indices(names: Sequence[str], available: Sequence[str], what: str) -> list[int]:
    missing = [n for n in names if n not in available]
    if missing:
        raise InputError(
            f"{what} {', '.join(map(repr, missing))}: not in the model; allowed: "
            f"{', '.join(available)}"
        )
    return [list(available).index(n) for n in names]


def linearize_casadi(model, trim: TrimResult, p=None, *, modes: bool = True) -> Linearization:
    """Exact linearisation of a CasADi model at a trim point.

    Parameters
    ----------
    model : an object with ``jacobians`` (casadi Function (x, u, wind, xcg) -> A, B, Bw, Cy,
        Dy, Dyw, built once per model, see ``CasadiF16``), and ``jacobians_p`` (the same with
        the parameter vector last) when ``p`` is given
    trim : the trim point
    p : parameter vector (``flightval.models.parameters.CASADI_PARAMETERS`` order); None:
        nominal. The Jacobians are taken at (trim.x, trim.u) with these parameters.
    modes : name the modes of A (False: ``modes`` is empty; saves about 2 ms)

    Returns
    -------
    Linearization
        States ``conventions.STATE_NAMES``; inputs throttle [-] and surfaces [per deg]; outputs
        the 13 states followed by nz, ny, qbar, mach (C is 17 x 13); wind inputs u_w, v_w, w_w
        [ft/s], p_w, q_w, r_w [rad/s]; modes named by ``identify_modes``.
    """
    calm = np.zeros(len(WIND_NAMES))
    args = (trim.x, trim.u, calm, trim.condition.xcg)
    mats = model.jacobians(*args) if p is None else model.jacobians_p(*args, np.asarray(p, float))
    a, b, bw, cy, dy, dyw = (np.asarray(m) for m in mats)
    n, m = len(STATE_NAMES), len(INPUT_NAMES)
    c = np.vstack([np.eye(n), cy])
    d = np.vstack([np.zeros((n, m)), dy])
    dw = np.vstack([np.zeros((n, len(WIND_NAMES))), dyw])
    return Linearization(
        trim=trim, A=a, B=b, C=c, D=d, Bw=bw, Dw=dw, states=STATE_NAMES, inputs=INPUT_NAMES,
        outputs=STATE_NAMES + OUTPUT_NAMES, wind_inputs=WIND_NAMES,
        modes=identify_modes(a, STATE_NAMES) if modes else (),
    )  # fmt: skip


# -- modes --------------------------------------------------------------------------------------

_LONG_CORE = {"vt", "u", "alpha", "theta", "q", "w"}
_LAT_CORE = {"beta", "phi", "p", "r", "v"}
_SPECIAL = {
    "alt": "altitude", "h": "altitude", "altitude": "altitude",
    "psi": "heading", "heading": "heading",
    "power": "engine", "thrust": "engine", "pa": "engine",
    "north": "position", "east": "position", "latitude": "position", "longitude": "position",
    "x": "position", "y": "position",
}  # fmt: skip
_MODE_ORDER = ("short period", "phugoid", "roll", "spiral", "dutch roll", "roll-spiral")


def _key(state: str) -> str:
    return state.strip().lower().replace("-", "_")


def _category(state: str) -> str:
    key = _key(state)
    if key in _LONG_CORE:
        return "long"
    if key in _LAT_CORE:
        return "lat"
    if key in _SPECIAL:
        return _SPECIAL[key]
    if "act" in key or key in INPUT_NAMES or key.startswith("delta"):
        return "actuator"
    return "other"


def _mode(name: str, lam: complex) -> Mode:
    wn = abs(lam)
    zeta = -lam.real / wn if wn > 0 else math.nan
    return Mode(name, float(lam.real), float(abs(lam.imag)), float(wn), float(zeta))


def _split_longitudinal(evs: list[complex], score: dict) -> list[Mode]:
    """Short period and phugoid when at most one longitudinal mode oscillates: each is the pair
    of poles (a complex pair or two real poles) with the largest mean participation of
    alpha and q (short period), then of vt and theta (phugoid)."""
    reals = [ev for ev in evs if ev.imag == 0.0 or abs(ev.imag) <= 1e-9 * max(1.0, abs(ev))]
    pairs: list[tuple[complex, ...]] = [(ev,) for ev in evs if ev not in reals]
    pairs += [(reals[a], reals[b]) for a in range(len(reals)) for b in range(a + 1, len(reals))]
    modes: list[Mode] = []
    used: set[complex] = set()
    for name, idx in (("short period", 0), ("phugoid", 1)):
        free = [pr for pr in pairs if not used.intersection(pr)]
        if not free:
            break
        best = max(free, key=lambda pr: (np.mean([score[ev][idx] for ev in pr]), max(map(abs, pr))))
        used.update(best)
        modes += [_mode(name, ev) for ev in best]
    modes += [_mode("longitudinal", ev) for ev in evs if ev not in used]
    return modes


def identify_modes(A, states: Sequence[str], zero_tol: float = 1e-12) -> tuple[Mode, ...]:
    """Name the modes of a linear aircraft model.

    Each eigenvalue (one per complex pair) is assigned to the group of states with the largest
    summed participation factor ``|w_ki v_ki|`` (left and right eigenvectors; independent of
    state scaling): longitudinal (vt, alpha, theta, q), lateral (beta, phi, p, r), or a leftover
    category named after its states ('altitude', 'heading', 'engine', 'position', 'actuator',
    'other'). Longitudinal: when two or more longitudinal modes oscillate, the fastest is the
    short period and the slowest the phugoid; otherwise (short period split into two real
    poles, as with relaxed static stability) the pole pair with the largest alpha/q
    participation is the short period and the pair with the largest vt/theta participation
    the phugoid. Lateral: the oscillatory mode is the dutch roll, the fastest real pole the roll
    mode, the slowest the spiral. States whose column of A is zero (pure integrators such as
    north, east, psi) give a zero eigenvalue named after their category.

    Parameters
    ----------
    A : (n, n) state matrix
    states : state names in the order of A (any order; names of ``flightval.conventions``,
        case-insensitive, with a few aliases such as 'latitude', 'h')
    zero_tol : relative threshold for a zero column

    Returns
    -------
    tuple[Mode, ...]
        Sorted: short period, phugoid, roll, spiral, dutch roll, then the others by frequency.
    """
    from scipy.linalg import eig

    a = np.asarray(A, dtype=float)
    n = a.shape[0]
    if a.shape != (n, n) or len(states) != n:
        raise ValueError(f"A is {a.shape}, states has {len(states)} names")
    cats = [_category(s) for s in states]
    scale = max(np.max(np.abs(a)), 1.0) if n else 1.0
    zero_cols = [k for k in range(n) if np.max(np.abs(a[:, k]), initial=0.0) <= zero_tol * scale]
    modes: list[Mode] = []
    for k in zero_cols:
        label = cats[k] if cats[k] not in ("long", "lat") else states[k]
        modes.append(_mode(label, 0j))
    keep = [k for k in range(n) if k not in zero_cols]
    if not keep:
        return tuple(modes)
    sub = a[np.ix_(keep, keep)]
    sub_cats = [cats[k] for k in keep]
    lam, vl, vr = eig(sub, left=True, right=True)
    part = np.abs(np.conj(vl) * vr)
    part = part / np.maximum(part.sum(axis=0, keepdims=True), 1e-300)
    groups = sorted(set(sub_cats))
    reps = []
    score: dict[complex, tuple[float, float]] = {}
    for i, li in enumerate(lam):
        if li.imag < -1e-12 * max(1.0, abs(li)):
            continue  # the conjugate of a pair: keep the one with imag >= 0
        weights = {g: part[[j for j, c in enumerate(sub_cats) if c == g], i].sum() for g in groups}
        reps.append((complex(li), max(weights, key=lambda g: weights[g])))
        sp = sum(part[j, i] for j, k in enumerate(keep) if _key(states[k]) in ("alpha", "q", "w"))
        ph = sum(part[j, i] for j, k in enumerate(keep) if _key(states[k]) in ("vt", "theta", "u"))
        score[complex(li)] = (sp, ph)

    def is_complex(lam_i: complex) -> bool:
        return abs(lam_i.imag) > 1e-9 * max(1.0, abs(lam_i))

    long_c = sorted((ev for ev, g in reps if g == "long" and is_complex(ev)), key=abs, reverse=True)
    long_r = sorted(
        (ev for ev, g in reps if g == "long" and not is_complex(ev)), key=abs, reverse=True
    )
    lat_c = sorted((ev for ev, g in reps if g == "lat" and is_complex(ev)), key=abs, reverse=True)
    lat_r = sorted(
        (ev for ev, g in reps if g == "lat" and not is_complex(ev)), key=abs, reverse=True
    )

    # longitudinal: by frequency when both modes oscillate, else by participation
    if len(long_c) >= 2:
        modes.append(_mode("short period", long_c[0]))
        modes.append(_mode("phugoid", long_c[-1]))
        modes += [_mode("longitudinal", ev) for ev in long_c[1:-1] + long_r]
    else:
        modes += _split_longitudinal(long_c + long_r, score)
    # lateral
    if lat_c:
        modes.append(_mode("dutch roll", lat_c[0]))
        if not lat_r and len(lat_c) >= 2:
            modes.append(_mode("roll-spiral", lat_c[1]))
            modes += [_mode("lateral", ev) for ev in lat_c[2:]]
        else:
            modes += [_mode("lateral", ev) for ev in lat_c[1:]]
    if len(lat_r) >= 2:
        modes.append(_mode("roll", lat_r[0]))
        modes.append(_mode("spiral", lat_r[-1]))
        modes += [_mode("lateral", ev) for ev in lat_r[1:-1]]
    elif len(lat_r) == 1:
        modes.append(_mode("roll" if abs(lat_r[0]) >= 1.0 else "spiral", lat_r[0]))
    # everything else, named by its states
    modes += [_mode(g, ev) for ev, g in reps if g not in ("long", "lat")]

    def order(m: Mode) -> tuple:
        rank = _MODE_ORDER.index(m.name) if m.name in _MODE_ORDER else len(_MODE_ORDER)
        return (rank, -m.wn)

    return tuple(sorted(modes, key=order))
