"""Figure of a task design: the half-section of the smallest design with the task rectangle drawn (matplotlib)."""

from __future__ import annotations

from pathlib import Path

from matplotlib.patches import Rectangle

__all__ = ["plot_task"]


def plot_task(result, path: str | Path) -> Path:
    """Draw the best design of ``result`` (a :class:`~orthorobots.search.task.TaskResult`) with the task and save it.

    The section is :func:`orthorobots.figures.plotting.plot_section` of the design's analysis; the task rectangle is
    drawn
    in green on top.

    Raises
    ------
    InvalidParameter
        When ``result`` has no design.
    """
    from orthorobots.exceptions import InvalidParameter
    from orthorobots.figures.plotting import plot_section, save_figure

    best = result.best
    if best is None or best.analysis is None:
        raise InvalidParameter("result", "no design", "a task result with a design (a feasible task)")
    a, b, c, d = result.task.bounds
    fig = plot_section(best.analysis)
    ax = fig.axes[0]
    ax.add_patch(Rectangle((a, c), b - a, d - c, fill=False, edgecolor="tab:green", linewidth=2.0,
                           label=f"task ρ {a:g}:{b:g}, z {c:g}:{d:g}"))
    ax.legend(loc="upper right", fontsize=7, framealpha=0.85)
    return save_figure(fig, path)
