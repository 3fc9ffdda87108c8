"""Hand-eye calibration: dualkin against every OpenCV solver on the same data.

Run ``python benchmarks/bench_handeye.py`` (about 3 minutes on 2 cores; ``--quick`` for a
short run, ``--trials N`` to change the number of trials).  Needs ``opencv-python-headless``.

Tables (Markdown, printed):

1. Accuracy: median rotation (deg) and translation (mm) errors of X over the trials, eye-in-hand
   stations of ``dualkin.demo.simulate_hand_eye`` (camera 0.4–0.8 m from the target, spread
   viewpoints), noise 0.5° / 1 mm per axis on every robot and camera pose (R ← exp(w̃)R,
   t ← t + e), N = 10, 20, 50: ``calibrate_hand_eye`` (maximum likelihood, noise estimated),
   its closed form (``method="dual-tensor"``), OpenCV's ``calibrateHandEye`` (TSAI, PARK,
   HORAUD, ANDREFF, DANIILIDIS) and ``calibrateRobotWorldHandEye`` (SHAH, LI), and the
   Cramér–Rao bound of the noise model (the median error an efficient estimator would have).
2. Degenerate and outlier sets: planar (SCARA-like) N = 20; 20 % spoiled stations N = 20, 50.
3. Coverage of the 95 % ellipsoid of ``X_covariance`` (noise given / estimated).
4. Timing (median of repeated calls, same data).
5. The real robot-arm + camera pair (``../shared/data/handeye``): clock offset, loop residuals
   of each solver, X with 95 % bounds.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
import warnings
from pathlib import Path

import numpy as np

import dualkin as dk
from dualkin.demo import simulate_hand_eye
from dualkin.estimate.handeye import closed_form, covariance, fit, inputs, model

try:
    import cv2
except ImportError:  # pragma: no cover
    sys.exit("bench_handeye.py needs OpenCV: pip install opencv-python-headless")

SIGMA_R, SIGMA_T = np.radians(0.5), 1e-3
#: robot rotation, robot translation, camera rotation, camera translation (rad, m)
PRECISE_ROBOT = (np.radians(0.02), 1e-4, np.radians(0.5), 1e-3)
HE_METHODS = {"TSAI": cv2.CALIB_HAND_EYE_TSAI, "PARK": cv2.CALIB_HAND_EYE_PARK,
              "HORAUD": cv2.CALIB_HAND_EYE_HORAUD, "ANDREFF": cv2.CALIB_HAND_EYE_ANDREFF,
              "DANIILIDIS": cv2.CALIB_HAND_EYE_DANIILIDIS}
RW_METHODS = {"SHAH": cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH, "LI": cv2.CALIB_ROBOT_WORLD_HAND_EYE_LI}
DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "handeye"


def opencv(G: dk.Displacement, C: dk.Displacement, name: str
           ) -> tuple[dk.Displacement, dk.Displacement | None]:
    """X (cam2gripper) and, for the robot-world solvers, Z (target2base) from OpenCV."""
    Gm, Cm = G.as_matrix(), C.as_matrix()
    if name in HE_METHODS:
        R, t = cv2.calibrateHandEye(list(Gm[:, :3, :3]), list(Gm[:, :3, 3:]),
                                    list(Cm[:, :3, :3]), list(Cm[:, :3, 3:]),
                                    method=HE_METHODS[name])
        return dk.Displacement.from_rotation_translation(R, t.ravel(), tol=1e-4), None
    Bm = G.inv().as_matrix()  # base2gripper; world = the target
    Rbw, tbw, Rgc, tgc = cv2.calibrateRobotWorldHandEye(
        list(Cm[:, :3, :3]), list(Cm[:, :3, 3:]), list(Bm[:, :3, :3]), list(Bm[:, :3, 3:]),
        method=RW_METHODS[name])
    X = dk.Displacement.from_rotation_translation(Rgc, tgc.ravel(), tol=1e-4).inv()
    Z = dk.Displacement.from_rotation_translation(Rbw, tbw.ravel(), tol=1e-4).inv()
    return X, Z


def errors(true: dk.Displacement, est: dk.Displacement, unit: float = 1e3) -> tuple[float, float]:
    xi = np.asarray((true @ est.inv()).as_exp_coords())
    return (float(np.degrees(np.linalg.norm(xi[:3]))),
            unit * float(np.linalg.norm(np.asarray(true.translation)
                                        - np.asarray(est.translation))))


def crb_median(d, rng: np.random.Generator, sigmas: tuple[float, ...] | None = None
               ) -> tuple[float, float]:
    """Median errors of an efficient estimator: the inverse Fisher information at the truth."""
    RG, tG = inputs._as_rt(d.robot_true, "robot")
    RC, tC = inputs._as_rt(d.camera_true, "camera")
    n = len(RG)
    p = model._Problem(RG, tG, RC, tC, model._identity_maps(n), model._identity_maps(n))
    # robot rotation, robot translation, camera rotation, camera translation
    var = np.square(sigmas if sigmas is not None else (SIGMA_R, SIGMA_T, SIGMA_R, SIGMA_T))
    RX, tX = np.asarray(d.X.rotation), np.asarray(d.X.translation)
    H = fit._information(p, RX, tX, np.asarray(d.Z.rotation), np.asarray(d.Z.translation), var,
                        None)
    C = np.linalg.inv(H)[:6, :6]
    z = rng.standard_normal((4000, 6)) @ np.linalg.cholesky(C).T
    dt = z[:, 3:] + np.cross(z[:, :3], tX)          # δt = v + ω × t
    return (float(np.median(np.degrees(np.linalg.norm(z[:, :3], axis=1)))),
            float(np.median(1e3 * np.linalg.norm(dt, axis=1))))


def quiet(fn, *a, **k):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", dk.DegenerateMotionWarning)
        return fn(*a, **k)


def accuracy_medians(trials: int, n: int, closed_form: bool = True,
                     sigmas: tuple[float, ...] | None = None, **geometry
                     ) -> dict[str, np.ndarray]:
    """Median (rotation deg, translation mm) errors of X per solver over seeded trials."""
    names = ["dualkin (ML)", *(["dualkin closed form"] if closed_form else []), *HE_METHODS,
             *RW_METHODS, "Cramér–Rao bound"]
    rows: dict[str, list] = {k: [] for k in names}
    rng = np.random.default_rng(0)
    for k in range(trials):
        noise = {} if sigmas is None else {"rotation_sigma": (sigmas[0], sigmas[2]),
                                           "translation_sigma": (sigmas[1], sigmas[3])}
        d = simulate_hand_eye(n, seed=1000 * n + k, **noise, **geometry)
        res = quiet(dk.calibrate_hand_eye, d.robot, d.camera)
        rows["dualkin (ML)"].append(errors(d.X, res.X))
        if closed_form:
            cf = quiet(dk.calibrate_hand_eye, d.robot, d.camera, method="dual-tensor")
            rows["dualkin closed form"].append(errors(d.X, cf.X))
        for m in (*HE_METHODS, *RW_METHODS):
            rows[m].append(errors(d.X, opencv(d.robot, d.camera, m)[0]))
        rows["Cramér–Rao bound"].append(crb_median(d, rng, sigmas))
    return {k: np.median(v, axis=0) for k, v in rows.items()}


def table_accuracy(trials: int, sizes: list[int], sigmas: tuple[float, ...] | None = None
                   ) -> list[str]:
    med = {n: accuracy_medians(trials, n, sigmas=sigmas) for n in sizes}
    names = list(med[sizes[0]])
    out = ["| method | " + " | ".join(f"N = {n}: rot (deg) / trans (mm)" for n in sizes) + " |",
           "|---|" + "---|" * len(sizes)]
    best = {n: np.min([med[n][m] for m in (*HE_METHODS, *RW_METHODS)], axis=0) for n in sizes}
    for name in names:
        cells = [f"{med[n][name][0]:.3f} / {med[n][name][1]:.2f}" for n in sizes]
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    cells = []
    for n in sizes:
        gain = 100 * (1 - med[n]["dualkin (ML)"] / best[n])
        cells.append(f"{gain[0]:.0f} % / {gain[1]:.0f} %")
    out.append("| dualkin below OpenCV's best (per column) | " + " | ".join(cells) + " |")
    cells = []
    for n in sizes:
        ml, cr = med[n]["dualkin (ML)"], med[n]["Cramér–Rao bound"]
        cells.append(f"{ml[0] / cr[0]:.2f} / {ml[1] / cr[1]:.2f}")
    out.append("| dualkin / Cramér–Rao bound | " + " | ".join(cells) + " |")
    return out


#: Station geometries of the sweep: (viewpoint spread, camera–target distance range in m).
GEOMETRIES = [(0.25, (0.4, 0.8)), (0.5, (0.4, 0.8)), (1.0, (0.4, 0.8)), (0.5, (1.0, 2.0))]


def table_geometry(trials: int, sizes: list[int]) -> list[str]:
    """How far below OpenCV's best an efficient estimator lands depends on the stations."""
    out = ["| viewpoint spread (median tilt) | distance (m) | N "
           "| OpenCV best: rot (deg) / trans (mm) | dualkin | Cramér–Rao bound "
           "| dualkin below OpenCV's best | OpenCV's best / bound |",
           "|---|---|---|---|---|---|---|---|"]
    for spread, dist in GEOMETRIES:
        tilt = np.degrees(np.arctan(spread * np.sqrt(2 * np.log(2))))
        for n in sizes:
            med = accuracy_medians(trials, n, closed_form=False, spread=spread, distance=dist)
            cv = {m: med[m] for m in (*HE_METHODS, *RW_METHODS)}
            best = np.min(list(cv.values()), axis=0)
            who = [min(cv, key=lambda m, i=i: cv[m][i]) for i in (0, 1)]
            ml, cr = med["dualkin (ML)"], med["Cramér–Rao bound"]
            gain = 100 * (1 - ml / best)
            out.append(f"| {spread} ({tilt:.0f}°) | {dist[0]}–{dist[1]} | {n} | "
                       f"{best[0]:.3f} ({who[0]}) / {best[1]:.2f} ({who[1]}) | "
                       f"{ml[0]:.3f} / {ml[1]:.2f} | {cr[0]:.3f} / {cr[1]:.2f} | "
                       f"{gain[0]:.0f} % / {gain[1]:.0f} % | "
                       f"{best[0] / cr[0]:.2f} / {best[1] / cr[1]:.2f} |")
    return out


