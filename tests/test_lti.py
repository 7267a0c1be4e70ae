"""The one linear-system type and the one way to close a loop (``flightval.lti``).

The closed loops are checked against python-control's own interconnection of the same named
systems (``control.interconnect`` connects signals by name, positive sum), which shares no code
with :func:`flightval.lti.close_loop`.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from flightval.analysis.sigma import freqresp
from flightval.design.controller import LinearController
from flightval.lti import REFERENCE_PREFIX, LinearSystem, close_loop, loop_transfer, reference_name

W = np.logspace(-2, 2, 25)


def _plant(seed: int, *, d: bool = True, gust: bool = True) -> LinearSystem:
    """4 states; inputs u1, u2 (driven) and w (a gust, undriven); outputs y1, y2, y3."""
    rng = np.random.default_rng(seed)
    m = 3 if gust else 2
    return LinearSystem(
        rng.normal(size=(4, 4)) - 3.0 * np.eye(4),
        rng.normal(size=(4, m)),
        rng.normal(size=(3, 4)),
        0.2 * rng.normal(size=(3, m)) if d else np.zeros((3, m)),
        ("x1", "x2", "x3", "x4"),
        ("u1", "u2", "w")[:m],
        ("y1", "y2", "y3"),
    )


def _controller(seed: int, *, d: bool = True) -> LinearController:
    """2 states; measures y2, y1 (not in plant order), references r, s; drives u2, u1."""
    rng = np.random.default_rng(seed)
    return LinearController(
        A=-2.0 * np.eye(2) + 0.3 * rng.normal(size=(2, 2)),
        B=rng.normal(size=(2, 4)),
        C=rng.normal(size=(2, 2)),
        D=0.3 * rng.normal(size=(2, 4)) if d else np.zeros((2, 4)),
        measurements=("y2", "y1"),
        references=("r", "s"),
        commands=("u2", "u1"),
        state_names=("k1", "k2"),
        name="test",
    )


def _resp(sys: LinearSystem) -> np.ndarray:
    """python-control's frequency response of the named system, shape (n, p, m)."""
    return np.moveaxis(sys.ss().frequency_response(W).complex, -1, 0)


def _interconnect(plant: LinearSystem, ctrl: LinearSystem, inputs, outputs) -> np.ndarray:
    """Frequency response (n, p, m) of python-control's interconnection by signal names
    (it refuses algebraic loops: for loops without a feedthrough from u back to u)."""
    cl = control.interconnect(
        [plant.ss(), ctrl.ss()], inplist=list(inputs), outlist=list(outputs), check_unused=False
    )
    return np.moveaxis(cl.frequency_response(W).complex, -1, 0)


def _by_frequency(plant: LinearSystem, ctrl: LinearSystem, inputs, outputs) -> np.ndarray:
    """The loop solved at each frequency from python-control's responses of the two systems:
    ``u = Km y_m + Kr r``, ``y = Pu u + Pw w`` ⇒ ``(I - Km Pmu) u = Km Pmw w + Kr r``; an input
    name feeds every undriven plant input and controller reference of that name."""
    p, k = _resp(plant), _resp(ctrl)
    iu = [plant.inputs.index(c) for c in ctrl.outputs]
    km = [j for j, n in enumerate(ctrl.inputs) if n in plant.outputs]
    kr = [j for j, n in enumerate(ctrl.inputs) if n not in plant.outputs]
    iw = [i for i in range(plant.n_inputs) if i not in iu]
    im = [plant.outputs.index(ctrl.inputs[j]) for j in km]
    sw = np.array([[float(plant.inputs[i] == n) for n in inputs] for i in iw]).reshape(
        -1, len(inputs)
    )
    sr = np.array([[float(ctrl.inputs[j] == n) for n in inputs] for j in kr]).reshape(
        -1, len(inputs)
    )
    out = []
    for pf, kf in zip(p, k, strict=True):
        pu, pw = pf[:, iu], pf[:, iw] @ sw
        kmf, krf = kf[:, km], kf[:, kr] @ sr
        u = np.linalg.solve(np.eye(len(iu)) - kmf @ pu[im], kmf @ pw[im] + krf)
        y = pu @ u + pw
        rows = [y[plant.outputs.index(o)] if o in plant.outputs else u[ctrl.outputs.index(o)]
                for o in outputs]  # fmt: skip
        out.append(np.array(rows))
    return np.array(out)


def _freqresp_by_hand(sys: LinearSystem, w: float) -> np.ndarray:
    """G(jω) = C (jωI - A)^-1 B + D."""
    n = sys.n_states
    return sys.C @ np.linalg.solve(1j * w * np.eye(n) - sys.A, sys.B) + sys.D


