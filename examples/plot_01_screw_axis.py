"""
Screw axis of a displacement
============================

Every rigid displacement is a rotation about a line followed by a slide along the same
line (Mozzi–Chasles). Here we build a displacement from a 4×4 matrix, read its screw
parameters, and draw the helical path that the screw motion gives each point of a body.
"""

# %%
# A displacement from a homogeneous matrix
# ----------------------------------------
# A quarter turn about the vertical line through (0.5, 0.5, 0), with a slide of 2
# along it.
import numpy as np
from matplotlib.figure import Figure

import dualkin as dk

T = np.array([[0.0, -1.0, 0.0, 1.0],
              [1.0, 0.0, 0.0, 0.0],
              [0.0, 0.0, 1.0, 2.0],
              [0.0, 0.0, 0.0, 1.0]])
R = dk.Displacement.from_matrix(T)
s = R.screw()
print("direction ", s.direction)
print("point     ", s.point, "(the axis point closest to the origin)")
print(f"angle      {np.degrees(s.angle):.1f} deg, slide {s.slide:.3f}, "
      f"pitch {s.pitch:.4f} per rad")

# %%
# The screw motion: R(t) = exp(t log R)
# -------------------------------------
# ``R.power(t)`` follows the screw from the identity (t = 0) to R (t = 1): every point
# moves on a helix about the axis, and points on the axis only slide.
body = np.array([[1.0, 0.0, 0.0], [1.5, 0.0, 0.0], [1.0, 0.4, 0.0], [1.0, 0.0, 0.3]])
t = np.linspace(0.0, 1.0, 60)
paths = R.power(t)[:, None].apply(body)          # (60, 4, 3)

fig = Figure(figsize=(7.0, 6.0))
ax = fig.add_subplot(projection="3d")
for j in range(len(body)):
    ax.plot(*paths[:, j].T, color="0.5", lw=1)
for k, colour in ((0, "C0"), (-1, "C2")):
    tri = paths[k][[0, 1, 2, 0, 3, 1]]
    ax.plot(*tri.T, color=colour, lw=2, label="body at t = 0" if k == 0 else "body at t = 1")
axis = s.point + np.linspace(-0.5, 2.5, 2)[:, None] * s.direction
ax.plot(*axis.T, color="C3", lw=3, label="screw axis")
ax.set_xlabel("x"), ax.set_ylabel("y"), ax.set_zlabel("z")
ax.set_xlim(0.0, 1.7), ax.set_ylim(-0.2, 1.5), ax.set_zlim(-0.5, 2.5)
ax.set_box_aspect((1.7, 1.7, 3.0))
ax.legend(loc="upper left")
ax.set_title(f"{np.degrees(s.angle):.0f}° about the axis, {s.slide:.1f} along it")

# %%
# The singular cases are exact
# ----------------------------
# A half turn has an axis with a deterministic sign and no NaN; a pure translation has an
# infinite pitch; a tiny rotation keeps its (far away) axis rather than being rounded to a
# translation.
half = dk.Displacement.from_rotation_translation(np.diag([1.0, -1.0, -1.0]), [3.0, 0.0, 0.0])
slide = dk.Displacement.from_rotation_translation(np.eye(3), [0.0, 0.0, 5.0])
tiny = dk.Displacement.exp(dk.DualVector([0.0, 0.0, 1e-9], [1e-3, 0.0, 0.0]))
for name, D in (("half turn", half), ("translation", slide), ("1e-9 rad", tiny)):
    sc = D.screw()
    print(f"{name:12s} angle {sc.angle:.3e}  slide {sc.slide:.3g}  pitch {sc.pitch:.3g}"
          f"  point {np.array2string(sc.point, precision=3)}")
