"""What every figure shares: the output formats, the titles, the paper's claims, colours as matplotlib takes them.

No matplotlib import here: :func:`save_figure` only calls ``fig.savefig``.
"""

from __future__ import annotations

from pathlib import Path

from orthorobots import colors
from orthorobots._paths import FIGURE_SUFFIXES, check_output_path
from orthorobots.analysis.report import analysis_label, design_lengths  # the names figures and 3D pages share

__all__ = ["FIGURE_SUFFIXES", "PAPER_CLAIMS", "PNG_DPI", "analysis_label", "design_lengths", "hex_color", "save_figure"]

#: Resolution of the PNG files.
PNG_DPI = 200

#: What the paper states about each type's iso-eta map (k^-1 min = 0.25), its Section IV. ``ratio`` is the
#: ratio y/x of the plane's axes (``d4/d3`` or ``d4/r2``) on which the paper places its best designs.
PAPER_CLAIMS = {
    "B1": {"figure": 7, "eta": 0.50, "where": "d3 ≈ 1.5 d4", "ratio": 1 / 1.5},
    "C": {"figure": 8, "eta": 0.55, "where": "r2 ≈ d4 (the bisector)", "ratio": 1.0},
    "E": {"figure": 9, "eta": 0.40, "where": "not stated", "ratio": None},
    "G": {"figure": 10, "eta": 0.50, "where": "d3 ≈ 1.5 d4 (r3 = 1)", "ratio": 1 / 1.5},
    "H": {"figure": 11, "eta": 0.55, "where": "r2 ≈ d4 (r3 = 1)", "ratio": 1.0},
}


def hex_color(name: str) -> str:
    """``"#rrggbb"`` of the named colour of :mod:`orthorobots.colors` (``"RDW"``, ``"SINGULAR"``, ...)."""
    return colors.to_hex(getattr(colors, name))


def save_figure(fig, path: str | Path, dpi: int = PNG_DPI) -> Path:
    """Write ``fig`` to ``path`` in the format of its suffix (PNG at ``dpi``, SVG or PDF) and return the path.

    Missing parent folders are created. The path returned is the file written, so a caller can print it.

    Raises
    ------
    InvalidParameter
        Naming ``path``, when the suffix is not one of :data:`~orthorobots._paths.FIGURE_SUFFIXES` or the path cannot
        be written (:func:`~orthorobots._paths.check_output_path`; nothing is written).
    """
    path = check_output_path(path, "path", suffixes=FIGURE_SUFFIXES, create_parents=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight", format=path.suffix[1:].lower())
    return path