def table_special(trials: int) -> list[str]:
    out = ["| set | solver | flagged | rot (deg) | trans (mm) | outliers found "
           "| good ones dropped |",
           "|---|---|---|---|---|---|---|"]
    # planar
    flags, ours, ocv = [], [], {m: [] for m in (*HE_METHODS, *RW_METHODS)}
    broken = {m: 0 for m in ocv}
    for k in range(trials):
        d = simulate_hand_eye(20, kind="planar", seed=5000 + k)
        res = quiet(dk.calibrate_hand_eye, d.robot, d.camera)
        flags.append(res.degenerate)
        u = res.unobservable[0, 3:] if res.degenerate else np.zeros(3)
        dt = np.asarray(res.X.translation) - np.asarray(d.X.translation)
        ours.append((errors(d.X, res.X)[0], 1e3 * np.linalg.norm(dt - u * (u @ dt))))
        for m in ocv:
            try:
                ocv[m].append(errors(d.X, opencv(d.robot, d.camera, m)[0]))
            except (cv2.error, dk.NotOrthogonalError):  # e.g. a reflection returned
                ocv[m].append((np.nan, np.nan))
                broken[m] += 1
    med = np.median(ours, axis=0)
    out.append(f"| planar N = 20 | dualkin | {np.mean(flags):.0%} | {med[0]:.3f} | {med[1]:.2f} "
               "(in-plane) | | |")
    for m, e in ocv.items():
        med = np.nanmedian(e, axis=0) if broken[m] < len(e) else (np.nan, np.nan)
        note = f" ({broken[m]} of {len(e)} not a rotation)" if broken[m] else ""
        out.append(f"| planar N = 20 | {m}{note} | — | {med[0]:.2f} | {med[1]:.1f} (full) | | |")
    # outliers
    for n in (20, 50):
        clean, rob, naive, found, dropped, oracle = [], [], [], [], [], []
        ocvb = {m: [] for m in (*HE_METHODS, *RW_METHODS)}
        for k in range(4 * trials):  # a ratio of two medians needs more trials
            d = simulate_hand_eye(n, outliers=0.2, seed=7000 + k)
            c = simulate_hand_eye(n, seed=7000 + k)  # the same stations before spoiling
            clean.append(errors(c.X, quiet(dk.calibrate_hand_eye, c.robot, c.camera).X))
            r = quiet(dk.calibrate_hand_eye, d.robot, d.camera, robust=True)
            rob.append(errors(d.X, r.X))
            naive.append(errors(d.X, quiet(dk.calibrate_hand_eye, d.robot, d.camera).X))
            good = ~d.outliers
            oracle.append(errors(d.X, quiet(dk.calibrate_hand_eye, d.robot[good],
                                            d.camera[good]).X))
            found.append(np.mean(~r.inliers[d.outliers]))
            dropped.append(np.mean(~r.inliers[~d.outliers]))
            for m in ocvb:
                ocvb[m].append(errors(d.X, opencv(d.robot, d.camera, m)[0]))
        mc, mr, mn, mo = (np.median(x, axis=0) for x in (clean, rob, naive, oracle))
        out.append(f"| 20 % outliers N = {n} | dualkin, clean data | | {mc[0]:.3f} | {mc[1]:.2f} "
                   "| | |")
        out.append(f"| 20 % outliers N = {n} | dualkin robust=True | | {mr[0]:.3f} | {mr[1]:.2f} | "
                   f"{np.mean(found):.0%} | {np.mean(dropped):.1%} |")
        out.append(f"| 20 % outliers N = {n} | robust / clean | | {mr[0] / mc[0]:.2f}× | "
                   f"{mr[1] / mc[1]:.2f}× | | |")
        out.append(f"| 20 % outliers N = {n} | only the good stations (oracle) / clean | | "
                   f"{mo[0] / mc[0]:.2f}× | {mo[1] / mc[1]:.2f}× | | |")
        out.append(f"| 20 % outliers N = {n} | dualkin robust=False | | {mn[0]:.2f} | {mn[1]:.1f} "
                   "| | |")
        bm = min(ocvb, key=lambda m: float(np.median(ocvb[m], axis=0)[0]))
        mb = np.median(ocvb[bm], axis=0)
        out.append(f"| 20 % outliers N = {n} | OpenCV best ({bm}) | | {mb[0]:.2f} | {mb[1]:.1f} "
                   "| | |")
    return out


