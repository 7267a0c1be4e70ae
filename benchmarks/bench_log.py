"""Run-log cost against the simulation it records: write and read a full MCAP log of a 60 s run.

Scenario: the closed-loop CasADi run of ``bench_sim.py`` (60 s at 502 ft/s, 10 000 ft,
hand-made pitch-rate PI at 100 Hz, pitch-rate doublets, moderate Dryden gusts, the same seeds).
Times are the best of several repetitions: the ``simulate_casadi`` call (compilation and trim
excluded), ``write_run_log`` of its channels and events with run metadata and a geodetic
origin (all topics, /aircraft/pose and /aircraft/fix: format ``flightval-log/2``, ROS 2 CDR
messages built with numpy, zstd chunks every 2 s), the same run as a "summary" log, and
``read_log`` of the full log. Baseline, in the same process: the same channels written the way
``flightval-log/1`` did, one JSON message per topic and sample (a ``%``-template per channel)
through the pure-Python ``mcap.writer.Writer`` with zstd chunks (pose and fix left out, so the
baseline is favoured).

Run: python benchmarks/bench_log.py
(last line: RESULT log_over_sim=... read_over_sim=... kb_per_sim_s=...)
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from bench_sim import COMMANDS, COND, DURATION_S, best_of
from flightval.flightlog import read_log, run_metadata, write_run_log
from flightval.models.casadi_f16 import CasadiF16
from flightval.models.session import ModelSession
from flightval.simulate import SimConfig, make_gust, simulate_casadi
from flightval.simulate.handmade import pitch_rate_pi

ORIGIN = (37.0, -115.8, 1400.0)  # geodetic origin [deg, deg, m]: adds /aircraft/fix


def json_per_message_log(path: Path, channels: dict, dt_ns: int) -> Path:
    """The baseline: one JSON message per topic and sample through mcap's Python writer."""
    import json

    from mcap.writer import CompressionType, Writer

    with path.open("wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="", library="bench baseline")
        plan = []
        for topic, fields in channels.items():
            if not fields:
                continue
            names = list(fields)
            schema = {"type": "object", "properties": {f: {"type": "number"} for f in names}}
            sid = writer.register_schema(name=topic, encoding="jsonschema",
                                         data=json.dumps(schema).encode())  # fmt: skip
            cid = writer.register_channel(topic=topic, message_encoding="json", schema_id=sid)
            template = "{" + ",".join(f'"{f}":%r' for f in names) + "}"
            plan.append(
                (cid, template, list(zip(*(fields[f].tolist() for f in names), strict=True)))
            )
        n = len(plan[0][2])
        for k in range(n):
            t = k * dt_ns
            for cid, template, rows in plan:
                data = (template % rows[k]).encode()
                writer.add_message(channel_id=cid, log_time=t, publish_time=t, data=data)
        writer.finish()
    return path


def main() -> None:
    with ModelSession() as session, tempfile.TemporaryDirectory(prefix="bench_log_") as tmp:
        run(session, Path(tmp))


def run(session: ModelSession, folder: Path) -> None:
    cfg = SimConfig(duration_s=DURATION_S, dt_s=0.01)
    model = CasadiF16()
    trim = model.trim(COND)
    ctrl = pitch_rate_pi()
    gust = make_gust(COND.vt_fps, COND.alt_ft, cfg, seed=2026, intensity="moderate")

    def simulate():
        return simulate_casadi(
            model, trim, ctrl, cfg, commands=COMMANDS, gust=gust, seed=7, session=session
        )

    simulate()  # build + JIT
    sim_s, sim_cpu, res = best_of(simulate, 7)
    assert not res.departed, res.departure_reason
    channels, events = res.channels(), res.events
    meta = {"run": run_metadata(scenario="bench", point="vt502_h10000", model="casadi", seed=7,
                                dt_s=cfg.dt_s)}  # fmt: skip
    full, summary = folder / "full.mcap", folder / "summary.mcap"

    count = iter(range(1_000_000))

    def write(path: Path, mode: str) -> Path:
        """A new file each time, as a run writes (replacing a file adds its truncation)."""
        out = path.with_name(f"{path.stem}{next(count)}.mcap")
        return write_run_log(out, dt_s=cfg.dt_s, channels=channels, events=events,
                             metadata=meta, geodetic_origin=ORIGIN, mode=mode)  # fmt: skip

    write_s, write_cpu, _ = best_of(lambda: write(full, "full"), 7)
    full = write(full, "full")
    summary_s, _c, _ = best_of(lambda: write(summary, "summary"), 7)
    summary = write(summary, "summary")
    read_s, read_cpu, log = best_of(lambda: read_log(full), 7)
    dt_ns = round(cfg.dt_s * 1e9)
    base_s, _bc, _ = best_of(
        lambda: json_per_message_log(folder / f"baseline{next(count)}.mcap", channels, dt_ns), 2
    )
    assert log.topics["/aircraft/state"]["q_rps"].size == res.n

    size_kb = full.stat().st_size / 1e3
    n_msgs = sum(len(next(iter(f.values()))) for f in channels.values() if f) + 2 * res.n
    print(f"machine load average (1 min): {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    try:  # the shared helper of the benchmarks (how much the machine gives 2 processes)
        from capacity import capacity

        print(capacity().text())
    except ImportError:
        pass
    print(f"run: {res.n} samples, {len(channels)} data topics, ~{n_msgs} messages")
    print(f"simulate (casadi)   wall {sim_s * 1e3:7.1f} ms (cpu {sim_cpu * 1e3:6.1f} ms)")
    print(
        f"write full log      wall {write_s * 1e3:7.1f} ms (cpu {write_cpu * 1e3:6.1f} ms)  "
        f"{size_kb:8.1f} kB  {write_s / sim_s:5.2f}x the simulation"
    )
    print(
        f"write summary log   wall {summary_s * 1e3:7.1f} ms"
        f"{'':23s}{summary.stat().st_size / 1e3:8.1f} kB  {summary_s / sim_s:5.2f}x"
    )
    print(
        f"read_log full log   wall {read_s * 1e3:7.1f} ms (cpu {read_cpu * 1e3:6.1f} ms)  "
        f"{read_s / sim_s:5.2f}x the simulation"
    )
    print(
        f"on CPU time (less sensitive to other load): write {write_cpu / sim_cpu:.2f}x, "
        f"read {read_cpu / sim_cpu:.2f}x the simulation"
    )
    print(
        f"baseline (JSON per message, mcap Python writer) wall {base_s * 1e3:7.1f} ms  "
        f"{base_s / sim_s:5.2f}x the simulation; ours is {base_s / write_s:.1f}x faster"
    )
    print(
        f"RESULT log_over_sim={write_s / sim_s:.2f} read_over_sim={read_s / sim_s:.2f} "
        f"kb_per_sim_s={size_kb / DURATION_S:.1f} baseline_over_sim={base_s / sim_s:.1f} "
        f"speedup={base_s / write_s:.1f}"
    )


if __name__ == "__main__":
    main()
