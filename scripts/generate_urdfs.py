"""Write the URDF of every preset design into ``urdf/``; ``--check`` fails if a committed file differs.

Usage::

    python scripts/generate_urdfs.py          # regenerate urdf/*.urdf
    python scripts/generate_urdfs.py --check  # exit 1 if any file is missing or differs from the generator
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from orthorobots.robot.design import PRESETS
from orthorobots.robot.urdf import urdf_string

ROOT = Path(__file__).resolve().parent.parent / "urdf"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare instead of writing")
    parser.add_argument("--dir", type=Path, default=ROOT, help="output folder (default: the repository's urdf/)")
    args = parser.parse_args(argv)
    stale = []
    args.dir.mkdir(parents=True, exist_ok=True)
    for name, design in PRESETS.items():
        path = args.dir / f"{name}.urdf"
        text = urdf_string(design, name=name.replace("-", "_"))
        if args.check:
            if not path.exists() or path.read_text(encoding="utf-8") != text:
                stale.append(path.name)
        else:
            path.write_text(text, encoding="utf-8")
    if stale:
        print(f"out of date: {', '.join(stale)}; run python scripts/generate_urdfs.py", file=sys.stderr)
        return 1
    print(f"{'checked' if args.check else 'wrote'} {len(PRESETS)} URDFs in {args.dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