# ---- close_loop against an independent interconnection ---------------------------------------


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_close_loop_matches_control_interconnect_with_algebraic_loop(seed):
    """D ≠ 0 in plant and controller: the algebraic loop u = Dk (Dp u + ...) is solved exactly."""
    plant, ctrl = _plant(seed), _controller(seed + 10)
    assert np.abs(plant.D).max() > 0 and np.abs(ctrl.D).max() > 0
    cl = close_loop(plant, ctrl)
    assert cl.inputs == ("ref:r", "ref:s", "w")
    assert cl.outputs == plant.outputs
    assert cl.states == plant.states + ctrl.states
    expected = _by_frequency(plant, ctrl, cl.inputs, cl.outputs)
    np.testing.assert_allclose(freqresp(cl, W), expected, rtol=0, atol=1e-10)
    # python-control's feedback solves the same algebraic loop (u, y at the measurements)
    p = plant.select(inputs=ctrl.commands, outputs=ctrl.measurements)
    fb = control.feedback(p.ss(), ctrl.select(inputs=ctrl.measurements).ss(), sign=1)
    np.testing.assert_allclose(
        np.sort_complex(cl.poles), np.sort_complex(np.linalg.eigvals(fb.A)), rtol=1e-10, atol=1e-10
    )


@pytest.mark.parametrize("commands_as_outputs", [False, True])
def test_close_loop_matches_control_interconnect_without_algebraic_loop(commands_as_outputs):
    """No feedthrough from the commands to the measurements (the gust and the controller keep
    theirs): python-control's interconnect by names applies."""
    plant, ctrl = _plant(4), _controller(5)
    d = plant.D.copy()
    d[:, :2] = 0.0
    plant = LinearSystem(plant.A, plant.B, plant.C, d, plant.states, plant.inputs, plant.outputs)
    cl = close_loop(plant, ctrl, commands_as_outputs=commands_as_outputs)
    assert cl.outputs == plant.outputs + (("u2", "u1") if commands_as_outputs else ())
    expected = _interconnect(plant, ctrl, cl.inputs, cl.outputs)
    np.testing.assert_allclose(freqresp(cl, W), expected, rtol=0, atol=1e-10)
    by_freq = _by_frequency(plant, ctrl, cl.inputs, cl.outputs)
    np.testing.assert_allclose(by_freq, expected, rtol=0, atol=1e-10)


def test_close_loop_commands_as_outputs_with_algebraic_loop():
    plant, ctrl = _plant(4), _controller(5)
    cl = close_loop(plant, ctrl, commands_as_outputs=True)
    assert cl.outputs == (*plant.outputs, "u2", "u1")
    expected = _by_frequency(plant, ctrl, cl.inputs, cl.outputs)
    np.testing.assert_allclose(freqresp(cl, W), expected, rtol=0, atol=1e-10)


def test_close_loop_poles_match_control_feedback():
    """Without references or gusts the loop is python-control's positive feedback."""
    plant, ctrl = _plant(6, gust=False), _controller(7)
    p = plant.select(inputs=ctrl.commands, outputs=ctrl.measurements)
    k = ctrl.select(inputs=ctrl.measurements)
    expected = control.feedback(p.ss(), k.ss(), sign=1)
    np.testing.assert_allclose(
        np.sort_complex(close_loop(plant, ctrl).poles),
        np.sort_complex(np.linalg.eigvals(expected.A)),
        rtol=1e-10,
        atol=1e-10,
    )


def test_close_loop_input_order_references_then_undriven_plant_inputs():
    """References in controller order, then the undriven plant inputs in plant order."""
    rng = np.random.default_rng(8)
    plant = LinearSystem(
        -np.eye(2), rng.normal(size=(2, 4)), rng.normal(size=(1, 2)), np.zeros((1, 4)),
        inputs=("w_b", "u", "w_a", "w_c"), outputs=("y",),
    )  # fmt: skip
    ctrl = LinearController(
        A=-np.eye(1), B=rng.normal(size=(1, 3)), C=rng.normal(size=(1, 1)),
        D=np.zeros((1, 3)), measurements=("y",), references=("z", "a"), commands=("u",),
    )  # fmt: skip
    cl = close_loop(plant, ctrl)
    assert cl.inputs == ("ref:z", "ref:a", "w_b", "w_a", "w_c")
    expected = _interconnect(plant, ctrl, cl.inputs, cl.outputs)
    np.testing.assert_allclose(freqresp(cl, W), expected, rtol=0, atol=1e-10)


