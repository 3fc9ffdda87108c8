"""
Hand-eye calibration with its uncertainty
=========================================

A camera is fixed on a robot's gripper ("eye in hand") and looks at a calibration target
fixed in the robot's world. At each station i the robot reports the gripper's pose in its
base frame, Gᵢ (gripper → base), and the camera reports the target's pose, Cᵢ
(target → camera). Two transforms are unknown and constant: X, the camera in the gripper
frame, and Z, the target in the base frame; every station closes the loop

    base ← target  =  Gᵢ X Cᵢ  =  Z.

Between two stations the relative motions Aᵢ = Gᵢ⁻¹ Gᵢ₊₁ of the gripper and
Bᵢ = Cᵢ Cᵢ₊₁⁻¹ of the camera are the same screw seen from two frames, so they have the
same dual angle (rotation and slide) — a cheap consistency test of the data — and X maps
the screw axes of one onto the other (AX = XB).

The calibration itself is :func:`dualkin.calibrate_hand_eye`; this page shows its result
and the 95 % bounds of X when the installed dualkin provides it.
"""

# %%
# Simulated stations
# ------------------
# 20 stations, noise 0.5° and 1 mm on every robot and camera pose.
import numpy as np
from matplotlib.figure import Figure

import dualkin as dk

rng = np.random.default_rng(11)
N = 20
X_true = dk.Displacement.from_exp_coords([0.1, -0.2, 1.4, 30.0, -45.0, 80.0])   # mm
Z_true = dk.Displacement.from_exp_coords([0.0, 0.3, -0.5, 900.0, 150.0, 40.0])


def noisy(P, deg=0.5, mm=1.0):
    w = rng.normal(0.0, np.radians(deg), (len(P), 3))
    noise = dk.Displacement.from_rotation_translation(
        dk.Displacement.exp(dk.DualVector(w, 0.0)).rotation, rng.normal(0.0, mm, (len(P), 3)))
    return noise @ P


# gripper poses spread around a working point 400 mm in front of the target
w = rng.normal(0.0, 0.5, (N, 3))
G = dk.Displacement.from_rotation_translation(
    dk.Displacement.exp(dk.DualVector(w, 0.0)).rotation,
    [600.0, 100.0, 400.0] + rng.normal(0.0, 120.0, (N, 3)))
C = X_true.inv() @ G.inv() @ Z_true          # target → camera, exactly
G_meas, C_meas = noisy(G), noisy(C)

# %%
# The screw invariants agree
# --------------------------
# Consecutive relative motions: A = G₁⁻¹ G₂ (gripper), B = C₁ C₂⁻¹ (camera); with
# A X = X B their dual angles are equal, up to the noise.
A = G_meas[:-1].inv() @ G_meas[1:]
B = C_meas[:-1] @ C_meas[1:].inv()
sa, sb = A.screw(), B.screw()
fig = Figure(figsize=(9.0, 3.6))
ax1, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
ax1.plot(np.degrees(sa.angle), np.degrees(sb.angle), "o")
ax1.axline((0, 0), slope=1, color="0.6", lw=1)
ax1.set_xlabel("rotation of A [deg]"), ax1.set_ylabel("rotation of B [deg]")
ax2.plot(sa.translation, sb.translation, "o", color="C1")
ax2.axline((0, 0), slope=1, color="0.6", lw=1)
ax2.set_xlabel("slide of A [mm]"), ax2.set_ylabel("slide of B [mm]")
fig.suptitle("each motion pair has one dual angle: rotation and slide agree")
fig.tight_layout()
print(f"rotation mismatch {np.degrees(np.abs(sa.angle - sb.angle)).mean():.2f} deg (mean), "
      f"slide mismatch {np.abs(sa.translation - sb.translation).mean():.2f} mm")

# %%
# The calibration
# ---------------
# ``res.X_covariance`` is the (6, 6) covariance of ξ = log(X_true X̂⁻¹), written
# (rotation, translation); its diagonal gives 95 % bounds per axis.
res = dk.calibrate_hand_eye(G_meas, C_meas, setup="eye-in-hand")
xi = (X_true @ res.X.inv()).log()
err = np.concatenate([xi.real, xi.dual])
sd = np.sqrt(np.diag(res.X_covariance))
print(f"rotation error of X {np.degrees(np.linalg.norm(xi.real)):.3f} deg, "
      f"translation error {np.linalg.norm(res.X.translation - X_true.translation):.2f} mm")
fig_x = Figure(figsize=(9.0, 3.6))
bx1, bx2 = fig_x.add_subplot(1, 2, 1), fig_x.add_subplot(1, 2, 2)
names = ["x", "y", "z"]
bx1.errorbar(names, np.degrees(err[:3]), yerr=1.96 * np.degrees(sd[:3]), fmt="o", capsize=4)
bx1.axhline(0.0, color="0.6", lw=1)
bx1.set_ylabel("rotation error of X [deg]")
bx2.errorbar(names, err[3:], yerr=1.96 * sd[3:], fmt="o", color="C1", capsize=4)
bx2.axhline(0.0, color="0.6", lw=1)
bx2.set_ylabel("translation error of X [mm]")
fig_x.suptitle("errors of X with their 95 % bounds")
fig_x.tight_layout()
fig_r = Figure(figsize=(9.0, 3.0))
r1 = fig_r.add_subplot()
r1.bar(np.arange(N), np.degrees(res.rotation_residuals), color="C0")
r1.set_xlabel("station"), r1.set_ylabel("loop rotation residual [deg]")
fig_r.tight_layout()