def table_coverage(trials: int, sizes: list[int]) -> list[str]:
    q = model._CHI2_6_95
    out = ["| N | noise given | noise estimated | precise robot, noise estimated |",
           "|---|---|---|---|"]
    precise = {"rotation_sigma": (PRECISE_ROBOT[0], PRECISE_ROBOT[2]),
               "translation_sigma": (PRECISE_ROBOT[1], PRECISE_ROBOT[3])}
    for n in sizes:
        g, e, pr = [], [], []
        for k in range(trials):
            d = simulate_hand_eye(n, seed=9000 + 100 * n + k)
            dp = simulate_hand_eye(n, seed=9000 + 100 * n + k, **precise)
            for lst, dd, kw in ((g, d, {"rotation_sigma": SIGMA_R, "translation_sigma": SIGMA_T}),
                                (e, d, {}), (pr, dp, {})):
                r = quiet(dk.calibrate_hand_eye, dd.robot, dd.camera, **kw)
                xi = np.asarray((dd.X @ r.X.inv()).as_exp_coords())
                lst.append(float(xi @ np.linalg.solve(r.X_covariance, xi)) < q)
        out.append(f"| {n} | {np.mean(g):.1%} | {np.mean(e):.1%} | {np.mean(pr):.1%} |")
    return out


