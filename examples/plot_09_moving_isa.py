"""
How a knee's screw axis moves: jets of a recorded motion
========================================================

A knee is not a hinge: as it flexes the femoral condyles roll back on the tibia and the
tibia turns a little about its own long axis. Its instantaneous screw axis (ISA) therefore
moves. We simulate a flexion of this kind sampled at 100 Hz with 0.1° / 0.1 mm of pose noise
(the recording a pair of tracked segment clusters would give), estimate the twist and its
rate on the group (:func:`dualkin.twists_from_displacements` with ``order=2``), build the
jet of the motion (:class:`dualkin.MotionJet`) and read off how the ISA moves: its
striction point (where it is closest to its neighbour an instant later) and the
distribution parameter (how far it slides per radian it turns).
"""

# %%
# The motion: flexion about a lateral axis whose position rolls back with the angle,
# with a coupled axial rotation (the tibia in femur coordinates, mm)
import numpy as np
from matplotlib.figure import Figure

import dualkin as dk

rng = np.random.default_rng(1)
t = np.arange(0.0, 2.0, 0.01)                               # 100 Hz, 2 s
flex = np.radians(60.0) * (1 - np.cos(np.pi * t)) / 2       # 0 → 60° → 0 … (half a cycle)
roll = 12.0 * flex                                          # rollback of the axis, mm
axial = 0.15 * flex                                         # coupled axial rotation, rad

lateral = dk.DualVector.from_line(np.stack([0 * t, -roll, 0 * t], axis=1), [1.0, 0.0, 0.0])
R = (dk.Displacement.exp(lateral * flex)
     @ dk.Displacement.exp(dk.DualVector([0.0, 0.0, 1.0], [0.0, 0.0, 0.0]) * axial))
noise = rng.normal(size=(t.size, 6)) * [*(3 * [np.radians(0.1)]), *(3 * [0.1])]
R = dk.Displacement.exp(dk.DualVector(noise[:, :3], noise[:, 3:])) @ R

# %%
# The twist and its rate, the jet, and the moving ISA
tw = dk.twists_from_displacements(R, t, smoothing=4.0, order=2)
jet = dk.MotionJet.from_twists(R, tw)
isa = jet.isa_motion()
moving = (np.linalg.norm(tw[0].real, axis=1) > 0.2)         # flexing faster than 0.2 rad/s
mid = np.flatnonzero(moving)[len(np.flatnonzero(moving)) // 2]
print(f"{moving.sum()} of {t.size} frames with the knee flexing or extending")
print("ISA direction at the middle frame:", np.round(isa.direction[mid], 3))
print(f"striction point there: {np.round(isa.striction_point[mid], 1)} mm")
print(f"distribution parameter: median {np.nanmedian(isa.distribution_parameter[moving]):.1f} "
      "mm/rad")

# %%
# The acceleration pole: the one point of the tibia with zero acceleration at each instant
pole = jet.pole(2)
print(f"acceleration pole exists in {int(jet.pole_exists(2).sum())} frames")

# %%
# The figure: where the ISA crosses the sagittal plane (x = 0) over the motion, and its
# striction points, in femur coordinates
fig = Figure(figsize=(9.0, 3.8))
ax = fig.add_subplot(1, 2, 1)
u, p = isa.direction[moving], isa.point[moving]
s = -p[:, 0] / u[:, 0]                                       # where the ISA meets x = 0
cross = p + s[:, None] * u
sc = ax.scatter(cross[:, 1], cross[:, 2], c=np.degrees(flex[moving]), s=8, cmap="viridis")
ax.set_xlabel("y (anterior) [mm]"), ax.set_ylabel("z (proximal) [mm]")
ax.set_title("ISA in the sagittal plane")
fig.colorbar(sc, ax=ax, label="flexion [deg]")
ax2 = fig.add_subplot(1, 2, 2)
ax2.plot(t[moving], isa.distribution_parameter[moving], ".", ms=3)
ax2.set_xlabel("time [s]"), ax2.set_ylabel("distribution parameter [mm/rad]")
ax2.set_title("How far the ISA slides per radian")
fig.tight_layout()
