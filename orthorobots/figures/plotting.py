"""Figures (matplotlib, Agg canvas: no display needed): half-sections like the paper's Figures 4-6 and 12, iso-eta
maps like its Figures 7-11, and the comparison of ``orthorobots compare``.

The drawing lives in leaf modules, the only ones importing matplotlib: :mod:`orthorobots.figures.section`,
:mod:`orthorobots.figures.fig12`, :mod:`orthorobots.figures.map`, :mod:`orthorobots.figures.compare` and
:mod:`orthorobots.figures.task`; :func:`save_figure` writes PNG (200 dpi), SVG
or PDF by the file's suffix.
"""

from __future__ import annotations

from orthorobots.figures.common import FIGURE_SUFFIXES, PNG_DPI, analysis_label, save_figure
from orthorobots.figures.compare import plot_comparison
from orthorobots.figures.fig12 import plot_fig12
from orthorobots.figures.map import plot_map
from orthorobots.figures.section import plot_section

__all__ = ["FIGURE_SUFFIXES", "PNG_DPI", "analysis_label", "plot_comparison", "plot_fig12", "plot_map",
           "plot_section", "save_figure"]
