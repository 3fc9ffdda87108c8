"""Per-pose cost of the SE(3) primitives: numpy and numba backends against the references.

Usage::

    python benchmarks/bench_primitives.py              # one pose, then 1e3, 1e5, 1e6 poses
    python benchmarks/bench_primitives.py 1000 100000  # one pose, then the chosen sizes
    python benchmarks/bench_primitives.py 1            # one pose only

One pose (batch shape ()): dualkin (numpy and numba backends) against scipy's single
``RigidTransform`` and pytransform3d's single-transform functions
(``transform_from_exponential_coordinates``, ``exponential_coordinates_from_transform``,
``concat``, ``transform``, ``invert_transform``), µs per call, and the ratio to the faster of
the two (the target: ≤ 1).

For exp, log, compose, apply and inv, at each size: dualkin with the numpy backend and with the
numba backend (``dk.set_backend``), a hand-written single-thread numba kernel of the textbook
formulas (log and exp only: the yardstick of the issue's target), scipy's ``RigidTransform``,
pytransform3d's batch functions, and the memory floor: every input byte read once
(``np.add.reduce``) and every output byte written once into fresh arrays (``np.ones``) — the
traffic that any operation returning new arrays must at least make, as plain copies.  Figures
are ns per pose of CPU time, the best of 9 interleaved rounds (5 at 1e6; every function of a
row runs in each round, so all see the same load of a shared machine); the hand-written kernels
are checked against dualkin first.
"""

from __future__ import annotations

import math
import sys

import numba
import numpy as np
from _timing import argv_sizes, environment, fmt_ns, interleaved, table

import dualkin as dk
from dualkin import _backend


@numba.njit(cache=True, error_model="numpy")
def hand_exp(x, Q, t):  # pragma: no cover - compiled
    """A plain single-thread exp(ω + ε v) kernel (textbook Rodrigues + V, series near 0)."""
    for n in range(x.shape[0]):
        w0, w1, w2, v0, v1, v2 = x[n, 0], x[n, 1], x[n, 2], x[n, 3], x[n, 4], x[n, 5]
        th2 = w0 * w0 + w1 * w1 + w2 * w2
        th = math.sqrt(th2)
        if th < 1e-3:
            A = 1.0 - th2 / 6.0
            B = 0.5 - th2 / 24.0
            C = 1.0 / 6.0 - th2 / 120.0
        else:
            s, c = math.sin(th), math.cos(th)
            A = s / th
            B = (1.0 - c) / th2
            C = (th - s) / (th2 * th)
        for i in range(3):
            for j in range(3):
                Q[n, i, j] = 0.0
        Q[n, 0, 0] = 1.0 - B * (w1 * w1 + w2 * w2)
        Q[n, 1, 1] = 1.0 - B * (w0 * w0 + w2 * w2)
        Q[n, 2, 2] = 1.0 - B * (w0 * w0 + w1 * w1)
        Q[n, 0, 1] = B * w0 * w1 - A * w2
        Q[n, 1, 0] = B * w0 * w1 + A * w2
        Q[n, 0, 2] = B * w0 * w2 + A * w1
        Q[n, 2, 0] = B * w0 * w2 - A * w1
        Q[n, 1, 2] = B * w1 * w2 - A * w0
        Q[n, 2, 1] = B * w1 * w2 + A * w0
        c0 = w1 * v2 - w2 * v1
        c1 = w2 * v0 - w0 * v2
        c2 = w0 * v1 - w1 * v0
        d0 = w1 * c2 - w2 * c1
        d1 = w2 * c0 - w0 * c2
        d2 = w0 * c1 - w1 * c0
        t[n, 0] = v0 + B * c0 + C * d0
        t[n, 1] = v1 + B * c1 + C * d1
        t[n, 2] = v2 + B * c2 + C * d2


