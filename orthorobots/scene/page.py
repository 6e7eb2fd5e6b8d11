"""The HTML page of a scene: meshcat's viewer, the scene's commands, a title and an information panel.

:class:`Recorder` is a meshcat "window" that keeps the scene tree in memory instead of sending it to a server, so
that a self-contained page is built without opening any socket. :func:`page_html` assembles the page, either
offline (viewer code and scene inlined) or live (served by :mod:`orthorobots.scene.server`, which streams the scene over
its websocket). The panel is plain HTML beside the viewer, not a meshcat object.
"""

from __future__ import annotations

import base64
import html
from importlib import resources

import umsgpack
from meshcat.servers.tree import SceneTree, find_node

__all__ = ["Recorder", "page_html", "viewer_script"]

#: Width of the information panel (CSS pixels); the viewer takes the rest of the window.
PANEL_WIDTH = 290

_STYLE = """
body { margin: 0; font-family: "DejaVu Sans", Helvetica, Arial, sans-serif; }
#meshcat-pane { position: absolute; left: %(w)dpx; top: 0; width: calc(100vw - %(w)dpx); height: 100vh;
                overflow: hidden; }
#orthorobots-panel { position: absolute; left: 0; top: 0; width: %(iw)dpx; height: 100vh; overflow-y: auto;
                     box-sizing: border-box; padding: 10px 12px; background: #fbfbfc; color: #222;
                     border-right: 1px solid #ccd; font-size: 12px; line-height: 1.3;
                     scrollbar-gutter: stable; }
#orthorobots-panel h1 { font-size: 16px; margin: 0 0 2px 0; }
#orthorobots-panel h2 { font-size: 12px; margin: 8px 0 3px 0; color: #445; text-transform: uppercase;
                        letter-spacing: 0.04em; }
#orthorobots-panel p { margin: 2px 0; }
#orthorobots-panel table { border-collapse: collapse; }
#orthorobots-panel td { padding: 1px 8px 1px 0; }
#orthorobots-panel td.num, #orthorobots-panel th.num { text-align: right; font-variant-numeric: tabular-nums; }
#orthorobots-panel table.lengths th, #orthorobots-panel table.lengths td { width: 2.8em; padding: 1px 4px;
                                                                           font-weight: normal; }
#orthorobots-panel ul.legend { list-style: none; padding: 0; margin: 0; }
#orthorobots-panel ul.legend li { margin: 2px 0; display: flex; align-items: center; }
#orthorobots-panel .swatch { display: inline-block; width: 26px; height: 14px; margin-right: 8px;
                             border: 1px solid #556; flex: none; }
#orthorobots-panel .swatch.line { height: 4px; margin-top: 5px; margin-bottom: 5px; }
#orthorobots-panel button { font-size: 12px; width: 5.5em; padding: 2px 0; margin-right: 6px; }
#orthorobots-panel .note { color: #555; font-size: 11.5px; }
"""

_CONTROL = """
(function () {
    var button = document.getElementById("orthorobots-play");
    if (!button) { return; }
    function label() {  // once the animation is loaded (the scene's commands arrive after this script runs)
        if (viewer.animator.actions.length) { button.textContent = viewer.animator.playing ? "Pause" : "Play"; }
    }
    button.addEventListener("click", function () {
        if (viewer.animator.playing) { viewer.animator.pause(); } else { viewer.animator.play(); }
        label();
    });
    setInterval(label, 500);
    label();
})();
"""


def viewer_script() -> str:
    """The source of meshcat's bundled viewer (``main.min.js``)."""
    return resources.files("meshcat").joinpath("viewer", "dist", "main.min.js").read_text(encoding="utf-8")


def _command_script(data: bytes) -> str:
    """A meshcat drawing command as the ``fetch`` of a ``data:`` URL, as meshcat's own static pages embed them."""
    return ('fetch("data:application/octet-binary;base64,{}")\n    .then(res => res.arrayBuffer())\n'
            "    .then(buffer => viewer.handle_command_bytearray(new Uint8Array(buffer)));\n"
            ).format(base64.b64encode(data).decode("ascii"))


def page_html(title: str, panel: str, commands: list[bytes] | None = None, live: bool = False) -> str:
    """The HTML page of a scene.

    Parameters
    ----------
    title : str
        Text of ``<title>`` (escaped here).
    panel : str
        HTML of the information panel (trusted: built by :func:`orthorobots.scene.scene.build_scene`).
    commands : list of bytes, optional
        msgpack-encoded meshcat commands, in order (offline page only).
    live : bool
        False: a self-contained page, viewer code and commands inlined. True: the page served by
        :mod:`orthorobots.scene.server`, which loads ``main.min.js`` beside it and connects to the server's websocket.

    Returns
    -------
    str
    """
    style = _STYLE % {"w": PANEL_WIDTH, "iw": PANEL_WIDTH - 1}
    if live:
        viewer = '<script type="text/javascript" src="main.min.js"></script>'
        start = ("var viewer = new MeshCat.Viewer(document.getElementById(\"meshcat-pane\"));\n"
                 "try { viewer.connect(); } catch (e) { console.info(\"not connected: \", e); }\n")
    else:
        viewer = f"<script>\n{viewer_script()}\n</script>"
        start = ("var viewer = new MeshCat.Viewer(document.getElementById(\"meshcat-pane\"));\n"
                 + "".join(_command_script(c) for c in commands or []))
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{html.escape(title)}</title>
<style>{style}</style>
</head>
<body>
<div id="orthorobots-panel">
{panel}
</div>
<div id="meshcat-pane"></div>
{viewer}
<script>
{start}
</script>
<script>{_CONTROL}</script>
<script id="embedded-json"></script>
</body>
</html>
"""


def _walk(node, path=()):
    yield path, node
    for key, child in node.items():
        yield from _walk(child, (*path, key))


class Recorder:
    """A meshcat window that keeps the scene tree in memory: ``meshcat.Visualizer(window=Recorder())``.

    It stores each command as meshcat's server does (the last object, transform and animation of a node, and the
    node's properties since its object was set), so that the page holds the scene as a live viewer would see it.

    Attributes
    ----------
    title, panel : str
        Title and panel of the page (set by the scene).
    web_url : None
        There is no server.
    """

    web_url = None

    def __init__(self) -> None:
        self.tree = SceneTree()
        self.title = "orthorobots"
        self.panel = ""

    def send(self, command) -> None:
        """Record one meshcat command (what ``ViewerWindow.send`` would send to a server)."""
        data = command.lower()
        packed = umsgpack.packb(data)
        path = [p for p in data["path"].split("/") if p]
        kind = data["type"]
        if kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        else:
            raise ValueError(f"meshcat command {kind!r} cannot be recorded")

    def commands(self) -> list[tuple[str, str, bytes]]:
        """The scene as ``(type, path, msgpack data)`` commands: objects, properties and transforms in tree order,
        then the animations (so that the objects they move exist when they are loaded)."""
        out, animations = [], []
        for path, node in _walk(self.tree):
            name = "/" + "/".join(path)
            if node.object is not None:
                out.append(("set_object", name, node.object))
            out += [("set_property", name, p) for p in node.properties]
            if node.transform is not None:
                out.append(("set_transform", name, node.transform))
            if node.animation is not None:
                animations.append(("set_animation", name, node.animation))
        return out + animations

    def get_scene(self) -> str:
        """The self-contained page (what ``Visualizer.static_html`` returns)."""
        return page_html(self.title, self.panel, [data for _, _, data in self.commands()])

    def close(self) -> None:
        """Nothing to close."""
