"""The information panel of the scene's page: what the page says about the analysis, as HTML (no meshcat).

The values come from ``Analysis.to_dict()`` (with fallbacks for keys it may not have), so that the panel works for
any result object that has that method.
"""

from __future__ import annotations

import html
import math

from orthorobots.analysis.pipeline import Analysis
from orthorobots.analysis.report import analysis_label
from orthorobots.scene.meshes import LAYER_STEP

__all__ = ["panel_html", "panel_info"]


def _label(analysis: Analysis, name: str | None) -> str:
    """Short text naming what was analysed, as the figures name it
    (:func:`~orthorobots.analysis.report.analysis_label`), after the preset's name when there is one."""
    label = analysis_label(analysis)
    return f"{name} ({label})" if name else label


def panel_info(analysis: Analysis, name: str | None = None) -> dict:
    """The values the information panel shows, from ``analysis.to_dict()`` (with fallbacks for missing keys).

    Parameters
    ----------
    analysis : Analysis
    name : str, optional
        The preset's name (e.g. ``"fig12-C"``).

    Returns
    -------
    dict
        ``label``, ``classification``, ``family`` and ``type`` (str or None), ``lengths`` (dict or None; a robot
        chain's ``chain``: its joints and tip), and the numbers ``kmin``, ``eta``, ``a_rdw``, ``a_regular``,
        ``rho_max``.
    """
    info = analysis.to_dict()
    rdw = info.get("rdw") or {}
    regular = info.get("regular") or {}
    return {
        "label": _label(analysis, name),
        "classification": info.get("classification") or "",
        "family": info.get("family"),
        "type": info.get("type"),
        "lengths": info.get("design"),
        "chain": ({k: info.get(k) for k in ("robot", "joints", "tip")} if info.get("joints") else None),
        "kmin": float(info.get("kmin", analysis.kmin)),
        "eta": float(info.get("eta", analysis.eta)),
        "a_rdw": float(rdw.get("edge", analysis.rdw.edge)),
        "a_regular": float(regular.get("edge", analysis.regular.edge)),
        "rho_max": float(info.get("rho_max", analysis.rho_max)),
    }


def panel_html(info: dict, legend: list, grid_step: float, frames: int, fps: float, always_singular: bool,
               cutaway=(0.0, math.pi / 2)) -> str:
    """HTML of the panel: ``info`` from :func:`panel_info`, the legend entries (``key``, ``label``, ``color``
    ``0xRRGGBB``, ``kind`` ``"surface"`` or ``"line"``), the grid's step, the animation's frames and rate, and
    the azimuths ``(start, stop)`` (radians) cut away from the surfaces (``(0, 0)``: none)."""
    e = html.escape
    rows = []
    lengths = info["lengths"]
    if lengths:  # each header right-aligned over its value, in columns of one width
        rows.append('<table class="lengths"><tr>' + "".join(f'<th class="num">{e(k)}</th>' for k in lengths)
                    + "</tr><tr>" + "".join(f'<td class="num">{v:.4g}</td>' for v in lengths.values())
                    + "</tr></table>")
    chain = info.get("chain")
    if not lengths and chain:
        joints = ", ".join(e(str(j)) for j in chain.get("joints", ()))
        rows.append(f"<p>positioning chain of {e(str(chain.get('robot', '')))}: joints {joints}; operation point "
                    f"{e(str(chain.get('tip', '')))} (the other joints frozen); lengths in the model's units</p>")
    numbers = [("k<sub>min</sub>", info["kmin"]), ("&eta; = a<sub>RDW</sub> / &rho;<sub>max</sub>", info["eta"]),
               ("a<sub>RDW</sub> (RDW edge)", info["a_rdw"]), ("a<sub>regular</sub> (regular edge)",
                                                               info["a_regular"]),
               ("&rho;<sub>max</sub> (reach)", info["rho_max"])]
    table = "".join(f'<tr><td>{k}</td><td class="num" data-key="{i}">{v:.4g}</td></tr>'
                    for i, (k, v) in enumerate(numbers))
    items = "".join(f'<li><span class="swatch{" line" if item["kind"] == "line" else ""}" data-key="{e(item["key"])}" '
                    f'data-color="#{item["color"]:06x}" style="background: #{item["color"]:06x}"></span>'
                    f'{e(item["label"])}</li>' for item in legend)
    if frames:
        motion_text = (f'<p><button id="orthorobots-play" type="button">Pause</button>'
                       f"the tip runs around the RDW square ({frames} frames at {fps:g} frames/s).</p>")
    else:
        motion_text = "<p>No motion: the RDW is empty.</p>"
    if always_singular:
        motion_text += ("<p>This design is always singular (d2 = d3 = r2 = 0): its workspace is a sphere, with no "
                        "regular workspace and no RDW.</p>")
    start, stop = (math.degrees(v) for v in cutaway)
    cut = (f"Cut-away: the azimuths {start:.0f}&deg; to {stop:.0f}&deg; (the quarter 0&deg;&ndash;90&deg; and "
           f"the robot's poses) are left out of every revolved surface (each outer layer "
           f"{math.degrees(LAYER_STEP):g}&deg; more); the plane of the motion is at 0&deg;. "
           if stop > start else "The plane of the motion is at azimuth 0&deg;. ")
    kind = (f"<p>family {e(info['family'] or 'none (no zero length)')} &middot; "
            f"type {e(info['type'] or 'none of B1, C, E, G, H')}</p>\n") if lengths else ""
    return (f"<h1>{e(info['label'])}</h1>\n<p>{e(info['classification'])}</p>\n{kind}"
            f"<h2>Lengths</h2>\n{''.join(rows)}\n"
            f"<h2>Results</h2>\n<table>{table}</table>\n"
            f"<h2>Motion</h2>\n{motion_text}\n"
            f"<h2>Legend</h2>\n<ul class=\"legend\">{items}</ul>\n"
            f'<p class="note">Lengths in any unit (the ratios are unitless); the grid, at the workspace\'s lowest z, '
            f'has squares of <span id="orthorobots-grid">{grid_step:g}</span> length units, the length of the scale '
            f"bar. {cut}"
            f"Drag to orbit, scroll to zoom; the viewer's Controls menu toggles each object.</p>")
