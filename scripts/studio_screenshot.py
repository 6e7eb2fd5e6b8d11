"""The screenshot of the design studio in the docs (docs/studio.png), taken in headless Chromium.

The page of a design (default: the paper's fig12-G) with the k^-1 heat map, a hovered and clicked point (the IK
solutions, the robot posed) and a finished proof.

    python scripts/studio_screenshot.py docs/studio.png
    python scripts/studio_screenshot.py --check        # into a temporary file: the page renders
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("output", nargs="?", default="docs/studio.png")
    parser.add_argument("--preset", default="fig12-G")
    parser.add_argument("--point", default="3.1,0.9", help="rho,z of the hovered and clicked point")
    parser.add_argument("--check", action="store_true", help="write into a temporary folder, skip the proof")
    args = parser.parse_args(argv)

    from selenium.webdriver.common.action_chains import ActionChains

    from orthorobots.studio import Studio
    from orthorobots.studio.headless import chromium, close, open_page, wait_for

    output = Path(tempfile.mkdtemp()) / "studio.png" if args.check else Path(args.output)
    rho, z = (float(v) for v in args.point.split(","))
    with Studio(preset=args.preset, port=0) as studio:
        driver = chromium(1400, 820)
        try:
            open_page(driver, studio.url + "&field=kinv")
            if not args.check:
                driver.find_element("id", "prove").click()
                wait_for(driver, "const s = window.studio.proof; return s && !s.running", timeout=300, every=0.2)
            svg = driver.find_element("id", "section")
            offset = driver.execute_script(
                "const svg = arguments[0], p = svg.createSVGPoint(); p.x = arguments[1]; p.y = -arguments[2];"
                "const q = p.matrixTransform(svg.getScreenCTM()), r = svg.getBoundingClientRect();"
                "return [q.x - (r.left + r.width / 2), q.y - (r.top + r.height / 2)];", svg, rho, z)
            ActionChains(driver).move_to_element_with_offset(svg, round(offset[0]), round(offset[1])).click().perform()
            wait_for(driver, "return window.studio.posed")
            wait_for(driver, "return window.studio.topology")
            driver.execute_script("return new Promise(r => requestAnimationFrame(() => setTimeout(r, 300)))")
            output.parent.mkdir(parents=True, exist_ok=True)
            driver.save_screenshot(str(output))
            errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        finally:
            close(driver)
    print(f"wrote {output} ({output.stat().st_size // 1024} kB); console errors: {len(errors)}")
    return 0 if not errors and output.stat().st_size > 10_000 else 1


if __name__ == "__main__":
    sys.exit(main())