@numba.njit(cache=True, error_model="numpy")
def hand_log(Q, t, x):  # pragma: no cover - compiled
    """A plain single-thread log kernel (atan2 angle, vee axis, symmetric part near π)."""
    for n in range(Q.shape[0]):
        c = 0.5 * (Q[n, 0, 0] + Q[n, 1, 1] + Q[n, 2, 2] - 1.0)
        c = min(max(c, -1.0), 1.0)
        a0 = 0.5 * (Q[n, 2, 1] - Q[n, 1, 2])
        a1 = 0.5 * (Q[n, 0, 2] - Q[n, 2, 0])
        a2 = 0.5 * (Q[n, 1, 0] - Q[n, 0, 1])
        s = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        th = math.atan2(s, c)
        if c > -0.9:
            f = th / s if s > 0 else 1.0
            w0, w1, w2 = a0 * f, a1 * f, a2 * f
        else:
            d0, d1, d2 = Q[n, 0, 0] - c, Q[n, 1, 1] - c, Q[n, 2, 2] - c
            if d0 >= d1 and d0 >= d2:
                u0, u1, u2 = d0, 0.5 * (Q[n, 0, 1] + Q[n, 1, 0]), 0.5 * (Q[n, 0, 2] + Q[n, 2, 0])
            elif d1 >= d2:
                u0, u1, u2 = 0.5 * (Q[n, 0, 1] + Q[n, 1, 0]), d1, 0.5 * (Q[n, 1, 2] + Q[n, 2, 1])
            else:
                u0, u1, u2 = 0.5 * (Q[n, 0, 2] + Q[n, 2, 0]), 0.5 * (Q[n, 1, 2] + Q[n, 2, 1]), d2
            f = th / math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
            if u0 * a0 + u1 * a1 + u2 * a2 < 0:
                f = -f
            w0, w1, w2 = u0 * f, u1 * f, u2 * f
        if th < 0.05:
            k = 1.0 / 12.0 + th * th / 720.0
        else:
            k = (1.0 - 0.5 * th * math.cos(0.5 * th) / math.sin(0.5 * th)) / (th * th)
        r0, r1, r2 = t[n, 0], t[n, 1], t[n, 2]
        c0 = w1 * r2 - w2 * r1
        c1 = w2 * r0 - w0 * r2
        c2 = w0 * r1 - w1 * r0
        x[n, 0], x[n, 1], x[n, 2] = w0, w1, w2
        x[n, 3] = r0 - 0.5 * c0 + k * (w1 * c2 - w2 * c1)
        x[n, 4] = r1 - 0.5 * c1 + k * (w2 * c0 - w0 * c2)
        x[n, 5] = r2 - 0.5 * c2 + k * (w0 * c1 - w1 * c0)


def run(n: int) -> list[list[str]]:
    import pytransform3d.trajectories as ptr
    from scipy.spatial.transform import RigidTransform

    R = dk.Displacement.random(0, n)
    B = dk.Displacement.random(1, n)
    psi = R.log()
    x = np.ascontiguousarray(np.concatenate([psi.real, psi.dual], axis=-1))
    p = np.random.default_rng(2).standard_normal((n, 3))
    T, TB = R.as_matrix(), B.as_matrix()
    ra, rb = RigidTransform.from_matrix(T), RigidTransform.from_matrix(TB)
    dq = R.as_dual_quaternion()
    Qo, to, xo = np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 6))
    Qc, tc = np.ascontiguousarray(R.rotation), np.ascontiguousarray(R.translation)
    QBc, tBc = np.ascontiguousarray(B.rotation), np.ascontiguousarray(B.translation)
    hand_exp(x, Qo, to)
    np.testing.assert_allclose(Qo, dk.Displacement.exp(psi).rotation, atol=1e-12)
    hand_log(Qc, tc, xo)
    np.testing.assert_allclose(xo, x, atol=1e-9)

    def hexp() -> None:
        hand_exp(x, np.empty((n, 3, 3)), np.empty((n, 3)))

    def hlog() -> None:
        hand_log(Qc, tc, np.empty((n, 6)))

    def numba(f):  # the same call with the numba backend
        def g() -> None:
            _backend._state["backend"] = "numba"
            try:
                f()
            finally:
                _backend._state["backend"] = "numpy"
        return g

    def floor(inputs: tuple[np.ndarray, ...], outputs: tuple[tuple[int, ...], ...]):
        """Read every input byte once and write every output byte of fresh arrays once."""
        def f() -> None:
            for a in inputs:
                np.add.reduce(a.reshape(-1))
            for shape in outputs:
                np.ones(shape)
        return f

    Q3, V3 = (n, 3, 3), (n, 3)
    ops = {
        "exp": (lambda: dk.Displacement.exp(psi), hexp,
                lambda: RigidTransform.from_exp_coords(x),
                lambda: ptr.transforms_from_exponential_coordinates(x),
                floor((x,), (Q3, V3))),
        "log": (lambda: R.log(), hlog, lambda: ra.as_exp_coords(),
                lambda: ptr.exponential_coordinates_from_transforms(T),
                floor((Qc, tc), (V3, V3))),
        "compose": (lambda: R @ B, None, lambda: ra * rb,
                    lambda: ptr.concat_many_to_many(TB, T),
                    floor((Qc, tc, QBc, tBc), (Q3, V3))),
        "apply": (lambda: R.apply(p), None, lambda: ra.apply(p),
                  lambda: ptr.batch_dq_prod_vector(dq, p),
                  floor((Qc, tc, p), (V3,))),
        "inv": (lambda: R.inv(), None, lambda: ra.inv(), None,
                floor((Qc, tc), (Q3, V3))),
    }
    dk.set_backend("numba")  # compiled and loaded before timing
    for f_dk, *_ in ops.values():
        f_dk()
    dk.set_backend("numpy")
    rows = []
    rounds = 5 if n >= 10**6 else 9
    for name, (f_dk, f_hand, f_sp, f_pt, f_floor) in ops.items():
        fns = {"numpy": f_dk, "numba": numba(f_dk), "scipy": f_sp, "floor": f_floor}
        if f_hand:
            fns["hand"] = f_hand
        if f_pt and n <= 10**6:
            fns["pt3d"] = f_pt
        t = interleaved(fns, rounds)
        per = 1.0 / n
        rows.append([
            f"{n:.0e}", name, fmt_ns(t["numpy"] * per), fmt_ns(t["numba"] * per),
            fmt_ns(t["hand"] * per) if "hand" in t else "—", fmt_ns(t["scipy"] * per),
            fmt_ns(t["pt3d"] * per) if "pt3d" in t else "—", fmt_ns(t["floor"] * per),
            f"{t['scipy'] / t['numpy']:.1f}×",
            (f"{t['numba'] / t['hand']:.2f}× hand" if "hand" in t
             else f"{t['numba'] / t['floor']:.2f}× floor"),
        ])
    return rows