def table_timing(sizes: list[int], repeats: int) -> list[str]:
    out = ["| N | dualkin (default) | dualkin closed form | PARK | TSAI | DANIILIDIS | SHAH |",
           "|---|---|---|---|---|---|---|"]
    for n in sizes:
        d = simulate_hand_eye(n, seed=11)
        G, C = d.robot, d.camera
        fns = {
            "ml": lambda G=G, C=C: dk.calibrate_hand_eye(G, C),
            "cf": lambda G=G, C=C: dk.calibrate_hand_eye(G, C, method="dual-tensor"),
            "PARK": lambda G=G, C=C: opencv(G, C, "PARK"),
            "TSAI": lambda G=G, C=C: opencv(G, C, "TSAI"),
            "DANIILIDIS": lambda G=G, C=C: opencv(G, C, "DANIILIDIS"),
            "SHAH": lambda G=G, C=C: opencv(G, C, "SHAH"),
        }
        cells = []
        for f in fns.values():
            f()
            ts = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                f()
                ts.append(time.perf_counter() - t0)
            cells.append(f"{1e3 * np.median(ts):.2f} ms")
        out.append(f"| {n} | " + " | ".join(cells) + " |")
    return out


def _load(path: Path) -> tuple[np.ndarray, dk.Displacement]:
    rows = np.loadtxt(path, delimiter=",")
    return rows[:, 0], dk.Displacement.from_quaternion_translation(rows[:, 4:8], rows[:, 1:4],
                                                                  scalar_first=False)


