"""Make the README's pictures from a bundled scenario: the report's first screen and a σ-plot.

Runs ``flightval run scenarios/f16_envelope.toml`` (plots on, into a temporary folder), copies
one σ-plot of the run and a screenshot of its ``report.html`` taken by headless Chromium
(Debian's ``chromium``, installed by ``scripts/test.sh``) into ``docs/images/``, reduced to a
palette PNG so that each stays small. Usage::

    python scripts/make_doc_images.py [--scenario scenarios/f16_envelope.toml]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "images"


def _small_png(src: Path, dst: Path, width: int) -> None:
    """Scale to ``width`` pixels and store as an optimised 128-colour palette PNG."""
    img = Image.open(src).convert("RGB")
    if img.width > width:
        img = img.resize((width, round(img.height * width / img.width)), Image.LANCZOS)
    img.quantize(colors=128, method=Image.Quantize.MEDIANCUT).save(dst, optimize=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="scenarios/f16_envelope.toml")
    args = parser.parse_args(argv)
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        print("make_doc_images: no chromium on PATH (scripts/test.sh installs it)", file=sys.stderr)
        return 2
    OUT.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="flightval-docimages-") as tmp:
        subprocess.run(
            [sys.executable, "-m", "flightval", "run", str(ROOT / args.scenario),
             "--set", f'output.log_dir="{tmp}"', "--no-progress"],
            check=False, cwd=ROOT, stdout=subprocess.DEVNULL,
        )  # fmt: skip
        reports = sorted(Path(tmp).glob("*/report.html"))
        if not reports:
            print("make_doc_images: the run wrote no report.html", file=sys.stderr)
            return 1
        report = reports[0]
        # the pitch-rate CAS at 500 ft/s, sea level: S and T against the flexible-mode bound
        sigma = sorted(report.parent.glob("figures/pitch_rate_cas_vt500_h0_S_T.png")) or sorted(
            report.parent.glob("figures/*_S_T.png")
        )
        if not sigma:
            print("make_doc_images: the run wrote no sigma-plot", file=sys.stderr)
            return 1
        _small_png(sigma[0], OUT / "sigma_plot.png", 900)
        shot = Path(tmp) / "report.png"
        subprocess.run(
            [chromium, "--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
             f"--user-data-dir={tmp}/chrome", "--window-size=1280,1100",
             f"--screenshot={shot}", report.as_uri()],
            check=True, capture_output=True, timeout=120,
        )  # fmt: skip
        _small_png(shot, OUT / "report.png", 1100)
    for p in sorted(OUT.glob("*.png")):
        print(f"{p.relative_to(ROOT)}: {p.stat().st_size / 1024:.0f} kB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
