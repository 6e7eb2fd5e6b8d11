"""Compiled kernel (numba) of :func:`orthorobots.robot.ik.square_least_best`: the points of a square's perimeter and
samples (:class:`~orthorobots.analysis.squares.Square`'s, the same operations) and the least of their
:func:`~orthorobots.robot._ik_kernels.section_best`, in one call (the RDW polish's margin).

Its loop is :mod:`orthorobots.robot._ik_kernels`'s, whose numbers it returns (``tests/test_engine.py``
compares it with the reference); that file is compiled in, so it is named in :data:`COMPILED_IN` with its digest.
"""

from __future__ import annotations

import numba
import numpy as np

from orthorobots.engine import JIT_OPTIONS
from orthorobots.robot._ik_kernels import _section

__all__ = ["square_least_best"]

#: The kernel files compiled into this one, each with the start of its SHA-256: numba's on-disk cache watches
#: only this file, so an edit of one of them must change this line too, which recompiles this file's kernels
#: (``tests/test_imports.py`` checks the digests).
COMPILED_IN = {"_ik_kernels.py": "0a3f60d66b4fff94"}
_jit = numba.njit(**JIT_OPTIONS)


@_jit
def square_least_best(d2, d3, r2, r3, d4, scale, divide, cr, cz, half, steps, n, probes, probe_c, probe_s, phases,
                       tol, beyond):
    """The least ``best`` of :func:`section_best` (NaN if one is) over ``Square((cr, cz), 2 half)``'s
    ``perimeter(len(steps) + 1)`` then ``samples(n)`` (the same operations), divided by ``divide`` unless it is 1,
    with the number of quartic rows and of rows the reference must solve.  A point is not solved past its first
    solution whose ``k^-1`` reaches the least so far (the same minimum)."""
    h = 2 * half / 2.0
    r0, r1, z0, z1 = cr - h, cr + h, cz - h, cz + h
    k = len(steps)
    rho, z = np.empty(4 * k + n * n), np.empty(4 * k + n * n)
    rho[:k], z[:k] = r0 + (r1 - r0) * steps, z0  # Square.perimeter
    rho[k:2 * k], z[k:2 * k] = r1, z0 + (z1 - z0) * steps
    rho[2 * k:3 * k], z[2 * k:3 * k] = r1 - (r1 - r0) * steps, z1
    rho[3 * k:4 * k], z[3 * k:4 * k] = r0, z1 - (z1 - z0) * steps
    across, down = np.arange(n) * ((r1 - r0) / (n - 1)) + r0, np.arange(n) * ((z1 - z0) / (n - 1)) + z0
    across[n - 1], down[n - 1] = r1, z1  # Square.samples: _rows.linspace of each side, row by row
    for i in range(n):
        rho[4 * k + i * n:4 * k + (i + 1) * n], z[4 * k + i * n:4 * k + (i + 1) * n] = across, down[i]
    if divide != 1.0:
        rho, z = rho / divide, z / divide
    _, _, _, best, _, _, bad, general = _section(d2, d3, r2, r3, d4, scale, rho, z, probes, probe_c, probe_s,
                                                 phases, tol, np.empty((0, 4)), beyond, np.empty(0, dtype=np.int64),
                                                 False, True)
    least = np.inf
    for v in best:
        if np.isnan(v):
            return np.nan, np.count_nonzero(general), np.count_nonzero(bad)
        least = min(least, v)
    return least, np.count_nonzero(general), np.count_nonzero(bad)
