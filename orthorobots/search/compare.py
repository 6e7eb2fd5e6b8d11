"""Real robots' positioning chains beside the best design of each orthogonal type, normalised by reach.

Every item is analysed by the global method with the same ``kmin``: a design (or a preset name) by
:func:`orthorobots.analysis.pipeline.analyze`, a robot (an example-robot-data name, or a
:class:`~orthorobots.analysis.chain.Chain`) by
the same function.  Lengths are divided by ``rho_max``, so the columns ``a_regular / rho_max``
and ``eta = a_RDW / rho_max`` compare robots of any size.

The best design of each type is the paper's Fig. 12 preset (``fig12-B1`` ... ``fig12-H``, :data:`TYPE_PRESETS`).
The robots with a default chain are those of :data:`orthorobots.analysis.chain.ROBOT_CHAINS`: the UR5 (and UR10),
shoulder
pan, shoulder lift and elbow with the tip at the wrist-1 frame, all joints unlimited; and the Franka Panda, joints
1, 2 and 4 with joint 3 (upper-arm roll) frozen at 0 and the tip at ``panda_link5`` (where the axes of joints 5 and 6
meet), with its joint limits on joints 2 and 4.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from orthorobots.analysis.chain import ROBOT_CHAINS, Chain, chain_from_robot
from orthorobots.analysis.pipeline import Analysis, analyze
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.design import PRESETS, Design

__all__ = ["DEFAULT_ITEMS", "TYPE_PRESETS", "Comparison", "ComparisonRow", "compare"]

#: The best design of each type (the paper's Fig. 12).
TYPE_PRESETS = ("fig12-B1", "fig12-C", "fig12-E", "fig12-G", "fig12-H")
#: What ``compare()`` sets side by side when given nothing.
DEFAULT_ITEMS = (*TYPE_PRESETS, "ur5", "panda")


@dataclass(frozen=True)
class ComparisonRow:
    """One line of the table (lengths normalised by ``rho_max``)."""

    name: str
    kind: str
    rho_max: float
    regular_ratio: float
    eta: float

    def as_dict(self) -> dict:
        return {"name": self.name, "kind": self.kind, "rho_max": self.rho_max, "regular_ratio": self.regular_ratio,
                "eta": self.eta}


@dataclass(frozen=True)
class Comparison:
    """Result of :func:`compare`: one row and one analysis per item, in the order given."""

    kmin: float
    rows: tuple[ComparisonRow, ...]
    results: tuple = field(repr=False)

    def to_dict(self) -> dict:
        return {"kmin": self.kmin, "rows": [row.as_dict() for row in self.rows]}

    def table_markdown(self) -> str:
        """A Markdown table: name, type/robot, rho_max, a_regular/rho_max, eta."""
        lines = [f"| name | type / robot | rho_max | a_regular / rho_max | eta (kmin = {self.kmin:g}) |",
                 "| --- | --- | ---: | ---: | ---: |"]
        lines += [f"| {r.name} | {r.kind} | {r.rho_max:.4g} | {r.regular_ratio:.3f} | {r.eta:.3f} |" for r in self.rows]
        return "\n".join(lines)


def _analyse(item, kmin: float, resolution: int):
    """``(name, kind, result)`` of one item."""
    if isinstance(item, tuple) and len(item) == 2 and isinstance(item[0], str):
        name, obj = item
    else:
        name, obj = None, item
    if isinstance(obj, str):
        if obj in PRESETS:
            name = name or obj
            obj = PRESETS[obj]
        elif obj in ROBOT_CHAINS:
            name = name or obj
            obj = chain_from_robot(obj)
        else:
            raise InvalidParameter("item", obj, f"a preset ({', '.join(PRESETS)}) or a robot with a default chain "
                                   f"({', '.join(ROBOT_CHAINS)}); other robots: pass a Chain")
    if isinstance(obj, Design):
        result = analyze(obj, kmin=kmin, resolution=resolution, backend="closed-form")
        params = ", ".join(f"{k}={v:g}" for k, v in obj.as_dict().items() if v)
        return name or params, f"type {obj.type}" if obj.type else "orthogonal", result
    if isinstance(obj, Chain):
        result = analyze(obj, kmin=kmin, resolution=resolution)
        return name or obj.robot, f"robot: {', '.join(obj.joints)} -> {obj.tip}", result
    if isinstance(obj, Analysis):
        design = obj.design
        if design is None:
            chain = obj.workspace
            return name or chain.robot, f"robot: {', '.join(chain.joints)} -> {chain.tip}", obj
        return name or "design", f"type {design.type}" if design.type else "orthogonal", obj
    raise InvalidParameter("item", obj, "a preset or robot name, a Design, a Chain, or an analysis of one")


def compare(items=DEFAULT_ITEMS, kmin: float = 0.25, resolution: int = 64) -> Comparison:
    """Analyse every item with the same ``kmin`` and set them side by side.

    Parameters
    ----------
    items : iterable
        Preset names, robot names with a default chain (:data:`orthorobots.analysis.chain.ROBOT_CHAINS`),
        :class:`Design`,
        :class:`~orthorobots.analysis.chain.Chain`, finished analyses, or ``(label, any of these)`` pairs.
    kmin : float
    resolution : int
        Grid steps across the reach of every section.

    Returns
    -------
    Comparison

    Examples
    --------
    >>> c = compare(["fig4-C"], resolution=32)
    >>> c.rows[0].kind, round(c.rows[0].rho_max, 3)
    ('type C', 2.5)
    """
    rows, results = [], []
    for item in items:
        name, kind, result = _analyse(item, kmin, resolution)
        if result.kmin != kmin:
            raise InvalidParameter("kmin", result.kmin, f"the comparison's kmin = {kmin:g} for every item")
        rows.append(ComparisonRow(name=name, kind=kind, rho_max=float(result.rho_max),
                                  regular_ratio=float(result.regular_ratio), eta=float(result.eta)))
        results.append(result)
    if not rows:
        raise InvalidParameter("items", [], "at least one preset, design or robot")
    return Comparison(kmin=float(kmin), rows=tuple(rows), results=tuple(results))
