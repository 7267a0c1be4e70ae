"""The one linear time-invariant system type, and the one way to close a loop.

Every stage that handles linear models (design, checks, schedule check, linear predictions,
flying qualities) uses :class:`LinearSystem`: state-space matrices with named states, inputs and
outputs, continuous time unless ``dt`` says otherwise. :func:`close_loop` connects a plant and a
controller by signal names; :func:`loop_transfer` breaks the loop at the plant input or output for
the robustness analysis. See ``docs/architecture.md`` ("Linear systems and signs").

Sign convention (one for the whole package): a controller is stored as the flight software runs
it, ``u = K(s) v`` — its output *is* the plant input it names, with whatever sign the design gave
it (an LQR law is stored as ``D = -K_lqr``). Loop analysis uses the return difference
``I + L`` (``S = (I + L)^-1``, ``T = L (I + L)^-1``), so the loop transfer of that controller is
``L = -P K`` at the plant output and ``L = -K P`` at the plant input; :func:`loop_transfer` is the
only place that negates.

Why not ``control.StateSpace``: python-control's named systems carry the same names and are
available from :meth:`LinearSystem.ss`, but they are mutable (they cannot live in frozen result
records); ``control.interconnect`` closes a named loop but costs 1–3 ms per loop and refuses
algebraic loops (feedthrough on both sides), and ``control.feedback`` is fast but connects
whole systems, with no references or undriven inputs (gusts) by name. The schedule check closes
thousands of loops; :func:`close_loop` is a few small matrix products (``benchmarks/bench_lti.py``
measures all three and checks they agree: about 10× faster than ``interconnect``).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

if TYPE_CHECKING:
    import control

__all__ = [
    "REFERENCE_PREFIX",
    "LinearSystem",
    "close_loop",
    "continuous",
    "discretize",
    "loop_transfer",
    "reference_name",
]

#: Prefix of a controller input that is a reference (a command), not a measurement, so that a
#: reference and a measurement of the same quantity ('q' commanded, 'q' measured) stay distinct.
REFERENCE_PREFIX = "ref:"


def reference_name(name: str) -> str:
    """Controller input name of the reference ``name`` (e.g. 'q' -> 'ref:q')."""
    return f"{REFERENCE_PREFIX}{name}"


def _names(given: Sequence[str], n: int, stem: str, what: str) -> tuple[str, ...]:
    if not given:
        return tuple(f"{stem}{i}" for i in range(n))
    names = tuple(str(s) for s in given)
    if len(names) != n:
        raise ValueError(f"LinearSystem: {len(names)} {what} names for {n} {what}")
    return names


@dataclass(frozen=True, eq=False)
class LinearSystem:
    """``x' = A x + B u,  y = C x + D u`` with named signals (continuous time unless ``dt``).

    Attributes
    ----------
    A, B, C, D : state-space matrices, shapes (n, n), (n, m), (p, n), (p, m); stored as float
        arrays of exactly these shapes whatever was given (an empty system has n = 0)
    states, inputs, outputs : signal names (default ``x0.., u0.., y0..``); units are those of
        the conventions in ``docs/architecture.md`` (deviations from trim)
    dt : 0 for continuous time, else the sample time [s]
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()
    dt: float = 0.0

    def __post_init__(self) -> None:
        a = np.asarray(self.A, float)
        b = np.asarray(self.B, float)
        c = np.asarray(self.C, float)
        d = np.asarray(self.D, float)
        n = a.shape[0] if a.ndim == 2 else round(float(np.sqrt(a.size)))
        if n:
            b = b.reshape(n, -1)
            c = c.reshape(-1, n)
            m, p = b.shape[1], c.shape[0]
        else:
            d2 = np.atleast_2d(d) if d.size else d
            m = d2.shape[1] if d2.size else len(self.inputs)
            p = d2.shape[0] if d2.size else len(self.outputs)
            b, c = np.zeros((0, m)), np.zeros((p, 0))
        d = d.reshape(p, m) if d.size else np.zeros((p, m))
        set_ = object.__setattr__
        for key, value in (("A", a.reshape(n, n)), ("B", b), ("C", c), ("D", d)):
            set_(self, key, value)
        set_(self, "states", _names(self.states, n, "x", "state"))
        set_(self, "inputs", _names(self.inputs, m, "u", "input"))
        set_(self, "outputs", _names(self.outputs, p, "y", "output"))
        set_(self, "dt", float(self.dt))

    @property
    def n_states(self) -> int:
        return int(self.A.shape[0])

    @property
    def n_inputs(self) -> int:
        return int(self.B.shape[1])

    @property
    def n_outputs(self) -> int:
        return int(self.C.shape[0])

    # python-control's spellings (``nstates`` ...), used across the analysis package
    @property
    def nstates(self) -> int:
        return self.n_states

    @property
    def ninputs(self) -> int:
        return self.n_inputs

    @property
    def noutputs(self) -> int:
        return self.n_outputs

    @property
    def poles(self) -> np.ndarray:
        """Eigenvalues of A [rad/s] (continuous) or z-plane poles (discrete)."""
        return np.linalg.eigvals(self.A) if self.A.size else np.zeros(0, complex)

    @property
    def stable(self) -> bool:
        """All poles in the open left half plane (continuous) or inside the unit circle."""
        if not self.A.size:
            return True
        if self.dt:
            return bool(np.max(np.abs(self.poles)) < 1.0)
        return bool(np.max(self.poles.real) < 0.0)

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C, D)."""
        return self.A, self.B, self.C, self.D

    def __iter__(self) -> Iterator[np.ndarray]:
        """Unpacks as ``A, B, C, D`` (like ``control.ssdata``), where (A, B, C, D) tuples went."""
        return iter(self.matrices())

    def select(
        self, inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None
    ) -> LinearSystem:
        """The subsystem from the named inputs to the named outputs (same states).

        Raises
        ------
        KeyError
            When a name is not an input (output) of the system.
        """
        iu = _positions(self.inputs, inputs, "input")
        iy = _positions(self.outputs, outputs, "output")
        return LinearSystem(
            self.A,
            self.B[:, iu],
            self.C[iy],
            self.D[np.ix_(iy, iu)],
            self.states,
            tuple(self.inputs[i] for i in iu),
            tuple(self.outputs[i] for i in iy),
            self.dt,
        )

    def ss(self) -> control.StateSpace:
        """The same system as a named ``control.StateSpace``."""
        import control

        return control.ss(
            self.A,
            self.B,
            self.C,
            self.D,
            self.dt if self.dt else 0,
            states=list(self.states) or None,
            inputs=list(self.inputs) or None,
            outputs=list(self.outputs) or None,
        )

    @classmethod
    def from_control(cls, sys: Any) -> LinearSystem:
        """A ``control.StateSpace`` (or anything ``control.ss`` accepts) with its names."""
        import control

        s = control.ss(sys)
        dt = 0.0 if s.dt in (None, 0) else (1.0 if s.dt is True else float(s.dt))
        return cls(
            np.asarray(s.A),
            np.asarray(s.B),
            np.asarray(s.C),
            np.asarray(s.D),
            tuple(s.state_labels),
            tuple(s.input_labels),
            tuple(s.output_labels),
            dt,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON form (no dt); kept for design/result.py and tests/test_lti.py (call it)."""
        from flightval.serialize import to_jsonable

        return {
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "C": self.C.tolist(),
            "D": self.D.tolist(),
            "states": list(self.states),
            "inputs": list(self.inputs),
            "outputs": list(self.outputs),
            "poles": to_jsonable(self.poles),
            "stable": self.stable,
        }


