"""Time and peak memory of the helical-axis chain against the number of frames.

Usage::

    python benchmarks/bench_scaling.py                 # 1e3, 1e4, 1e5, 1e6 frames
    python benchmarks/bench_scaling.py 1000 1000000

The chain is what ``dualkin axes`` does before its bootstrap: ``segment_poses`` (two
4-marker clusters: two fits to the template and the two frame-to-frame noise fits, the relative
poses) and ``finite_helical_axes`` (screws and their first-order errors).  Time is the best of
3 runs (CPU time of the process); memory is the peak of numpy's allocations during the chain
(``tracemalloc``, in a separate run), beyond the input marker arrays (2 × 96 bytes a frame),
per frame.
"""

from __future__ import annotations

import time
import tracemalloc

import numpy as np
from _timing import argv_sizes, environment, table

import dualkin as dk


def data(T: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    tpl = rng.standard_normal((4, 3)) * 50
    tpl2 = rng.standard_normal((4, 3)) * 50 + 200
    ang = np.linspace(0, 2, T)
    R = dk.Displacement.exp(dk.DualVector(ang[:, None] * [0, 0, 1.0], 0.0))
    seg = R[:, None].apply(tpl) + 0.3 * rng.standard_normal((T, 4, 3))
    ref = tpl2 + 0.3 * rng.standard_normal((T, 4, 3))
    return seg, ref


def chain(seg: np.ndarray, ref: np.ndarray) -> object:
    rel = dk.segment_poses(seg, ref)
    return dk.finite_helical_axes(rel)


def main() -> None:
    print(environment())
    rows = []
    for T in argv_sizes([1000, 10000, 100000, 1000000]):
        seg, ref = data(T)
        best = np.inf
        for _ in range(3):
            t0 = time.process_time()
            chain(seg, ref)
            best = min(best, time.process_time() - t0)
        tracemalloc.start()
        ax = chain(seg, ref)
        cur, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        del ax
        rows.append([f"{T:.0e}", f"{best:.3g} s", f"{best / T * 1e6:.2f} µs",
                     f"{peak / 2**20:.1f} MB", f"{peak / T:.0f} B", f"{cur / T:.0f} B"])
        print(rows[-1], flush=True)
    print(table(["frames", "time", "per frame", "peak memory", "peak per frame",
                 "results per frame"], rows))


if __name__ == "__main__":
    main()
