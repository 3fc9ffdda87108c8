"""
Screw interpolation through keyframes
=====================================

Between two poses, screw linear interpolation (ScLERP) follows the screw motion that takes
one to the other: a constant twist, a rotation about one line with a proportional slide
along it. Through several keyframes, piecewise ScLERP gives a path that passes through
every keyframe, continuous but with a kink at each one.
"""

# %%
# Keyframes
# ---------
import numpy as np
from matplotlib.figure import Figure

import dualkin as dk

key_times = np.array([0.0, 1.0, 2.0, 3.0])
keys = dk.Displacement.from_exp_coords([
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 1.2, 2.0, 1.0, 0.5],
    [0.6, 0.0, 2.0, 3.0, 3.0, 1.5],
    [0.6, 0.8, 2.6, 2.0, 5.0, 1.0],
])
keys = keys.accumulate(axis=0)  # each row relative to the previous keyframe

# %%
# Piecewise ScLERP
# ----------------
t = np.linspace(0.0, 3.0, 301)
seg = np.minimum(np.floor(t).astype(int), len(key_times) - 2)
local = (t - key_times[seg]) / (key_times[seg + 1] - key_times[seg])
path = dk.kinematics.sclerp(keys[seg], keys[seg + 1], local)        # batch (301,)
print("passes through the keyframes:",
      all(path[np.argmin(np.abs(t - tk))].allclose(keys[i], atol=1e-9)
          for i, tk in enumerate(key_times)))

# the screw of each segment: a constant twist
for i in range(len(keys) - 1):
    s = (keys[i + 1] @ keys[i].inv()).screw()
    print(f"segment {i}: {np.degrees(s.angle):6.1f} deg about the axis, slide {s.slide:.2f}")

# %%
# A smooth spline, when available
# -------------------------------
# ``dk.ScrewInterpolator(times, poses, kind="cubic")`` interpolates with a continuous
# velocity; it is used here when the installed dualkin provides it.
smooth = None
if hasattr(dk, "ScrewInterpolator"):
    smooth = dk.ScrewInterpolator(key_times, keys, kind="cubic")(t)
else:
    print("dk.ScrewInterpolator is not part of this version of dualkin: only piecewise ScLERP")

# %%
# The figure: the body's origin and its x axis along the path
fig = Figure(figsize=(7.5, 6.0))
ax = fig.add_subplot(projection="3d")
origin = path.translation
ax.plot(*origin.T, color="C0", lw=2, label="piecewise ScLERP")
if smooth is not None:
    ax.plot(*smooth.translation.T, color="C2", lw=2, label="cubic screw spline")
for k in range(0, len(t), 15):
    tip = path[k].apply([0.6, 0.0, 0.0])
    ax.plot(*np.stack([origin[k], tip]).T, color="C1", lw=1)
ax.scatter(*keys.translation.T, color="C3", s=40, depthshade=False, label="keyframes")
ax.set_xlabel("x"), ax.set_ylabel("y"), ax.set_zlabel("z")
ax.legend(loc="upper left")
ax.set_title("body origin (blue) and its x axis (orange) between keyframes")
