"""What the benchmarks that time a previous commit beside the working tree share: unpacking that commit's package."""

from __future__ import annotations

import subprocess
import sys
import tarfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def previous_tree(rev: str, folder: Path, what: str = "implementation") -> Path | None:
    """Unpack ``orthorobots/`` of ``rev`` (``git archive``) into ``folder`` and return it; None, with a note on
    stderr naming ``what`` is missing, when git or the commit is missing."""
    try:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", rev, "orthorobots"],
                                 capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as error:
        detail = getattr(error, "stderr", b"") or b""
        print(f"note: no previous {what} ({rev}): {detail.decode().strip() or error}", file=sys.stderr)
        return None
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "archive.tar"
    path.write_bytes(archive)
    with tarfile.open(path) as tar:
        tar.extractall(folder, filter="data")
    return folder
