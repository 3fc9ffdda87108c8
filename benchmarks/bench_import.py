"""Import cost: ``import dualkin`` beyond numpy's own import, and what it loads.

Run: ``python benchmarks/bench_import.py``.  Each figure is the best of N fresh interpreter
starts (the minimum filters out the noise of a shared machine); the target is ≤ 30 ms beyond
numpy, with no scipy, matplotlib, plotly, ezc3d, numba, pandas or dask loaded.
"""

from __future__ import annotations

import compileall
import os
import subprocess
import sys
import time

N = 20
HEAVY = ("scipy", "matplotlib", "plotly", "ezc3d", "numba", "pandas", "dask", "cv2")


#: Bytecode caches as a user's installation has them (a session may set PYTHONDONTWRITEBYTECODE,
#: which would time the compiler instead of the import).
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def best(code: str, n: int = N) -> float:
    out = float("inf")
    for _ in range(n):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True, env=ENV)
        out = min(out, time.perf_counter() - t0)
    return out


def main() -> None:
    import dualkin

    compileall.compile_dir(os.path.dirname(dualkin.__file__), quiet=1)
    base = best("pass")
    np_only = best("import numpy")
    for what in ("dualkin", "dualkin.io", "dualkin.cli"):
        t = best(f"import numpy, {what}")
        print(f"import {what:<12} {1e3 * (t - np_only):6.1f} ms beyond numpy "
              f"(numpy itself {1e3 * (np_only - base):.1f} ms)")
    code = ("import sys, dualkin, dualkin.cli; "
            f"print([m for m in {HEAVY!r} if m in sys.modules])")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True).stdout.strip()
    print(f"heavy modules loaded by import dualkin, dualkin.cli: {loaded}")


if __name__ == "__main__":
    main()
