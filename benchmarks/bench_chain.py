"""Serial chains (issue 22): FK, Jacobians and IK of dualkin against Pinocchio and the
Robotics Toolbox, in one run, printing the ratios of the issue's targets.

* FK and FK + Jacobian at N = 1e4 configurations of the Panda (example-robot-data's URDF,
  ``panda_link0`` → ``panda_hand_tcp``): ``Chain.fk`` / ``Chain.jacobian(q, "hybrid")`` with
  the numpy and the numba backends against a Python loop over Pinocchio's
  ``forwardKinematics`` + ``updateFramePlacement`` / ``computeFrameJacobian``
  (LOCAL_WORLD_ALIGNED), and rtb's batched ``fkine`` of its own Panda (ERobot);
* one configuration: the same calls once (numba and numpy) against Pinocchio's single call;
* IK on ``--targets`` random reachable targets within the joint limits: one batched
  ``Chain.ik`` call with the defaults (numba and numpy; time per target = total / N), the
  numba kernel timed target by target (median, p95), against rtb's C++ ``ik_LM`` at
  ``tol=1e-10`` with ``joint_limits=True`` on its Panda (its own random in-limit targets: rtb's
  Panda model is not the example-robot-data URDF) — every success re-checked from FK.

Times are CPU times of this process (``benchmarks/_timing.py``), best of ``--repeats``.
Usage::

    python benchmarks/bench_chain.py                  # ~1 min
    python benchmarks/bench_chain.py --n 2000 --targets 100 --repeats 2   # quick look
"""

from __future__ import annotations

import argparse
import glob
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import best_time, table

import dualkin as dk


def _robots() -> Path:
    for p in [*sys.path, sys.prefix]:
        hits = glob.glob(str(Path(p) / "**/example-robot-data/robots"), recursive=True)
        if hits:
            return Path(hits[0])
    raise SystemExit("bench_chain: example-robot-data is not installed")


