"""
Instantaneous screw axis of a rolling wheel
===========================================

A wheel that rolls without slipping turns, at each instant, about its contact line with
the ground: the instantaneous screw axis (ISA) of its motion. We sample the poses of a
rolling wheel, differentiate them on the group
(:func:`dualkin.kinematics.twists_from_displacements`)
and recover the contact line from the twists, with zero pitch.
"""

# %%
# The motion
# ----------
# Radius 0.3 m, rolling along x with a speed that varies; the axle is along y.
import numpy as np
from matplotlib.figure import Figure

import dualkin as dk

r = 0.3
times = np.linspace(0.0, 4.0, 401)
x = 1.2 * times + 0.25 * np.sin(1.5 * times)        # centre position along x (m)
theta = x / r                                        # rolling without slipping
Q = dk.Displacement.exp(dk.DualVector(theta[:, None] * [0.0, 1.0, 0.0], 0.0)).rotation
centre = np.stack([x, 0 * x, np.full_like(x, r)], axis=1)
poses = dk.Displacement.from_rotation_translation(Q, centre)

# %%
# Twists and instantaneous screw axes
# -----------------------------------
twist = dk.kinematics.twists_from_displacements(poses, times)   # spatial twists ω + ε v
isa = dk.kinematics.instantaneous_screw(twist)
print("direction (first frame):", np.round(isa.direction[0], 6))
print(f"largest |pitch|: {np.max(np.abs(isa.pitch)):.2e} m/rad (rolling: no slide)")
contact = isa.point                                  # axis points closest to the origin
err = np.abs(contact[:, 0] - x)
print(f"ISA vs contact point: max |x error| {err.max() * 1e3:.3f} mm, "
      f"max height {np.abs(contact[:, 2]).max() * 1e3:.3f} mm")

# %%
# The figure: the wheel at a few instants, and where its ISA meets the x–z plane
fig = Figure(figsize=(9.0, 3.4))
ax = fig.add_subplot()
phi = np.linspace(0.0, 2 * np.pi, 100)
for k in range(0, len(times), 50):
    ax.plot(x[k] + r * np.cos(phi), r + r * np.sin(phi), color="0.7", lw=1)
    spoke = poses[k].apply([[0.0, 0.0, 0.0], [r, 0.0, 0.0]])
    ax.plot(spoke[:, 0], spoke[:, 2], color="0.4", lw=1.5)
ax.plot(x, np.full_like(x, r), color="C0", lw=1, label="wheel centre")
ax.plot(contact[::10, 0], contact[::10, 2], "o", color="C3", ms=4,
        label="instantaneous screw axis (every 10th frame)")
ax.axhline(0.0, color="k", lw=0.8)
ax.set_aspect("equal")
ax.set_xlabel("x [m]"), ax.set_ylabel("z [m]")
ax.set_ylim(-0.08, 0.68)
ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.3), ncol=2, fontsize="small")
ax.set_title("A rolling wheel turns about its contact line")
fig.tight_layout()

# %%
# The speed along the axis is the pitch times the angular speed: zero here, while the
# angular speed follows the rolling speed (‖ω‖ = ẋ / r).
fig2 = Figure(figsize=(9.0, 3.0))
a2 = fig2.add_subplot()
a2.plot(times, isa.angular_speed, label="‖ω‖ from the poses")
a2.plot(times, np.gradient(x, times) / r, "--", label="ẋ / r")
a2.set_xlabel("time [s]"), a2.set_ylabel("angular speed [rad/s]")
a2.legend(fontsize="small")
fig2.tight_layout()
