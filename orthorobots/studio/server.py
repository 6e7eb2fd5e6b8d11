"""The studio's web server: the page, its files and its JSON/binary API, on tornado (which meshcat brings).

It runs as a child process, ``python -m orthorobots.studio.server --host H --port P --parent-pid PID``, started by
:class:`orthorobots.studio.launch.Studio`, with the process hygiene of the meshcat server
(:mod:`orthorobots.scene.server`): it dies with its parent (``PR_SET_PDEATHSIG`` and a watchdog on its standard
input), ends on SIGTERM, ignores SIGINT (the parent stops it), and binds only the address asked for (127.0.0.1 by
default).  Every request must name the server in its ``Host`` header (DNS rebinding), and a request that carries an
``Origin`` header (every script request and every POST) must come from the page's own origin; the page is served with
a content-security policy that allows nothing from elsewhere (no CDN: it works offline).

Requests are answered in lanes (worker threads): the section and the hovered point, the 3D view, and the downloads;
in each lane the latest request of a page wins (an older one still waiting is answered ``superseded``).  The
topology, which holds the interpreter for about half a second, runs in a worker process that dies with the server,
started with the server and niced (``WORKER_NICE``): its work yields to the page's requests.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from importlib import resources
from pathlib import Path
from urllib.parse import urlsplit

from orthorobots.exceptions import OrthorobotsError
from orthorobots.scene.server import die_with_parent, url_host
from orthorobots.studio._serving import DEFAULT_PORT, allowed_hosts, bind, server_timing, worker_start
from orthorobots.studio.state import FAMILIES, RESOLUTIONS, StudioState, free_lengths

__all__ = ["DEFAULT_PORT", "allowed_hosts", "main", "make_app", "server_timing"]

#: Nothing from outside: scripts, styles and data from this server only (images also as data: and blob: URLs, which
#: the page makes for the heat map and the PNG export); the page may be framed by a loopback page (Jupyter).
CSP = ("default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; "
       "connect-src 'self'; frame-ancestors 'self' http://localhost:* http://127.0.0.1:*")
#: Seconds the 3D view of a design waits for the section of that design to be encoded.
SECTION_FIRST = 0.25
STATIC = {"studio.js": "application/javascript", "studio.css": "text/css", "index.html": "text/html"}


def _viewer_script() -> Path:
    return Path(str(resources.files("meshcat").joinpath("viewer", "dist", "main.min.js")))


def make_app(hosts: set[str], max_boxes: int | None = None, warm: StudioState | None = None):
    """The tornado application of the studio, answering only requests to one of ``hosts``; ``warm`` is analysed
    and drawn at once (the first analysis of a process also loads the compiled kernels: about a second)."""
    import tornado.web

    from orthorobots import colors
    from orthorobots.robot.design import PRESETS
    from orthorobots.studio.compute import Clock, ProofJob, Workbench, topology
    from orthorobots.studio.scene3d import live_scene

    workbench = Workbench()
    lanes = {name: ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"studio-{name}")
             for name in ("section", "scene", "slow")}
    # The topology holds the interpreter for about half a second: a worker process (that dies with this one).
    def new_worker():
        return ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=worker_start, initargs=(os.getpid(),))

    worker = [new_worker()]
    latest: dict = {}
    scenes: dict = {}
    jobs: dict = {}
    proofs_started: list = []
    encoded: dict = {}
    lock = threading.Lock()

    class Guarded(tornado.web.RequestHandler):
        def set_default_headers(self):
            self.set_header("Content-Security-Policy", CSP)
            self.set_header("X-Content-Type-Options", "nosniff")
            self.set_header("Cache-Control", "no-store")

        def prepare(self):
            if self.request.host not in hosts:
                raise tornado.web.HTTPError(403, "unexpected Host header")
            origin = self.request.headers.get("Origin")
            if origin is not None and not (urlsplit(origin).scheme == "http" and urlsplit(origin).netloc in hosts):
                raise tornado.web.HTTPError(403, "cross-origin request")
            if self.request.method == "POST" and origin is None:
                raise tornado.web.HTTPError(403, "a POST must come from the page")

        def query(self) -> dict:
            return {k: self.get_argument(k) for k in self.request.arguments}

        def fail(self, error: Exception) -> None:
            """The refusal, as the page shows it: a normal answer (200: the browser logs no error for it)."""
            self.set_header("Content-Type", "application/json")
            self.finish(json.dumps({"ok": False, "error": str(error), "parameter": getattr(error, "name", None)}))

        async def run(self, lane: str, function, *args):
            """``function(*args)`` in a lane, or None when a newer request of this page's lane came in meanwhile."""
            key = (self.get_argument("client", ""), lane, self.request.path)
            ticket = latest[key] = latest.get(key, 0) + 1

            marks = {}

            def call():
                marks["start"] = time.perf_counter()
                try:
                    return None if latest[key] != ticket else function(*args)
                finally:
                    marks["end"] = time.perf_counter()

            queued = time.perf_counter()
            try:
                return await asyncio.get_running_loop().run_in_executor(lanes[lane], call)
            finally:  # the hand-overs to the lane's thread and back (Server-Timing "queue" and "resume")
                now = time.perf_counter()
                self.lane_seconds = {"queue": {"wall": marks.get("start", now) - queued, "cpu": 0.0},
                                     "resume": {"wall": now - marks.get("end", now), "cpu": 0.0}}

        def state(self, *extra: str) -> StudioState:
            query = self.query()
            for k in ("client", "field", *extra):
                query.pop(k, None)
            return StudioState.from_query(query)

        def superseded(self) -> None:
            self.set_header("Content-Type", "application/json")
            self.finish(json.dumps({"ok": False, "superseded": True}))

    class Page(Guarded):
        def get(self, name=None):
            name = name or "index.html"
            path = _viewer_script() if name == "main.min.js" else Path(str(resources.files(__package__).joinpath(
                "static", name)))
            self.set_header("Content-Type", STATIC.get(name, "application/javascript") + "; charset=utf-8")
            self.finish(path.read_bytes())

    class Icon(Guarded):
        def get(self):
            self.set_status(204)

    def _is_rgb(value) -> bool:
        """An RGB triple of the palette (the colour module also holds the names of pairs and a threshold)."""
        return isinstance(value, tuple) and len(value) == 3 and all(isinstance(c, (int, float)) for c in value)

    class Config(Guarded):
        def get(self):
            hexes = {k: colors.to_hex(v) for k in colors.__all__ if k.isupper()
                     and _is_rgb(v := getattr(colors, k))}
            presets = {k: {"family": StudioState.from_design(d).family, "lengths": d.as_dict()}
                       for k, d in PRESETS.items()}
            self.finish({"families": {f: list(free_lengths(f)) for f in FAMILIES}, "presets": presets,
                         "colors": hexes, "resolutions": list(RESOLUTIONS), "max_boxes": max_boxes})

    def answered(key: str) -> threading.Event:
        """Set once the section of ``key`` is encoded (the 3D view waits for it: the section goes first)."""
        with lock:
            if key not in encoded:
                encoded[key] = threading.Event()
                while len(encoded) > 32:
                    encoded.pop(next(iter(encoded)))
            return encoded[key]

    def section_body(state, grid: bool) -> tuple[bytes, dict]:
        out = workbench.section(state, grid)
        timing, clock = out.pop("timing"), Clock()  # the timings go in the Server-Timing header
        body = json.dumps(out, allow_nan=False, separators=(",", ":")).encode()
        clock.lap("encode")
        return body, timing | clock.seconds

    class Section(Guarded):
        async def get(self):
            try:
                state = self.state()
            except OrthorobotsError as error:
                return self.fail(error)
            try:
                grid = self.get_argument("field", "") == "kinv"
                answer = await self.run("section", section_body, state, grid)
                if answer is None:
                    return self.superseded()
                self.set_header("Content-Type", "application/json")
                self.set_header("Server-Timing", server_timing(answer[1] | self.lane_seconds))
                self.finish(answer[0])
            except OrthorobotsError as error:
                return self.fail(error)
            finally:  # the 3D view of this state may start (once the answer is written: both need the interpreter)
                answered(state.query()).set()

    class Point(Guarded):
        async def get(self):
            try:
                state = self.state("rho", "z")
                rho, z = float(self.get_argument("rho")), float(self.get_argument("z"))
                out = await self.run("section", workbench.point, state, rho, z)
            except (OrthorobotsError, ValueError) as error:
                return self.fail(error)
            if out is None:
                return self.superseded()
            self.finish(out)

    def _scene(state, timing: dict):
        key = state.query()
        if key not in scenes:
            computed = workbench.computed(state)
            answered(key).wait(SECTION_FIRST)  # the section's encoding first (both hold the interpreter)
            clock = Clock()
            scenes[key] = live_scene(computed)
            clock.lap("scene")
            timing.update(clock.seconds)
            while len(scenes) > 4:
                scenes.pop(next(iter(scenes)))
        return scenes[key]

    def scene_body(state, camera: bool, robot: str | None, timing: dict) -> tuple[bytes, str]:
        scene = _scene(state, timing)
        clock = Clock()
        body = scene.body(camera, robot)
        clock.lap("encode")
        timing.update(clock.seconds)
        return body, scene.robot.key

    class Scene(Guarded):
        async def get(self):
            try:
                state = self.state("q", "camera", "robot")
                q = self.get_argument("q", None)
                timing: dict = {}
                if q is None:
                    camera = self.get_argument("camera", "") == "1"
                    answer = await self.run("scene", scene_body, state, camera, self.get_argument("robot", None),
                                            timing)
                else:
                    angles = [float(v) for v in q.split(",")]
                    if len(angles) != 3:
                        raise ValueError(f"q={q!r} is not allowed: three joint angles t1,t2,t3")
                    answer = await self.run("scene", lambda s: (_scene(s, timing).pose(angles), None), state)
            except (OrthorobotsError, ValueError) as error:
                return self.fail(error)
            if answer is None:
                return self.superseded()
            self.set_header("Content-Type", "application/octet-stream")
            self.set_header("Server-Timing", server_timing(timing | self.lane_seconds))
            if answer[1] is not None:
                self.set_header("X-Robot", answer[1])
            self.finish(answer[0])

    class Topology(Guarded):
        async def get(self):
            try:
                state = self.state()
                state.design()
                out = await asyncio.get_running_loop().run_in_executor(worker[0], topology, state)
            except OrthorobotsError as error:
                return self.fail(error)
            except BrokenProcessPool as error:  # the worker was killed: a new one for the next request
                worker[0] = new_worker()
                return self.fail(error)
            self.finish(out)

    class Download(Guarded):
        async def get(self, kind):  # a refused design downloads the refusal's JSON
            try:
                state = self.state()
                if kind == "urdf":
                    text = await self.run("slow", workbench.urdf, state)
                    name, mime = "orthorobots.urdf", "application/xml"
                else:
                    text = await self.run("section", lambda s: workbench.computed(s).geometry.to_json(indent=1), state)
                    name, mime = "section.json", "application/json"
            except OrthorobotsError as error:
                return self.fail(error)
            self.set_header("Content-Type", f"{mime}; charset=utf-8")
            self.set_header("Content-Disposition", f'attachment; filename="{name}"')
            self.finish(text)

    class Prove(Guarded):
        def post(self):
            running = [j for j in jobs.values() if j.running]
            if running:
                self.set_status(409)
                return self.finish({"ok": False, "error": "a proof is running; wait for it to end",
                                    "job": id(running[0])})
            try:
                state = self.state()
                state.design()
            except OrthorobotsError as error:
                return self.fail(error)
            job = ProofJob(workbench, state, max_boxes)
            jobs.clear()
            key = f"{len(proofs_started)}"
            proofs_started.append(key)
            jobs[key] = job
            self.finish({"ok": True, "job": key})

        def get(self):
            job = jobs.get(self.get_argument("job", ""))
            if job is None:
                self.set_status(404)
                return self.finish({"ok": False, "error": "no such proof"})
            self.finish({"ok": True, **job.status()})

    if warm is not None:
        lanes["section"].submit(workbench.section, warm)
        lanes["scene"].submit(scene_body, warm, True, None, {})
        worker[0].submit(topology, warm)  # starts the worker (a new interpreter) before the page asks
    return tornado.web.Application([
        (r"/", Page),
        (r"/static/(studio\.js|studio\.css|main\.min\.js)", Page),
        (r"/favicon\.ico", Icon),
        (r"/api/config", Config),
        (r"/api/section", Section),
        (r"/api/point", Point),
        (r"/api/scene", Scene),
        (r"/api/topology", Topology),
        (r"/api/(urdf|geometry)", Download),
        (r"/api/prove", Prove),
    ])


