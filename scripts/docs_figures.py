"""The figures and 3D screenshots of the docs (docs/*.png), regenerated from the code that draws them.

Sections (every one drawn from its analysis's section geometry, the object ``analyze --export`` writes): the paper's
Fig. 4 and Fig. 6 design, fig12-E (its RDW limited by an inward dent of k^-1 = kmin, its regular square by the
isolated singular point), the fixed-posture figure of issue 21 (``analyze --r2 2.5 --r3 1 --d4 1.8 --posture fixed
--plot``), fig12-E's k^-1 heat map, the Fig. 12 panel and the comparison with the UR5 and the Panda; then the 3D pages
of fig12-E and of the UR5's positioning chain, shot in headless Chromium (as the browser tests render them). The
figures are written at 110 dpi and stored with an adaptive 256-colour palette, to keep the repository small.
(fig11-map-H.png needs a 31 x 31 sweep: ``orthorobots reproduce`` writes it.)

    python scripts/docs_figures.py                 # into docs/
    python scripts/docs_figures.py --check         # small (resolution 16), into a temporary folder: every file made
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DPI = 110
#: Window of the 3D screenshots (the framing's aspect, scene.camera.ASPECT, is made for it).
WINDOW = (1280, 800)


def _store(fig, path: Path) -> None:
    """Save a figure at :data:`DPI` and re-store the PNG with a 256-colour palette."""

    from orthorobots.figures.common import save_figure

    save_figure(fig, path, dpi=DPI)
    _palette(path)


def _palette(path: Path) -> None:
    from PIL import Image

    with Image.open(path) as im:
        small = im.convert("RGB").quantize(colors=256, method=Image.Quantize.MAXCOVERAGE, dither=Image.Dither.NONE)
    small.save(path, optimize=True)


def sections(out: Path, resolution: int, items) -> list[Path]:
    """The half-section figures of the docs; the comparison of ``items``."""
    from orthorobots import preset
    from orthorobots.analysis.options import AnalysisOptions
    from orthorobots.analysis.pipeline import analyze
    from orthorobots.figures.compare import plot_comparison
    from orthorobots.figures.fig12 import plot_fig12
    from orthorobots.figures.section import plot_section
    from orthorobots.robot.design import Design
    from orthorobots.search.compare import TYPE_PRESETS, compare

    written = []
    fig4 = analyze(preset("fig4-C"), resolution=resolution)
    of = "of type C (r2 = 1, d4 = 1.5)"
    for name, title, layers in (
            ("fig4-section.png", f"Fig. 4: workspace section {of}; Step 1: segment AB of z = 0 and its middle M0",
             ("regions", "singular", "segment", "m0")),
            ("fig6-rdw.png", f"Fig. 6: the RDW {of} for k⁻¹min = 0.25",
             ("regions", "singular", "kinv", "m0", "regular", "rdw", "limits"))):
        _store(plot_section(fig4, title=title, layers=layers), out / name)
        written.append(out / name)
    e = analyze(preset("fig12-E"), resolution=resolution)
    _store(plot_section(e), out / "fig12-E-section.png")
    _store(plot_section(e, field="kinv"), out / "fig12-E-kinv.png")
    fixed = analyze(Design(r2=2.5, r3=1, d4=1.8), options=AnalysisOptions(posture="fixed", both_postures=True,
                                                                          resolution=resolution))
    _store(plot_section(fixed), out / "fixed-posture.png")
    written += [out / "fig12-E-section.png", out / "fig12-E-kinv.png", out / "fixed-posture.png"]
    _store(plot_fig12([analyze(preset(k), resolution=resolution) for k in TYPE_PRESETS]), out / "fig12-panel.png")
    _store(plot_comparison(compare(items, resolution=resolution)), out / "compare.png")
    return [*written, out / "fig12-panel.png", out / "compare.png"]


def screenshots(out: Path, resolution: int, frames: int) -> list[Path]:
    """The 3D pages of fig12-E and of the UR5's chain, shot in headless Chromium at their home pose."""
    from orthorobots import preset
    from orthorobots.analysis.chain import chain_from_robot
    from orthorobots.analysis.pipeline import analyze
    from orthorobots.scene.scene import build_scene

    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        raise SystemExit("chromium is needed for the 3D screenshots (apt-get install -y chromium)")
    written = []
    with tempfile.TemporaryDirectory() as work:
        for name, analysis, label in (("scene-fig12-E.png", analyze(preset("fig12-E"), resolution=resolution),
                                       "fig12-E"),
                                      ("scene-ur5.png", analyze(chain_from_robot("ur5"), resolution=resolution),
                                       None)):
            page = Path(work) / (name + ".html")
            page.write_text(build_scene(analysis, frames=frames, name=label, play=False).html(), encoding="utf-8")
            shot = out / name
            subprocess.run([exe, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                            "--virtual-time-budget=8000", "--no-first-run", "--disable-background-networking",
                            "--disable-component-update", "--disable-sync", f"--user-data-dir={work}/profile-{name}",
                            f"--window-size={WINDOW[0]},{WINDOW[1]}", "--hide-scrollbars", f"--screenshot={shot}",
                            page.as_uri()], capture_output=True, timeout=300, check=False)
            if not shot.exists():
                raise SystemExit(f"no screenshot of {name}")
            written.append(shot)  # full colour: a palette would band the viewer's background gradient
    return written


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs", help="output folder (default docs)")
    parser.add_argument("--check", action="store_true",
                        help="small: resolution 16, fig12-C and the UR5 compared, into a temporary folder")
    args = parser.parse_args(argv)
    out = Path(tempfile.mkdtemp()) if args.check else Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from orthorobots.search.compare import DEFAULT_ITEMS

    resolution, frames = (16, 8) if args.check else (64, 120)
    items = ("fig12-C", "ur5") if args.check else DEFAULT_ITEMS
    start = time.perf_counter()
    written = sections(out, resolution, items) + screenshots(out, resolution, frames)
    for path in written:
        print(f"wrote {path} ({path.stat().st_size // 1024} kB)")
    small = [p for p in written if p.stat().st_size < 10_000]
    print(f"{len(written)} files in {time.perf_counter() - start:.0f} s")
    if args.check:
        shutil.rmtree(out)
    return 1 if small else 0


if __name__ == "__main__":
    sys.exit(main())
