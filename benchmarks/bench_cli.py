"""``dualkin axes`` end to end, this tree against a previous release, side by side.

Usage::

    git worktree add /tmp/dualkin-old 320d782        # the release to compare with
    python benchmarks/bench_cli.py --old /tmp/dualkin-old 10000 30000 100000

Writes a simulated elbow trial (8 markers, 100 Hz, 0.5 mm noise, one gap) as a TRC file per
size, then runs ``python -m dualkin axes FILE --segment 'ForearmR*' --reference 'ArmR*' -o
out.csv`` (defaults: finite helical axes, bootstrap of 20 replicates) with this tree's
``src`` and with the old tree's ``src`` on PYTHONPATH, each in a fresh process, alternately,
best of ``--repeats``.  Reports the CPU time (user + system) and the peak resident memory of the
process; the
outputs' per-frame tables are checked to agree.  ``--backend numba`` also times this tree
with ``DUALKIN_BACKEND=numba``.
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from _timing import environment, table

HERE = Path(__file__).resolve().parents[1]


def write_trc(path: Path, n_frames: int) -> None:
    sys.path.insert(0, str(HERE / "src"))
    from dualkin.demo import simulate_joint

    demo = simulate_joint(n_frames=n_frames, seed=3, cycles=max(2.0, n_frames / 600))
    m = demo.markers
    pts = np.asarray(m.points)
    T, n = pts.shape[:2]
    head = [
        "\t".join(["PathFileType", "4", "(X/Y/Z)", path.name]),
        "\t".join(["DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units",
                   "OrigDataRate", "OrigDataStartFrame", "OrigNumFrames"]),
        "\t".join(str(v) for v in [m.rate, m.rate, T, n, "mm", m.rate, 1, T]),
        "\t".join(["Frame#", "Time", *[c for lab in m.labels for c in (lab, "", "")]]),
        "\t".join(["", "", *[f"{a}{i + 1}" for i in range(n) for a in "XYZ"]]),
        "",
    ]
    cells = np.where(np.isnan(pts), "", np.char.mod("%.5f", pts)).reshape(T, -1)
    rows = ["\t".join([str(k + 1), f"{k / m.rate:.5f}", *r]) for k, r in enumerate(cells)]
    path.write_text("\n".join(head + rows) + "\n")


#: Runs ``python -m dualkin ARGS`` and writes the process's own peak RSS (VmHWM, in kB) to
#: stderr at exit.  (Not getrusage: Linux keeps ru_maxrss across exec, so a child started by a
#: big parent reports the parent's size.)
_WRAPPER = ("import atexit, runpy, sys\n"
            "def _hwm():\n"
            "    for line in open('/proc/self/status'):\n"
            "        if line.startswith('VmHWM:'):\n"
            "            print('maxrss', line.split()[1], file=sys.stderr)\n"
            "atexit.register(_hwm)\n"
            "sys.argv = ['dualkin', *sys.argv[1:]]\n"
            "runpy.run_module('dualkin', run_name='__main__')\n")


def run(src: Path, trc: Path, out: Path, env_extra: dict[str, str]) -> tuple[float, float]:
    """(CPU seconds, peak RSS MB) of one ``dualkin axes`` run (user + system time of the process:
    on a shared machine, waiting for a core does not count)."""
    env = {**os.environ, "PYTHONPATH": str(src), **env_extra}
    cmd = [sys.executable, "-c", _WRAPPER, "axes", str(trc), "--segment", "ForearmR*",
           "--reference", "ArmR*", "-o", str(out), "--force"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    cpu = usage.ru_utime + usage.ru_stime
    err = proc.stderr.read().decode() if proc.stderr else ""
    if status != 0:
        raise RuntimeError(f"{cmd} failed: {err}")
    rss = [float(line.split()[1]) for line in err.splitlines() if line.startswith("maxrss ")]
    return cpu, rss[-1] / 1024.0


def columns(path: Path) -> dict[str, np.ndarray]:
    with path.open() as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("sizes", nargs="*", type=lambda s: int(float(s)),
                    default=[10000, 30000, 100000])
    ap.add_argument("--old", type=Path, required=True, help="a worktree of the old release")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--backend", choices=("numpy", "numba"), default="numpy")
    args = ap.parse_args()
    print(environment())
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            trc = Path(tmp) / f"trial{n}.trc"
            write_trc(trc, n)
            new_out, old_out = Path(tmp) / "new.csv", Path(tmp) / "old.csv"
            variants = {"new": (HERE / "src", new_out, {}),
                        "old": (args.old / "src", old_out, {})}
            if args.backend == "numba":
                variants["new+numba"] = (HERE / "src", Path(tmp) / "nb.csv",
                                         {"DUALKIN_BACKEND": "numba"})
            best = {k: (np.inf, 0.0) for k in variants}
            for _ in range(args.repeats):
                for k, (src, out, env) in variants.items():
                    w, m = run(src, trc, out, env)
                    best[k] = (min(best[k][0], w), max(best[k][1], m))
            a, b = columns(new_out), columns(old_out)
            for k in ("dir_x", "dir_y", "dir_z", "angle_deg"):
                ok = np.isfinite(a[k]) & np.isfinite(b[k])
                assert np.allclose(a[k][ok], b[k][ok], atol=1e-9), k
            row = [f"{n:.0e}", f"{best['old'][0]:.2f} s", f"{best['new'][0]:.2f} s",
                   f"{best['old'][0] / best['new'][0]:.1f}×", f"{best['old'][1]:.0f} MB",
                   f"{best['new'][1]:.0f} MB"]
            if "new+numba" in best:
                row += [f"{best['new+numba'][0]:.2f} s",
                        f"{best['old'][0] / best['new+numba'][0]:.1f}×"]
            rows.append(row)
            print(rows[-1], flush=True)
    header = ["frames", "old (320d782)", "this tree", "speed-up", "old peak RSS",
              "this tree peak RSS"]
    if args.backend == "numba":
        header += ["this tree, numba", "speed-up, numba"]
    print(table(header, rows))


if __name__ == "__main__":
    main()