def _positions(names: tuple[str, ...], wanted: Sequence[str] | None, what: str) -> list[int]:
    if wanted is None:
        return list(range(len(names)))
    index = {n: i for i, n in enumerate(names)}
    missing = [w for w in wanted if w not in index]
    if missing:
        raise KeyError(f"not a {what} of the system: {missing}; {what}s: {list(names)}")
    return [index[w] for w in wanted]


def close_loop(
    plant: LinearSystem,
    controller: LinearSystem,
    *,
    commands_as_outputs: bool = False,
) -> LinearSystem:
    """The plant with the controller connected by signal names (positive sum, no sign flip).

    Every controller output must name a plant input, which it drives (``u = y_K``); every
    controller input that names a plant output is fed by it (a measurement); the other
    controller inputs (references, e.g. ``'ref:q'``) and the plant inputs the controller does not
    drive (e.g. gusts) become the closed loop's inputs, in that order; a reference named like an
    undriven plant input is that one signal, fed to both (a design plant whose integrators take
    the reference ``'ref:q'`` closed by a compensator that also reads it). With ``Dp`` and ``Dk``
    the feedthroughs between the connected signals, the algebraic loop is solved exactly:
    ``u = E (Ck xk + Dky (Cp xp + Dpw w) + Dkr r)``, ``E = (I - Dky Dpu)^-1``.

    Parameters
    ----------
    plant : the open-loop plant (deviations from trim)
    controller : the controller as the software runs it, ``u = K(s) [y_meas; r]``
    commands_as_outputs : also output the driven plant inputs (the commands), after the plant
        outputs

    Returns
    -------
    LinearSystem
        States ``plant.states + controller.states``; inputs the references then the undriven plant
        inputs; outputs the plant outputs (then the commands).

    Raises
    ------
    ValueError
        When a controller output is not a plant input, or the loop is algebraically singular
        (``I - Dky Dpu`` not invertible).
    """
    p_in = {n: i for i, n in enumerate(plant.inputs)}
    p_out = {n: i for i, n in enumerate(plant.outputs)}
    unknown = [c for c in controller.outputs if c not in p_in]
    if unknown:
        raise ValueError(
            f"close_loop: controller outputs {unknown} are not plant inputs; "
            f"allowed: {list(plant.inputs)}"
        )
    iu = [p_in[c] for c in controller.outputs]
    iw = [i for i in range(plant.n_inputs) if i not in set(iu)]
    km = [j for j, n in enumerate(controller.inputs) if n in p_out]
    kr = [j for j, n in enumerate(controller.inputs) if n not in p_out]
    iy = [p_out[controller.inputs[j]] for j in km]

    ap, bp, cp, dp = plant.matrices()
    ak, bk, ck, dk = controller.matrices()
    npl, nk = plant.n_states, controller.n_states
    bpu, bpw = bp[:, iu], bp[:, iw]
    cpm, dpu, dpw = cp[iy], dp[np.ix_(iy, iu)], dp[np.ix_(iy, iw)]
    bky, bkr, dky, dkr = bk[:, km], bk[:, kr], dk[:, km], dk[:, kr]
    lhs = np.eye(len(iu)) - dky @ dpu
    try:
        e = np.linalg.inv(lhs)
    except np.linalg.LinAlgError as exc:
        raise ValueError("close_loop: algebraic loop I - Dk Dp is singular") from exc
    # u = u_x [xp; xk] + u_r r + u_w w
    u_x = e @ np.hstack([dky @ cpm, ck])
    u_r = e @ dkr
    u_w = e @ dky @ dpw
    # measured outputs, y_m = Cpm xp + Dpu u + Dpw w
    ym_x = np.hstack([cpm, np.zeros((len(iy), nk))]) + dpu @ u_x
    ym_r = dpu @ u_r
    ym_w = dpw + dpu @ u_w
    a = np.vstack(
        [
            np.hstack([ap, np.zeros((npl, nk))]) + bpu @ u_x,
            np.hstack([np.zeros((nk, npl)), ak]) + bky @ ym_x,
        ]
    )
    b = np.vstack(
        [np.hstack([bpu @ u_r, bpw + bpu @ u_w]), np.hstack([bkr + bky @ ym_r, bky @ ym_w])]
    )
    c = np.hstack([cp, np.zeros((plant.n_outputs, nk))]) + dp[:, iu] @ u_x
    d = np.hstack([dp[:, iu] @ u_r, dp[:, iw] + dp[:, iu] @ u_w])
    outputs = plant.outputs
    if commands_as_outputs:
        c = np.vstack([c, u_x])
        d = np.vstack([d, np.hstack([u_r, u_w])])
        outputs = outputs + controller.outputs
    inputs = tuple(controller.inputs[j] for j in kr) + tuple(plant.inputs[i] for i in iw)
    if len(set(inputs)) != len(inputs):
        b, d, inputs = _merge_inputs(b, d, inputs)
    return LinearSystem(a, b, c, d, plant.states + controller.states, inputs, outputs, plant.dt)