def test_reference_named_like_an_undriven_plant_input_is_one_signal():
    """A design plant whose integrator reads 'ref:q', closed by a controller that reads it too:
    one closed-loop input feeding both (the columns are summed)."""
    rng = np.random.default_rng(9)
    plant = LinearSystem(
        -np.eye(3), rng.normal(size=(3, 3)), rng.normal(size=(2, 3)), 0.1 * rng.normal(size=(2, 3)),
        inputs=("u", "ref:q", "w"), outputs=("q", "e"),
    )  # fmt: skip
    ctrl = LinearController(
        A=-np.eye(1), B=rng.normal(size=(1, 3)), C=rng.normal(size=(1, 1)),
        D=0.2 * rng.normal(size=(1, 3)), measurements=("q", "e"), references=("q",),
        commands=("u",),
    )  # fmt: skip
    cl = close_loop(plant, ctrl)
    assert cl.inputs == ("ref:q", "w")
    # the input name feeds every system input with that name
    expected = _by_frequency(plant, ctrl, cl.inputs, cl.outputs)
    np.testing.assert_allclose(freqresp(cl, W), expected, rtol=0, atol=1e-10)
    # and it is the sum of the two separate columns of the loop with the plant input renamed
    renamed = LinearSystem(*plant, plant.states, ("u", "q_plant", "w"), plant.outputs)
    apart = close_loop(renamed, ctrl)
    assert apart.inputs == ("ref:q", "q_plant", "w")
    np.testing.assert_allclose(cl.B[:, 0], apart.B[:, 0] + apart.B[:, 1], rtol=0, atol=1e-14)
    np.testing.assert_allclose(cl.D[:, 0], apart.D[:, 0] + apart.D[:, 1], rtol=0, atol=1e-14)


def test_close_loop_discrete_keeps_the_sample_time():
    plant, ctrl = _plant(10), _controller(11)
    dp = LinearSystem(*plant, plant.states, plant.inputs, plant.outputs, dt=0.01)
    dk = LinearSystem(*ctrl, ctrl.states, ctrl.inputs, ctrl.outputs, dt=0.01)
    cl = close_loop(dp, dk)
    assert cl.dt == 0.01
    np.testing.assert_allclose(cl.A, close_loop(plant, ctrl).A, rtol=0, atol=0)


def test_close_loop_errors():
    plant, ctrl = _plant(12), _controller(13)
    wrong = LinearSystem(*ctrl, ctrl.states, ctrl.inputs, ("u2", "aileron"))
    with pytest.raises(ValueError, match=r"\['aileron'\] are not plant inputs"):
        close_loop(plant, wrong)
    # I - Dky Dpu singular: Dp = 1 from u to y, Dk = 1 from y to u
    one = LinearSystem(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]],
                       inputs=("u",), outputs=("y",))  # fmt: skip
    gain = LinearSystem(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]],
                        inputs=("y",), outputs=("u",))  # fmt: skip
    with pytest.raises(ValueError, match="singular"):
        close_loop(one, gain)


# ---- loop_transfer: the one sign flip ---------------------------------------------------------


@pytest.mark.parametrize("at", ["output", "input"])
def test_loop_transfer_sign_gives_the_positive_feedback_sensitivity(at):
    """S = (I + L)^-1 from the factors equals (I - P K)^-1 (output) or (I - K P)^-1 (input)
    with P, K evaluated by hand at one frequency: the controller runs as u = K y."""
    plant, ctrl = _plant(14), _controller(15)
    first, second = loop_transfer(plant, ctrl, at)
    w = 0.7
    lg = _freqresp_by_hand(first, w) @ _freqresp_by_hand(second, w)
    s_ours = np.linalg.inv(np.eye(lg.shape[0]) + lg)
    a, b, c, d = plant.matrices()
    p_cols = [plant.inputs.index(u) for u in ctrl.commands]
    p_rows = [plant.outputs.index(y) for y in ctrl.measurements]
    p = (c @ np.linalg.solve(1j * w * np.eye(4) - a, b) + d)[np.ix_(p_rows, p_cols)]
    ak, bk, ck, dk = ctrl.matrices()
    k = ck @ np.linalg.solve(1j * w * np.eye(2) - ak, bk[:, :2]) + dk[:, :2]
    pk = p @ k if at == "output" else k @ p
    np.testing.assert_allclose(s_ours, np.linalg.inv(np.eye(2) - pk), rtol=1e-12, atol=1e-12)
    if at == "output":
        assert first.inputs == ctrl.commands and first.outputs == ctrl.measurements
    else:
        assert second.inputs == ctrl.commands and second.outputs == ctrl.measurements


def test_loop_transfer_unknown_measurement():
    plant, ctrl = _plant(16), _controller(17)
    k = LinearSystem(*ctrl, ctrl.states, ctrl.inputs, ("u2", "rudder"))
    with pytest.raises(KeyError, match="rudder"):
        loop_transfer(plant, k, "output")


