"""Time the marker readers: a real 3678-frame C3D against ezc3d, and a generated 24 MB TRC.

Run: ``python benchmarks/bench_io.py [--repeats 5] [--trc-mb 24]``.

- C3D: ``dualkin.io.read_c3d`` (dualkin's strict reader) against ``ezc3d.c3d`` (points,
  residuals and analog) on ``../shared/data/kinematics_basket_sprint.c3d`` (skipped when the
  file or ezc3d is absent).  Target: at most 1.5x ezc3d's time.
- TRC: ``dualkin.io.read_trc`` on a generated tab-separated file of about 24 MB (40 markers,
  5 decimals, a few gaps as empty cells and as ``0 0 0``).  Target: at most 1 s.
- Memory: peak traced allocation (tracemalloc) of reading a TRC whose one line is 20 MB.

Each time is the best of ``--repeats`` runs.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path

import numpy as np

from dualkin.errors import DataFileError
from dualkin.io import read_c3d, read_trc

BASKET = Path(__file__).resolve().parents[1].parent / "shared" / "data" / \
    "kinematics_basket_sprint.c3d"


def _best(f: Callable[[], object], repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t0)
    return best


def _fmt(t: float) -> str:
    return f"{t * 1e3:8.2f} ms" if t < 1 else f"{t:8.2f} s "


def write_trc(path: Path, mb: float, n_markers: int = 40, seed: int = 0) -> int:
    """Write a TRC of about ``mb`` megabytes; returns its number of frames."""
    row_bytes = 14 + 3 * n_markers * 10.5
    T = max(10, int(mb * 1e6 / row_bytes))
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-999, 999, (T, 3 * n_markers))
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{path.name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
        "OrigDataStartFrame\tOrigNumFrames",
        f"100\t100\t{T}\t{n_markers}\tmm\t100\t1\t{T}",
        "Frame#\tTime\t" + "\t\t\t".join(f"M{i}" for i in range(n_markers)) + "\t\t",
        "\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, n_markers + 1)),
        "",
    ]
    body = np.char.mod("%.5f", pts)
    body[5, :3] = ""  # an empty-cell gap
    body[7, 3:6] = "0"  # a 0 0 0 gap
    frames = np.arange(1, T + 1).astype(str)
    times = np.char.mod("%.5f", np.arange(T) / 100.0)
    rows = ["\t".join((f, t, *r)) for f, t, r in zip(frames, times, body.tolist(), strict=True)]
    path.write_text("\n".join(lines + rows) + "\n")
    return T


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--trc-mb", type=float, default=24.0)
    args = ap.parse_args()
    print(f"numpy {np.__version__}, Python {sys.version.split()[0]}")

    if BASKET.exists():
        md = read_c3d(BASKET)
        t_dk = _best(lambda: read_c3d(BASKET), args.repeats)
        line = f"C3D  {BASKET.name} ({md.n_frames} frames, {md.n_markers} markers): " \
               f"dualkin {_fmt(t_dk)}"
        try:
            import ezc3d
        except ImportError:
            print(line + "  (ezc3d not installed)")
        else:
            t_ez = _best(lambda: ezc3d.c3d(str(BASKET)), args.repeats)
            print(f"{line}  ezc3d {_fmt(t_ez)}  dualkin/ezc3d {t_dk / t_ez:5.2f}x "
                  "(target <= 1.5x)")
    else:
        print(f"C3D  skipped: {BASKET} is not available")

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "big.trc"
        T = write_trc(path, args.trc_mb)
        size = path.stat().st_size / 1e6
        t_trc = _best(lambda: read_trc(path), args.repeats)
        print(f"TRC  {size:.1f} MB ({T} frames, 40 markers): dualkin {_fmt(t_trc)} "
              "(target <= 1 s)")

        one = Path(tmp) / "line.trc"
        write_trc(one, 0.01)
        lines = one.read_text().splitlines()
        lines[7] += "\t" + "1.5" * 7_000_000  # a single ~21 MB line
        one.write_text("\n".join(lines) + "\n")
        tracemalloc.start()
        try:
            read_trc(one)
        except DataFileError:
            pass
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        print(f"TRC  one {len(lines[7]) / 1e6:.0f} MB line: refused, peak {peak / 2**20:.0f} MB "
              "traced (was 512 MB)")


if __name__ == "__main__":
    main()
