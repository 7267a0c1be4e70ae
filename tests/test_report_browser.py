"""The report in a real browser: headless Chromium (Debian's ``chromium``) over DevTools.

A report is made by ``flightval run`` as a user makes it (a subprocess), opened from disk with
``file://`` and checked: every image loads, nothing in the page logs an error or throws, and a
screenshot of the page is saved next to the run. ``scripts/test.sh`` installs chromium when it is
missing; without it these tests fail (they are never skipped).
"""

from __future__ import annotations

import base64
import json
import shutil
import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from cdp import MISSING_CHROMIUM, Browser

REPO = Path(__file__).resolve().parents[1]

IMAGES_JS = """
(() => Array.from(document.images).map(img => ({
    src: img.currentSrc.slice(0, 120),
    complete: img.complete,
    naturalWidth: img.naturalWidth,
})))()
"""


def make_report(scenario: str, log_dir: Path, *sets: str, timeout_s: float = 600.0) -> Path:
    """Run ``flightval run SCENARIO --json`` into ``log_dir`` and return its ``report.html``.

    Parameters
    ----------
    scenario : str
        Scenario file, relative to the repository root.
    log_dir : Path
        ``output.log_dir`` of the run.
    *sets : str
        Further ``--set KEY=VALUE`` overrides.
    timeout_s : float
        Longest the run may take.

    Returns
    -------
    Path
        The report the run wrote.
    """
    args = ["--set", f"output.log_dir={json.dumps(str(log_dir))}"]
    for s in sets:
        args += ["--set", s]
    proc = subprocess.run(
        [sys.executable, "-m", "flightval", "run", scenario, "--json", *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )
    # 0: all requirements met, 1: some not met -- both write a complete report
    assert proc.returncode in (0, 1), proc.stderr[-4000:]
    report = Path(json.loads(proc.stdout)["report"])
    assert report.is_file(), report
    return report


def png_size(data: bytes) -> tuple[int, int]:
    """Width and height of a PNG from its IHDR chunk (asserting it is one)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", data[:16]
    assert data[12:16] == b"IHDR"
    width, height = struct.unpack(">II", data[16:24])
    return int(width), int(height)


def check_in_browser(report: Path, workdir: Path) -> dict[str, Any]:
    """Open ``report`` in headless Chromium; assert images load and no errors; save a screenshot.

    Parameters
    ----------
    report : Path
        The ``report.html`` to open.
    workdir : Path
        Where the browser profile and ``report-screenshot.png`` go.

    Returns
    -------
    dict
        ``images`` (what each ``<img>`` reported) and ``screenshot`` (the PNG's path).
    """
    assert shutil.which("chromium"), MISSING_CHROMIUM
    with Browser(workdir / "chromium-profile") as browser:
        browser.send("Page.enable")
        browser.send("Runtime.enable")
        browser.send("Log.enable")
        nav = browser.send("Page.navigate", url=report.resolve().as_uri())
        assert "errorText" not in nav, nav
        browser.wait_event("Page.loadEventFired")
        # images decoded after the load event (lazy ones) still count: wait for every one
        browser.evaluate(
            "Promise.all(Array.from(document.images).map(i => i.decode().catch(() => null)))"
        )
        images: list[dict[str, Any]] = browser.evaluate(IMAGES_JS)
        title = browser.evaluate("document.title")
        text_len = browser.evaluate("document.body ? document.body.innerText.length : 0")
        shot = browser.send("Page.captureScreenshot", format="png", captureBeyondViewport=False)
        errors = browser.errors()

    assert images, "the report has no <img> at all"
    broken = [i for i in images if not (i["complete"] and i["naturalWidth"] > 0)]
    assert not broken, f"{len(broken)} of {len(images)} images did not load: {broken[:5]}"
    assert not errors, "the page reported errors:\n" + "\n".join(errors)
    assert title, "the report has no <title>"
    assert text_len > 200, f"the report shows only {text_len} characters of text"

    data = base64.b64decode(shot["data"])
    width, height = png_size(data)
    assert width >= 800 and height >= 600, (width, height)
    assert len(data) > 10_000, f"screenshot is only {len(data)} bytes: a blank page?"
    path = workdir / "report-screenshot.png"
    path.write_bytes(data)
    return {"images": images, "screenshot": path}


def test_small_report_renders_in_chromium(tmp_path: Path) -> None:
    """A short pitch-rate CAS run: the report opens, every image loads, nothing logs an error."""
    assert shutil.which("chromium"), MISSING_CHROMIUM  # before the run, not after it
    report = make_report(
        "scenarios/pitch_rate_cas.toml", tmp_path / "logs", "simulation.duration_s=2"
    )
    out = check_in_browser(report, tmp_path)
    assert out["screenshot"].stat().st_size > 10_000


@pytest.mark.slow
def test_main_job_report_renders_in_chromium(tmp_path: Path) -> None:
    """The main job (``scenarios/f16_envelope.toml``, about 50 s): the same checks in Chromium."""
    assert shutil.which("chromium"), MISSING_CHROMIUM
    report = make_report("scenarios/f16_envelope.toml", tmp_path / "logs")
    out = check_in_browser(report, tmp_path)
    assert len(out["images"]) >= 10, f"only {len(out['images'])} images in the main report"
