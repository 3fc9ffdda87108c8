"""Benchmark dualkin's SE(3) calculus (means, interpolation, Jacobians, covariances, dual
quaternions) against scipy and pytransform3d, and check the covariances by Monte Carlo.

Usage::

    python benchmarks/bench_se3.py                     # 1e3 and 1e5 poses, 1e5 Monte Carlo samples
    python benchmarks/bench_se3.py --sizes 1000 10000  # chosen sizes
    python benchmarks/bench_se3.py --quick             # 1e3 and 1e4, 3 repeats, 2e4 samples

What each row calls (outputs are checked against dualkin's on the first poses before timing;
see benchmarks/README.md):

- mean (bi-inv.): ``R.mean()`` | ``Rotation.mean()`` (rotation only; scipy's is the chordal mean)
- mean (chordal): ``R.mean(method="chordal")`` | ``Rotation.mean()``
- slerp: ``ScrewInterpolator(t, R)(tq)`` (build + evaluate) | ``Slerp(t, rot)(tq)``
- spline: ``ScrewInterpolator(t, R, kind="cubic")(tq)`` | ``RotationSpline(t, rot)(tq)``
- spline eval: evaluation only, both built beforehand
- left_jacobian: ``dk.kinematics.left_jacobian(psi)`` | ``transformations.left_jacobian_SE3`` per
  pose, scaled
- compose cov.: ``dk.kinematics.compose_covariance(..., second_order=True)`` |
  ``uncertainty.concat_globally_uncertain_transforms`` per pose, scaled
- dq product / dq power / dq sclerp: ``p * q``, ``q ** t``, ``p * (p.conjugate() * q) ** t`` |
  ``trajectories.batch_concatenate_dual_quaternions``, ``dual_quaternions_power``,
  ``dual_quaternions_sclerp``
- dq blend: ``DualQuaternion.blend(bones, w)`` for n vertices and 4 bones (no peer)
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import dualkin as dk

#: How many poses the per-pose loops run on (their time is scaled to n).
LOOP_SUBSET = 2000


def best_time(fn: Callable[[], Any], repeats: int, min_time: float = 0.02) -> float:
    """Best of ``repeats`` runs of the mean time of a call (a run lasts ≥ min_time)."""
    t0 = time.perf_counter()
    fn()
    once = time.perf_counter() - t0
    number = max(1, int(min_time / max(once, 1e-9)))
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def close(a: Any, b: Any, what: str, tol: float = 1e-9) -> None:
    err = float(np.max(np.abs(np.asarray(a) - np.asarray(b))))
    if not err <= tol:
        raise AssertionError(f"{what}: results differ by {err:.3g}")


def cluster(rng: np.random.Generator, n: int, spread: float) -> dk.Displacement:
    c = dk.Displacement.random(rng, (), translation_scale=2.0)
    return c @ dk.Displacement.exp(dk.DualVector(spread * rng.standard_normal((n, 3)),
                                                 rng.standard_normal((n, 3))))


def walk(rng: np.random.Generator, n: int, step: float) -> tuple[np.ndarray, dk.Displacement]:
    steps = dk.Displacement.exp(dk.DualVector(step / np.sqrt(3) * rng.standard_normal((n, 3)),
                                              0.1 * rng.standard_normal((n, 3))))
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 1.5, n - 1))])
    return t, steps.accumulate()


Row = tuple[str, float, float | None, float | None, str]


def run_size(n: int, repeats: int) -> list[Row]:
    import pytransform3d.trajectories as ptr
    import pytransform3d.transformations as pt
    import pytransform3d.uncertainty as pu
    from scipy.spatial.transform import Rotation, RotationSpline, Slerp

    rng = np.random.default_rng(0)
    k = min(n, 100)
    sub = min(n, LOOP_SUBSET)
    rows: list[Row] = []

    def row(name: str, f_dk: Callable[[], Any], f_sp: Callable[[], Any] | None,
            f_pt: Callable[[], Any] | None, note: str = "", pt_scale: float = 1.0) -> None:
        t_dk = best_time(f_dk, repeats)
        t_sp = best_time(f_sp, repeats) if f_sp else None
        t_pt = best_time(f_pt, repeats) * pt_scale if f_pt else None
        rows.append((name, t_dk, t_sp, t_pt, note))

    # means
    R = cluster(rng, n, 0.5)
    rot = Rotation.from_matrix(R.rotation)
    close(R.mean(method="chordal").rotation, rot.mean().as_matrix(), "chordal mean/scipy", 1e-10)
    row("mean (bi-inv.)", lambda: R.mean(), lambda: rot.mean(), None,
        "scipy: rotation only, chordal")
    row("mean (chordal)", lambda: R.mean(method="chordal"), lambda: rot.mean(), None,
        "scipy: rotation only")

    # interpolation: n keyframes, n query times
    t, K = walk(rng, n, 0.3)
    tq = np.sort(rng.uniform(t[0], t[-1], n))
    krot = Rotation.from_matrix(K.rotation)
    close(dk.ScrewInterpolator(t, K)(tq[:k]).rotation, Slerp(t, krot)(tq[:k]).as_matrix(),
          "slerp/scipy", 1e-12)
    spline = dk.ScrewInterpolator(t, K, kind="cubic")
    ref = RotationSpline(t, krot)
    close(spline(tq[:k]).rotation, ref(tq[:k]).as_matrix(), "spline/scipy", 1e-7)
    row("slerp", lambda: dk.ScrewInterpolator(t, K)(tq), lambda: Slerp(t, krot)(tq), None,
        "build + evaluate; scipy: rotation only")
    row("spline", lambda: dk.ScrewInterpolator(t, K, kind="cubic")(tq),
        lambda: RotationSpline(t, krot)(tq), None,
        "build + evaluate; scipy: rotation only, iterates to 1e-9 (dk: 1e-13)")
    row("spline eval", lambda: spline(tq), lambda: ref(tq), None, "evaluate only")

    # Jacobians
    x = np.concatenate([0.5 * rng.standard_normal((n, 3)), rng.standard_normal((n, 3))], -1)
    psi = dk.DualVector(x[:, :3], x[:, 3:])
    close(dk.kinematics.left_jacobian(psi[:k]).as_block_matrix(),
          [pt.left_jacobian_SE3(xi) for xi in x[:k]], "left_jacobian/pytransform3d", 1e-12)
    xs = x[:sub]
    row("left_jacobian", lambda: dk.kinematics.left_jacobian(psi), None,
        lambda: [pt.left_jacobian_SE3(xi) for xi in xs],
        f"pt3d: per pose on {sub}, ×{n / sub:g}", n / sub)

    # covariances
    A = dk.Displacement.random(rng, n)
    B = dk.Displacement.random(rng, n)
    S = 1e-4 * (np.eye(6) + 0.1 * np.ones((6, 6)))
    SA = np.broadcast_to(S, (n, 6, 6))
    TA, TB = A.as_matrix(), B.as_matrix()
    _, got = dk.kinematics.compose_covariance(A[:k], SA[:k], B[:k], SA[:k], second_order=True)
    close(got, [pu.concat_globally_uncertain_transforms(TB[i], S, TA[i], S)[1] for i in range(k)],
          "compose_covariance/pytransform3d", 1e-15)

    def pt_cov() -> None:
        for i in range(sub):
            pu.concat_globally_uncertain_transforms(TB[i], S, TA[i], S)

    row("compose cov.",
        lambda: dk.kinematics.compose_covariance(A, SA, B, SA, second_order=True), None,
        pt_cov, f"second order; pt3d: per pose on {sub}, ×{n / sub:g}", n / sub)

    # dual quaternions
    p = dk.DualQuaternion.from_displacement(A)
    q = dk.DualQuaternion.from_displacement(B)
    pa, qa = p.as_array(), q.as_array()
    s = rng.uniform(0, 1, n)
    close((p * q)[:k].as_array(), ptr.batch_concatenate_dual_quaternions(pa[:k], qa[:k]),
          "dq product/pytransform3d", 1e-13)
    close((q[:k] ** s[:k]).as_array(), ptr.dual_quaternions_power(qa[:k], s[:k]),
          "dq power/pytransform3d", 1e-12)
    close((p[:k] * (p[:k].conjugate() * q[:k]) ** s[:k]).as_array(),
          ptr.dual_quaternions_sclerp(pa[:k], qa[:k], s[:k]), "dq sclerp/pytransform3d", 1e-12)
    row("dq product", lambda: p * q, None,
        lambda: ptr.batch_concatenate_dual_quaternions(pa, qa))
    row("dq power", lambda: q**s, None, lambda: ptr.dual_quaternions_power(qa, s))
    row("dq sclerp", lambda: p * (p.conjugate() * q) ** s, None,
        lambda: ptr.dual_quaternions_sclerp(pa, qa, s))
    bones = p[:4]
    w = rng.dirichlet(np.ones(4), n)
    row("dq blend", lambda: dk.DualQuaternion.blend(bones, w), None, None,
        "DLB, 4 bones per vertex; no peer")
    return rows


def monte_carlo(n_samples: int, sigma: float = 0.02) -> list[tuple[str, float, float]]:
    """(case, relative Frobenius error, worst relative diagonal error) against Monte Carlo."""
    rng = np.random.default_rng(1)
    A = dk.Displacement.random(rng, (), translation_scale=1.0)
    B = dk.Displacement.random(rng, (), translation_scale=1.0)
    L = np.eye(6) + 0.3 * rng.standard_normal((6, 6))
    C = L @ L.T
    d = np.sqrt(np.diag(C))
    SA = sigma**2 * C / np.outer(d, d)
    SB = SA[::-1, ::-1].copy()

    def draw(S: np.ndarray) -> dk.Displacement:
        return dk.Displacement.from_exp_coords(rng.multivariate_normal(np.zeros(6), S, n_samples))

    def mc(X: dk.Displacement) -> np.ndarray:
        x = X.as_exp_coords()
        return x.T @ x / n_samples

    def err(S: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
        return (float(np.linalg.norm(S - ref) / np.linalg.norm(ref)),
                float(np.max(np.abs(np.diag(S) / np.diag(ref) - 1))))

    out = []
    ref = mc((draw(SA) @ A) @ (draw(SB) @ B) @ (A @ B).inv())
    for so in (False, True):
        _, S = dk.kinematics.compose_covariance(A, SA, B, SB, second_order=so)
        out.append((f"compose, {'second' if so else 'first'} order, σ = {sigma:g}", *err(S, ref)))
    _, Si = dk.kinematics.invert_covariance(A, SA)
    out.append((f"invert (exact), σ = {sigma:g}", *err(Si, mc((draw(SA) @ A).inv() @ A))))
    return out


def fmt_time(t: float | None) -> str:
    if t is None:
        return "—"
    for unit, f in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6)):
        if t >= f:
            return f"{t / f:.3g} {unit}"
    return f"{t / 1e-9:.3g} ns"


def fmt_ratio(t: float | None, ref: float) -> str:
    return "—" if t is None else f"{t / ref:.2f}×"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=None,
                    help="batch sizes (default 1000 100000)")
    ap.add_argument("--quick", action="store_true", help="sizes 1000 and 10000, 3 repeats")
    ap.add_argument("--repeats", type=int, default=None, help="repeats per timing (best is kept)")
    ap.add_argument("--samples", type=int, default=None,
                    help="Monte Carlo samples of the covariance check (default 100000)")
    args = ap.parse_args(argv)
    sizes = args.sizes or ([1000, 10000] if args.quick else [1000, 100000])
    samples = args.samples or (20000 if args.quick else 100000)
    import pytransform3d
    import scipy

    print(f"dualkin {dk.__version__}, numpy {np.__version__}, scipy {scipy.__version__}, "
          f"pytransform3d {pytransform3d.__version__}, Python {platform.python_version()}, "
          f"{platform.machine()}")
    header = (f"| {'n':>8s} | {'operation':14s} | {'dualkin':>9s} | {'scipy':>9s} | "
              f"{'pt3d':>9s} | {'scipy/dk':>8s} | {'pt3d/dk':>8s} | note |")
    print(header)
    print("|" + "|".join("-" * len(c) for c in header.split("|")[1:-1]) + "|")
    t_start = time.perf_counter()
    for n in sizes:
        reps = args.repeats or (3 if args.quick else 5)
        for name, t_dk, t_sp, t_pt, note in run_size(n, reps):
            print(f"| {n:8d} | {name:14s} | {fmt_time(t_dk):>9s} | {fmt_time(t_sp):>9s} | "
                  f"{fmt_time(t_pt):>9s} | {fmt_ratio(t_sp, t_dk):>8s} | "
                  f"{fmt_ratio(t_pt, t_dk):>8s} | {note} |")
            sys.stdout.flush()
    print(f"\nCovariances against Monte Carlo ({samples} samples):\n")
    print("| case | relative Frobenius error | worst relative diagonal error |")
    print("|---|---|---|")
    for case, fro, diag in monte_carlo(samples):
        print(f"| {case} | {100 * fro:.2f} % | {100 * diag:.2f} % |")
    print(f"\ntimes per call, best of repeats; ratio = other/dualkin (> 1: dualkin faster); "
          f"total {time.perf_counter() - t_start:.1f} s")


if __name__ == "__main__":
    main()
