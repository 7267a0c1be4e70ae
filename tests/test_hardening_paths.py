"""Hardening: nothing written outside the log folder, inputs never destroyed, bad logs listed,
messages pointing at the right key and line. Real subprocesses and real files, no mocks."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flightval.flightlog import CONTRACT_FIELDS, write_run_log
from flightval.paths import make_run_dir, name_problem, safe_component

SCENARIO = """\
[scenario]
name = {name}

[aircraft]
name = {aircraft}

[envelope]
vt_fps = [502.0]
alt_ft = [0.0]

[[design]]
recipe = "pitch_rate_cas"
{params}
[output]
log_dir = {log_dir}
report = "none"
plots = false
"""


def _scenario(path: Path, name="hard", aircraft="f16", log_dir="logs", params="") -> Path:
    text = SCENARIO.format(name=json.dumps(name), aircraft=json.dumps(aircraft),
                           log_dir=json.dumps(str(log_dir)), params=params)  # fmt: skip
    path.write_text(text, encoding="utf-8")
    return path


def _line_of(path: Path, needle: str) -> int:
    lines = path.read_text(encoding="utf-8").splitlines()
    return next(i for i, line in enumerate(lines, start=1) if needle in line)


def _cli(*args, cwd=None, timeout=240) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "flightval", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)  # fmt: skip


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


def _error(proc: subprocess.CompletedProcess) -> str:
    """The one JSON error object of a --json run that exited 2 (never a traceback)."""
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    data = json.loads(proc.stdout)
    assert data["exit_code"] == 2 and len(proc.stderr.strip().splitlines()) == 1
    return data["error"]


def _log(path: Path, events=(), n: int = 300) -> Path:
    state = {f: np.zeros(n) for f in CONTRACT_FIELDS["/aircraft/state"]}
    state["q_rps"] = np.linspace(0.0, 0.1, n)
    return write_run_log(path, dt_s=0.01, channels={"/aircraft/state": state,
                         "/reference": {"q_rps": np.full(n, 0.1)}}, events=events,
                         metadata={"run": {"model": path.stem, "seed": "0"}},
                         flush_every_s=0.5)  # fmt: skip


def _truncated(good: Path, bad: Path) -> Path:
    data = good.read_bytes()
    bad.write_bytes(data[: len(data) // 2])
    return bad


# -------------------------------------------------------------------------------- item 1


def test_safe_component_and_run_dir_stay_inside(tmp_path):
    assert safe_component("pitch step/gusts") == "pitch_step_gusts"
    assert safe_component("../../x") == "x" and safe_component("a..b") == "a.b"
    assert len(safe_component("y" * 500)) == 64
    for empty in ("", "..", "///", "._-"):
        with pytest.raises(ValueError):
            safe_component(empty)
    for bad in ("../../x", "/abs/path", "a/b", "a\\b", "..", "x" * 65, "tab\tname"):
        assert name_problem(bad), bad
    assert name_problem("odd *?:<> name") is None  # made safe: odd_name
    base = tmp_path / "logs"
    first = make_run_dir(base, "../../evil", stamp="S")
    second = make_run_dir(base, "../../evil", stamp="S")  # same stamp: a new folder, not reused
    assert first != second and first.parent == base == second.parent
    assert {p.name for p in base.iterdir()} == {"evil-S", "evil-S-1"}
    assert _files(tmp_path) == {base, first, second}


@pytest.mark.parametrize("via", ["set", "file"])
def test_hostile_scenario_names_write_nothing_outside_log_dir(tmp_path, via):
    work = tmp_path / "a" / "b" / "work"
    work.mkdir(parents=True)
    log_dir = work / "logs"
    names = ["../../x", "/abs/path", str(tmp_path / "outside" / "evil"), "a/b", "a\\b", "..",
             "z" * 300, "tab\tname", "odd *?:<>é name"]  # fmt: skip
    if via == "file":  # the same check; a few names for its FILE:LINE
        names = [names[0], names[2], names[-1]]
    for i, name in enumerate(names):
        if via == "set":
            sc = _scenario(work / f"s{i}.toml")
            args = ["--set", f"scenario.name={json.dumps(name)}"]
        else:
            sc = _scenario(work / f"s{i}.toml", name=name)
            args = []
        before = _files(tmp_path)
        proc = _cli("run", sc.name, *args, "--set", "simulation.enabled=false", "--log-dir",
                    "logs", "--no-progress", "--json", cwd=work)  # fmt: skip
        new = _files(tmp_path) - before
        assert all(log_dir in p.parents or p == log_dir for p in new), (name, new)
        if proc.returncode == 2:
            message = _error(proc)
            assert "key 'scenario.name'" in message, message
            where = f"{sc.name} (--set)" if via == "set" else f"{sc.name}:2"
            assert message.startswith(where), message
            assert not new, new
        else:
            assert proc.returncode == 0, (name, proc.stderr)
            run_dir = (work / json.loads(proc.stdout)["run_dir"]).resolve()
            assert run_dir.parent == log_dir.resolve()
            assert run_dir.name.startswith("odd_name-"), run_dir
    assert not (tmp_path / "outside").exists() and not (tmp_path / "a" / "x").exists()


def test_schedule_twice_keeps_both_results(tmp_path):
    sc = tmp_path / "sched.toml"
    sc.write_text(
        '[scenario]\nname = "sched"\n[envelope]\nvt_fps = [500.0, 600.0]\nalt_ft = [0.0]\n'
        '[[design]]\nrecipe = "pitch_rate_cas"\n[schedule]\nenabled = true\nrefine = false\n'
        f"[output]\nlog_dir = {json.dumps(str(tmp_path / 'logs'))}\n",
        encoding="utf-8",
    )
    first = _cli("schedule", sc, "--json")
    assert first.returncode == 0, first.stderr
    out1 = Path(json.loads(first.stdout)["out_dir"])
    saved = {p: p.read_bytes() for p in out1.iterdir()}
    assert any(p.name == "schedule_pitch_rate_cas.json" for p in saved)
    second = _cli("schedule", sc, "--json")
    assert second.returncode == 0, second.stderr
    out2 = Path(json.loads(second.stdout)["out_dir"])
    assert out1 != out2 and out1.parent == out2.parent == tmp_path / "logs"
    assert {p: p.read_bytes() for p in out1.iterdir()} == saved  # the first result untouched
    assert (out2 / "schedule_pitch_rate_cas.json").is_file()
    # an explicit --out that already holds files is refused before any work
    message = _error(_cli("schedule", sc, "--out", out1, "--json"))
    assert f"--out {out1}" in message and "not empty" in message
    assert {p: p.read_bytes() for p in out1.iterdir()} == saved


def test_log_dir_that_is_a_file_exits_2(tmp_path):
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("keep me\n")
    sc = _scenario(tmp_path / "s.toml", log_dir=blocker)
    line = _line_of(sc, "log_dir =")
    for command in (["run", sc, "--set", "simulation.enabled=false"], ["schedule", sc]):
        message = _error(_cli(*command, "--json"))
        assert message.startswith(f"{sc}:{line}: key 'output.log_dir'"), message
        assert "is a file, not a folder" in message
    message = _error(_cli("run", _scenario(tmp_path / "t.toml"), "--log-dir", blocker / "sub",
                          "--json"))  # fmt: skip
    assert message.startswith(f"--log-dir {blocker / 'sub'}:"), message
    assert blocker.read_text() == "keep me\n"
    assert _files(tmp_path) == {blocker, sc, tmp_path / "t.toml"}


# -------------------------------------------------------------------------------- item 2


def test_recover_never_destroys_the_input(tmp_path):
    good = _log(tmp_path / "good.mcap")
    broken = _truncated(good, tmp_path / "broken.mcap")
    original = broken.read_bytes()
    hard = tmp_path / "hard.mcap"
    os.link(broken, hard)
    soft = tmp_path / "soft.mcap"
    soft.symlink_to(broken)
    for out in (hard, soft, broken):
        for force in ([], ["--force"]):  # --force never allows writing over the input
            message = _error(_cli("log", "recover", broken, "-o", out, *force, "--json"))
            assert f"-o {out}" in message and "input" in message, message
            assert broken.read_bytes() == original and hard.read_bytes() == original
    # an existing output is kept unless --force
    other = tmp_path / "other.mcap"
    other.write_bytes(b"an earlier result")
    message = _error(_cli("log", "recover", broken, "-o", other, "--json"))
    assert "exists" in message and "--force" in message
    assert other.read_bytes() == b"an earlier result"
    proc = _cli("log", "recover", broken, "-o", other, "--force", "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["messages"] > 0
    assert _cli("log", "info", other, "--json").returncode == 0
    # --force on a symlink output replaces the link, not the file it points to
    target = tmp_path / "target.bin"
    target.write_bytes(b"not mine")
    link = tmp_path / "link.mcap"
    link.symlink_to(target)
    assert _cli("log", "recover", broken, "-o", link, "--force").returncode == 0
    assert target.read_bytes() == b"not mine" and not link.is_symlink()
    assert broken.read_bytes() == original
    assert not list(tmp_path.glob(".*.part"))  # no temporary file left behind


# -------------------------------------------------------------------------------- item 3


def test_replay_folder_with_a_truncated_log(tmp_path):
    logs = tmp_path / "logs"
    logs.mkdir()
    good = _log(logs / "a_good.mcap")
    bad = _truncated(_log(tmp_path / "spare.mcap"), logs / "b_bad.mcap")
    proc = _cli("replay", logs, "--json")
    assert proc.returncode == 1, proc.stderr
    out = json.loads(proc.stdout)
    assert [r["path"] for r in out["logs"]] == [str(good)]
    (entry,) = out["bad_logs"]
    assert entry["path"] == str(bad) and "truncated" in entry["error"]
    assert entry["hint"].startswith(f"flightval log recover {bad} -o ")
    assert f"cannot read {bad}" in proc.stderr
    human = _cli("replay", logs)
    assert human.returncode == 1
    assert "could not be read" in human.stdout and f"flightval log recover {bad}" in human.stdout
    # the hint works; with the recovered log in place every log reads: exit 0
    hint = entry["hint"].split()
    assert _cli(*hint[1:]).returncode == 0
    bad.unlink()
    assert _cli("replay", logs, "--json").returncode == 0
    help_text = _cli("replay", "--help").stdout
    assert "1 some logs could not be read" in " ".join(help_text.split())


def test_aborted_run_is_not_a_departure(tmp_path):
    end = (2.99, "info", "end")
    abort = (1.0, "error", "run aborted: KeyboardInterrupt")  # RunLogWriter on an exception
    aborted = _log(tmp_path / "aborted.mcap", [abort, end])
    departed = _log(tmp_path / "departed.mcap", [(1.5, "error", "departure: alpha"), end])
    proc = _cli("replay", aborted, departed, "--json")
    assert proc.returncode == 0, proc.stderr
    runs = {Path(r["path"]).name: r for r in json.loads(proc.stdout)["logs"]}
    assert runs["aborted.mcap"]["departures"] == []
    assert [e["text"] for e in runs["departed.mcap"]["departures"]] == ["departure: alpha"]


# -------------------------------------------------------------------------------- item 4


def test_unknown_recipe_parameter_names_it_and_its_line(tmp_path):
    params = "[design.params]\ngains = [-0.08, -0.47, 1.36]\nq_wieght = 3.0\n"
    sc = _scenario(tmp_path / "s.toml", params=params)
    line = _line_of(sc, "q_wieght")
    message = _error(_cli("run", sc, "--log-dir", tmp_path / "logs", "--json"))
    assert message.startswith(f"{sc}:{line}: key 'design[0].params.q_wieght'"), message
    assert "allowed: " in message and "gains" in message.split("allowed: ")[1]
    assert not (tmp_path / "logs").exists()


def test_missing_aircraft_folder_names_aircraft_name(tmp_path):
    sc = _scenario(tmp_path / "s.toml", aircraft=str(tmp_path / "no_such_jet"))
    line = _line_of(sc, "no_such_jet")
    for command in (["run", sc, "--log-dir", tmp_path / "logs"], ["schedule", sc]):
        message = _error(_cli(*command, "--json"))
        assert message.startswith(f"{sc}:{line}: key 'aircraft.name'"), message
        assert "not a folder and not a bundled aircraft" in message and "f16" in message
    assert not (tmp_path / "logs").exists()


def test_trim_beyond_the_thrust_table_warns(tmp_path):
    proc = _cli("trim", "--vt", "1200", "--alt", "0", "--json")  # Mach 1.07 > last Mach 1.0
    assert proc.returncode == 0, proc.stderr
    trim = json.loads(proc.stdout)
    assert trim["converged"] and trim["outputs"]["mach"] > 1.0
    (warning,) = trim["warnings"]
    assert warning.startswith("Mach 1.07") and "thrust_max" in warning
    assert f"flightval: warning: {warning}" in proc.stderr
    inside = _cli("trim", "--vt", "502", "--alt", "0", "--json")
    assert inside.returncode == 0 and json.loads(inside.stdout)["warnings"] == []
    assert "warning" not in inside.stderr
