"""
Elbow helical axes from a recording
===================================

The whole chain on a marker file: read the recording, fit the pose of the forearm's
cluster relative to the arm's in every frame, compute the finite helical axis of each
frame relative to the reference frame, and their mean axis with its uncertainty — what
``dualkin axes`` does.

The recording is the built-in simulated elbow (``dualkin demo --save`` writes the same
file, ``arm.c3d``), so the true axis is known and drawn beside the estimate.
"""

# %%
# Write and read the recording
# ----------------------------
import tempfile
from pathlib import Path

import numpy as np

import dualkin as dk
from dualkin.demo import simulate_joint
from dualkin.io import read_markers, write_trc
from dualkin.plot import axes_figure

demo = simulate_joint(seed=0)                       # 600 frames at 100 Hz, mm, one gap
path = Path(tempfile.mkdtemp()) / "arm.trc"
write_trc(path, demo.markers)
md = read_markers(path)
print(md.summary())

# %%
# Poses, axes and the mean axis
# -----------------------------
# The poses are relative to row 283, the file's frame 284 (the elbow nearly extended, in
# the middle of the trial; Python functions take rows, ``md.rows_of_frames(284)`` converts
# the file's numbers): every axis is then in the arm's frame with the laboratory's
# coordinates at that frame.
forearm, arm = md.select("ForearmR*"), md.select("ArmR*")
k0 = md.rows_of_frames(284)                         # 283
rel = dk.segment_poses(forearm, arm, reference_frame=k0)
axes = dk.finite_helical_axes(rel, min_angle=np.radians(10), times=md.times)
mean = axes.mean(weights=dk.inverse_variance_weights(axes))
unc = dk.mean_axis_uncertainty(forearm, arm, reference_frame=k0, n_boot=20,
                               min_angle=np.radians(10))
print(mean)
print(f"{int(axes.valid.sum())} valid axes of {len(axes)}; {int(axes.gap.sum())} touch the gap")
print(f"95 % bound of the mean axis: {unc.direction_95_deg:.2f} deg, {unc.position_95:.2f} mm")

true_u, true_p = demo.axis_in_lab(k0)
error_deg = np.degrees(np.arccos(abs(mean.direction @ true_u)))
print(f"error against the truth: {error_deg:.2f} deg, {float(mean.distance_to(true_p)):.2f} mm")

# %%
# The figure
# ----------
# Forearm markers in grey (dots at frame 284), arm markers in orange, one axis per valid
# frame coloured by frame (the file's numbers), the mean axis in red and the true axis
# dashed; on the right the rotation from the reference pose, the pitch and the slide of
# the valid frames (frames within 10° of the reference pose are shaded: their axes are
# mostly noise).
fig = axes_figure(axes, rel, forearm, arm, mean=mean, title="simulated elbow, frame 284",
                  true_axis=(true_u, true_p))
