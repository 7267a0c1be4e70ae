"""Files written for a checked schedule: heat-map, σ-plots of the worst pairs, JSON.

* ``schedule_margins.png``: the envelope (VT × altitude); each neighbour pair drawn as a segment
  coloured by its worst bound margin [dB] (both directions, first-order and exact ΔG), each node
  by the worst margin of its own controller; failed pairs dashed, undesigned nodes as crosses;
* ``schedule_sigma_<k>.png``: σ_max(T_i(jω)) (or σ_max(K_i S_i) for the additive form) against
  1/m_ij(ω), first-order and exact, for the worst pairs;
* ``schedule_<recipe>.json``: the gain table (:meth:`GainSchedule.to_file`);
* ``schedule_<recipe>_result.json``: :meth:`ScheduleResult.to_dict`.

(the stem is ``ScheduleSettings.label``: ``schedule_<recipe>``, with ``_xcg<value>`` appended
when a scenario schedules several c.g. values.)
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

__all__ = ["plot_margin_map", "plot_sigma_pair", "write_outputs"]

_CLIP_DB = 40.0


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finite_db(x: float) -> float:
    return float(np.clip(x, -_CLIP_DB, _CLIP_DB)) if not math.isnan(x) else math.nan


def plot_margin_map(result, path: Path) -> Path:
    """Heat-map of bound margins over the envelope (module docstring)."""
    plt = _pyplot()
    from matplotlib.collections import LineCollection

    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    cmap = plt.get_cmap("RdYlGn")
    norm = plt.Normalize(-_CLIP_DB / 2, _CLIP_DB / 2)
    pair_margin: dict[tuple, float] = {}
    for p in result.pairs:
        key = tuple(sorted((p.i, p.j)))
        pair_margin[key] = min(pair_margin.get(key, math.inf), p.worst_margin_db)
    failed = {tuple(sorted((p.i, p.j))) for p in result.pairs if not p.passed}
    segs = [list(k) for k in pair_margin]
    if segs:
        lc = LineCollection(
            segs,
            cmap=cmap,
            norm=norm,
            linewidths=6,
            linestyles=["--" if k in failed else "-" for k in pair_margin],
        )
        lc.set_array(np.array([_finite_db(v) for v in pair_margin.values()]))
        ax.add_collection(lc)
        fig.colorbar(lc, ax=ax, label="worst bound margin [dB] (clipped ±20)")
    node_margin: dict[tuple[float, float], float] = {}
    for p in result.pairs:
        node_margin[p.i] = min(node_margin.get(p.i, math.inf), p.worst_margin_db)
    ok = [pt for pt in result.points if pt.ok]
    bad = [pt for pt in result.points if not pt.ok]
    if ok:
        ax.scatter(
            [pt.vt_fps for pt in ok],
            [pt.alt_ft for pt in ok],
            s=90,
            zorder=3,
            c=[_finite_db(node_margin.get((pt.vt_fps, pt.alt_ft), math.nan)) for pt in ok],
            cmap=cmap,
            norm=norm,
            edgecolors="k",
        )
    if bad:
        ax.scatter(
            [pt.vt_fps for pt in bad],
            [pt.alt_ft for pt in bad],
            marker="x",
            s=80,
            c="k",
            zorder=3,
            label="not designed",
        )
        ax.legend(loc="best")
    ax.set_xlabel("true airspeed VT [ft/s]")
    ax.set_ylabel("altitude [ft]")
    verdict = "PASS" if result.passed else "FAIL"
    kinds = {p.kind for p in result.pairs}
    extra = (
        "\n(additive bound for information; the exact check decides)" if "additive" in kinds else ""
    )
    ax.set_title(
        f"{result.settings.recipe} (xcg {result.settings.xcg:g}): σ_max(Q) < 1/m over the "
        f"envelope: {verdict}{extra}",
        fontsize=10,
    )
    ax.margins(0.08)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_sigma_pair(pair, path: Path) -> Path:
    """σ_max(Q_i(jω)) against 1/m_ij(ω) (first-order and exact ΔG) for one pair."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.5))
    w = pair.omega_rps
    with np.errstate(divide="ignore"):
        q_db = 20 * np.log10(pair.sigma_q)
        inv1 = -20 * np.log10(pair.m_first_order)
        inv2 = -20 * np.log10(pair.m_exact)
    qname = "σ_max(T_i)" if pair.kind == "multiplicative" else "σ_max(K_i S_i)"
    ax.semilogx(w, q_db, "k-", lw=2, label=qname)
    ax.semilogx(w, inv1, "b--", label="1/m_ij, first-order ΔG")
    ax.semilogx(w, inv2, "r-.", label="1/m_ij, exact ΔG")
    top = np.nanmax(np.where(np.isfinite(inv2), inv2, np.nan)) if np.isfinite(inv2).any() else 40
    ax.fill_between(w, np.minimum(inv2, 200), 200, color="r", alpha=0.08, label="forbidden (exact)")
    shown = np.concatenate([q_db, inv1, inv2])
    lo = np.min(shown[np.isfinite(shown)]) if np.isfinite(shown).any() else -60
    ax.set_ylim(max(lo - 10, -120), min(max(top, 0) + 10, 120))
    ax.axvline(pair.exact.worst_omega_rps, color="0.5", lw=0.8)
    ax.set_xlabel("ω [rad/s]")
    ax.set_ylabel("[dB]")
    ax.set_title(
        f"controller at VT {pair.i[0]:g} ft/s, h {pair.i[1]:g} ft vs plant at VT {pair.j[0]:g}, "
        f"h {pair.j[1]:g}\nmargin {pair.worst_margin_db:.2f} dB ({pair.kind})",
        fontsize=9,
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_outputs(result, out_dir, n_worst: int = 3) -> list[Path]:
    """Write the plots and JSON files of a schedule result; returns the paths."""
    from flightval.serialize import to_jsonable

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = result.settings.label
    paths = [plot_margin_map(result, out / f"{stem}_margins.png")]
    for k, pair in enumerate(result.worst_pairs(n_worst)):
        paths.append(plot_sigma_pair(pair, out / f"{stem}_sigma_{k + 1}.png"))
    paths.append(result.schedule.to_file(out / f"{stem}.json"))
    res_path = out / f"{stem}_result.json"
    data = to_jsonable(result.to_dict())
    data["plots"] = [str(p) for p in paths] + [str(res_path)]
    res_path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    paths.append(res_path)
    return paths
