"""``orthorobots show``: the live server binds only loopback, serves the page with its panel, and leaves nothing
behind after SIGTERM, SIGINT or the SIGKILL of its parent; bad output paths and odd designs give one line."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import psutil
import pytest

from orthorobots._paths import check_output_path
from orthorobots.cli import main
from orthorobots.exceptions import InvalidParameter
from orthorobots.scene import live as live_mod
from orthorobots.scene import scene as scene_mod
from orthorobots.scene import server as _server

SHOW = [sys.executable, "-m", "orthorobots", "show", "--preset", "fig4-C", "--no-browser", "--backend",
        "closed-form", "--resolution", "32"]


def _tree(pid: int) -> list[psutil.Process]:
    root = psutil.Process(pid)
    return [root, *root.children(recursive=True)]


def _listening(processes) -> list:
    out = []
    for proc in processes:
        try:
            out += [c for c in proc.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
        except psutil.NoSuchProcess:
            pass
    return out


def _wait_gone(processes, timeout: float = 10.0) -> list:
    """The processes still alive after ``timeout`` seconds (zombies count as gone)."""
    _, alive = psutil.wait_procs(processes, timeout=timeout)
    return [p for p in alive if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]


def _start_show(*extra: str, ignore_sigint: bool = False) -> tuple[subprocess.Popen, str]:
    def ignore():  # what a background job of a non-interactive shell inherits
        signal.signal(signal.SIGINT, signal.SIG_IGN)

    proc = subprocess.Popen([*SHOW, *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=ignore if ignore_sigint else None)
    line = proc.stdout.readline()
    if "http://" not in line:
        proc.kill()
        _, err = proc.communicate(timeout=30)
        pytest.fail(f"no URL printed: {line!r} {err[-2000:]}")
    return proc, line.strip().split()[-1]


def test_ctrl_c_stops_show_even_when_sigint_was_ignored_at_start():
    proc, _url = _start_show(ignore_sigint=True)
    try:
        tree = _tree(proc.pid)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
        assert proc.returncode == 0 and not _wait_gone(tree)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate(timeout=30)


@pytest.mark.slow
@pytest.mark.parametrize("stop", ["SIGTERM", "SIGINT", "SIGHUP", "SIGKILL-parent"])
def test_show_serves_on_loopback_and_leaves_nothing_behind(stop):
    proc, url = _start_show()
    try:
        assert url.startswith("http://127.0.0.1:") and url.endswith("/static/")
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200
            page = response.read().decode("utf-8")
        assert "<title>orthorobots — fig4-C (type C: r2 = 1, d4 = 1.5)</title>" in page
        assert '<div id="orthorobots-panel">' in page and 'id="orthorobots-play"' in page
        assert 'src="main.min.js"' in page  # the live page loads the viewer from the server and connects back
        with urllib.request.urlopen(url + "main.min.js", timeout=10) as response:
            assert response.status == 200
        tree = _tree(proc.pid)
        assert len(tree) == 2  # orthorobots show and its server
        listening = _listening(tree)
        assert len(listening) >= 2  # the web server and the ZMQ socket
        assert {c.laddr.ip for c in listening} == {"127.0.0.1"}, listening
        assert int(url.rsplit(":", 1)[1].split("/")[0]) in {c.laddr.port for c in listening}
        if stop == "SIGKILL-parent":
            proc.kill()
        else:
            proc.send_signal(getattr(signal, stop))
        proc.wait(timeout=30)
        assert not _wait_gone(tree), f"left running after {stop}"
        if stop != "SIGKILL-parent":
            assert proc.returncode in (0, 128 + signal.SIGTERM, 128 + signal.SIGHUP), proc.returncode
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate(timeout=30)


def _has_ipv6_loopback() -> bool:
    import socket

    try:
        with socket.socket(socket.AF_INET6) as sock:
            sock.bind(("::1", 0))
        return True
    except OSError:
        return False


@pytest.mark.skipif(not _has_ipv6_loopback(), reason="no IPv6 loopback on this machine")
def test_show_on_ipv6_loopback_binds_only_loopback():
    proc, url = _start_show("--host", "::1")
    try:
        assert url.startswith("http://[::1]:")
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200
        tree = _tree(proc.pid)
        assert {c.laddr.ip for c in _listening(tree)} == {"::1", "127.0.0.1"}  # web on ::1, ZMQ on 127.0.0.1
        proc.terminate()
        proc.wait(timeout=30)
        assert not _wait_gone(tree)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate(timeout=30)


def test_show_on_an_address_of_no_interface_gives_one_line(capsys):
    before = {p.pid for p in psutil.Process().children()}  # e.g. joblib's reusable workers of earlier tests
    assert main(["show", "--preset", "fig4-C", "--backend", "closed-form", "--resolution", "32", "--no-browser",
                 "--host", "192.0.2.1"]) == 2  # TEST-NET-1: documentation only, on no interface of this machine
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--host 192.0.2.1 exited before it was ready: OSError" in err
    assert not [p for p in psutil.Process().children() if p.pid not in before]


def test_server_refuses_foreign_host_headers_and_stops_when_closed():
    server = _server.MeshcatServer()
    try:
        child = psutil.Process(server.pid)
        listening = _listening([child])
        assert listening and {c.laddr.ip for c in listening} == {"127.0.0.1"}
        assert server.zmq_url.startswith("tcp://127.0.0.1:")
        request = urllib.request.Request(server.web_url, headers={"Host": "attacker.example"})
        with pytest.raises(urllib.error.HTTPError) as error:
            urllib.request.urlopen(request, timeout=10)
        assert error.value.code == 403
        error.value.close()
        with urllib.request.urlopen(server.web_url.replace("127.0.0.1", "localhost"), timeout=10) as response:
            assert response.status == 200  # meshcat's own page until a scene page is sent
    finally:
        server.close()
    assert not _wait_gone([child], timeout=5)
    server.close()  # idempotent


def test_server_dies_when_its_parent_is_killed(tmp_path):
    """The child of a Python process that holds a MeshcatServer outlives neither SIGKILL nor SIGTERM of it."""
    script = tmp_path / "parent.py"
    script.write_text("import sys, time\nfrom orthorobots.scene.server import MeshcatServer\n"
                      "server = MeshcatServer()\nprint(server.pid, flush=True)\ntime.sleep(600)\n")
    for sig in (signal.SIGKILL, signal.SIGTERM):
        parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
        try:
            child = psutil.Process(int(parent.stdout.readline()))
            os.kill(parent.pid, sig)
            parent.wait(timeout=30)
            assert not _wait_gone([child]), f"the server outlived its parent's {sig.name}"
        finally:
            if parent.poll() is None:
                parent.kill()
            parent.communicate(timeout=30)


def test_server_child_watchdog_exits_at_the_end_of_its_pipe_or_without_its_parent():
    """The child's own guards, without the parent dying: end of the stdin pipe, and a parent pid that is not its."""
    args = [sys.executable, "-m", "orthorobots.scene.server", "--parent-pid"]
    child = subprocess.Popen([*args, str(os.getpid())], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             stderr=subprocess.DEVNULL)
    try:
        assert child.stdout.readline().startswith(b"zmq_url=tcp://127.0.0.1:")
        assert child.stdout.readline().startswith(b"web_url=http://127.0.0.1:")
        assert child.poll() is None
        child.stdin.close()  # what the kernel does when the parent dies
        assert child.wait(timeout=10) == 0
    finally:
        if child.poll() is None:
            child.kill()
            child.wait(timeout=10)
        for stream in (child.stdin, child.stdout):
            stream.close()
    orphan = subprocess.run([*args, "1"], stdin=subprocess.PIPE, capture_output=True, timeout=30)
    assert orphan.returncode == 0 and orphan.stdout == b""  # its parent is not pid 1: it leaves before serving


