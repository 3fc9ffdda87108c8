"""Benchmark MotionJet: the acceleration dual tensors Φ₁ … Φ₆ of many poses, against one
``Displacement.log`` of the same poses (the yardstick of issue #24: no peer computes them).

Usage::

    python benchmarks/bench_jet.py              # 1e5 poses, orders 2, 4 and 6
    python benchmarks/bench_jet.py --size 10000 --quick

Each row: ``MotionJet.from_twists(R, twists)`` then ``tensor(1) … tensor(order)`` (the jet
caches its tensors, so it is rebuilt for every call), with the numpy backend and — when numba
is installed — with ``dk.set_backend("numba")``; the ratio is to the numpy backend's
``R.log()`` of the same batch in the same run.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import best_time, environment, table

import dualkin as dk


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=100_000)
    ap.add_argument("--quick", action="store_true", help="3 repeats")
    args = ap.parse_args(argv)
    repeats = 3 if args.quick else 7
    rng = np.random.default_rng(0)
    n = args.size
    R = dk.Displacement.random(rng, (n,))
    twists = [dk.DualVector(rng.normal(size=(n, 3)), rng.normal(size=(n, 3))) for _ in range(6)]
    backends = ["numpy"]
    try:
        import numba  # noqa: F401

        backends.append("numba")
    except ImportError:
        pass
    dk.set_backend("numpy")
    t_log = best_time(R.log, repeats)
    rows = [["Displacement.log (numpy)", "", f"{t_log * 1e3:.1f}", "1.0"]]
    for backend in backends:
        dk.set_backend(backend)  # type: ignore[arg-type]
        for order in (2, 4, 6):
            def run(order: int = order) -> None:
                jet = dk.MotionJet.from_twists(R, twists[:order])
                for k in range(1, order + 1):
                    jet.tensor(k)

            t = best_time(run, repeats)
            rows.append([f"from_twists + tensor(1..{order})", backend, f"{t * 1e3:.1f}",
                         f"{t / t_log:.1f}"])
    dk.set_backend("numpy")
    print(f"{n} poses; {environment()}")
    print(table(["operation", "backend", "ms", "× log"], rows))


if __name__ == "__main__":
    main()
