"""
Elbow helical axes from a recording
===================================

The whole chain on a marker file: read the recording, fit the pose of the forearm's
cluster relative to the arm's in every frame, compute the finite helical axis of each
frame relative to the reference frame, and their mean axis with its uncertainty — what
``dualkin axes`` does.

The recording is the built-in simulated elbow (``dualkin demo --save arm.c3d`` writes the
same file), so the true axis is known. If the real wheelchair-racing recording
``kinematics_racing_propulsion.c3d`` is available beside the repository (in
``../shared/data``), it is analysed too.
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
# The poses are relative to frame 283 (the elbow nearly extended, in the middle of the
# trial): every axis is then in the arm's frame with the laboratory's coordinates at
# frame 283.
forearm, arm = md.select("ForearmR*"), md.select("ArmR*")
rel = dk.segment_poses(forearm, arm, reference_frame=283)
axes = dk.finite_helical_axes(rel, min_angle=np.radians(10), times=md.times)
mean = axes.mean(weights=dk.biomech.inverse_variance_weights(axes))
unc = dk.biomech.mean_axis_uncertainty(forearm, arm, reference_frame=283, n_boot=20,
                               min_angle=np.radians(10))
print(mean)
print(f"{int(axes.valid.sum())} valid axes of {len(axes)}; {int(axes.gap.sum())} touch the gap")
print(f"95 % bound of the mean axis: {unc.direction_95_deg:.2f} deg, {unc.position_95:.2f} mm")

true_u, true_p = demo.axis_in_lab(283)
error_deg = np.degrees(np.arccos(abs(mean.direction @ true_u)))
print(f"error against the truth: {error_deg:.2f} deg, {float(mean.distance_to(true_p)):.2f} mm")

# %%
# The figure
# ----------
# Forearm markers in grey (dots at frame 283), arm markers in orange, one axis per valid
# frame coloured by frame, the mean axis in red; on the right the rotation from the
# reference pose, the pitch and the slide of the valid frames (frames within 10° of the
# reference pose are shaded: their axes are mostly noise).
fig = axes_figure(axes, rel, forearm, arm, mean=mean, title="simulated elbow, frame 283")

# %%
# A real recording, if present
# ----------------------------
candidates = [Path.cwd() / ".." / ".." / "shared" / "data",
              Path.cwd() / ".." / "shared" / "data"]
racing = next((c / "kinematics_racing_propulsion.c3d" for c in candidates
               if (c / "kinematics_racing_propulsion.c3d").is_file()), None)
if racing is None:
    print("kinematics_racing_propulsion.c3d not found beside the repository: skipped")
else:
    real = read_markers(racing)
    fa, ar = real.select("ForearmR*"), real.select("ArmR*")
    rel_r = dk.segment_poses(fa, ar)
    axes_r = dk.finite_helical_axes(rel_r, min_angle=np.radians(5), times=real.times)
    mean_r = axes_r.mean(weights=dk.biomech.inverse_variance_weights(axes_r))
    print(mean_r)
    fig_real = axes_figure(axes_r, rel_r, fa, ar, mean=mean_r, title=racing.name)