def correlated_stream(seed: int, m: int = 200, rho: float = 0.97
                      ) -> tuple[dk.Displacement, dk.Displacement, dk.Displacement]:
    """The stream of dualkin.estimate.handeye.demo.simulate_correlated_stream."""
    from dualkin.estimate.handeye.demo import simulate_correlated_stream

    return simulate_correlated_stream(seed, m, rho)


def table_stream_coverage(trials: int) -> list[str]:
    """Coverage of the 95 % ellipsoid for stations from a stream with correlated errors."""
    out = ["| ρ (per station) | block-dispersion (default) | autocorrelation sandwich alone |",
           "|---|---|---|"]
    for rho in (0.9, 0.97):
        cols = []
        for block in (True, False):
            old = covariance.BLOCK_MIN_STATIONS
            if not block:
                covariance.BLOCK_MIN_STATIONS = 10 ** 9
            hits = []
            try:
                for k in range(trials):
                    X, G, C = correlated_stream(k, rho=rho)
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        r = dk.calibrate_hand_eye(G, C)
                    xi = np.asarray((X @ r.X.inv()).as_exp_coords())
                    hits.append(float(xi @ np.linalg.solve(r.X_covariance, xi)) < model._CHI2_6_95)
            finally:
                covariance.BLOCK_MIN_STATIONS = old
            cols.append(f"{100 * np.mean(hits):.0f} %")
        out.append(f"| {rho} | {cols[0]} | {cols[1]} |")
    return out