# ---- the type: shapes, names, select, python-control round trip -------------------------------


def test_select_ss_from_control_round_trip_keeps_names():
    plant = _plant(18)
    sub = plant.select(inputs=["w", "u1"], outputs=["y3"])
    assert sub.inputs == ("w", "u1") and sub.outputs == ("y3",) and sub.states == plant.states
    np.testing.assert_array_equal(sub.B, plant.B[:, [2, 0]])
    np.testing.assert_array_equal(sub.D, plant.D[[2]][:, [2, 0]])
    back = LinearSystem.from_control(plant.ss())
    assert (back.states, back.inputs, back.outputs) == (plant.states, plant.inputs, plant.outputs)
    for x, y in zip(back, plant, strict=True):
        np.testing.assert_array_equal(x, y)
    assert back.dt == 0.0
    disc = LinearSystem(*plant, plant.states, plant.inputs, plant.outputs, dt=0.02)
    assert LinearSystem.from_control(disc.ss()).dt == 0.02
    assert disc.ss().dt == 0.02
    ss = plant.ss()
    assert list(ss.input_labels) == list(plant.inputs)
    assert list(ss.output_labels) == list(plant.outputs)
    assert list(ss.state_labels) == list(plant.states)


def test_default_names_shapes_and_empty_system():
    sys = LinearSystem([[-1.0]], [1.0, 2.0], [[1.0], [3.0]], np.zeros((2, 2)))
    assert sys.B.shape == (1, 2) and sys.C.shape == (2, 1) and sys.D.shape == (2, 2)
    assert sys.states == ("x0",) and sys.inputs == ("u0", "u1") and sys.outputs == ("y0", "y1")
    assert (sys.nstates, sys.ninputs, sys.noutputs) == (1, 2, 2)
    assert sys.stable and not LinearSystem([[0.5]], [[1]], [[1]], 0).stable
    assert LinearSystem([[0.5]], [[1]], [[1]], 0, dt=0.1).stable
    gain = LinearSystem(np.zeros((0, 0)), [], [], [[2.0, 3.0]])
    assert gain.n_states == 0 and gain.B.shape == (0, 2) and gain.C.shape == (1, 0)
    assert gain.stable and gain.poles.size == 0
    d = sys.to_dict()
    assert d["inputs"] == ["u0", "u1"] and d["stable"] is True


def test_shape_and_name_errors():
    with pytest.raises(ValueError, match="2 input names for 1 input"):
        LinearSystem([[-1.0]], [[1.0]], [[1.0]], [[0.0]], inputs=("a", "b"))
    with pytest.raises(ValueError, match="1 state names for 2 state"):
        LinearSystem(-np.eye(2), np.ones((2, 1)), np.ones((1, 2)), 0, states=("x",))
    with pytest.raises(ValueError):
        LinearSystem(-np.eye(2), np.ones((3, 1)), np.ones((1, 2)), 0)  # B has 3 rows
    with pytest.raises(ValueError):
        LinearSystem(-np.eye(2), np.ones((2, 1)), np.ones((1, 2)), np.ones((2, 2)))  # D shape
    with pytest.raises(KeyError, match="not a output of the system"):
        _plant(19).select(outputs=["nz"])
    with pytest.raises(KeyError, match=r"\['elevator'\]"):
        _plant(19).select(inputs=["u1", "elevator"])


def test_linear_controller_is_a_linear_system_with_reference_inputs():
    ctrl = _controller(20)
    assert isinstance(ctrl, LinearSystem)
    assert ctrl.inputs == ("y2", "y1", "ref:r", "ref:s")
    assert ctrl.inputs[2:] == tuple(reference_name(r) for r in ctrl.references)
    assert all(n.startswith(REFERENCE_PREFIX) for n in ctrl.inputs[2:])
    assert ctrl.outputs == ctrl.commands and ctrl.states == ctrl.state_names
    again = LinearController.from_dict(ctrl.to_dict())
    assert (again.inputs, again.outputs, again.states) == (ctrl.inputs, ctrl.outputs, ctrl.states)
    for x, y in zip(again, ctrl, strict=True):
        np.testing.assert_array_equal(x, y)
    # the given system names are replaced by the controller's own
    other = LinearController(
        A=ctrl.A, B=ctrl.B, C=ctrl.C, D=ctrl.D, states=("a", "b"), inputs=("p",) * 4,
        outputs=("q", "q"), measurements=ctrl.measurements, references=ctrl.references,
        commands=ctrl.commands, state_names=ctrl.state_names,
    )  # fmt: skip
    assert other.inputs == ctrl.inputs and other.outputs == ctrl.outputs
