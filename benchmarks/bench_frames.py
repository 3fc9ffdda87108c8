"""Benchmark FrameGraph against pytransform3d's TransformManager and TemporalTransformManager.

Usage::

    python benchmarks/bench_frames.py            # 10-edge path; 1000 time samples
    python benchmarks/bench_frames.py --quick

Rows (results checked against pytransform3d before timing):

- static lookup, 10 edges: ``g.get("f0", "f10")`` (its result is kept after the first call;
  one row drops the result each call, keeping the path as TransformManager keeps its
  shortest paths; one row drops both, a pair's first lookup (paths are kept for good: a
  forest's paths never change); one row replaces an edge's pose, then looks up through it,
  against TransformManager's lookup after a re-added edge) |
  ``tm.get_transform("f10", "f0")``
- time-series lookup per sample: one frame with a 100-sample time series behind 3 static
  edges, ``g.get(a, b, times=t)`` for M samples in one call, divided by M |
  ``ttm.get_transform_at_time(b, a, t)`` per sample (ScLERP in both)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import best_time, environment, interleaved, table

import dualkin as dk


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    repeats = 3 if args.quick else 7
    from pytransform3d import transform_manager as ptm
    from pytransform3d.transformations import pq_from_transform

    rng = np.random.default_rng(0)
    g = dk.FrameGraph()
    tm = ptm.TransformManager(check=False)
    for i in range(10):
        T = dk.Displacement.random(rng)
        g.add(f"f{i}", f"f{i + 1}", T)
        tm.add_transform(f"f{i + 1}", f"f{i}", T.as_matrix())
    assert np.allclose(g.get("f0", "f10").as_matrix(), tm.get_transform("f10", "f0"),
                       atol=1e-12)

    def uncached() -> None:  # the result is not kept, the path is (as TransformManager's)
        g._cache.clear()
        g.get("f0", "f10")

    def first() -> None:  # nothing kept: the first lookup of the pair (path search too)
        g._forget()
        g.get("f0", "f10")

    rows = []
    M9 = tm.get_transform("f10", "f9")

    def tm_first() -> None:  # TransformManager after a change: it re-finds its paths
        tm.add_transform("f10", "f9", M9)
        tm.get_transform("f10", "f0")

    T9 = g.get("f9", "f10")

    def replaced() -> None:  # one edge's pose replaced, then the lookup through it
        g.add("f9", "f10", T9)
        g.get("f0", "f10")

    best = interleaved({"cached": lambda: g.get("f0", "f10"), "uncached": uncached,
                        "first": first, "forget": g._forget,
                        "tm": lambda: tm.get_transform("f10", "f0"),
                        "tm_add": lambda: tm.add_transform("f10", "f9", M9),
                        "tm_first": tm_first, "add": lambda: g.add("f9", "f10", T9),
                        "replaced": replaced}, rounds=repeats)
    t_ours, t_unc, t_tm = (best[k] for k in ("cached", "uncached", "tm"))
    t_first = best["first"] - best["forget"]  # the lookup only, not the dropping
    t_tm_first = best["tm_first"] - best["tm_add"]  # the lookup only, not the add
    t_repl = best["replaced"] - best["add"]
    rows.append(["static lookup, 10 edges (cached)", f"{t_ours * 1e6:.2f}", f"{t_tm * 1e6:.1f}",
                 f"{t_ours / t_tm:.3f}"])
    rows.append(["static lookup, 10 edges (result not kept, path known)",
                 f"{t_unc * 1e6:.1f}", f"{t_tm * 1e6:.1f}", f"{t_unc / t_tm:.3f}"])
    rows.append(["static lookup, 10 edges (the pair's first: path search too)",
                 f"{t_first * 1e6:.1f}", f"{t_tm * 1e6:.1f}", f"{t_first / t_tm:.3f}"])
    rows.append(["the same against TransformManager's first lookup after a change",
                 f"{t_first * 1e6:.1f}", f"{t_tm_first * 1e6:.1f}",
                 f"{t_first / t_tm_first:.3f}"])
    rows.append(["one edge replaced, then the lookup (the lookup only; the add: "
                 f"{best['add'] * 1e6:.1f} / {best['tm_add'] * 1e6:.1f} µs)",
                 f"{t_repl * 1e6:.1f}", f"{t_tm_first * 1e6:.1f}",
                 f"{t_repl / t_tm_first:.3f}"])

    # a time series behind three static edges
    xi = dk.DualVector([0.1, -0.4, 1.0], [0.3, 0.2, -0.5])
    ts = np.linspace(0.0, 10.0, 100)
    series = dk.Displacement.exp(xi * ts)
    g2 = dk.FrameGraph()
    ttm = ptm.TemporalTransformManager(check=False)
    pqs = np.array([pq_from_transform(M) for M in series.as_matrix()])
    g2.add("world", "tool", (ts, series))
    ttm.add_transform("tool", "world", ptm.NumpyTimeseriesTransform(ts, pqs))
    for a, b in [("tool", "s1"), ("s1", "s2"), ("s2", "cam")]:
        T = dk.Displacement.random(rng)
        g2.add(a, b, T)
        ttm.add_transform(b, a, ptm.StaticTransform(T.as_matrix()))
    q = np.sort(rng.uniform(0.0, 10.0, args.samples))
    got = g2.get("world", "cam", times=q[:5]).as_matrix()
    want = np.array([ttm.get_transform_at_time("cam", "world", x) for x in q[:5]])
    assert np.allclose(got, want, atol=1e-9), np.abs(got - want).max()
    t_peer = best_time(lambda: ttm.get_transform_at_time("cam", "world", q[7]), repeats)
    for backend in ("numpy", "numba"):
        try:
            dk.set_backend(backend)  # type: ignore[arg-type]
        except ImportError:
            continue
        t_s = best_time(lambda: g2.get("world", "cam", times=q), repeats) / q.size
        rows.append([f"time-series lookup per sample ({backend}, {q.size} at once)",
                     f"{t_s * 1e6:.2f}", f"{t_peer * 1e6:.1f}", f"{t_s / t_peer:.3f}"])
    dk.set_backend("numpy")
    print(environment())
    print(table(["operation", "dualkin µs", "pytransform3d µs", "ratio"], rows))


if __name__ == "__main__":
    main()
