"""Shared helpers of the benchmarks: best-of timing and markdown tables.

Times are CPU times of this process (``time.process_time``: user + system, so page faults of
fresh arrays count), not wall-clock times: on a machine shared with other jobs, a process that
waits for a core does not count the wait.  Everything timed runs on one thread.
"""

from __future__ import annotations

import platform
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

_clock = time.process_time


def best_time(fn: Callable[[], Any], repeats: int = 5, min_time: float = 0.02) -> float:
    """Best of ``repeats`` runs of the mean time of a call (a run lasts ≥ ``min_time``)."""
    t0 = _clock()
    fn()
    once = _clock() - t0
    number = max(1, int(min_time / max(once, 1e-9)))
    best = np.inf
    for _ in range(repeats):
        t0 = _clock()
        for _ in range(number):
            fn()
        best = min(best, (_clock() - t0) / number)
    return float(best)


def table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A markdown table."""
    cells = [[str(c) for c in r] for r in rows]
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in cells]
    return "\n".join(out)


def environment() -> str:
    """One line: versions and machine."""
    import numpy

    parts = [f"numpy {numpy.__version__}"]
    for mod in ("scipy", "numba", "pytransform3d"):
        try:
            parts.append(f"{mod} {__import__(mod).__version__}")
        except ImportError:
            pass
    import os

    parts.append(f"Python {platform.python_version()}, {platform.machine()}, "
                 f"{os.cpu_count()} CPUs")
    return ", ".join(parts)


def fmt_ns(t: float) -> str:
    return f"{t * 1e9:.1f}" if t < 1e-6 else f"{t * 1e9:.0f}"


def argv_sizes(default: Sequence[int]) -> list[int]:
    return [int(float(a)) for a in sys.argv[1:]] or list(default)


def interleaved(fns: dict[str, Callable[[], Any]], rounds: int = 7,
                min_time: float = 0.02) -> dict[str, float]:
    """Best per-call time of each function, measured in interleaved rounds.

    Every round runs each function in turn (repeated until it lasts ``min_time``), so all of
    them see the same load of a shared machine; the best round of each is kept.
    """
    number = {}
    for k, f in fns.items():
        t0 = _clock()
        f()
        number[k] = max(1, int(min_time / max(_clock() - t0, 1e-9)))
    best = dict.fromkeys(fns, np.inf)
    for _ in range(rounds):
        for k, f in fns.items():
            t0 = _clock()
            for _ in range(number[k]):
                f()
            best[k] = min(best[k], (_clock() - t0) / number[k])
    return best
