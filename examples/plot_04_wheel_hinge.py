"""
A wheel on its chair: a hinge
=============================

A wheelchair moves and turns; its rear wheel spins about the axle, which is fixed to the
chair. Markers on the chair frame and on the wheel, with noise, give the wheel's motion
relative to the chair: a pure rotation about one fixed line, the axle. Its finite helical
axes form a tight bundle (a fraction of a degree here; tens of degrees for an elbow) and
their mean is the axle.
"""

# %%
# Simulated markers
# -----------------
import numpy as np

import dualkin as dk
from dualkin.io import MarkerData
from dualkin.plot import axes_figure

rng = np.random.default_rng(7)
rate, T = 100.0, 400
t = np.arange(T) / rate

# the chair: moves forward 2 m and turns by 40° in 4 s, with a little rocking
yaw = np.radians(40.0) * t / t[-1]
rock = np.radians(2.0) * np.sin(2 * np.pi * 1.5 * t)
w_chair = np.stack([0 * t, rock, yaw], axis=1)
chair = dk.Displacement.from_rotation_translation(
    dk.Displacement.exp(dk.DualVector(w_chair, 0.0)).rotation,
    np.stack([0.5 * t, 0.1 * t**2, 0 * t], axis=1) * 1000.0)      # mm

# the wheel: radius 300 mm, axle along the chair's y axis through (0, 280, 300) mm
axle_point, axle_dir = np.array([0.0, 280.0, 300.0]), np.array([0.0, 1.0, 0.0])
spin = np.cumsum(np.full(T, 0.025)) + 0.4 * np.sin(2 * np.pi * 0.5 * t)  # rad
wheel_in_chair = dk.Displacement.from_screw(
    dk.Screw.from_point_direction(axle_point, axle_dir, spin, 0.0))

chair_local = np.array([[200.0, 250.0, 500.0], [-150.0, 250.0, 520.0],
                        [0.0, 100.0, 700.0], [50.0, 300.0, 350.0]])
wheel_local = axle_point + np.array([[180.0, 20.0, 0.0], [-90.0, 25.0, 160.0],
                                     [-90.0, 15.0, -160.0], [0.0, 30.0, 60.0]])
chair_xyz = chair[:, None].apply(chair_local)
wheel_xyz = (chair @ wheel_in_chair)[:, None].apply(wheel_local)
points = np.concatenate([chair_xyz, wheel_xyz], axis=1) + rng.normal(0.0, 0.5, (T, 8, 3))
md = MarkerData([f"Chair{i}" for i in range(1, 5)] + [f"Wheel{i}" for i in range(1, 5)],
                points, rate=rate, units="mm")

# %%
# Helical axes of the wheel relative to the chair
# -----------------------------------------------
wheel, frame = md.select("Wheel*"), md.select("Chair*")
rel = dk.segment_poses(wheel, frame)
axes = dk.finite_helical_axes(rel, min_angle=np.radians(10), times=md.times)
mean = axes.mean(weights=dk.biomech.inverse_variance_weights(axes))
print(mean)

# the axle in the same coordinates (the chair's frame, laboratory coordinates at frame 0)
true_u = chair[0].rotation @ axle_dir
true_p = chair[0].apply(axle_point)
print(f"angle to the axle {np.degrees(np.arccos(abs(mean.direction @ true_u))):.2f} deg, "
      f"distance {float(mean.distance_to(true_p)):.2f} mm, "
      f"angular spread {mean.angular_spread_deg:.2f} deg")

# %%
fig = axes_figure(axes, rel, wheel, frame, mean=mean, title="rear wheel relative to the chair")
