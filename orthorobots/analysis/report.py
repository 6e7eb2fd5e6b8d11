"""Text reports of analyses and certificates: the one formatter the CLI, ``reproduce`` and ``compare`` use.

Every number comes from the result objects' ``to_dict()``, so the table, ``--json`` and the reproduction report
print the same values.
"""

from __future__ import annotations

__all__ = ["analysis_label", "design_lengths", "format_analysis", "format_square", "table"]


def format_square(summary: dict) -> str:
    """``edge ...  centre (rho, z) = (...)`` of a square's summary, or ``empty``."""
    if summary["edge"] == 0:
        return "empty"
    rho, z = summary["center"]
    return f"edge {summary['edge']:.6g}  centre (rho, z) = ({rho:.6g}, {z:.6g})"


def table(rows: list[tuple[str, str]]) -> str:
    """Two aligned columns."""
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def format_analysis(result) -> str:
    """The readable table ``orthorobots analyze`` prints for a design or a robot chain (the numbers of ``--json``).

    Examples
    --------
    >>> from orthorobots import preset
    >>> from orthorobots.analysis.pipeline import analyze
    >>> print(format_analysis(analyze(preset("fig4-C"), resolution=32)).splitlines()[0])
    design                    d2=0  d3=0  r2=1  r3=0  d4=1.5
    """
    d = result.to_dict()
    if "design" in d:
        rows = [("design", "  ".join(f"{k}={v:g}" for k, v in d["design"].items())),
                ("classification", d["classification"])]
    else:
        limits = ", ".join(f"{k}: " + ("unlimited" if v is None else f"[{v[0]:.4g}, {v[1]:.4g}]")
                           for k, v in d["joint_limits"].items())
        rows = [("robot", d["robot"]), ("joints / tip", f"{', '.join(d['joints'])} / {d['tip']}"),
                ("joint limits", limits)]
    ik = f"numeric IK, {d['ik_seeds']} seeds" if "ik_seeds" in d else "closed-form IK"
    rows += [
        ("method / Jacobians / IK", f"{d['method']} / {d['backend']} / {ik}  (resolution {d['resolution']})"),
        ("kmin", f"{d['kmin']:g}"),
        ("rho_max", f"{d['rho_max']:.6g}"),
        ("z range", f"[{d['z_min']:.6g}, {d['z_max']:.6g}]"),
        ("M0 (Step 1)", "none (no singularity-free piece of z = 0)" if d["m0"] is None
         else f"({d['m0'][0]:.6g}, {d['m0'][1]:.6g})"),
        ("regular square", format_square(d["regular"])),
        (f"RDW square ({d['posture']} posture)", format_square(d["rdw"])),
        ("eta = a_RDW / rho_max", f"{d['eta']:.4f}"),
        ("eta by posture rule", "  ".join(f"{k}: {v:.4f}" for k, v in d["eta_by_posture"].items())),
        ("a_regular / rho_max", f"{d['regular_ratio']:.4f}"),
        ("tolerance (half-edge)", f"{d['tolerance']:.2g}"),
        ("k^-1 spread over IK sols", f"{d['kinv_spread_over_solutions']:.3g}"),
    ]
    if d.get("fixed_branch") and "theta2" in d["fixed_branch"]:
        b = d["fixed_branch"]
        rows.insert(-3, ("fixed-posture branch", f"det J {'> 0' if b['det_sign'] > 0 else '< 0'}, at the RDW centre "
                         f"theta2 = {b['theta2']:.4f}, theta3 = {b['theta3']:.4f} rad"))
    return table(rows)


def design_lengths(design) -> str:
    """The non-zero lengths of a design as the figures write them: ``"r2 = 1, d4 = 1.5"``."""
    return ", ".join(f"{k} = {v:g}" for k, v in design.as_dict().items() if v)


def analysis_label(analysis) -> str:
    """A short name of what an analysis is of, the same in every figure title and 3D page: the design's type and
    non-zero lengths (``"type C: r2 = 1, d4 = 1.5"``), else the analysis' ``label`` (a robot chain's), else
    ``"design"``.

    Examples
    --------
    >>> from orthorobots import preset
    >>> from types import SimpleNamespace
    >>> analysis_label(SimpleNamespace(design=preset("fig12-G")))
    'type G: d3 = 4, r3 = 1, d4 = 2.5'
    """
    design = getattr(analysis, "design", None)
    if design is not None:
        lengths = design_lengths(design)
        if design.type:
            return f"type {design.type}: {lengths}"
        family = getattr(design, "family", None)
        return f"family {family}: {lengths}" if family else f"general: {lengths}"
    label = getattr(analysis, "label", None)
    if label:
        return str(label)
    chain = getattr(analysis, "chain", None)
    if chain is not None:
        return str(getattr(chain, "robot", None) or "robot chain")
    return "design"