def main(argv: list[str] | None = None) -> int:
    """Entry point of the child process (see the module notes)."""
    parser = argparse.ArgumentParser(prog="python -m orthorobots.studio.server", description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=None)
    parser.add_argument("--parent-pid", type=int, required=True)
    parser.add_argument("--max-boxes", type=int, default=None)
    parser.add_argument("--warm", default=None, help="URL query of the design to analyse at once")
    args = parser.parse_args(argv)
    die_with_parent(args.parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop (Ctrl-C reaches it, not us)
    import tornado.httpserver
    import tornado.ioloop

    try:
        sockets = bind(args.host, args.port)
    except Exception as error:  # one line for the parent, then leave at once (the watchdog thread holds stdin)
        print(f"{type(error).__name__}: {error}", file=sys.stderr, flush=True)
        os._exit(2)
    port = sockets[0].getsockname()[1]
    from urllib.parse import parse_qsl

    warm = StudioState.from_query(dict(parse_qsl(args.warm))) if args.warm else None
    app = make_app(allowed_hosts(args.host, port), args.max_boxes, warm)
    server = tornado.httpserver.HTTPServer(app)
    server.add_sockets(sockets)
    shown = "127.0.0.1" if args.host in ("0.0.0.0", "") else ("::1" if args.host == "::" else args.host)
    print(f"url=http://{url_host(shown)}:{port}/", flush=True)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    log = os.environ.get("ORTHOROBOTS_SERVER_LOG")
    os.dup2(os.open(log, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o600) if log else devnull, 2)
    tornado.ioloop.IOLoop.current().start()
    os._exit(0)


if __name__ == "__main__":  # pragma: no cover - run as the child process
    sys.exit(main())
