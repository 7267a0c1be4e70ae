"""The σ bound of a loop over a box of parameter dispersions, and the largest box it covers.

Formulation (docs/uncertainty.md, "Linear robustness box"). The plant G(p) of a loop depends on
k parameters; the box is p = p0 + δ with |δ_i| <= s h_i (half-widths h_i, scale s). With the
exact sensitivities ∂A/∂p_i .. ∂D/∂p_i of the plant at p0, the first-order change is
ΔG(δ) = Σ δ_i ΔG_i, ΔG_i = C Φ ∂B_i + ∂C_i Φ B + C Φ ∂A_i Φ B + ∂D_i (Φ = (jωI − A)^-1,
``analysis.uncertainty.first_order_delta_g``). For a square plant the output multiplicative
perturbation is M(δ) = ΔG(δ) G^-1 (``output_multiplicative``), m(ω) = max over the box of
σ_max(M(δ)(jω)) and the loop stays stable for every plant of the box when
σ_max(T(jω)) m(ω) < 1 at every ω (Doyle & Stein, IEEE TAC 26(1), 1981). For a non-square plant
the additive form σ_max(K S) σ_max(ΔG) < 1 is used (as the schedule check does).

* First order, sound over the whole box: M(δ) is linear in δ and σ_max is convex, so the
  maximum over the box is attained at one of its 2^k vertices; for k <= ``MAX_VERTEX_PARAMETERS``
  every vertex is evaluated, beyond it the triangle inequality m <= Σ s h_i σ_max(M_i) bounds it
  (conservative). The first-order m scales with s, so the largest first-order scale is
  s* = 1 / max_ω σ_max(Q) m(ω) exactly (Q = T or K S).
* Exact: the plant relinearised at p0 + δ at the same trim (x0, u0): ΔG = G(p0 + δ) − G(p0).
  G(p) is not affine in p, so the exact maximum over the box need not lie at a vertex: the
  exact check evaluates the vertices (all for k <= ``MAX_EXACT_PARAMETERS``, else the
  ``N_EXACT_VERTICES`` vertices with the largest first-order peak) — a check at those
  plants, not a guarantee for the interior.
* Segment test (as the schedule): ρ(T M(δ)) < 1 for the plants on the ray from p0 to each
  vertex checked (``schedule.check.segment_checks``); for one parameter the two rays cover the
  interval, for several they cover only the rays.
* Largest scale (exact and per parameter): bisection on s for the smallest failing scale,
  bracketed from the first-order scale (joint) or from 1 / (its exact peak at scale 1)
  (per parameter), to a relative tolerance ``SCALE_RTOL`` (the
  result is a scale that holds; one ``SCALE_RTOL`` larger fails), assuming the bound holds on
  [0, s*) and fails beyond (exact for the first-order bound). Scales are capped at
  ``SCALE_MAX`` and so that every multiplier stays positive.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from flightval.analysis.sigma import freqresp, singular_values
from flightval.analysis.uncertainty import (
    ParameterVariation,
    first_order_delta_g,
    output_multiplicative,
)
from flightval.lti import LinearSystem

__all__ = [
    "MAX_EXACT_PARAMETERS",
    "MAX_VERTEX_PARAMETERS",
    "SCALE_MAX",
    "SCALE_RTOL",
    "BoxBound",
    "ParameterScale",
    "box_bound",
    "largest_scale",
    "vertex_signs",
]

#: Up to this many parameters every vertex of the box is evaluated (first order).
MAX_VERTEX_PARAMETERS = 8
#: Up to this many parameters every vertex is also relinearised (exact check).
MAX_EXACT_PARAMETERS = 3
#: Beyond it, the exact check takes this many vertices (largest first-order peaks).
N_EXACT_VERTICES = 8
#: Largest scale factor searched [-].
SCALE_MAX = 16.0
#: Relative tolerance of the bisection on the scale [-].
SCALE_RTOL = 0.01


def vertex_signs(k: int) -> np.ndarray:
    """The 2^k sign patterns of a k-dimensional box, shape (2^k, k), entries ±1."""
    if k == 0:
        return np.zeros((1, 0))
    grid = np.array(np.meshgrid(*([[-1.0, 1.0]] * k), indexing="ij"))
    return grid.reshape(k, -1).T


def largest_scale(
    holds: Callable[[float], bool],
    s_max: float = SCALE_MAX,
    rtol: float = SCALE_RTOL,
    guess: float | None = None,
) -> tuple[float, bool, int]:
    """The largest scale s in [0, s_max] for which ``holds(s)``, by bisection.

    Parameters
    ----------
    holds : the bound at scale s (assumed true on [0, s*) and false beyond)
    s_max : largest scale searched
    rtol : stop when the bracket [lo, hi] has hi - lo <= rtol hi
    guess : a first estimate (e.g. the first-order scale) to bracket from

    Returns
    -------
    (scale, capped, evaluations) : the largest scale found to hold (``holds(scale)`` is true
    unless it is 0, and ``holds(scale (1 + rtol))`` is false), whether it is ``s_max``, and
    how many times ``holds`` was called
    """
    calls = 0

    def test(s: float) -> bool:
        nonlocal calls
        calls += 1
        return bool(holds(s))

    lo, hi = 0.0, s_max
    if guess is not None and math.isfinite(guess) and 0.0 < guess < s_max:
        # bracket from the guess by factors 1.1, 1.21, 1.46, ... (few calls for a good guess)
        factor = 1.1
        if test(guess):
            lo = guess
            while lo < s_max:
                nxt = min(s_max, lo * factor)
                if not test(nxt):
                    hi = nxt
                    break
                lo, factor = nxt, factor**2
            else:
                return s_max, True, calls
        else:
            hi = guess
            while hi > 1e-6 * s_max:
                nxt = hi / factor
                if test(nxt):
                    lo = nxt
                    break
                hi, factor = nxt, factor**2
            else:
                return 0.0, False, calls
    elif test(s_max):
        return s_max, True, calls
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if test(mid):
            lo = mid
        else:
            hi = mid
    return lo, False, calls


@dataclass(frozen=True)
class ParameterScale:
    """The largest scale on one parameter's dispersion (the others nominal).

    Attributes
    ----------
    name : the parameter
    half_width : its box half-width at scale 1 [parameter unit]
    scale_first_order, scale_exact : largest scale for which the bound holds [-]
        (``SCALE_MAX`` when capped; nan when not evaluated)
    peak_first_order : max_ω σ_max(Q) m_i(ω) at scale 1 (first order) [-]
    """

    name: str
    half_width: float
    scale_first_order: float
    scale_exact: float
    peak_first_order: float


@dataclass(frozen=True)
class BoxBound:
    """The bound over a box of parameter dispersions (module docstring).

    Attributes
    ----------
    parameters, half_widths : the box at scale 1 [parameter units]
    kind : 'multiplicative' (σ_max(T) m < 1, square plant) or 'additive' (σ_max(K S) m < 1)
    first_order_method : 'vertices' (exact maximum over the box) or 'triangle' (a bound)
    omega_rps : frequency grid [rad/s]
    sigma_q : σ_max(T) or σ_max(K S) on the grid [-]
    m_first_order, m_exact : m(ω) at scale 1 [-] (exact: over the vertices checked)
    peak_first_order, peak_exact : max_ω σ_max(Q) m(ω) at scale 1 (< 1 passes) [-]
    worst_vertex_first_order, worst_vertex_exact : signs of the vertex of the peak
    n_vertices_first_order, n_vertices_exact : vertices evaluated
    scale_first_order : largest joint scale, first order (closed form) [-]
    scale_exact, scale_exact_capped : largest joint scale, exact (bisection), and whether
        it is the cap ``scale_max``
    scale_max : the cap of the scale search [-]
    per_parameter : the same per parameter
    segments : first-order and exact ΔG at each vertex of the exact check, for the segment
        test (``schedule.check.segment_checks``; not serialised)
    note : what was approximated or skipped
    """

    parameters: tuple[str, ...]
    half_widths: tuple[float, ...]
    kind: str
    first_order_method: str
    omega_rps: np.ndarray
    sigma_q: np.ndarray
    m_first_order: np.ndarray
    m_exact: np.ndarray | None
    peak_first_order: float
    peak_exact: float
    worst_vertex_first_order: tuple[float, ...]
    worst_vertex_exact: tuple[float, ...]
    n_vertices_first_order: int
    n_vertices_exact: int
    scale_first_order: float
    scale_exact: float
    scale_exact_capped: bool
    scale_max: float
    per_parameter: tuple[ParameterScale, ...]
    segments: tuple[ParameterVariation, ...] = field(default=(), repr=False)
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        """Plain data: the fields without the segment responses."""
        from flightval.serialize import to_jsonable

        return {
            k: to_jsonable(getattr(self, k)) for k in self.__dataclass_fields__ if k != "segments"
        }


def _m_of(dg: np.ndarray, g: np.ndarray, w: np.ndarray, kind: str) -> np.ndarray:
    """σ_max of ΔG G^-1 (multiplicative) or of ΔG (additive), per frequency."""
    mm = output_multiplicative(g, dg, w) if kind == "multiplicative" else dg
    return singular_values(mm)[:, 0]


def box_bound(
    plant: LinearSystem,
    sigma_q: np.ndarray,
    kind: str,
    directions: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
    half_widths: Sequence[float] | np.ndarray,
    omega_rps: np.ndarray,
    *,
    names: Sequence[str] | None = None,
    plant_at: Callable[[np.ndarray], LinearSystem] | None = None,
    s_max: float = SCALE_MAX,
) -> BoxBound:
    """The σ bound over the box and the largest scales (module docstring).

    Parameters
    ----------
    plant : the nominal plant G (the loop's, ``LinearSystem``)
    sigma_q : σ_max(T(jω)) (kind 'multiplicative') or σ_max(K S(jω)) ('additive') on the grid
    kind : 'multiplicative' or 'additive'
    directions : per parameter, (∂A, ∂B, ∂C, ∂D) of the plant per unit of the parameter
    half_widths : box half-widths at scale 1 [parameter units], > 0
    omega_rps : frequency grid [rad/s]
    names : parameter names (default p1, p2, ...)
    plant_at : δ (k,) -> the exact plant at p0 + δ (same states, inputs, outputs); None: no
        exact check (its fields are nan)
    s_max : cap of the scale search (e.g. so that multipliers stay positive)
    """
    w = np.asarray(omega_rps, float)
    q = np.asarray(sigma_q, float)
    h_all = np.asarray(half_widths, float)
    k_all = h_all.size
    names = tuple(names or (f"p{i + 1}" for i in range(k_all)))
    g = freqresp(plant, w)
    # parameters that do not enter this plant (all four derivatives zero) leave the box
    act = [i for i in range(k_all) if any(np.any(np.asarray(x) != 0) for x in directions[i])]
    h, k = h_all[act], len(act)
    notes = []
    if len(act) < k_all:
        notes.append(f"no effect on this plant: {[names[i] for i in range(k_all) if i not in act]}")

    def full(v: np.ndarray) -> np.ndarray:
        """The parameter change of a signed vertex of the active box (inactive ones 0)."""
        out = np.zeros(k_all)
        out[act] = v * h
        return out

    d_g = np.stack([first_order_delta_g(plant, w, *directions[i]) for i in act]) if k else None
    m_i = (
        np.stack([h[j] * _m_of(d_g[j], g, w, kind) for j in range(k)]) if d_g is not None else None
    )
    signs, peaks_v, iv = vertex_signs(0), np.zeros(1), 0
    if d_g is None or m_i is None:
        m1, method, worst = np.zeros(w.size), "vertices", ()
    elif k <= MAX_VERTEX_PARAMETERS:
        signs = vertex_signs(k)
        dg_v = np.einsum("vk,k...->v...", signs * h, d_g)  # (n_v, n_w, p, m)
        m_v = np.stack([_m_of(x, g, w, kind) for x in dg_v])
        peaks_v = np.max(m_v * q, axis=1)
        iv = int(np.argmax(peaks_v))
        m1, method, worst = m_v.max(axis=0), "vertices", tuple(signs[iv])
    else:
        m1, method, worst = m_i.sum(axis=0), "triangle", ()
        notes.append(f"{k} parameters: first-order m(omega) by the triangle inequality")
    peak1 = float(np.max(q * m1))
    scale1 = min(s_max, 1.0 / peak1) if peak1 > 0 else s_max
    per_peak = np.zeros(k_all)
    if m_i is not None:
        per_peak[act] = np.max(q * m_i, axis=1)
    per_first = [min(s_max, 1.0 / pk) if pk > 0 else s_max for pk in per_peak]

    m_exact, peak_e, worst_e, scale_e, capped_e = None, math.nan, (), math.nan, False
    segments: list[ParameterVariation] = []
    per_exact = [math.nan] * k_all
    n_exact = 0
    if plant_at is not None:
        per_exact = [s_max] * k_all
        if k == 0:
            m_exact, peak_e, scale_e, capped_e = np.zeros(w.size), 0.0, s_max, True
    if plant_at is not None and k and d_g is not None:
        if k <= MAX_EXACT_PARAMETERS:
            check_signs = vertex_signs(k)
        elif method == "vertices":
            check_signs = signs[np.argsort(-peaks_v)[:N_EXACT_VERTICES]]
            notes.append(
                f"exact check at the {len(check_signs)} vertices of largest first-order peak"
            )
        else:
            eye = np.eye(k)
            check_signs = np.vstack([eye, -eye, np.ones((1, k)), -np.ones((1, k))])
            notes.append("exact check at the axis end points and the two diagonal vertices")

        def m_exact_at(delta: np.ndarray) -> np.ndarray:
            return _m_of(freqresp(plant_at(delta), w) - g, g, w, kind)

        m_ev = []
        for sv in check_signs:
            dge = freqresp(plant_at(full(sv)), w) - g
            m_ev.append(_m_of(dge, g, w, kind))
            dg1 = np.einsum("k,k...->...", sv * h, d_g)
            segments.append(ParameterVariation(w, dg1, dge, None, None))
        peaks_e = np.max(np.stack(m_ev) * q, axis=1)
        ie = int(np.argmax(peaks_e))
        m_exact, peak_e, worst_e = np.max(m_ev, axis=0), float(peaks_e[ie]), tuple(check_signs[ie])
        n_exact = len(check_signs)
        order = check_signs[np.argsort(-peaks_e)]  # worst first: a failing scale exits early

        def joint(s: float) -> bool:
            return all(np.max(q * m_exact_at(s * full(sv))) < 1.0 for sv in order)

        scale_e, capped_e, _ = largest_scale(joint, s_max, guess=scale1)
        for i in act:
            e_i = np.zeros(k_all)
            e_i[i] = h_all[i]

            def single(s: float, e_i: np.ndarray = e_i) -> bool:
                return all(np.max(q * m_exact_at(sg * s * e_i)) < 1.0 for sg in (1.0, -1.0))

            peak_i = max(np.max(q * m_exact_at(sg * e_i)) for sg in (1.0, -1.0))
            guess_i = 1.0 / peak_i if peak_i > 0 else s_max
            per_exact[i] = largest_scale(single, s_max, guess=guess_i)[0]
    per = tuple(
        ParameterScale(
            names[i], float(h_all[i]), float(per_first[i]), float(per_exact[i]), float(per_peak[i])
        )
        for i in range(k_all)
    )

    def expand(v: tuple) -> tuple[float, ...]:
        """A vertex of the active box as signs over every parameter (0: not in the box)."""
        out = np.zeros(k_all)
        out[act] = v if len(v) else 0.0
        return tuple(float(x) for x in out) if len(v) else ()

    return BoxBound(
        parameters=names, half_widths=tuple(float(x) for x in h_all), kind=kind,
        first_order_method=method, omega_rps=w, sigma_q=q, m_first_order=m1, m_exact=m_exact,
        peak_first_order=peak1, peak_exact=float(peak_e), worst_vertex_first_order=expand(worst),
        worst_vertex_exact=expand(worst_e), n_vertices_first_order=len(signs) if k else 0,
        n_vertices_exact=n_exact, scale_first_order=float(scale1), scale_exact=float(scale_e),
        scale_exact_capped=bool(capped_e), scale_max=float(s_max), per_parameter=per,
        segments=tuple(segments), note="; ".join(notes),
    )  # fmt: skip


def with_note(b: BoxBound, note: str) -> BoxBound:
    """The same result with a note appended."""
    return replace(b, note="; ".join(x for x in (b.note, note) if x))