def run_single(rounds: int = 9) -> list[list[str]]:
    """One pose (batch shape ()): µs per call of each operation, ours against the peers'
    single-transform functions, and ours / the faster peer (the issue's target: ≤ 1)."""
    import pytransform3d.transformations as pt
    from scipy.spatial.transform import RigidTransform

    R, B = dk.Displacement.random(0), dk.Displacement.random(1)
    psi = R.log()
    x = np.concatenate([psi.real, psi.dual])
    p = np.array([0.3, -1.2, 2.0])
    ph = np.append(p, 1.0)
    T, TB = R.as_matrix(), B.as_matrix()
    ra, rb = RigidTransform.from_matrix(T), RigidTransform.from_matrix(TB)
    ops = {
        "exp": (lambda: dk.Displacement.exp(psi), lambda: RigidTransform.from_exp_coords(x),
                lambda: pt.transform_from_exponential_coordinates(x)),
        "log": (R.log, ra.as_exp_coords, lambda: pt.exponential_coordinates_from_transform(T)),
        "compose": (lambda: R @ B, lambda: ra * rb, lambda: pt.concat(TB, T)),
        "apply": (lambda: R.apply(p), lambda: ra.apply(p), lambda: pt.transform(T, ph)),
        "inv": (R.inv, ra.inv, lambda: pt.invert_transform(T)),
    }
    for f_dk, _, _ in ops.values():  # compile and load the kernels before timing
        _backend._state["backend"] = "numba"
        f_dk()
        _backend._state["backend"] = "numpy"

    def numba(f):
        def g() -> None:
            _backend._state["backend"] = "numba"
            try:
                f()
            finally:
                _backend._state["backend"] = "numpy"
        return g

    rows = []
    for name, (f_dk, f_sp, f_pt) in ops.items():
        t = interleaved({"numpy": f_dk, "numba": numba(f_dk), "scipy": f_sp, "pt3d": f_pt},
                        rounds, min_time=0.01)
        best = min(t["scipy"], t["pt3d"])
        rows.append([name, f"{t['numpy'] * 1e6:.2f}", f"{t['numba'] * 1e6:.2f}",
                     f"{t['scipy'] * 1e6:.2f}", f"{t['pt3d'] * 1e6:.2f}",
                     f"{t['numpy'] / best:.2f}", f"{t['numba'] / best:.2f}"])
    return rows


def main() -> None:
    args = sys.argv[1:]
    single_only = args == ["1"]
    print(environment())
    print(f"numba backend above {_backend.NUMBA_MIN_BATCH} poses; numpy chunks of "
          f"{_backend.CHUNK}; per-pose path below {_backend.SMALL_BATCH} poses")
    print("\none pose (batch shape ()), µs per call:")
    print(table(["op", "numpy", "numba", "scipy", "pt3d", "numpy / faster peer",
                 "numba / faster peer"], run_single()))
    if single_only:
        return
    sizes = argv_sizes([1000, 100000, 1000000])
    rows = []
    for n in sizes:
        rows += run(n)
    print("\nbatches, ns per pose:")
    print(table(["n", "op", "numpy", "numba", "hand numba", "scipy", "pt3d", "copy floor",
                 "scipy/numpy", "numba vs hand (or floor)"], rows))


if __name__ == "__main__":
    main()
