"""
A Panda reaching: FK, IK within the joint limits, the joint lines
=================================================================

A 7-joint Franka Panda described by its (modified) Denavit–Hartenberg table, as a chain of
joint screws. We solve the inverse kinematics of a straight reach of the hand — every pose
at once, in one batched call, each solution within the joint limits — and draw the arm at a
few of them with its joint axes as lines (the columns of the spatial Jacobian).
"""

# %%
# The arm
# -------
# Franka's table (Craig's convention: row i holds α_{i-1}, a_{i-1}, d_i, θ_i) and its
# joint limits; ``Chain.from_dh`` takes rows (θ, d, a, α).
import numpy as np
from matplotlib.figure import Figure

import dualkin as dk

table = [[0, 0.333, 0, 0], [0, 0, 0, -np.pi / 2], [0, 0.316, 0, np.pi / 2],
         [0, 0, 0.0825, np.pi / 2], [0, 0.384, -0.0825, -np.pi / 2], [0, 0, 0, np.pi / 2],
         [0, 0, 0.088, np.pi / 2]]
limits = [[-2.8973, 2.8973], [-1.7628, 1.7628], [-2.8973, 2.8973], [-3.0718, -0.0698],
          [-2.8973, 2.8973], [-0.0175, 3.7525], [-2.8973, 2.8973]]
panda = dk.Chain.from_dh(table, convention="modified", limits=limits)
print(panda)
q_ready = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
start = panda.fk(q_ready)
print("hand at the ready pose:", start.translation.round(4))

# %%
# A straight reach, solved all at once
# ------------------------------------
# 25 poses from the ready pose to a point 35 cm ahead and 20 cm lower, the hand keeping
# its orientation. Each target is solved from the previous solution's neighbourhood
# (``q0``); random restarts within the limits take over where that fails.
s = np.linspace(0.0, 1.0, 25)
goal = start.translation + np.array([0.25, 0.25, -0.2])
targets = dk.Displacement.from_rotation_translation(
    np.broadcast_to(start.rotation, (25, 3, 3)),
    start.translation + s[:, None] * (goal - start.translation))
sol = panda.ik(targets, q0=q_ready, seed=0)
print(sol.summary())
print("largest position error:", f"{sol.position_error.max():.2e} m")
lo, hi = panda.limits.T
print("every solution within the limits:", bool(np.all((sol.q >= lo) & (sol.q <= hi))))

# %%
# An unreachable target says so
# -----------------------------
far = dk.Displacement.from_rotation_translation(start.rotation, [1.5, 0.0, 0.5])
miss = panda.ik(far, seed=0)
print(bool(miss.success), "-", miss.reason.item())
print(f"closest: {miss.position_error.item():.3f} m away")

# %%
# The arm and its joint lines
# ---------------------------
# ``fk(q, links=True)`` gives every link frame; the spatial Jacobian's columns are the
# joint axes as unit lines u + ε p × u, drawn through their point closest to each joint.
fig = Figure(figsize=(7.5, 6.5))
ax = fig.add_subplot(projection="3d")
for k, colour in zip((0, 12, 24), ("C0", "C1", "C2"), strict=True):
    frames = panda.fk(sol.q[k], links=True)
    pts = np.vstack([[0.0, 0.0, 0.0], frames.translation])
    ax.plot(*pts.T, "-o", color=colour, lw=2, ms=3, label=f"pose {k}")
    J = panda.jacobian(sol.q[k])
    for i in range(panda.dof):
        u = J.real[i]
        origin = frames.translation[i - 1] if i else np.zeros(3)
        on_line = np.cross(u, J.dual[i])  # the line's point closest to the base origin
        foot = on_line + np.dot(origin - on_line, u) * u  # ... and closest to the joint
        seg = np.stack([foot - 0.08 * u, foot + 0.08 * u])
        ax.plot(*seg.T, color=colour, lw=1, alpha=0.6)
ax.plot(*targets.translation.T, "k--", lw=1, label="hand path")
ax.set_xlabel("x (m)"), ax.set_ylabel("y (m)"), ax.set_zlabel("z (m)")
ax.legend(loc="upper left")
ax.set_title("Panda reaching: links and joint lines")
