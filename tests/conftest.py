"""Shared test set-up: deterministic hypothesis, random-design strategies."""

from __future__ import annotations

import os
import sys

import numpy as np
import psutil
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from orthorobots.robot.design import Design

settings.register_profile("repro", derandomize=True, deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repro"))


def pytest_collection_modifyitems(config, items):
    """A test that drives a real Chromium is slow too: ``-m "not slow"`` (the everyday loop) leaves the browser out."""
    for item in items:
        if item.get_closest_marker("browser") is not None:
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session", autouse=True)
def nothing_left_running():
    """At the end of the session, fail if a child process of pytest is still alive or anything listens.

    joblib's reusable loky pool (kept alive between ``Parallel`` calls on purpose) is shut down first; the
    multiprocessing resource trackers are exempt: they read a pipe from this process and exit with it.
    """
    yield
    if "joblib" in sys.modules:
        from joblib.externals.loky import get_reusable_executor

        get_reusable_executor().shutdown(wait=True)
    me = psutil.Process()
    children = [p for p in me.children(recursive=True) if "resource_tracker" not in " ".join(_cmdline(p))]
    _, alive = psutil.wait_procs(children, timeout=10)
    alive = [p for p in alive if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
    listening = [c for c in me.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
    if alive or listening:
        pytest.fail(f"the tests left {len(alive)} process(es) running "
                    f"({'; '.join(' '.join(_cmdline(p))[:120] for p in alive)}) and {len(listening)} listening "
                    f"socket(s) ({', '.join(f'{c.laddr.ip}:{c.laddr.port}' for c in listening)})", pytrace=False)


def _cmdline(proc: psutil.Process) -> list[str]:
    try:
        return proc.cmdline()
    except psutil.Error:
        return []


# Non-zero lengths from 0.05: a length of 1e-16 beside lengths of 1 is a zero in all but name, and makes designs
# numerically degenerate (a continuum of IK solutions) rather than tests of the code.
length = st.floats(min_value=0.05, max_value=3.0, allow_nan=False, allow_infinity=False)
positive = st.floats(min_value=0.3, max_value=3.0, allow_nan=False, allow_infinity=False)


@st.composite
def designs(draw, zero_probability: float = 0.3) -> Design:
    """Any orthogonal design: each length 0 or in [0.05, 3]; d4 in [0.3, 3]."""
    values = {}
    for name in ("d2", "d3", "r2", "r3"):
        values[name] = 0.0 if draw(st.floats(0, 1)) < zero_probability else draw(length)
    return Design(d4=draw(positive), **values)


TYPE_DESIGNS = {
    "B1": lambda a, b: Design(d3=max(a, b) * 1.05 + 0.1, d4=min(a, b) + 0.1),
    "C": lambda a, b: Design(r2=a + 0.1, d4=b + 0.1),
    "E": lambda a, b: Design(d2=a + 0.1, d4=b + 0.1),
    "G": lambda a, b: Design(d3=a + 0.1, d4=b + 0.1, r3=1.0),
    "H": lambda a, b: Design(r2=a + 0.1, d4=b + 0.1, r3=1.0),
}


def type_design(kind: str, rng: np.random.Generator) -> Design:
    """A random design of one of the five types."""
    a, b = rng.uniform(0.0, 3.0, 2)
    return TYPE_DESIGNS[kind](a, b)
