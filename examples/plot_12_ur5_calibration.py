"""
Calibrating a UR5's joint lines with a laser tracker
====================================================

A simulated UR5 whose six joint axes are off by a few tenths of a degree and a millimetre or
so, with encoder offsets, measured by a laser tracker (0.03 mm noise) at a reflector on the
tool. We choose 30 stations from 400 candidates by the O1 observability index
(:func:`dualkin.select_calibration_poses`), identify the joint lines, the base and the
reflector (:func:`dualkin.calibrate_chain`, positions only), and compare the tool's error at
new configurations before and after, with the error bars the calibration predicts.
"""

# %%
# The nominal UR5 (its standard Denavit–Hartenberg table, metres) and the "real" one
import numpy as np
from matplotlib.figure import Figure

import dualkin as dk

dh = [[0, 0.089159, 0, np.pi / 2], [0, 0, -0.425, 0], [0, 0, -0.39225, 0],
      [0, 0.10915, 0, np.pi / 2], [0, 0.09465, 0, -np.pi / 2], [0, 0.0823, 0, 0]]
nominal = dk.Chain.from_dh(dh)
rng = np.random.default_rng(7)


def moved(chain, rng):
    """Each joint line moved rigidly by ~0.3° / 1 mm, then encoder offsets of ~0.15°."""
    lines = []
    for s in chain.screws:
        G = dk.Displacement.exp(dk.DualVector(rng.normal(size=3) * np.radians(0.3),
                                              rng.normal(size=3) * 1e-3))
        lines.append(G @ s)
    off = rng.normal(size=chain.dof) * np.radians(0.15)
    T, out = dk.Displacement.identity(), []
    for s, o in zip(lines, off, strict=True):
        out.append(T @ s)
        T = T @ dk.Displacement.exp(s * o)
    S = dk.DualVector(np.array([x.real for x in out]), np.array([x.dual for x in out]))
    return dk.Chain.from_screws(S, T @ chain.home)


real = moved(nominal, rng)
tracker = dk.Displacement.exp(dk.DualVector([0.0, 0.0, 0.4], [1.5, -0.8, 0.2]))  # its frame
reflector = np.array([0.0, 0.05, 0.12])                                         # on the tool

# %%
# Choose 30 stations and measure them
candidates = rng.uniform(-np.pi, np.pi, (400, 6))
pick = dk.select_calibration_poses(nominal, candidates, 30, kind="position", tool=reflector)
q = candidates[pick]
measured = (tracker @ real.fk(q)).apply(reflector) + rng.normal(size=(30, 3)) * 3e-5

# %%
# Calibrate, and test at 200 new configurations
cal = dk.calibrate_chain(nominal, q, measured, kind="position", tool=reflector)
print(cal.summary())
q_new = rng.uniform(-np.pi, np.pi, (200, 6))
truth = (tracker @ real.fk(q_new)).apply(reflector)
# before: the nominal model, with the tracker registered to it (a rigid fit of the points)
register = dk.displacement_from_points(nominal.fk(q).apply(reflector)[None], measured[None])[0]
before = np.linalg.norm((register @ nominal.fk(q_new)).apply(reflector) - truth, axis=1)
after = np.linalg.norm((cal.base @ cal.chain.fk(q_new)).apply(reflector) - truth, axis=1)
bound = np.sqrt(np.trace(cal.predict_error(q_new), axis1=1, axis2=2))
print(f"tool position error at 200 new configurations: nominal model "
      f"{1e3 * np.sqrt(np.mean(before**2)):.2f} mm RMS, calibrated "
      f"{1e3 * np.sqrt(np.mean(after**2)):.3f} mm RMS (predicted "
      f"{1e3 * np.sqrt(np.mean(bound**2)):.3f} mm)")
print(f"identifiable combinations: {cal.identifiable.rank} of {cal.identifiable.expected}")

# %%
# The error at each new configuration, and its predicted standard error
fig = Figure(figsize=(9.0, 3.4))
ax = fig.add_subplot()
order = np.argsort(after)
ax.semilogy(1e3 * before[order], ".", ms=3, color="0.6", label="nominal model")
ax.semilogy(1e3 * after[order], ".", ms=3, color="C0", label="calibrated")
ax.semilogy(1e3 * bound[order], "-", lw=1, color="C3", label="predicted (1σ, 3-D)")
ax.set_xlabel("new configuration (sorted by the calibrated error)")
ax.set_ylabel("tool position error [mm]")
ax.legend(fontsize="small")
fig.tight_layout()
