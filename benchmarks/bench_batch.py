"""Throughput of ``dk.batch_axes``: trials per second with 1 and 2 local worker processes.

Writes ``--files`` simulated elbows of ``--frames`` frames (TRC, ``dualkin.io.write_trc``) to a
temporary folder, then times, on the same files:

* ``direct``: a plain loop of ``read_markers`` + ``analyse_axes`` in this process — the work
  itself, with nothing of the batch machinery;
* ``batch_axes(workers=1)``: the batch in this process;
* ``batch_axes(workers=2)``: two worker processes (forkserver), pool start-up included.

Each figure is the best of ``--repeats`` interleaved runs.  The overhead per trial is
measured within a run, so that the load of the machine cancels: (wall time × workers −
Σ elapsed_s) / trials, where ``elapsed_s`` is each trial's own read-and-analyse time.  The
pool's start-up alone is timed on two trials of 50 frames: the first pool of a process (it
starts the forkserver, which imports dualkin once) and a later one.  Usage::

    python benchmarks/bench_batch.py                 # 40 files x 5000 frames (~4 min)
    python benchmarks/bench_batch.py --files 8 --frames 1000 --repeats 1   # quick look
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import dualkin as dk
from dualkin.biomech.trial import analyse_axes
from dualkin.demo import simulate_joint
from dualkin.io import read_markers, write_trc

SEG, REF = "ForearmR*", "ArmR*"


def write_files(folder: Path, n: int, frames: int) -> list[Path]:
    paths = []
    for k in range(n):
        demo = simulate_joint(n_frames=frames, seed=k, cycles=max(1.0, frames / 1200))
        p = folder / f"trial_{k:03d}.trc"
        write_trc(p, demo.markers)
        paths.append(p)
    return paths


def best(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", type=int, default=40)
    ap.add_argument("--frames", type=int, default=5000)
    ap.add_argument("--bootstrap", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        t0 = time.perf_counter()
        files = write_files(folder, args.files, args.frames)
        print(f"wrote {len(files)} files of {args.frames} frames in "
              f"{time.perf_counter() - t0:.1f} s", file=sys.stderr)
        (folder / "small").mkdir()
        small = write_files(folder / "small", 2, 50)
        n = len(files)
        kw = {"bootstrap": args.bootstrap}

        def direct() -> None:
            for p in files:
                analyse_axes(read_markers(p, units="mm"), [SEG], [REF], bootstrap=args.bootstrap,
                             seed=dk.study.trial_seed(p.name))

        def batch(workers: int, paths=files, out=folder / "t.csv") -> dk.BatchTable:
            return dk.batch_axes(paths, SEG, REF, workers=workers, output=out, force=True, **kw)

        t0 = time.perf_counter()  # the first pool of this process: the forkserver starts too
        batch(2, small, folder / "s.csv")
        cold = time.perf_counter() - t0
        ref = batch(1)
        assert ref.n_ok == n, ref.failed[:1]
        runs: dict[int, list[tuple[float, float]]] = {1: [], 2: []}

        def timed(workers: int) -> None:
            t0 = time.perf_counter()
            t = batch(workers)
            wall = time.perf_counter() - t0
            runs[workers].append((wall, float(np.sum(t.column("elapsed_s")))))

        # interleaved (direct, 1, 2, direct, 1, 2 ...), so that a change in the load of a shared
        # machine hits all three alike; the best of each
        t_direct = t1 = t2 = math.inf
        for _ in range(args.repeats):
            t_direct = min(t_direct, best(direct, 1))
            t1 = min(t1, best(lambda: timed(1), 1))
            t2 = min(t2, best(lambda: timed(2), 1))
        two = batch(2)
        # in the same run: wall time x workers minus the trials' own time (elapsed_s)
        over1 = min((w - e) / n for w, e in runs[1])
        over2 = min((2 * w - e) / n for w, e in runs[2])
        same = all(a[c] == b[c] for a, b in zip(ref, two, strict=True) for c in ref.columns
                   if c != "elapsed_s" and not (isinstance(a[c], float) and np.isnan(a[c])))
        tiny1 = best(lambda: batch(1, small, folder / "s.csv"), args.repeats)
        warm = best(lambda: batch(2, small, folder / "s.csv"), args.repeats) - tiny1
        cold -= tiny1

    load = f", load average {os.getloadavg()[0]:.1f}" if hasattr(os, "getloadavg") else ""
    print(f"dualkin {dk.__version__}, numpy {np.__version__}, Python "
          f"{platform.python_version()}, {platform.machine()}, {os.cpu_count()} CPUs{load}")
    print()
    print(f"{n} files x {args.frames} frames, bootstrap {args.bootstrap}, best of "
          f"{args.repeats}:")
    print()
    print("| run | time | trials/s | speed-up |")
    print("|---|---|---|---|")
    for name, t in (("direct loop (read + analyse_axes)", t_direct),
                    ("batch_axes, workers=1", t1), ("batch_axes, workers=2", t2)):
        print(f"| {name} | {t:.2f} s | {n / t:.2f} | {t1 / t:.2f}x |")
    print()
    print(f"work per trial (read + analyse) {t_direct / n * 1e3:.0f} ms; overhead per trial "
          f"(wall x workers minus the elapsed_s of the trials, / trials): workers=1 "
          f"{over1 * 1e3:.1f} ms (bookkeeping, table rewrites), workers=2 {over2 * 1e3:.1f} ms "
          "(pool start-up, transfers, the idle tail)")
    print(f"pool start-up (2 workers), on 2 tiny trials: {cold:.2f} s for the first pool of a "
          f"process (forkserver start: what every dualkin batch command pays), {warm:.2f} s "
          "for later ones")
    print(f"tables of workers=1 and workers=2 identical: {same}")


if __name__ == "__main__":
    main()
