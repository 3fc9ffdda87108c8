"""The marker fit: dualkin (numpy and numba backends) against one batched SVD and scipy.

Usage::

    python benchmarks/bench_fit.py              # 1e3 and 1e5 frames, 4 markers
    python benchmarks/bench_fit.py 100000 1000000

Per size: ``fit_displacement(template, frames)`` (the whole fit: validity, collinearity,
pose, residuals) with each backend; one ``np.linalg.svd`` of the (N, 3, 3) cross-covariances
(the core of any Kabsch fit, without the rest); and scipy's ``Rotation.align_vectors`` (one
frame a call, timed on 2000 frames and scaled).  The rotations are checked equal first;
dualkin and the SVD are timed in interleaved rounds (best of 7), so they see the same load.
"""

from __future__ import annotations

import numpy as np
from _timing import argv_sizes, best_time, environment, interleaved, table

import dualkin as dk


def run(n: int, m: int = 4) -> list[list[str]]:
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(0)
    R = dk.Displacement.random(1, n, translation_scale=100.0)
    tpl = rng.standard_normal((m, 3)) * 50.0
    p1 = R[:, None].apply(tpl) + 0.5 * rng.standard_normal((n, m, 3))
    x0 = tpl - tpl.mean(0)
    x1 = p1 - p1.mean(1, keepdims=True)
    H = np.einsum("ni,tnj->tij", x0, x1)
    fit = dk.fit_displacement(tpl, p1)
    k = min(n, 2000)
    for i in range(0, k, 97):
        rot, _ = Rotation.align_vectors(x1[i], x0)
        np.testing.assert_allclose(rot.as_matrix(), fit.displacement.rotation[i], atol=1e-10)
    from dualkin import _backend

    def with_numba() -> None:
        _backend._state["backend"] = "numba"
        try:
            dk.fit_displacement(tpl, p1)
        finally:
            _backend._state["backend"] = "numpy"

    dk.set_backend("numba")
    dk.fit_displacement(tpl, p1)  # compiled / loaded before timing
    dk.set_backend("numpy")
    t = interleaved({"numpy": lambda: dk.fit_displacement(tpl, p1), "numba": with_numba,
                     "svd": lambda: np.linalg.svd(H)}, 7)
    t_np, t_nb, t_svd = t["numpy"], t["numba"], t["svd"]

    def scipy_loop() -> None:
        for i in range(k):
            Rotation.align_vectors(x1[i], x0)

    t_sp = best_time(scipy_loop, 3) * n / k
    us = 1e6 / n
    return [[f"{n:.0e}", f"{t_np * us:.3g}", f"{t_nb * us:.3g}", f"{t_svd * us:.3g}",
             f"{t_sp * us:.3g}", f"{t_np / t_svd:.2f}", f"{t_nb / t_svd:.2f}"]]


def main() -> None:
    print(environment())
    rows = []
    for n in argv_sizes([1000, 100000]):
        rows += run(n)
    print(table(["frames (4 markers)", "dualkin numpy µs/frame", "dualkin numba µs/frame",
                 "one batched SVD µs/frame", "scipy align_vectors µs/frame",
                 "numpy / SVD", "numba / SVD"], rows))


if __name__ == "__main__":
    main()
