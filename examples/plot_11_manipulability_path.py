"""
Manipulability along a path, and the singular configuration
===========================================================

Yoshikawa's manipulability √det(J Jᵀ) measures how far the joint lines of an arm are from
being linearly dependent. Along a path that stretches a UR5-like arm's elbow straight, it
falls to zero; ``singularity`` names the twist the arm then cannot produce.
"""

# %%
# The arm: a UR5 by its standard DH table
import numpy as np
from matplotlib.figure import Figure

import dualkin as dk

ur5 = dk.Chain.from_dh([[0, 0.089159, 0, np.pi / 2], [0, 0, -0.425, 0], [0, 0, -0.39225, 0],
                        [0, 0.10915, 0, np.pi / 2], [0, 0.09465, 0, -np.pi / 2],
                        [0, 0.0823, 0, 0]])

# %%
# The path: the elbow opens from -1.6 rad to 0 (stretched) while the wrist stays put
t = np.linspace(0.0, 1.0, 200)
q = np.zeros((200, 6))
q[:, 1] = -0.6
q[:, 2] = -1.6 * (1.0 - t)
q[:, 3] = -0.5
q[:, 4] = 1.0
m = ur5.manipulability(q)                    # (200,): batched
sv = ur5.jacobian(q, frame="hybrid").singular_values()
print(f"manipulability: {m[0]:.4f} at the start, {m[-1]:.1e} stretched")

# %%
# At the end the joint lines are dependent: the lost twist
s = ur5.singularity(q[-1])
print(s.describe())

# %%
fig = Figure(figsize=(7.5, 4.5))
ax = fig.add_subplot()
ax.plot(q[:, 2], m, lw=2, label="manipulability √det(J Jᵀ)")
ax.plot(q[:, 2], sv[:, -1], lw=1.5, ls="--", label="smallest singular value")
ax.set_xlabel("elbow angle q3 (rad)")
ax.set_ylabel("value")
ax.set_title("UR5: the elbow straightens, the joint lines become dependent")
ax.legend()
