"""CLI: ``flightval trim`` and ``flightval linearize`` (docs/architecture.md, "CLI contract").

Both trim a model at one flight condition; ``linearize`` adds the exact linear model at the
trim (A, B, C, D, the wind input matrices and the named modes). Exit 0 on success, 1 when the
trim does not converge (the JSON says ``"converged": false`` and why), 2 for bad flag values.
"""

from __future__ import annotations

import argparse
import math
import sys

from flightval.cli.common import EXIT_CHECK_FAILED, EXIT_OK, add_json_flag, emit, format_table


def _float_in(name: str, lo: float | None, hi: float | None, allowed: str):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            msg = f"{text!r} is not a number; allowed: {allowed}"
            raise argparse.ArgumentTypeError(msg) from None
        if (
            not math.isfinite(value)
            or (lo is not None and value < lo)
            or (hi is not None and value > hi)
        ):
            raise argparse.ArgumentTypeError(f"{text!r} out of range; allowed: {allowed}")
        return value

    parse.__name__ = name
    return parse


def _add_condition_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--aircraft",
        default="f16",
        help="bundled aircraft name or path to an aircraft folder (default f16)",
    )
    p.add_argument("--model", default="casadi", help="model backend: casadi or jsbsim")
    p.add_argument(
        "--vt",
        type=_float_in("vt", 1e-6, None, "true airspeed > 0 ft/s"),
        required=True,
        metavar="FT_S",
        help="true airspeed [ft/s]",
    )
    p.add_argument(
        "--alt",
        type=_float_in("alt", -1000.0, 100000.0, "-1000..100000 ft"),
        required=True,
        metavar="FT",
        help="altitude [ft]",
    )
    p.add_argument(
        "--xcg",
        type=_float_in("xcg", 0.0, 1.0, "0..1 (fraction of cbar)"),
        default=0.35,
        metavar="FRAC",
        help="c.g. [fraction of cbar] (default 0.35)",
    )
    p.add_argument(
        "--gamma",
        type=_float_in("gamma", -89.0, 89.0, "-89..89 deg"),
        default=0.0,
        metavar="DEG",
        help="flight-path angle [deg] (climb positive)",
    )
    group = p.add_mutually_exclusive_group()
    group.add_argument(
        "--turn-rate",
        type=_float_in("turn-rate", -100.0, 100.0, "-100..100 deg/s"),
        default=0.0,
        metavar="DEG_S",
        help="coordinated-turn rate psi-dot [deg/s]",
    )
    group.add_argument(
        "--pull-up-rate",
        type=_float_in("pull-up-rate", -100.0, 100.0, "-100..100 deg/s"),
        default=0.0,
        metavar="DEG_S",
        help="pull-up pitch rate [deg/s]",
    )
    p.add_argument(
        "--allow-throttle-above-one",
        action="store_true",
        help="let throttle exceed 1 (tgear extrapolates; the book's pull-up needs it)",
    )
    add_json_flag(p)  # fmt: skip


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``trim`` and ``linearize``."""
    p = subparsers.add_parser("trim", help="trim a model at a flight condition",
                              description="Trim a model at one flight condition.")  # fmt: skip
    _add_condition_flags(p)
    p.set_defaults(handler=run_trim)
    p = subparsers.add_parser(
        "linearize", help="trim, then the exact linear model and its modes",
        description="Trim, then linearise at the trim: A, B, C, D, Bw and the named modes.",
    )  # fmt: skip
    _add_condition_flags(p)
    p.set_defaults(handler=run_linearize)


def _trim(args: argparse.Namespace):
    from flightval.models import get_model
    from flightval.trim import FlightCondition

    model = get_model(args.model, args.aircraft)
    condition = FlightCondition(
        vt_fps=args.vt,
        alt_ft=args.alt,
        xcg=args.xcg,
        gamma_rad=math.radians(args.gamma),
        turn_rate_rps=math.radians(args.turn_rate),
        pull_up_rate_rps=math.radians(args.pull_up_rate),
        allow_throttle_above_one=args.allow_throttle_above_one,
    )
    trim = model.trim(condition)
    for warning in trim.warnings:  # beyond the data tables: visible, numbers unchanged
        sys.stderr.write(f"flightval: warning: {warning}\n")
    return model, trim


def _failed(args: argparse.Namespace, trim) -> int:
    sys.stderr.write(f"flightval: {trim.message}\n")
    emit(args, {**trim.to_dict(), "reason": trim.message}, lambda: _trim_text(trim))
    return EXIT_CHECK_FAILED


def run_trim(args: argparse.Namespace) -> int:
    """Handler of ``flightval trim``."""
    _, trim = _trim(args)
    if not trim.converged:
        return _failed(args, trim)
    emit(args, trim.to_dict(), lambda: _trim_text(trim))
    return EXIT_OK


def run_linearize(args: argparse.Namespace) -> int:
    """Handler of ``flightval linearize``."""
    model, trim = _trim(args)
    if not trim.converged:
        return _failed(args, trim)
    lin = model.linearize(trim)
    emit(args, lin.to_dict(), lambda: _trim_text(trim) + "\n\n" + _linear_text(lin))
    return EXIT_OK


def _trim_text(trim) -> str:
    from flightval.conventions import INPUT_UNITS, OUTPUT_UNITS, STATE_UNITS

    cond = trim.condition
    head = (
        f"trim ({trim.model}, {cond.kind}): vt {cond.vt_fps:g} ft/s, alt {cond.alt_ft:g} ft, "
        f"xcg {cond.xcg:g}, gamma {math.degrees(cond.gamma_rad):g} deg, turn rate "
        f"{math.degrees(cond.turn_rate_rps):g} deg/s, pull-up rate "
        f"{math.degrees(cond.pull_up_rate_rps):g} deg/s\n"
        f"converged: {trim.converged}   cost: {trim.cost:.3g}"
    )
    if trim.message:
        head += f"\nreason: {trim.message}"
    rows = [[n, v, STATE_UNITS[n]] for n, v in trim.state.items()]
    rows += [[n, v, INPUT_UNITS[n]] for n, v in trim.controls.items()]
    rows += [[n, float(v), OUTPUT_UNITS[n]] for n, v in zip(OUTPUT_UNITS, trim.y, strict=True)]
    return head + "\n\n" + format_table(["name", "value", "unit"], rows)


def _linear_text(lin) -> str:
    modes = format_table(
        ["mode", "real [1/s]", "imag [rad/s]", "wn [rad/s]", "zeta"],
        [[m.name, m.real, m.imag, m.wn, m.zeta] for m in lin.modes],
        floatfmt=".5g",
    )
    lon = lin.select(["vt", "alpha", "theta", "q"], ["throttle", "elevator"], [])
    a_rows = [[s, *row] for s, row in zip(lon.states, lon.A, strict=True)]
    a_text = format_table(["A (long.)", *lon.states], a_rows, floatfmt=".5g")
    b_rows = [[s, *row] for s, row in zip(lon.states, lon.B, strict=True)]
    b_text = format_table(["B (long.)", *lon.inputs], b_rows, floatfmt=".5g")
    return (
        f"linear model: {len(lin.states)} states, {len(lin.inputs)} inputs, "
        f"{len(lin.outputs)} outputs (use --json for all matrices)\n\n"
        f"{modes}\n\n{a_text}\n\n{b_text}"
    )
