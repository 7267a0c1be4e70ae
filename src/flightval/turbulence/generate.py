"""Gust records: exact discretisation of the shaping filter, seeds, the block recursion.

Part of :mod:`flightval.turbulence` (which re-exports every name).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.signal

from flightval.conventions import WIND_NAMES, WIND_UNITS
from flightval.errors import InputError
from flightval.serialize import to_jsonable
from flightval.turbulence.filters import DrydenFilter


@dataclass(frozen=True, eq=False)
class GustHistory:
    """A frozen body-axis gust record, replayable into either model.

    Attributes
    ----------
    t_s : sample times [s], shape (n,), t_s[k] = k * dt_s
    values : shape (n, 6), columns in ``conventions.WIND_NAMES`` order
        (u_w, v_w, w_w [ft/s], p_w, q_w, r_w [rad/s])
    dt_s : sample step [s]
    info : how it was made (parameters, airspeed, seed entropy), plain data
    """

    t_s: np.ndarray
    values: np.ndarray
    dt_s: float
    info: dict = field(default_factory=dict)
    names: tuple[str, ...] = WIND_NAMES

    def __post_init__(self) -> None:
        if self.values.shape != (self.t_s.shape[0], len(WIND_NAMES)):
            raise ValueError(f"gust values shape {self.values.shape} != ({self.t_s.size}, 6)")
        self.t_s.setflags(write=False)
        self.values.setflags(write=False)

    @property
    def n(self) -> int:
        return int(self.t_s.shape[0])

    def column(self, name: str) -> np.ndarray:
        return self.values[:, self.names.index(name)]

    @property
    def translational_fps(self) -> np.ndarray:
        """(n, 3) u_w, v_w, w_w [ft/s] (what JSBSim accepts)."""
        return self.values[:, :3]

    def without_rotation(self) -> GustHistory:
        """The same history with p_w = q_w = r_w = 0."""
        v = np.array(self.values)
        v[:, 3:] = 0.0
        return GustHistory(np.array(self.t_s), v, self.dt_s, {**self.info, "rotational": False})

    def rms(self) -> dict[str, float]:
        return {
            n: float(np.sqrt(np.mean(self.values[:, i] ** 2))) for i, n in enumerate(self.names)
        }

    @staticmethod
    def zeros(n: int, dt_s: float) -> GustHistory:
        return GustHistory(np.arange(n) * dt_s, np.zeros((n, 6)), dt_s, {"kind": "none"})

    def to_dict(self) -> dict:
        """Not the fields: a summary (n, units, rms) without the time series."""
        return {
            "n": self.n,
            "dt_s": self.dt_s,
            "names": list(self.names),
            "units": {n: WIND_UNITS[n] for n in self.names},
            "rms": self.rms(),
            "info": self.info,
        }


def as_seed_sequence(seed: int | np.random.SeedSequence | None) -> np.random.SeedSequence:
    """A ``SeedSequence`` from an int, an existing sequence or None (fresh entropy)."""
    if isinstance(seed, np.random.SeedSequence):
        return seed
    return np.random.SeedSequence(seed)


def child_seed(seed: int | np.random.SeedSequence | None, i: int) -> np.random.SeedSequence:
    """The i-th child of a seed, without mutating it (``SeedSequence.spawn`` counts calls)."""
    ss = as_seed_sequence(seed)
    return np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, i), pool_size=ss.pool_size)


def generate_gusts(
    filt: DrydenFilter,
    dt_s: float,
    n_samples: int,
    seed: int | np.random.SeedSequence | None = 0,
    *,
    stationary_start: bool = True,
) -> GustHistory:
    """Sample a Dryden record by the exact discretisation of the shaping filter.

    Parameters
    ----------
    filt : the combined shaping filter (``dryden_filter``)
    dt_s : sample step [s]
    n_samples : number of samples n (t = 0, dt, ..., (n-1) dt)
    seed : int or ``numpy.random.SeedSequence`` (one per run)
    stationary_start : draw x[0] from the stationary covariance (else x[0] = 0)
    """
    if not dt_s > 0 or n_samples < 1:
        raise InputError(f"gust record dt_s={dt_s!r}, n={n_samples!r}: allowed dt > 0, n >= 1")
    ss = as_seed_sequence(seed)
    rng = np.random.default_rng(ss)
    ad, qd = filt.discretize(dt_s)
    ld = _psd_sqrt(qd)
    n = filt.n_states
    x = np.zeros(n)
    if stationary_start:
        x = _psd_sqrt(filt.state_covariance()) @ rng.standard_normal(n)
    e = rng.standard_normal((n_samples, n)) @ ld.T
    # x[k] = A_d x[k-1] + E[k] with E[0] = x[0], E[k] = e[k-1]
    drive = np.vstack([x[None, :], e[:-1]])
    xs = _block_recursion(ad, drive, filt.blocks)
    values = xs @ filt.C.T
    info = {
        "kind": "dryden",
        "params": to_jsonable(filt.params),
        "vt_fps": filt.vt_fps,
        "seed_entropy": str(ss.entropy),
        "seed_spawn_key": list(ss.spawn_key),
        "discretisation": "exact (expm, Van Loan)",
        "rotational": True,
    }
    return GustHistory(np.arange(n_samples) * dt_s, values, float(dt_s), info)


def _block_recursion(ad: np.ndarray, drive: np.ndarray, blocks) -> np.ndarray:
    """x[k] = A x[k-1] + E[k] (x[-1] = 0) for a block lower-triangular A, block by block.

    Blocks of one or two states in an order where each block depends only on earlier ones are
    run as IIR filters (``scipy.signal.lfilter``, C speed); anything else by a plain loop.
    """
    n_samples, n = drive.shape
    order = [i for b in (blocks or ()) for i in b]
    ok = sorted(order) == list(range(n)) and all(len(b) <= 2 for b in blocks)
    if ok:
        seen: list[int] = []
        for b in blocks:
            later = [i for i in range(n) if i not in seen and i not in b]
            ok = ok and not np.any(ad[np.ix_(b, later)])
            seen += list(b)
    if not ok:
        xs = np.empty((n_samples, n))
        x = np.zeros(n)
        for k in range(n_samples):
            x = ad @ x + drive[k]
            xs[k] = x
        return xs
    xs = np.zeros((n_samples, n))
    done: list[int] = []
    for b in blocks:
        s = np.array(drive[:, b])
        if done:
            coupling = xs[:-1, done] @ ad[np.ix_(b, done)].T
            s[1:] += coupling
        if len(b) == 1:
            xs[:, b[0]] = scipy.signal.lfilter([1.0], [1.0, -ad[b[0], b[0]]], s[:, 0])
        else:
            (a00, a01), (a10, a11) = ad[np.ix_(b, b)]
            den = [1.0, -(a00 + a11), a00 * a11 - a01 * a10]
            xs[:, b[0]] = scipy.signal.lfilter([1.0, -a11], den, s[:, 0]) + scipy.signal.lfilter(
                [0.0, a01], den, s[:, 1]
            )
            xs[:, b[1]] = scipy.signal.lfilter([0.0, a10], den, s[:, 0]) + scipy.signal.lfilter(
                [1.0, -a00], den, s[:, 1]
            )
        done += list(b)
    return xs


def _psd_sqrt(m: np.ndarray) -> np.ndarray:
    """A square root S (S S^T = m) of a symmetric positive semi-definite matrix."""
    w, v = np.linalg.eigh(0.5 * (m + m.T))
    return v * np.sqrt(np.clip(w, 0.0, None))


__all__ = ["GustHistory", "as_seed_sequence", "child_seed", "generate_gusts"]