def test_html_page_starts_no_server_and_leaves_nothing(tmp_path):
    out = tmp_path / "scene.html"
    proc = subprocess.Popen([*SHOW, "--html", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = set()
    while proc.poll() is None:  # watch the whole run: it never has a child or a listening socket
        try:
            tree = _tree(proc.pid)
            seen |= {p.pid for p in tree[1:]}
            assert not _listening(tree)
        except psutil.NoSuchProcess:
            break
        time.sleep(0.05)
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 0, stderr
    assert f"wrote {out}" in stdout and out.stat().st_size > 1_000_000
    assert not seen


@pytest.mark.parametrize("make, message", [
    (lambda tmp: "", "it is empty"),
    (lambda tmp: str(tmp), "not a folder"),
    (lambda tmp: str(tmp / "file.txt" / "scene.html"), "is a file, not a folder"),
    (lambda tmp: str(tmp / "missing" / ("s" * 300 + ".html")), "names of at most 255 bytes"),
    (lambda tmp: str(tmp / "scene.png"), "ending in .html"),
])
def test_show_html_bad_paths_give_one_line_and_exit_2(tmp_path, capsys, make, message):
    (tmp_path / "file.txt").write_text("x")
    assert main(["show", "--preset", "fig4-C", "--backend", "closed-form", "--html", make(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("orthorobots show: error: --html=") and message in err
    assert not (tmp_path / "missing").exists()


def test_show_of_an_always_singular_design_works(tmp_path, capsys):
    out = tmp_path / "sphere.html"
    assert main(["show", "--r3", "0.5", "--d4", "1", "--backend", "closed-form", "--html", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    assert "always singular" in text and "<title>orthorobots — family r3,d4: r3 = 0.5, d4 = 1</title>" in text


def test_check_output_path_is_general(tmp_path):
    assert check_output_path(tmp_path / "a.svg", "--plot", suffixes=(".png", ".svg")) == tmp_path / "a.svg"
    assert check_output_path(str(tmp_path / "A.PNG"), "--plot", suffixes=(".png",)).name == "A.PNG"
    with pytest.raises(InvalidParameter, match=r"--plot=.*ending in \.png, \.svg"):
        check_output_path(tmp_path / "noext", "--plot", suffixes=(".png", ".svg"))
    assert check_output_path(tmp_path / "new" / "deep" / "x.npz", "--out").name == "x.npz"  # folders can be made
    assert not (tmp_path / "new").exists()  # but are not, by a check
    made = check_output_path(tmp_path / "new" / "deep" / "x.npz", "--out", create_parents=True)
    assert made.parent.is_dir()
    with pytest.raises(InvalidParameter, match="not a folder"):
        check_output_path(str(tmp_path) + os.sep + "sub" + os.sep, "-o")
    with pytest.raises(InvalidParameter, match="NUL"):
        check_output_path("a\x00b.html", "-o")
    (tmp_path / "f").write_text("")
    with pytest.raises(InvalidParameter, match="is a file"):
        check_output_path(tmp_path / "f" / "g" / "h.png", "--plot", create_parents=True)


def test_loopback_detection_and_the_warning_for_other_hosts(monkeypatch, capsys):
    for host in ("127.0.0.1", "127.0.0.2", "::1", "localhost"):
        assert _server.is_loopback(host), host
    for host in ("0.0.0.0", "::", "192.168.1.10", "10.0.0.1"):
        assert not _server.is_loopback(host), host
    assert _server.url_host("::1") == "[::1]" and _server.url_host("127.0.0.1") == "127.0.0.1"

    class Stopped:  # a server that has already stopped: the command returns at once
        web_url = "http://0.0.0.0:7000/static/"

        def alive(self):
            return False

    monkeypatch.setattr(live_mod, "serve", lambda *args, **kwargs: Stopped())
    assert main(["show", "--preset", "fig4-C", "--backend", "closed-form", "--resolution", "32", "--no-browser",
                 "--host", "0.0.0.0"]) == 1
    err = capsys.readouterr().err
    assert "warning: serving on 0.0.0.0, which is not a loopback address" in err
    assert main(["show", "--preset", "fig4-C", "--host", " "]) == 2
    assert "--host=' ' is not allowed" in capsys.readouterr().err


def test_only_the_scene_modules_import_meshcat():
    root = Path(scene_mod.__file__).parent
    users = {p.name for p in root.glob("*.py")
             if any(line.startswith(("import meshcat", "from meshcat")) for line in
                    (raw.strip() for raw in p.read_text(encoding="utf-8").splitlines()))}
    assert users == {"scene.py", "drawing.py", "page.py", "server.py"}
    code = ("import sys, orthorobots.scene.meshes, orthorobots.scene.motion, orthorobots.scene.browser, "
            "orthorobots._paths; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('meshcat', 'tornado', 'zmq')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip() == "[]"