def _random_q(chain: dk.Chain, rng: np.random.Generator, n: int) -> np.ndarray:
    lo = np.where(np.isfinite(chain.limits[:, 0]), chain.limits[:, 0], -np.pi)
    hi = np.where(np.isfinite(chain.limits[:, 1]), chain.limits[:, 1], np.pi)
    return lo + (hi - lo) * rng.random((n, chain.dof))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--targets", type=int, default=500)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()

    import pinocchio as pin
    import roboticstoolbox as rtb

    path = _robots() / "panda_description/urdf/panda.urdf"
    chain = dk.Chain.from_urdf(path, base="panda_link0", tip="panda_hand_tcp")
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    fid = model.getFrameId("panda_hand_tcp")
    rng = np.random.default_rng(0)
    q = _random_q(chain, rng, args.n)
    qp = np.zeros((args.n, model.nq))
    qp[:, :7] = q
    rep = args.repeats

    def pin_fk() -> None:
        for x in qp:
            pin.forwardKinematics(model, data, x)
            pin.updateFramePlacement(model, data, fid)

    def pin_frames() -> None:  # every frame's placement (the usual call for a frame pose)
        for x in qp:
            pin.framesForwardKinematics(model, data, x)

    def pin_jac() -> None:
        for x in qp:
            pin.computeFrameJacobian(model, data, x, fid, pin.LOCAL_WORLD_ALIGNED)

    robot = rtb.models.Panda()
    rtb_q = np.clip(q, robot.qlim[0], robot.qlim[1])
    x0 = qp[0]

    backend_of: dict[str, str] = {}  # the backend each dualkin contender runs with

    def dk_call(backend: str, key: str, fn: Any) -> Any:
        backend_of[key] = backend
        return fn

    contenders: dict[str, Any] = {
        "pin_fk": pin_fk, "pin_frames": pin_frames, "pin_jac": pin_jac,
        "pin_one": lambda: (pin.forwardKinematics(model, data, x0),
                            pin.updateFramePlacement(model, data, fid)),
        "pin_one_jac": lambda: pin.computeFrameJacobian(model, data, x0, fid,
                                                        pin.LOCAL_WORLD_ALIGNED),
        "rtb_fk": lambda: robot.fkine(rtb_q),
    }
    for backend in ("numpy", "numba"):
        dk.set_backend(backend)
        chain.fk(q[:10])
        chain.jacobian(q[:10], "hybrid")
        chain.fk(q[0])
        chain.jacobian(q[0], "hybrid")
        q0 = q[0].copy()  # one configuration, as Pinocchio's x0
        for key, fn in ((f"{backend}_fk", lambda: chain.fk(q)),
                        (f"{backend}_jac", lambda: chain.jacobian(q, "hybrid")),
                        (f"{backend}_one", lambda q0=q0: chain.fk(q0)),
                        (f"{backend}_one_jac", lambda q0=q0: chain.jacobian(q0, "hybrid"))):
            contenders[key] = dk_call(backend, key, fn)
    best = {k: np.inf for k in contenders}
    for _ in range(rep):  # interleaved rounds: the machine's load hits every contender alike
        for k, fn in contenders.items():
            if k in backend_of:  # set once per timing, not inside the timed calls
                dk.set_backend(backend_of[k])  # type: ignore[arg-type]
            best[k] = min(best[k], best_time(fn, 1, min_time=0.05))
    per = {k: v / (args.n if not k.endswith(("one", "one_jac")) else 1) for k, v in best.items()}
    t_pin_fk, t_pin_jac, t_rtb_fk = per["pin_fk"], per["pin_jac"], per["rtb_fk"]
    t_pin_one, t_pin_one_jac = per["pin_one"], per["pin_one_jac"]
    res = {b: {"fk": per[f"{b}_fk"], "jac": per[f"{b}_jac"], "one": per[f"{b}_one"],
               "one_jac": per[f"{b}_one_jac"]} for b in ("numpy", "numba")}
    dk.set_backend("numpy")
    us = 1e6
    t_pin_frames = per["pin_frames"]
    print(f"## FK and Jacobian, Panda, N = {args.n} (µs per configuration)\n")
    print("Pinocchio loops: FK = `forwardKinematics` + `updateFramePlacement` (the tip frame "
          "only), or `framesForwardKinematics` (every frame); Jacobian = "
          "`computeFrameJacobian` (it runs the FK).\n")
    rows = []
    for name, key, ref, target in (("fk", "fk", t_pin_fk, (0.6, 0.3)),
                                   ("jacobian", "jac", t_pin_jac, (1.0, 0.5))):
        for i, backend in enumerate(("numpy", "numba")):
            t = res[backend][key]
            alt = (f"{t_pin_frames * us:.2f} ({t / t_pin_frames:.2f}×)" if name == "fk"
                   else "")
            rows.append([name, backend, f"{t * us:.2f}", f"{ref * us:.2f}",
                         f"**{t / ref:.2f}×**", alt, f"≤ {target[i]}×"])
    rows.append(["fk", "rtb fkine (batched, SE3 objects)", f"{t_rtb_fk * us:.2f}",
                 f"{t_pin_fk * us:.2f}", f"{t_rtb_fk / t_pin_fk:.2f}×", "", ""])
    print(table(["op", "dualkin backend", "µs", "Pinocchio loop µs", "ratio",
                 "framesForwardKinematics loop µs (ratio)", "target"], rows))
    print("\n## One configuration (µs per call)\n")
    rows = []
    for key, ref, name in (("one", t_pin_one, "fk"), ("one_jac", t_pin_one_jac, "jacobian")):
        for backend, target in (("numba", "≤ 6×"), ("numpy", "≤ 100×")):
            t = res[backend][key]
            rows.append([name, backend, f"{t * us:.2f}", f"{ref * us:.2f}",
                         f"**{t / ref:.1f}×**", target if name == "fk" else ""])
    print(table(["op", "dualkin backend", "µs", "Pinocchio µs", "ratio", "target"], rows))

    # ----------------------------------------------------------------- IK
    N = args.targets
    goals = chain.fk(_random_q(chain, np.random.default_rng(1), N))
    ik_rows = []
    out: dict[str, tuple[float, ...]] = {}
    for backend in ("numba", "numpy"):
        dk.set_backend(backend)
        chain.ik(goals[:2], seed=0)
        t0 = time.process_time()
        sol = chain.ik(goals, seed=0)
        total = time.process_time() - t0
        T = chain.fk(sol.q)
        perr = np.linalg.norm(T.translation - goals.translation, axis=-1)
        lo, hi = chain.limits.T
        inside = bool(np.all((sol.q >= lo) & (sol.q <= hi)))
        honest = bool(np.all(perr[sol.success] <= 1e-4))
        out[backend] = (total / N, float(sol.success.mean()), inside, honest)
    dk.set_backend("numba")
    from dualkin import _numba_chain
    from dualkin.kinematics import ik as ikmod

    lim = chain.limits
    starts = lim[:, 0] + (lim[:, 1] - lim[:, 0]) * np.random.default_rng(0).random(
        (51, N, chain.dof))
    Qt = np.ascontiguousarray(goals.rotation)
    pt = np.ascontiguousarray(goals.translation)
    tol6 = np.array([1e-3] * 3 + [1e-4] * 3)
    per = []
    bad = np.zeros(1, dtype=bool)
    for i in range(N):
        s = np.ascontiguousarray(starts[:, i:i + 1])
        t0 = time.perf_counter()
        _numba_chain.ik(chain, Qt[i:i + 1], pt[i:i + 1], s, lim, np.ones(6), tol6, 100,
                        ikmod.STALL_ITERATIONS, ikmod.POLISH_STEPS, ikmod.POLISH_GAIN,
                        ikmod.LAMBDA_MIN, bad)
        per.append(time.perf_counter() - t0)
    dk.set_backend("numpy")
    per_a = np.array(per)
    r_goals = robot.fkine(robot.qlim[0] + (robot.qlim[1] - robot.qlim[0])
                          * np.random.default_rng(2).random((N, 7)))
    r_times, r_ok = [], 0
    for k in range(N):
        t0 = time.perf_counter()
        s = robot.ik_LM(r_goals[k], tol=1e-10, joint_limits=True)
        r_times.append(time.perf_counter() - t0)
        if s.success:
            qi = np.asarray(s.q)
            inside = np.all((qi >= robot.qlim[0] - 1e-12) & (qi <= robot.qlim[1] + 1e-12))
            err = np.linalg.norm(robot.fkine(qi).t - r_goals[k].t)
            r_ok += bool(inside and err <= 1e-4)
    rt = np.array(r_times)
    med, p95 = float(np.median(rt)), float(np.percentile(rt, 95))
    print(f"\n## IK, {N} random reachable in-limit Panda targets (ms per target)\n")
    for backend in ("numba", "numpy"):
        t, ok, inside, honest = out[backend]
        ik_rows.append([f"dualkin {backend}, one batched call (total / N)", f"{ok:.1%}",
                        f"{t * 1e3:.3f}", "", "", f"**{t / med:.2f}×**",
                        f"in limits: {inside}, no false success: {honest}"])
    ik_rows.append(["dualkin numba kernel, target by target", "", f"{per_a.mean() * 1e3:.3f}",
                    f"{np.median(per_a) * 1e3:.3f}", f"{np.percentile(per_a, 95) * 1e3:.3f}",
                    f"**{np.median(per_a) / med:.2f}×** (p95 "
                    f"{np.percentile(per_a, 95) / p95:.2f}×)", "median ≤ 0.5×, p95 ≤ 1×"])
    ik_rows.append(["rtb ik_LM (C++), tol 1e-10, joint_limits", f"{r_ok / N:.1%}",
                    f"{rt.mean() * 1e3:.3f}", f"{med * 1e3:.3f}", f"{p95 * 1e3:.3f}", "1×",
                    "wall time per call"])
    print(table(["solver", "success", "mean", "median", "p95", "vs rtb median", "note"],
                ik_rows))


if __name__ == "__main__":
    main()
