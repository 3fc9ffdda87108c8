"""
Hand-eye calibration: conventions, uncertainty, degeneracy, outliers
====================================================================

A camera on a gripper, simulated stations with a known answer
(:func:`dualkin.demo.simulate_hand_eye`): the calibration and its 95 % bounds, the same
stations in millimetres, a SCARA-like robot whose motions cannot determine the camera's
height, spoiled stations left out by ``robust=True``, and the eye-to-hand set-up.  Run it
with ``python examples/plot_07_hand_eye_tour.py`` (a few seconds); every number it prints is
compared with the truth of the simulation.
"""

from __future__ import annotations

import warnings

import numpy as np

import dualkin as dk
from dualkin.demo import simulate_hand_eye


def errors(true: dk.Displacement, est: dk.Displacement) -> tuple[float, float]:
    """Rotation error (deg) and translation error (mm) of an estimate of X."""
    xi = (true @ est.inv()).as_exp_coords()
    dt = np.asarray(true.translation) - np.asarray(est.translation)
    return float(np.degrees(np.linalg.norm(xi[:3]))), float(1e3 * np.linalg.norm(dt))


def main() -> None:
    # 1. a camera on the gripper, 20 stations, 0.5° / 1 mm of noise on every pose
    data = simulate_hand_eye(20, seed=2)
    res = dk.calibrate_hand_eye(data.robot, data.camera)   # gripper2base, target2cam
    print(res.summary("m"))
    rot, trans = errors(data.X, res.X)
    xi = (data.X @ res.X.inv()).as_exp_coords()
    inside = float(xi @ np.linalg.solve(res.X_covariance, xi)) < 12.59
    print(f"\ntruth: X is off by {rot:.3f} deg and {trans:.2f} mm; "
          f"inside the 95 % ellipsoid: {inside}")

    # 2. the same stations in millimetres: same rotation, translations × 1000
    mm = simulate_hand_eye(20, seed=2, scale=1000.0)
    res_mm = dk.calibrate_hand_eye(mm.robot, mm.camera)
    same = np.allclose(np.asarray(res_mm.X.rotation), np.asarray(res.X.rotation), atol=1e-9)
    print(f"in mm: same rotation {same}, translation "
          f"{np.round(np.asarray(res_mm.X.translation), 2)} mm")

    # 3. a SCARA-like robot: every rotation about the vertical
    planar = simulate_hand_eye(20, kind="planar", seed=3)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", dk.DegenerateMotionWarning)
        res_p = dk.calibrate_hand_eye(planar.robot, planar.camera)
    print(f"\nplanar motion: degenerate={res_p.degenerate}, {len(caught)} warning:")
    print("  " + str(caught[0].message))
    u = res_p.unobservable[0, 3:]
    dt = np.asarray(res_p.X.translation) - np.asarray(planar.X.translation)
    print(f"  in-plane translation error {1e3 * np.linalg.norm(dt - u * (u @ dt)):.2f} mm")

    # 4. 20 % of the stations spoiled: wrong images, late robot poses, mis-detections
    bad = simulate_hand_eye(25, outliers=0.2, seed=4)
    naive = dk.calibrate_hand_eye(bad.robot, bad.camera)
    robust = dk.calibrate_hand_eye(bad.robot, bad.camera, robust=True)
    found = int((~robust.inliers & bad.outliers).sum())
    print(f"\noutliers: {int(bad.outliers.sum())} spoiled, {found} found "
          f"({int((~robust.inliers & ~bad.outliers).sum())} good ones dropped); error of X "
          f"{errors(bad.X, naive.X)[0]:.2f} deg without, {errors(bad.X, robust.X)[0]:.2f} deg "
          "with robust=True")

    # 5. eye-to-hand: the camera fixed in the cell, the target on the gripper
    e2h = simulate_hand_eye(15, setup="eye-to-hand", seed=5)
    res_e = dk.calibrate_hand_eye(e2h.robot, e2h.camera, setup="eye-to-hand")
    print(f"\neye-to-hand: X = cam2base off by {errors(e2h.X, res_e.X)[0]:.3f} deg, "
          f"{errors(e2h.X, res_e.X)[1]:.2f} mm")


if __name__ == "__main__":
    main()
