"""The run report's layout: a reviewer's page (issue 17, "The report").

First the document model (tables print '–' where a value does not apply, collapsible sections
with anchors, figures embedded once as small data: URIs, no external references, the Markdown
form with the same content), then the report of a small real run (the reduced main job) and,
slow, the main job's report size.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flightval.report.document import (
    MISSING,
    Link,
    Report,
    ReportSection,
    ReportTable,
    _cell,
    text_table,
)

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
MAX_MAIN_JOB_BYTES = 1_500_000


def _png(path: Path) -> Path:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.0, 3.0), dpi=100)
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(np.linspace(0, 1, 50), np.sin(np.linspace(0, 6, 50)))
    fig.savefig(path)
    return path


def assert_reviewer_page(text: str) -> None:
    """The properties every HTML report has: no 'nan' cell, figures as data: URIs, no
    external script, style sheet or font, every envelope link lands on a section."""
    cells = re.findall(r"<td[^>]*>(.*?)</td>", text, flags=re.S)
    assert cells
    plain = [re.sub(r"<[^>]+>", "", c).strip().lower() for c in cells]
    assert not [c for c in plain if c in ("nan", "none", "-", "", "inf")], "bad cells"
    assert not re.search(r"\bnan\b", " ".join(plain))
    for src in re.findall(r"<img[^>]*\ssrc='([^']*)'", text):
        assert src.startswith(("data:image/png;base64,", "data:image/svg+xml;base64,"))
    assert not re.search(r"<(script|link|img|iframe)[^>]*(src|href)=['\"]?https?://", text)
    assert not re.search(r"@import|@font-face|url\(\s*['\"]?https?:", text)
    ids = set(re.findall(r"\sid='([^']+)'", text))
    targets = set(re.findall(r"href='#([^']+)'", text))
    assert targets <= ids, targets - ids


def test_cells_print_a_dash_where_a_value_does_not_apply():
    for missing in (None, math.nan, np.float64("nan"), "nan", "-", ""):
        assert _cell(missing, ".4g") == MISSING == "–"
    assert _cell(math.inf, ".3g") == "∞" and _cell(-math.inf, ".3g") == "−∞"
    assert _cell(np.float64(1.23456), ".3g") == "1.23" and _cell(3, ".3g") == "3"
    assert _cell(True, ".3g") == "yes" and _cell(Link("vt450", "#pt-vt450"), "") == "vt450"
    table = ReportTable(("a [deg]", "b [dB]"), ((1.0, math.nan), (None, 2.5)))
    assert "nan" not in text_table(table) and text_table(table).count(MISSING) == 2


def test_sections_collapse_link_and_embed_each_figure_once(tmp_path):
    fig = _png(tmp_path / "sigma.png")
    (tmp_path / "data.json").write_text("{}")
    point = ReportSection(
        "vt450_h0",
        ("a point",),
        tables=(ReportTable(("x [ft]", "y [g]"), ((1.0, None),)),),
        figures=(fig, tmp_path / "data.json"),  # not an image: not embedded
        anchor="pt-vt450_h0",
        collapsible=True,
        links=(Link("log.mcap", "logs/log.mcap"),),
        subsections=(ReportSection("design", figures=(fig,), anchor="pt-d", collapsible=True),),
    )
    grid = ReportTable(("h [ft] / VT [ft/s]", "450"), (("0", Link("PASS", "#pt-vt450_h0")),))
    report = Report("t", "PASS: ok", (ReportSection("Envelope map", tables=(grid,)), point))
    text = report.to_html()
    assert_reviewer_page(text)
    assert "<details id='pt-vt450_h0'><summary>vt450_h0</summary>" in text
    assert "<details id='pt-d'>" in text and "<a href='logs/log.mcap'>log.mcap</a>" in text
    assert text.count("<img") == 1  # the same figure in the subsection is not drawn again
    assert f"<td class='n'>{MISSING}</td>" in text
    md = report.to_markdown(tmp_path)
    assert '<a id="pt-vt450_h0"></a>' in md and "## vt450_h0" in md and "### design" in md
    assert "[PASS](#pt-vt450_h0)" in md and "[log.mcap](logs/log.mcap)" in md
    assert md.count("![sigma](sigma.png)") == 1 and "data.json" not in md
    assert "| 1 | –" in md


def test_point_without_logs_has_no_blank_figure_and_no_dead_links(tmp_path):
    from types import SimpleNamespace

    from flightval.report.run_sections import point_simulations

    result = SimpleNamespace(run_dir=tmp_path)
    rms = {"predicted_rms": {"alpha": 0.01}, "measured_rms": {"alpha": 0.012}}
    sims = [  # simulation.log = "none": no log at all; and a log path whose file is gone
        SimpleNamespace(model="casadi", seed=1, log_path=None, command_response={}, linear_rms=rms),
        SimpleNamespace(
            model="jsbsim",
            seed=1,
            log_path=str(tmp_path / "logs" / "gone.mcap"),
            command_response={"log": str(tmp_path / "logs" / "calm_gone.mcap")},
            linear_rms=None,
        ),
    ]
    section = point_simulations(result, "vt450_h0", sims)  # type: ignore[arg-type]
    assert section.figures == () and section.links == ()
    assert not list(tmp_path.rglob("*.png"))
    assert any("no response figure" in p for p in section.paragraphs)
    assert any("casadi seed 1" in p for p in section.paragraphs)  # the RMS lines stay
    text = Report("t", "PASS: ok", (section,)).to_html()
    assert "<img" not in text and ".mcap" not in text


def test_embedded_png_is_smaller_than_the_file(tmp_path):
    from matplotlib.figure import Figure

    from flightval.report.document import embed_image

    fig = Figure(figsize=(12.0, 8.0), dpi=150)
    ax = fig.add_subplot(1, 1, 1)
    for k in range(6):
        ax.fill_between(np.linspace(0, 1, 200), k, k + np.random.default_rng(k).random(200),
                        alpha=0.3)  # fmt: skip
    path = tmp_path / "big.png"
    fig.savefig(path)
    uri = embed_image(path)
    assert uri.startswith("data:image/png;base64,")
    assert len(uri) * 3 / 4 < 0.6 * path.stat().st_size


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """The main job reduced to two envelope points at sea level (three after refinement),
    one simulated point, both models."""
    from flightval.pipeline.run import run_scenario
    from flightval.scenario.loader import load_scenario

    sc = load_scenario(
        SCENARIOS / "f16_envelope.toml",
        {
            "envelope.vt_fps": [450.0, 550.0],
            "envelope.alt_ft": [0.0],
            "simulation.points": [0],
            "simulation.duration_s": 2.0,
        },
    )
    res = run_scenario(sc, log_dir=tmp_path_factory.mktemp("runs"), progress=False)
    return sc, res


@pytest.mark.slow
def test_small_run_report_is_a_reviewers_page(small_run):
    from flightval.report.run_report import build_report, point_anchor

    sc, res = small_run
    text = Path(res.report_path).read_text(encoding="utf-8")
    assert_reviewer_page(text)
    # first screen: verdict, the requirements not met, then the envelope map
    first = [text.index(s) for s in ("class='verdict", "Requirements not met", "Envelope map")]
    assert first == sorted(first) and text.index("id='points'") > first[-1]
    assert "envelope_map_casadi" in text and "envelope_map_jsbsim" in text
    # each envelope grid cell links to its point's collapsible section
    for p in res.points:
        assert f"<a href='#{point_anchor(p.label)}'>" in text
        assert f"<details id='{point_anchor(p.label)}'>" in text
    for c in res.checks:  # per design: σ-plots in its section
        assert f"<details id='{point_anchor(c.point, c.design)}'>" in text
    # links to the MCAP logs, relative to the report's folder, and the files exist
    for href in re.findall(r"href='([^'#]+\.mcap)'", text):
        assert not href.startswith("/") and (Path(res.report_path).parent / href).exists()
    assert len(re.findall(r"href='[^'#]+\.mcap'", text)) >= len(res.simulations)
    # the Markdown variant has the same sections
    md = build_report(sc, res).to_markdown(Path(res.report_path).parent)
    for p in res.points:
        assert f'<a id="{point_anchor(p.label)}"></a>' in md
    assert "Requirements not met" in md and "Envelope map" in md and "nan" not in md


@pytest.mark.slow
def test_main_job_report_is_at_most_1_5_mb(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "flightval", "run", str(SCENARIOS / "f16_envelope.toml"),
         "--json", "--no-progress", "--log-dir", str(tmp_path)],
        capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    import json

    result = json.loads(proc.stdout)
    report = Path(result["report"])
    assert report.stat().st_size <= MAX_MAIN_JOB_BYTES, report.stat().st_size
    assert_reviewer_page(report.read_text(encoding="utf-8"))