def table_real() -> list[str]:
    r = DATA / "robot_arm_complete_bag_color_and_ir_base_link_sr300_hinge.csv"
    c = DATA / "robot_arm_complete_bag_color_and_ir_target_ir.csv"
    if not (r.exists() and c.exists()):
        return [f"(real pair not found in {DATA})"]
    ta, H = _load(r)
    tb, E = _load(c)
    al = dk.align_streams(ta, H, tb, E)
    G, C = al.a, al.b.inv()
    out = [f"clock offset (camera + offset = robot): {1e3 * al.offset:.1f} ms ± "
           f"{1e3 * al.offset_std:.1f} ms, angular-speed correlation {al.correlation:.3f}, "
           f"{len(al.times)} stations", "",
           "| solver | loop rotation RMS (deg) | loop translation RMS (mm) | X translation (mm) |",
           "|---|---|---|---|"]

    def loops(X: dk.Displacement, Z: dk.Displacement | None
              ) -> tuple[float, float, dk.Displacement]:
        Zs = G @ X @ C
        if Z is None:  # the best Z for this X: chordal mean rotation, mean translation
            RZ = closed_form._mean_rotation(np.asarray(Zs.rotation))
            Z = dk.Displacement.from_rotation_translation(RZ, np.asarray(Zs.translation).mean(0))
        E_ = Z.inv() @ Zs
        xi = np.asarray(E_.as_exp_coords())
        rot = np.degrees(np.sqrt(np.mean(np.sum(xi[:, :3] ** 2, axis=1))))
        tr = 1e3 * np.sqrt(np.mean(np.sum(np.asarray(E_.translation) ** 2, axis=1)))
        return rot, tr, X

    res = dk.calibrate_hand_eye(G, C)
    rows = {"dualkin (ML)": loops(res.X, res.Z)}
    rob = dk.calibrate_hand_eye(G, C, robust=True)
    rows["dualkin robust=True"] = loops(rob.X, rob.Z)
    for m in (*HE_METHODS, *RW_METHODS):
        X, Z = opencv(G, C, m)
        rows[m] = loops(X, Z)
    for name, (rr, tt, X) in rows.items():
        t = 1e3 * np.asarray(X.translation)
        out.append(f"| {name} | {rr:.3f} | {tt:.2f} | ({t[0]:.2f}, {t[1]:.2f}, {t[2]:.2f}) |")
    rot, trans = res.bounds()
    t = 1e3 * np.asarray(res.X.translation)
    out += ["", f"X (cam2gripper) translation ({t[0]:.2f}, {t[1]:.2f}, {t[2]:.2f}) mm ± "
            f"({', '.join(f'{1e3 * b:.2f}' for b in trans)}) mm (95 %), rotation ± "
            f"({', '.join(f'{np.degrees(b):.3f}' for b in rot)}) deg (95 %); covariance: "
            f"{res.covariance_method} (block dispersion "
            f"{', '.join(f'{v:.1f}' for v in res.block_dispersion)} for 4, 8, 16 blocks)"]
    n = len(G)
    for label, sl in (("even stations", slice(0, n, 2)), ("odd stations", slice(1, n, 2)),
                      ("first half", slice(0, n // 2)), ("second half", slice(n // 2, n))):
        h = dk.calibrate_hand_eye(G[sl], C[sl])
        xi = np.asarray((h.X @ res.X.inv()).as_exp_coords())
        dt = 1e3 * (np.asarray(h.X.translation) - np.asarray(res.X.translation))
        ok = np.all(np.abs(xi[:3]) <= rot) and np.all(np.abs(dt) <= 1e3 * trans)
        hr, ht = h.bounds()
        own = np.all(np.abs(xi[:3]) <= hr) and np.all(np.abs(dt) <= 1e3 * ht)
        maha = float(xi @ np.linalg.solve(res.X_covariance, xi))  # 95 %: <= 12.59
        out.append(f"* {label}: ΔX rotation ({', '.join(f'{np.degrees(v):.3f}' for v in xi[:3])})"
                   f" deg, translation ({', '.join(f'{v:.2f}' for v in dt)}) mm; its own bounds "
                   f"± ({', '.join(f'{np.degrees(b):.3f}' for b in hr)}) deg, "
                   f"({', '.join(f'{1e3 * b:.2f}' for b in ht)}) mm — "
                   f"{'within' if own else 'outside'} its own 95 % bounds, "
                   f"{'within' if ok else 'outside'} those of all stations (per axis), "
                   f"ellipsoid of all stations ξᵀC⁻¹ξ = {maha:.2f}")
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=50)
    ap.add_argument("--quick", action="store_true", help="10 trials, fewer timing repeats")
    args = ap.parse_args(argv)
    trials = 10 if args.quick else args.trials
    print(f"dualkin {dk.__version__}, numpy {np.__version__}, OpenCV {cv2.__version__}, "
          f"Python {platform.python_version()}, {platform.machine()}, {trials} trials\n")
    t0 = time.perf_counter()
    print("### Accuracy (median errors of X; 0.5° / 1 mm per axis on every pose)\n")
    print("\n".join(table_accuracy(trials, [10, 20, 50])) + "\n")
    print("### Accuracy with a precise robot (0.02° / 0.1 mm) and a noisy camera "
          "(0.5° / 1 mm)\n")
    print("\n".join(table_accuracy(trials, [10, 20, 50], PRECISE_ROBOT)) + "\n")
    print("### Accuracy over station geometries (median errors of X)\n")
    print("\n".join(table_geometry(trials, [10, 20, 50])) + "\n")
    print("### Degenerate motions and outliers\n")
    print("\n".join(table_special(trials)) + "\n")
    print("### Coverage of the 95 % ellipsoid of X_covariance\n")
    print("\n".join(table_coverage(max(trials, 100) if not args.quick else 20, [10, 20, 50]))
          + "\n")
    print("### Coverage for stations from a stream with correlated errors (N = 200)\n")
    print("\n".join(table_stream_coverage(20 if args.quick else 100)) + "\n")
    print("### Timing (median of repeated calls)\n")
    print("\n".join(table_timing([10, 20, 50, 200], 5 if args.quick else 15)) + "\n")
    print("### Real robot arm + camera (ETH ASL), all common times as stations\n")
    print("\n".join(table_real()) + "\n")
    print(f"(total {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
