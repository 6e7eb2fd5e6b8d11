"""What the studio computes for a page: the analysis and its geometry, the readout, a point's IK, the topology, the
URDF and the interval proof, each for a :class:`~orthorobots.studio.state.StudioState` (no web code here).

The numbers of the page come from one :class:`~orthorobots.analysis.pipeline.Analysis` and its
:class:`~orthorobots.analysis.geometry.SectionGeometry`, computed by :func:`orthorobots.analysis.pipeline.analyze`
with the state's options: the page cannot disagree with ``orthorobots analyze`` run with the same options
(:meth:`StudioState.cli`).  The last analyses are kept (a few designs), so that the 3D view, a hover or a proof of the
design on the page does not analyse it again.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, replace

import numpy as np

from orthorobots import engine
from orthorobots.analysis.geometry import SectionGeometry, section_geometry
from orthorobots.analysis.pipeline import Analysis, analyze
from orthorobots.analysis.rdw import EMPTY
from orthorobots.analysis.workspace import DHWorkspace
from orthorobots.robot.conditioning import inverse_condition
from orthorobots.robot.ik import inverse_kinematics
from orthorobots.studio.drawing import drawing
from orthorobots.studio.state import StudioState

__all__ = ["Clock", "Computed", "ProofJob", "Workbench", "readout", "topology"]

#: Analyses kept (most recent first out last).
KEEP = 12


class Clock:
    """Wall and CPU time (of this thread) of the steps of a request: :meth:`lap` after each step."""

    def __init__(self) -> None:
        self.seconds: dict = {}
        self._wall, self._cpu = time.perf_counter(), time.thread_time()

    def lap(self, name: str) -> None:
        """Record the step ``name`` as ``{"wall": s, "cpu": s}`` since the previous lap (or the start)."""
        wall, cpu = time.perf_counter(), time.thread_time()
        self.seconds[name] = {"wall": wall - self._wall, "cpu": cpu - self._cpu}
        self._wall, self._cpu = wall, cpu


@dataclass(frozen=True)
class Computed:
    """One state's analysis and geometry, how long each took (``{"analysis": {"wall": s, "cpu": s}, "geometry":
    ...}``, :class:`Clock`) and the engine that ran them (``"numba"`` where it is installed)."""

    state: StudioState
    analysis: Analysis
    geometry: SectionGeometry
    seconds: dict
    engine: str = "numpy"


def readout(computed: Computed) -> dict:
    """The readout of the page: eta, the squares, the reach, the type and the 2-solution share of the section."""
    a, g = computed.analysis, computed.geometry
    areas = a.section.areas()
    reachable = sum(v for k, v in areas.items() if k > 0)
    design = a.design
    label = a.label if computed.state.preset is None else f"{computed.state.preset} ({a.label})"
    return {"label": label, "eta": a.eta, "a_rdw": a.rdw.edge, "a_regular": a.regular.edge, "rho_max": a.rho_max,
            "regular_ratio": a.regular_ratio, "type": design.type, "family": design.family,
            "classification": design.describe_type(), "two_solution_share": areas.get(2, 0.0) / reachable
            if reachable > 0 else 0.0, "kmin": a.kmin, "method": a.method, "posture": a.posture,
            "tolerance": a.tolerance, "rdw_limited_by": [t.kind for t in g.squares["rdw"].limits],
            "regular_limited_by": [t.kind for t in g.squares["regular"].limits]}


class Workbench:
    """The computations of one studio server, with the last analyses kept (thread-safe)."""

    def __init__(self) -> None:
        self._kept: OrderedDict[str, Computed] = OrderedDict()
        self._busy: dict[str, threading.Event] = {}
        self._lock = threading.Lock()

    def computed(self, state: StudioState) -> Computed:
        """The analysis and geometry of ``state`` (computed once while kept).

        Raises
        ------
        InvalidParameter
            The refusal of the design or of the options, with the analysis's own message.
        """
        key = state.query()
        while True:
            with self._lock:
                if key in self._kept:
                    self._kept.move_to_end(key)
                    return self._kept[key]
                busy = self._busy.get(key)
                if busy is None:
                    self._busy[key] = threading.Event()
                    break
            busy.wait()  # another thread computes this state: use its result (or compute if it failed)
        try:
            return self._compute(state, key)
        finally:
            with self._lock:
                self._busy.pop(key).set()

    def _compute(self, state: StudioState, key: str) -> Computed:
        with engine.batch() as used:
            clock = Clock()
            analysis = analyze(state.design(), options=state.options())
            clock.lap("analysis")
            geometry = section_geometry(analysis)
            clock.lap("geometry")
        done = Computed(state, analysis, geometry, clock.seconds, used)
        with self._lock:
            self._kept[key] = done
            while len(self._kept) > KEEP:
                self._kept.popitem(last=False)
        return done

    def section(self, state: StudioState, grid: bool = False) -> dict:
        """The page's answer to a change of state: readout, the drawing of the geometry
        (:func:`orthorobots.studio.drawing.drawing`, with the ``k^-1`` grid when ``grid``), the equivalent command
        line, the engine that ran and the server-side timings (:attr:`Computed.seconds`, plus ``drawing``)."""
        computed = self.computed(state)
        clock = Clock()
        out = {"ok": True, "query": state.query(), "readout": readout(computed),
               "geometry": drawing(computed.geometry, grid), "cli": state.cli(), "engine": computed.engine}
        clock.lap("drawing")
        out["timing"] = computed.seconds | clock.seconds
        return out

    def point(self, state: StudioState, rho: float, z: float) -> dict:
        """Every IK solution of the section point ``(rho, z)`` (at azimuth 0: ``x = rho, y = 0``) with its
        ``k^-1`` and the sign of ``det J`` (:func:`orthorobots.robot.ik.inverse_kinematics`)."""
        design = state.design()
        q, count = inverse_kinematics(design, [[rho, 0.0, z]])
        n = int(count[0])
        solutions = []
        if n:
            ws = DHWorkspace(design, "closed-form")
            jac = ws.jacobians(q[0, :n, 1], q[0, :n, 2])
            kinv = inverse_condition(jac)
            det = ws.det(q[0, :n, 1], q[0, :n, 2])
            solutions = [{"q": [float(v) for v in q[0, k]], "kinv": float(kinv[k]), "det_sign": int(np.sign(det[k]))}
                         for k in range(n)]
        return {"rho": float(rho), "z": float(z), "count": n, "solutions": solutions,
                "best_kinv": max((s["kinv"] for s in solutions), default=0.0)}

    def urdf(self, state: StudioState) -> str:
        from orthorobots.robot.urdf import urdf_string

        return urdf_string(state.design())


def topology(state: StudioState) -> dict:
    """Cusps, well-connectedness and the 2-solution share of :func:`orthorobots.analysis.topology.classify` (what
    ``orthorobots classify`` prints).  A module-level function: the server runs it in a worker process (it holds the
    interpreter for about half a second, which a thread would take from the page's other requests)."""
    from orthorobots.analysis.topology import classify

    with engine.batch():
        topo = classify(state.design())
    return {"cuspidal": topo.cuspidal, "cusps": len(topo.cusps), "nodes": len(topo.nodes),
            "well_connected": topo.well_connected, "two_solution_ratio": topo.two_solution_ratio,
            "t_connected": topo.t_connected, "voids": len(topo.voids), "resolution": topo.resolution}


class ProofJob:
    """The interval proof (:func:`orthorobots.proof.certificate.certify`) of one state's squares, in a background
    thread, square by square; :meth:`status` reports its progress (the boxes of the square being proved)."""

    def __init__(self, workbench: Workbench, state: StudioState, max_boxes: int | None = None) -> None:
        from orthorobots.proof.certificate import DEFAULT_MAX_BOXES

        self.state = state
        self.max_boxes = DEFAULT_MAX_BOXES if max_boxes is None else int(max_boxes)
        self.squares: dict = {}
        self.phase = "analysis"
        self.error: str | None = None
        self.started = time.perf_counter()
        self.seconds: float | None = None
        self._workbench = workbench
        self._thread = threading.Thread(target=self._run, name="studio-proof", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        from orthorobots.proof.certificate import certify

        try:
            analysis = self._workbench.computed(self.state).analysis
            for name in ("regular", "rdw"):
                self.phase = name
                square = getattr(analysis, name)
                if square.edge <= 0:
                    self.squares[name] = {"status": "empty"}
                    continue
                self.squares[name] = {"status": "running"}
                other = "rdw" if name == "regular" else "regular"
                only = replace(analysis, **{other: EMPTY})  # certify proves the non-empty squares
                with engine.batch():
                    result = certify(only, max_boxes=self.max_boxes, progress=True).squares[name]
                self.squares[name] = {k: v for k, v in result.items() if k != "components"}  # the page shows no more
            self.phase = "done"
        except Exception as error:  # shown in the page, as the CLI would print it
            self.error, self.phase = f"{type(error).__name__}: {error}", "error"
        finally:
            self.seconds = time.perf_counter() - self.started

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def _boxes(self) -> int | None:
        """Boxes evaluated so far by the running square's proof (its progress bar's count)."""
        from tqdm import tqdm

        for bar in list(getattr(tqdm, "_instances", ())):
            if getattr(bar, "total", None) == self.max_boxes:
                return int(bar.n)
        return None

    def status(self) -> dict:
        """JSON-ready progress: phase, each square's status (``running``, then the certificate's entry: status,
        claim, witness, boxes, seconds), the overall status once done."""
        squares = {k: dict(v) for k, v in self.squares.items()}
        if self.running and self.phase in squares and squares[self.phase].get("status") == "running":
            squares[self.phase]["boxes"] = self._boxes()
        overall = None
        if self.phase == "done":
            claimed = [v["status"] for v in squares.values() if v["status"] != "empty"]
            overall = next((s for s in ("refuted", "undecided") if s in claimed), "proved" if claimed else "empty")
        return {"query": self.state.query(), "phase": self.phase, "squares": squares, "status": overall,
                "error": self.error, "max_boxes": self.max_boxes, "running": self.running,
                "seconds": (time.perf_counter() - self.started) if self.seconds is None else self.seconds}
