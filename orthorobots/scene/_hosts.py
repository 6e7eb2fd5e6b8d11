"""Which ``Host`` headers the meshcat server answers: the guard against DNS rebinding, on every interface.

A page that a browser loaded from an attacker's name, which then resolves to this machine, sends that name in its
``Host`` header; the server answers only the names it is known by (:func:`allowed_hosts`) and refuses the others
with 403, websocket upgrades included.
"""

from __future__ import annotations

import contextlib
import ipaddress
import re
import socket

from orthorobots.exceptions import InvalidParameter

__all__ = ["allowed_hosts", "check_allow_hosts", "is_loopback", "url_host"]


def is_loopback(host: str) -> bool:
    """True when every address ``host`` names is a loopback address (``127.0.0.0/8``, ``::1``, ``localhost``)."""
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        pass
    try:
        infos = socket.getaddrinfo(host, None)
    except OSError:
        return False
    return bool(infos) and all(ipaddress.ip_address(info[4][0].split("%")[0]).is_loopback for info in infos)


def url_host(host: str) -> str:
    """``host`` as it is written in a URL (IPv6 addresses in brackets)."""
    return f"[{host}]" if ":" in host and not host.startswith("[") else host


_LOOPBACK_NAMES = ("localhost", "127.0.0.1", "[::1]")
_HOST_NAME = re.compile(r"(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.\-]+)(:[0-9]{1,5})?")


def _machine_names() -> set[str]:
    """This machine's names and the addresses they (and its default route) lead to, as written in a URL."""
    names = {"localhost"}
    with contextlib.suppress(OSError):
        names |= {socket.gethostname(), socket.getfqdn()}
    for name in list(names):
        with contextlib.suppress(OSError, UnicodeError):
            names |= {url_host(info[4][0].split("%")[0]) for info in socket.getaddrinfo(name, None)}
    for family, probe in ((socket.AF_INET, "192.0.2.1"), (socket.AF_INET6, "2001:db8::1")):
        with contextlib.suppress(OSError), socket.socket(family, socket.SOCK_DGRAM) as udp:
            udp.connect((probe, 9))  # UDP: nothing is sent; the system picks the address of its default route
            names.add(url_host(udp.getsockname()[0].split("%")[0]))
    return {n for n in names if n}


def check_allow_hosts(allow_hosts) -> tuple[str, ...]:
    """``allow_hosts`` checked: host names or addresses, each with an optional ``:port`` (IPv6 in brackets).

    Raises
    ------
    InvalidParameter
        For anything else (a URL, a path, a space, an empty name).
    """
    if isinstance(allow_hosts, str) or not all(isinstance(h, str) for h in allow_hosts):
        raise InvalidParameter("allow_hosts", allow_hosts, "a list of host names, e.g. ['mybox.lan']")
    for name in allow_hosts:
        if not _HOST_NAME.fullmatch(name):
            raise InvalidParameter("allow_hosts", name, "a host name or address with an optional :port, e.g. "
                                   "mybox.lan or [fe80::1]:7000 (no scheme, path or spaces)")
    return tuple(allow_hosts)


def allowed_hosts(host: str, port: int, allow_hosts=()) -> frozenset[str]:
    """The ``Host`` headers a server bound to ``host:port`` answers (lower case; the others get 403).

    The bound address; on loopback the loopback names; on any other address (every interface included) also this
    machine's names (:func:`socket.gethostname`, its FQDN, the loopback names) and the addresses they lead to; and
    ``allow_hosts`` (names without a port get ``port``).  A page reached by any other name is refused, which is the
    guard against DNS rebinding.
    """
    names = {url_host(host), *_LOOPBACK_NAMES} if is_loopback(host) else {url_host(host), *_machine_names(),
                                                                          *_LOOPBACK_NAMES}
    allowed = {f"{name}:{port}" for name in names}
    for name in check_allow_hosts(allow_hosts):
        allowed.add(name if _HOST_NAME.fullmatch(name).group(2) else f"{url_host(name)}:{port}")
    return frozenset(a.lower() for a in allowed)