def _merge_inputs(
    b: np.ndarray, d: np.ndarray, names: tuple[str, ...]
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """Columns of B and D with the same input name summed (one signal), first-seen order."""
    unique = tuple(dict.fromkeys(names))
    at = {n: i for i, n in enumerate(unique)}
    bm = np.zeros((b.shape[0], len(unique)))
    dm = np.zeros((d.shape[0], len(unique)))
    for j, n in enumerate(names):
        bm[:, at[n]] += b[:, j]
        dm[:, at[n]] += d[:, j]
    return bm, dm, unique


def loop_transfer(
    plant: LinearSystem, controller: LinearSystem, at: Literal["input", "output"]
) -> tuple[LinearSystem, LinearSystem]:
    """The two factors of the loop broken at the plant input or output, for ``S = (I + L)^-1``.

    Returns ``(first, second)`` with ``L = first · second``: at the output ``L = P (-K)``
    (``(P, -K)``), at the input ``L = (-K) P`` (``(-K, P)``), where ``P`` is the plant from the
    controller's commands to its measurements and ``K`` the controller from the measurements to
    the commands (references dropped). This is the one place the sign of a controller is
    changed: loop analysis (``flightval.analysis.loops``) takes negative-feedback factors.

    Raises
    ------
    KeyError
        When the controller measures or drives a signal the plant does not have.
    """
    p_out = set(plant.outputs)
    meas = [n for n in controller.inputs if n in p_out]
    p = plant.select(inputs=controller.outputs, outputs=meas)
    k = controller.select(inputs=meas)
    neg_k = LinearSystem(k.A, k.B, -k.C, -k.D, k.states, k.inputs, k.outputs, k.dt)
    return (p, neg_k) if at == "output" else (neg_k, p)


def discretize(
    sys: LinearSystem, dt_s: float, method: Literal["zoh", "tustin"] = "zoh"
) -> LinearSystem:
    """The sampled system: exact zero-order hold or Tustin (bilinear), same names.

    ZOH: ``Ad = e^{A dt}``, ``Bd = ∫_0^dt e^{A s} ds B``, ``Cd = C``, ``Dd = D`` (the matrix
    exponential of ``[[A, B], [0, 0]] dt``). Tustin: ``s = (2/dt)(z - 1)/(z + 1)``.
    A system without states keeps its D (and no states).
    """
    if sys.dt:
        raise ValueError("discretize: the system is already discrete")
    if sys.n_states == 0:
        return LinearSystem(sys.A, sys.B, sys.C, sys.D, (), sys.inputs, sys.outputs, dt_s)
    import scipy.signal

    ad, bd, cd, dd, _ = scipy.signal.cont2discrete(
        sys.matrices(), dt_s, method="zoh" if method == "zoh" else "bilinear"
    )
    return LinearSystem(ad, bd, cd, dd, sys.states, sys.inputs, sys.outputs, dt_s)


def continuous(sys: LinearSystem, method: Literal["zoh", "tustin"] = "zoh") -> LinearSystem:
    """The continuous system whose :func:`discretize` is ``sys`` (the inverse map).

    ZOH: the principal matrix logarithm of ``[[Ad, Bd], [0, I]]`` divided by dt (exists and is
    real when no eigenvalue of Ad is on the closed negative real axis, i.e. every continuous pole
    has ``|Im λ| dt < π``). Tustin: ``A = (2/dt)(Ad + I)^-1 (Ad - I)``, then B, C, D from
    ``Bd = M^-1 B dt``, ``Cd = C M^-1``, ``Dd = D + C M^-1 B dt/2`` with ``M = I - A dt/2``.

    Raises
    ------
    ValueError
        When the logarithm is not real (a pole too fast for the sample time) or ``sys`` is
        continuous.
    """
    if not sys.dt:
        raise ValueError("continuous: the system is already continuous")
    dt = sys.dt
    n, m = sys.n_states, sys.n_inputs
    if n == 0:
        return LinearSystem(sys.A, sys.B, sys.C, sys.D, (), sys.inputs, sys.outputs, 0.0)
    ad, bd, cd, dd = sys.matrices()
    if method == "zoh":
        import scipy.linalg

        big = np.block([[ad, bd], [np.zeros((m, n)), np.eye(m)]])
        ev = np.linalg.eigvals(ad)
        if np.any((np.abs(ev.imag) < 1e-12) & (ev.real <= 0.0)):
            raise ValueError(
                "continuous: an eigenvalue of Ad is on the negative real axis; no real "
                "continuous system has this zero-order-hold sampling"
            )
        import warnings

        with warnings.catch_warnings():
            # scipy warns above an error of ~1e-13; the accuracy is judged here instead
            warnings.simplefilter("ignore", RuntimeWarning)
            log = scipy.linalg.logm(big)
        err = float(np.linalg.norm(scipy.linalg.expm(log) - big, 1) / np.linalg.norm(big, 1))
        if not np.isfinite(err) or err > 1e-8:
            raise ValueError(f"continuous: the matrix logarithm is inaccurate (error {err:.3g})")
        log = np.real_if_close(log, tol=1e6)
        if np.iscomplexobj(log):
            raise ValueError("continuous: the matrix logarithm is not real")
        a, b = log[:n, :n] / dt, log[:n, n:] / dt
        return LinearSystem(a, b, cd, dd, sys.states, sys.inputs, sys.outputs, 0.0)
    # Tustin inverse: Ad = (I - A dt/2)^-1 (I + A dt/2), Bd = (I - A dt/2)^-1 B dt,
    # Cd = C (I - A dt/2)^-1, Dd = D + C (I - A dt/2)^-1 B dt/2.
    eye = np.eye(n)
    inv = np.linalg.inv(ad + eye)
    a = (2.0 / dt) * inv @ (ad - eye)
    m_inv = eye - a * dt / 2.0  # (I - A dt/2)
    b = m_inv @ bd / dt
    c = cd @ m_inv
    d = dd - c @ np.linalg.solve(m_inv, b) * dt / 2.0
    return LinearSystem(a, b, c, d, sys.states, sys.inputs, sys.outputs, 0.0)
