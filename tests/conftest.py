"""Shared test set-up: deterministic hypothesis, random-design strategies."""

from __future__ import annotations

import os

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from orthorobots.design import Design

settings.register_profile("repro", derandomize=True, deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repro"))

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
