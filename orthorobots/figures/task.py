"""Figure of a task design: the half-section of the smallest design, the region the task criterion uses, the task.

What is drawn, and what each mark means (every one is named in the legend):

- the regions of IK solutions and the singular curves, as in every section;
- the *dextrous region* of the task criterion (:mod:`orthorobots.search.containment`), shaded: the points with
  ``k^-1 > kmin + margin`` under the posture rule (the best IK solution, or for a fixed posture the IK branch the
  search chose), bounded by the drawn level curve ``k^-1 = kmin``; it excludes the singular curves (``k^-1 = 0``
  there), so a rectangle inside one piece of it meets no singularity;
- the task rectangle, in the palette's task colour (amber, as in the 3D scene);
- the RDW square outlined (not filled) and its centre, with the legend saying whether the task lies inside it: the
  task only needs the dextrous region, not the square.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.patches import Patch, Rectangle

from orthorobots.figures._layers import lighten
from orthorobots.figures.common import analysis_label, hex_color

__all__ = ["TASK_LAYERS", "plot_task", "task_figure"]

#: The layers of the design's section under the task.
TASK_LAYERS = ("regions", "singular", "kinv", "rdw")


def _criterion_field(best, geometry, posture: str) -> np.ndarray:
    """The ``k^-1`` the task criterion scores, on the geometry's grid: the best IK solution's, or the search's
    branch's."""
    if posture != "fixed" or best.branch is None:
        return geometry.kinv
    from orthorobots.analysis.posture import branch_score
    from orthorobots.search.containment import ShapeProbe

    probe = ShapeProbe(best.design, 0.5, "fixed")  # the search's aspect table (kmin does not enter the field)
    rr, zz = np.meshgrid(geometry.kinv_rho, geometry.kinv_z)
    return branch_score(probe.workspace, probe.table, best.branch)(rr.ravel(), zz.ravel()).reshape(rr.shape)


def task_figure(result):
    """The figure of :func:`plot_task` (not saved).

    Raises
    ------
    InvalidParameter
        When ``result`` has no design.
    """
    from orthorobots.analysis.geometry import section_geometry
    from orthorobots.exceptions import InvalidParameter
    from orthorobots.figures.section import plot_section

    best = result.best
    if best is None or best.analysis is None:
        raise InvalidParameter("result", "no design", "a task result with a design (a feasible task)")
    analysis = best.analysis
    a, b, c, d = result.task.bounds
    geometry = section_geometry(analysis)
    title = f"Task design: {analysis_label(analysis)}, the smallest reach for the task ({result.posture} posture)"
    fig = plot_section(analysis, title=title, layers=TASK_LAYERS, geometry=geometry, fill_squares=False)
    ax = fig.axes[0]
    old = ax.get_legend()
    handles = dict(zip((t.get_text() for t in old.get_texts()), old.legend_handles, strict=True))
    bound = result.kmin + result.kinv_margin
    field = _criterion_field(best, geometry, result.posture)
    tint = lighten("KINV_LEVEL", 0.78)
    if field.max() > bound:
        ax.contourf(geometry.kinv_rho, geometry.kinv_z, field, levels=[bound, max(float(field.max()), 1.0) + 1.0],
                    colors=[tint], zorder=1)
    rule = "the best IK solution" if result.posture != "fixed" else "one IK branch"
    region = {f"dextrous region of the task criterion: k⁻¹ > {bound:g} ({rule}), no singularity":
              Patch(facecolor=tint, edgecolor="none")}
    inside = "inside" if best.check is not None and best.check.passed else "NOT inside"
    task = Rectangle((a, c), b - a, d - c, fill=False, edgecolor=hex_color("TASK"), linewidth=2.4, zorder=9,
                     gid="task")
    ax.add_patch(task)
    checked = f"sampled check: min k⁻¹ − k⁻¹min = {best.check.min_kinv_minus_kmin:+.3f}" if best.check else ""
    region[f"task ρ {a:g}:{b:g}, z {c:g}:{d:g}: {inside} the dextrous region ({checked})"] = task
    regions = sum(1 for text in handles if text.endswith(("IK solution", "IK solutions")))
    merged = {} if regions else dict(region)
    for k, (text, h) in enumerate(handles.items()):
        if text.startswith("RDW"):
            text += f" (outline; the task is {'inside' if best.inside_rdw_square else 'not inside'} it)"
        merged[text] = h
        if k + 1 == regions:  # the shaded region right after the regions of IK solutions
            merged.update(region)
    old.remove()
    ax.legend(list(merged.values()), list(merged.keys()), loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7,
              frameon=False, borderaxespad=0.0)
    return fig


def plot_task(result, path: str | Path) -> Path:
    """Draw the best design of ``result`` (a :class:`~orthorobots.search.task.TaskResult`) with the task and save it
    (see the module notes for what is drawn).

    Raises
    ------
    InvalidParameter
        When ``result`` has no design.
    """
    from orthorobots.figures.common import save_figure

    return save_figure(task_figure(result), path)
