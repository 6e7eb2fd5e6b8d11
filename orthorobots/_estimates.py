"""What a piece of work will cost, estimated from its options before it starts: the one cost model of the package.

Two uses, both before any work (the command line's plans, :mod:`orthorobots.cli._plans`, and
:func:`orthorobots.sweep.options.check_resources`):

- **memory**: an estimate of the peak memory above :data:`MEMORY_FRACTION` of this machine's RAM
  (:func:`physical_memory`) is refused, naming the option to lower (:func:`check_memory`);
- **time**: a run expected to take more than :data:`ANNOUNCE_AFTER` seconds says so in one line first
  (:func:`time_notice`), then proceeds.

The model is the measured cost of a unit of work (:class:`Cost`: an analysis or a classification, a fixed part and a
part per cell of the ``resolution x resolution`` section grid; a design of a sweep or a search; a task shape), times
the count of units the options ask for.  Memory is modelled as an upper bound of what was measured, time as what was
measured (CPU time, which is about the wall time on idle cores).

Measurements (``python scripts/calibrate_estimates.py``, which prints them beside the model; peak resident set and
user + system CPU time of a fresh process from ``os.wait4``, so imports count; 2 shared cores, Python 3.11, numpy 2,
the closed form and Pinocchio 3 on ``fig4-C``, the UR5 of example-robot-data):

=================================  ======================================  ===========================================
work                               peak memory                             CPU time
=================================  ======================================  ===========================================
``analyze``, closed form           47 MiB at 64, 237 at 512, 724 at 1024,  0.4 s at 64, 1.9 at 512, 6.5 at 1024,
                                   2616 at 2048: about 610 B per cell       32 at 2048: about 7.5 us per cell at 2048
``analyze``, Pinocchio backend     182 MiB at 64, 374 at 512, 895 at        1.2 s at 64, 4.2 at 512, 13 at 1024, 66 at
                                   1024, 2708 at 2048                       2048: about 15 us per cell at 2048
``analyze --robot ur5``            274 MiB at 16, 281 at 32, 612 at 64,     7.3 s at 16, 9.0 at 32, 11.8 at 64, 17 at
                                   1180 at 96: about 108 KiB per cell       96: about 1.2 ms per cell
``classify``                       106 MiB at 128, 152 at 1024, 387 at      1.0 s at 128, 3.9 at 1024, 12 at 2048
                                   2048: about 75 B per cell
one analysis of a batch (numba)    at most as ``analyze``, closed form      7.5 ms at 64 (the sweep benchmark), 52 at
                                   (211 MiB at 512)                         256, 194 at 512: about 0.75 us per cell
one task shape of ``design``       (small)                                  17-20 ms (10, 30 and 99 shapes of type C)
compiling the kernels (numba)      290 MiB                                  into an empty ``NUMBA_CACHE_DIR``: 17-20 s
                                                                            the analysis's, 21 s the proof's
=================================  ======================================  ===========================================

A cell costs more time at a finer grid (the arrays leave the caches): the time per cell is the one measured at the
finest resolution, so coarse grids are overestimated a little, never the fine ones that matter.  Memory per cell was
steady from 512 to 2048; the model adds about 10 % and a fixed part above every measurement.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from orthorobots.exceptions import InvalidParameter

__all__ = ["ANALYSIS", "ANNOUNCE_AFTER", "BATCH", "CERTIFY_SECONDS", "CLASSIFY", "COMPILE_SECONDS", "FIGURE_SECONDS",
           "MEMORY_FRACTION", "SHAPE_SECONDS", "SWEEP_CLIENT_BYTES_PER_DESIGN", "SWEEP_PROOF_SECONDS", "VERIFY_SECONDS",
           "Cost", "check_memory", "format_bytes", "format_duration", "physical_memory", "time_notice"]

#: Fraction of the machine's physical memory a command may plan to use.
MEMORY_FRACTION = 0.75
#: A run expected to take longer than this (seconds) says how long first.
ANNOUNCE_AFTER = 60.0
_MIB = 2.0**20


@dataclass(frozen=True)
class Cost:
    """The measured cost of one unit of work on a ``resolution x resolution`` grid: ``fixed + per_cell * cells``.

    Examples
    --------
    >>> Cost(fixed_bytes=100, bytes_per_cell=2, fixed_seconds=1.0, seconds_per_cell=0.5).bytes(4)
    132.0
    """

    fixed_bytes: float
    bytes_per_cell: float
    fixed_seconds: float
    seconds_per_cell: float

    def bytes(self, resolution: int) -> float:
        """Peak memory (bytes) at ``resolution``."""
        return float(self.fixed_bytes + self.bytes_per_cell * resolution * resolution)

    def seconds(self, resolution: int) -> float:
        """CPU time (seconds) at ``resolution``."""
        return float(self.fixed_seconds + self.seconds_per_cell * resolution * resolution)


#: One analysis as the command line runs it (numpy engine, both postures; the process's imports in the fixed part),
#: by backend; ``"chain"`` is a robot chain (numeric IK from a grid of seeds at every cell).
ANALYSIS = {
    "closed-form": Cost(fixed_bytes=200 * _MIB, bytes_per_cell=680, fixed_seconds=0.5, seconds_per_cell=7.5e-6),
    "pinocchio": Cost(fixed_bytes=350 * _MIB, bytes_per_cell=680, fixed_seconds=1.2, seconds_per_cell=15e-6),
    "chain": Cost(fixed_bytes=300 * _MIB, bytes_per_cell=120 * 1024, fixed_seconds=8.0, seconds_per_cell=1.3e-3),
}
#: ``classify`` of a design.
CLASSIFY = Cost(fixed_bytes=150 * _MIB, bytes_per_cell=85, fixed_seconds=1.0, seconds_per_cell=3e-6)
#: One analysis of a batch (a sweep's design, a search's point): compiled kernels, closed form, one posture; the
#: memory of a worker is that of :data:`ANALYSIS` (closed form).
BATCH = Cost(fixed_bytes=ANALYSIS["closed-form"].fixed_bytes, bytes_per_cell=ANALYSIS["closed-form"].bytes_per_cell,
             fixed_seconds=4.5e-3, seconds_per_cell=0.8e-6)
#: One task shape of ``design`` (the containment test of a shape: its samples' IK and ``k^-1``), CPU seconds.
SHAPE_SECONDS = 0.02
#: CPU seconds of a proved sweep's proofs per design (``sweep --prove``: H 31 x 31 took 837 s on 2 workers).
SWEEP_PROOF_SECONDS = 1.7
#: CPU seconds of the steps that follow a search, per family: its answer analysed at the final resolution (both
#: postures), classified and proved, or (``design``) checked densely and proved; 2-5 s on the Fig. 12 designs.
VERIFY_SECONDS = 5.0
#: CPU seconds of the proof of one analysis's squares at the default budget (1-3 s on the Fig. 12 designs), and of
#: one figure drawn and saved (matplotlib).
CERTIFY_SECONDS, FIGURE_SECONDS = 3.0, 2.0
#: What a sweep's client holds per design (points, status, pending indices, the arrays and grids of a map).
SWEEP_CLIENT_BYTES_PER_DESIGN = 200
#: CPU seconds of the first compilation of each group of kernels (numba; :data:`orthorobots.engine.KERNEL_GROUPS`),
#: said before it starts.
COMPILE_SECONDS = {"analysis": 20, "proof": 20}


def physical_memory() -> int:
    """This machine's RAM in bytes (``MemTotal`` of ``/proc/meminfo``, else ``sysconf``); 0 when unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as meminfo:
            for line in meminfo:
                if line.startswith("MemTotal:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return 0


def format_bytes(n: float) -> str:
    """``n`` bytes in MiB or GiB.

    Examples
    --------
    >>> format_bytes(3 * 2**30), format_bytes(5e6)
    ('3.0 GiB', '4.8 MiB')
    """
    return f"{n / 2**30:.1f} GiB" if n >= 2**30 else f"{n / _MIB:.1f} MiB"


def format_duration(seconds: float) -> str:
    """A duration as people say it: ``"45 s"``, ``"12 min"``, ``"3 h 20 min"``, ``"2.5 days"``.

    Examples
    --------
    >>> format_duration(44.6), format_duration(725), format_duration(12000), format_duration(3e5)
    ('45 s', '12 min', '3 h 20 min', '3.5 days')
    """
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    if seconds < 2 * 86400:
        hours, minutes = divmod(round(seconds / 60), 60)
        return f"{hours} h {minutes} min" if minutes else f"{hours} h"
    return f"{seconds / 86400:.1f} days"


def check_memory(need: float, option: str, value, what: str, remedy: str | None = None) -> None:
    """Refuse work whose estimated peak memory ``need`` (bytes) exceeds :data:`MEMORY_FRACTION` of the RAM.

    Parameters
    ----------
    need : float
        The estimate, bytes.
    option, value
        The option to lower, as the user spells it (``"--resolution"``), and its value.
    what : str
        What needs the memory (``"an analysis at 4096 x 4096"``).
    remedy : str, optional
        What to do instead (default: a lower ``option``).

    Raises
    ------
    InvalidParameter
        Naming ``option``, the estimate and the limit (nothing is refused when the RAM is unknown).
    """
    memory = physical_memory()
    limit = MEMORY_FRACTION * memory
    if memory and need > limit:
        raise InvalidParameter(option, value, f"at most what fits in memory: {what} would need about "
                               f"{format_bytes(need)} (estimate), above the limit of {format_bytes(limit)} "
                               f"({MEMORY_FRACTION:.0%} of this machine's {format_bytes(memory)}); "
                               f"{remedy or 'use a lower ' + option}")


def time_notice(seconds: float, what: str) -> str | None:
    """The line that announces a long run (``seconds`` of CPU time expected), or None below :data:`ANNOUNCE_AFTER`.

    Examples
    --------
    >>> time_notice(30, "the analysis") is None
    True
    >>> time_notice(600, "the analysis at 4096 x 4096")
    'this will take about 10 min (estimate: the analysis at 4096 x 4096)'
    """
    if not seconds > ANNOUNCE_AFTER:
        return None
    return f"this will take about {format_duration(seconds)} (estimate: {what})"
