"""Built-in demo data: a simulated elbow-like hinge seen by two marker clusters.

Everything here is generated in code (no file is read), so the demo works in any
installation and its ground truth is exact.

Conventions of :func:`simulate_joint`
-------------------------------------
Three frames of reference, all in millimetres:

*lab*
    x forward (anterior), y to the subject's left, z up.
*arm* (the reference segment)
    Fixed in the upper arm; its origin is the centroid of the four arm markers
    ``ArmR1``..``ArmR4``.  x anterior, y proximal (along the humerus, towards the
    shoulder), z lateral (to the subject's right).  ``arm_poses[t]`` maps arm
    coordinates to lab coordinates at frame t.
*forearm*
    Fixed in the forearm and defined to coincide with the arm frame at zero flexion
    (full extension).  ``forearm_poses[t]`` maps forearm coordinates to lab
    coordinates.

The relative pose ``relative_poses[t] = arm_poses[t].inv() @ forearm_poses[t]`` maps
forearm coordinates to arm coordinates; since the two frames coincide at zero
flexion it is exactly the screw motion

    relative_poses[t] = exp((angles[t] + ε pitch·angles[t]) u)

about the fixed hinge line u (``axis_direction``, ``axis_point``, both in the arm
frame).  The finite helical axis of the forearm relative to the arm between *any*
two frames i, j — ``relative_poses[j] @ relative_poses[i].inv()`` in arm coordinates
— is that same line, with angle ``angles[j] - angles[i]`` and slide
``pitch * (angles[j] - angles[i])`` (:meth:`Displacement.screw` reports it with the
direction flipped when the angle decreases, since its angle is in [0, π]).  The
instantaneous screw axis of the relative motion is the same line too, wherever the
flexion speed is not zero.  Seen in the lab the hinge moves with the arm:
:meth:`JointDemo.axis_in_lab` gives it at any frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .._deprecate import warn_renamed
from .._markers import MarkerData
from ..kinematics.displacement import Displacement
from ..kinematics.screw import Screw

__all__ = [
    "ARM_LABELS", "FOREARM_LABELS", "DemoRun", "JointDemo", "run_demo", "simulate_joint",
]

#: Labels of the reference (upper arm) cluster, in the order of ``JointDemo.arm_local``.
ARM_LABELS: tuple[str, ...] = ("ArmR1", "ArmR2", "ArmR3", "ArmR4")
#: Labels of the moving (forearm) cluster, in the order of ``JointDemo.forearm_local``.
FOREARM_LABELS: tuple[str, ...] = ("ForearmR1", "ForearmR2", "ForearmR3", "ForearmR4")

# Marker positions relative to their cluster centre, in mm (a rigid plate with
# non-coplanar markers, spread about 50 mm).  The arm plate sits on the lateral
# side of the upper arm; the forearm plate on the lateral side of the forearm.
_ARM_PLATE = np.array(
    [[28.0, 30.0, 6.0], [-26.0, 27.0, -5.0], [-24.0, -29.0, 7.0], [29.0, -25.0, -8.0]]
)
_FOREARM_PLATE = np.array(
    [[25.0, 28.0, -6.0], [-27.0, 24.0, 5.0], [-22.0, -30.0, -7.0], [27.0, -26.0, 8.0]]
)
#: Centre of the forearm plate in the arm frame at full extension (mm): 280 mm
#: distal to the arm cluster, about 130 mm beyond the elbow.
_FOREARM_CENTRE = np.array([12.0, -280.0, -2.0])

#: Default hinge, in the arm frame: a flexion axis roughly lateral (+z), tilted a
#: few degrees (carrying angle), through the elbow about 150 mm distal to and 40 mm
#: medial of the arm cluster centre.  Positive rotation about it is flexion.
DEFAULT_AXIS_DIRECTION = (0.06, -0.10, 1.0)
DEFAULT_AXIS_POINT = (6.0, -150.0, -40.0)
#: Default pitch in mm/rad: about 2.9 mm of slide along the axis over 110°.
DEFAULT_PITCH = 1.5

# Arm frame -> lab at rest: x anterior -> lab x, y proximal -> lab z, z lateral (right)
# -> lab -y; the shoulder centre is 150 mm proximal to the arm cluster centre.
_ARM_TO_LAB = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
_SHOULDER_IN_ARM = np.array([0.0, 150.0, -40.0])
_SHOULDER_IN_LAB = np.array([0.0, -200.0, 1400.0])


@dataclass(frozen=True, eq=False)
class JointDemo:
    """A simulated two-segment trial and its ground truth (see :mod:`dualkin.demo`).

    Produced by :func:`simulate_joint`; every array is read-only.  Lengths are in
    millimetres, angles in radians.

    Attributes
    ----------
    markers : MarkerData
        ``ArmR1``..``ArmR4`` then ``ForearmR1``..``ForearmR4``, points shape (T, 8, 3)
        in the lab frame, units ``"mm"``, with noise and the gap.
    relative_poses : Displacement, shape (T,)
        True pose of the forearm frame in the arm frame (forearm → arm coordinates).
    arm_poses, forearm_poses : Displacement, shape (T,)
        True poses of the arm and forearm frames in the lab (local → lab coordinates).
    arm_local, forearm_local : ndarray, shape (4, 3)
        Marker coordinates in their segment's frame (noise-free), in label order;
        ``markers.points[t, :4] ≈ arm_poses[t].apply(arm_local)``.
    axis_direction : ndarray, shape (3,)
        Unit direction of the hinge (helical) axis in the arm frame; flexion is a
        positive rotation about it.
    axis_point : ndarray, shape (3,)
        Point of the hinge axis closest to the arm-frame origin (like
        :attr:`Screw.point`), in the arm frame.
    pitch : float
        Slide along the axis per radian of flexion, mm/rad.
    angles : ndarray, shape (T,)
        True flexion angle in radians (0 = full extension).
    noise_mm : float
        Standard deviation of the Gaussian noise added to each marker coordinate.
    gap : tuple (start, stop, label) or None
        Marker ``label`` is missing (NaN) in frames ``start:stop`` (half-open).
    seed : int or None
        Seed of the noise generator.
    """

    markers: MarkerData
    relative_poses: Displacement
    arm_poses: Displacement
    forearm_poses: Displacement
    arm_local: np.ndarray
    forearm_local: np.ndarray
    axis_direction: np.ndarray
    axis_point: np.ndarray
    pitch: float
    angles: np.ndarray
    noise_mm: float
    gap: tuple[int, int, str] | None
    seed: int | None

    @property
    def times(self) -> np.ndarray:
        """Time of each frame in seconds, shape (T,)."""
        return self.markers.times

    @property
    def angles_deg(self) -> np.ndarray:
        """True flexion angle in degrees, shape (T,)."""
        return np.degrees(self.angles)

    @property
    def slides(self) -> np.ndarray:
        """True slide along the axis from full extension, ``pitch * angles`` in mm, shape (T,)."""
        return self.pitch * self.angles

    @property
    def translations(self) -> np.ndarray:
        """Deprecated name of :attr:`slides`."""
        warn_renamed("JointDemo.translations", "JointDemo.slides", stacklevel=3)
        return self.slides

    @property
    def screw(self) -> Screw:
        """The true screws of ``relative_poses``, shape (T,): the hinge, angles, slides."""
        return Screw.from_point_direction(
            self.axis_point, self.axis_direction, self.angles, self.slides
        )

    def axis_in_lab(self, frame: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The hinge axis in lab coordinates, where the arm is at ``frame``.

        Parameters
        ----------
        frame : int or None
            A frame index; None for every frame.

        Returns
        -------
        direction, point : ndarray, shape (3,) or (T, 3)
            Unit direction and a point of the axis (the image of ``axis_point``;
            not the point closest to the lab origin).

        Examples
        --------
        >>> demo = simulate_joint(n_frames=50)
        >>> u, p = demo.axis_in_lab(0)
        >>> U, P = demo.axis_in_lab()
        >>> U.shape, bool(np.allclose(U[0], u) and np.allclose(P[0], p))
        ((50, 3), True)
        """
        poses = self.arm_poses if frame is None else self.arm_poses[frame]
        return poses.rotation @ self.axis_direction, poses.apply(self.axis_point)


def _readonly(a: Any) -> np.ndarray:
    out = np.array(a, dtype=np.float64)
    out.setflags(write=False)
    return out


def _rotation_about(point: np.ndarray, direction: np.ndarray, angle: np.ndarray) -> Displacement:
    """Rotations by ``angle`` (shape (T,)) about the line through ``point`` along ``direction``."""
    return Displacement.from_screw(
        Screw.from_point_direction(point, direction, angle, np.zeros_like(angle))
    )


def _arm_motion(t: np.ndarray, duration: float) -> Displacement:
    """Slow motion of the upper arm: shoulder flexion, abduction, a little trunk sway."""
    s = t / duration if duration > 0 else np.zeros_like(t)
    flexion = np.radians(15.0 + 20.0 * (1.0 - np.cos(2.0 * np.pi * s)) / 2.0)
    abduction = np.radians(10.0 + 6.0 * np.sin(2.0 * np.pi * 0.75 * s))
    lateral = np.array([0.0, -1.0, 0.0])  # right lateral, lab; + flexes the shoulder
    forward = np.array([-1.0, 0.0, 0.0])  # + abducts the right arm
    rest = Displacement.from_rotation_translation(
        _ARM_TO_LAB, _SHOULDER_IN_LAB - _ARM_TO_LAB @ _SHOULDER_IN_ARM
    )
    sway = np.stack(
        [8.0 * np.sin(2.0 * np.pi * 0.5 * s), 5.0 * np.sin(2.0 * np.pi * s + 1.0),
         3.0 * np.sin(2.0 * np.pi * 1.5 * s)],
        axis=-1,
    )
    trunk = Displacement.from_rotation_translation(np.eye(3), sway)
    shoulder = _rotation_about(_SHOULDER_IN_LAB, lateral, flexion) @ _rotation_about(
        _SHOULDER_IN_LAB, forward, abduction
    )
    return trunk @ shoulder @ rest


def _resolve_gap(
    gap: tuple[int, int, str] | Literal["default"] | None, n_frames: int
) -> tuple[int, int, str] | None:
    if gap is None:
        return None
    if isinstance(gap, str):
        if gap != "default":
            raise ValueError(f"gap must be (start, stop, label), None or 'default', got {gap!r}")
        length = min(20, n_frames // 5)
        if length == 0:
            return None
        start = (n_frames - length) // 2
        return (start, start + length, "ForearmR2")
    try:
        start, stop, label = gap
    except (TypeError, ValueError):
        raise ValueError(
            f"gap must be (start, stop, label), None or 'default', got {gap!r}"
        ) from None
    start, stop, label = int(start), int(stop), str(label)
    if label not in ARM_LABELS + FOREARM_LABELS:
        raise ValueError(
            f"gap label {label!r} is not a demo marker; use one of "
            f"{', '.join(ARM_LABELS + FOREARM_LABELS)}"
        )
    if not 0 <= start < stop <= n_frames:
        raise ValueError(
            f"gap frames {start}:{stop} must satisfy 0 <= start < stop <= n_frames = {n_frames}"
        )
    return (start, stop, label)


def simulate_joint(
    *,
    n_frames: int = 600,
    rate: float = 100.0,
    axis_direction: Any = DEFAULT_AXIS_DIRECTION,
    axis_point: Any = DEFAULT_AXIS_POINT,
    pitch: float = DEFAULT_PITCH,
    range_deg: tuple[float, float] = (10.0, 120.0),
    cycles: float = 2.0,
    noise_mm: float = 0.5,
    gap: tuple[int, int, str] | Literal["default"] | None = "default",
    seed: int | None = 0,
) -> JointDemo:
    """Simulate an elbow-like helical joint observed by two moving marker clusters.

    The forearm flexes about a fixed helical axis of the upper arm, between
    ``range_deg[0]`` and ``range_deg[1]`` for ``cycles`` smooth (cosine) cycles,
    starting and ending at ``range_deg[0]``.  The upper arm itself moves slowly
    (shoulder flexion 15°–35°, abduction 4°–16°, trunk sway of a few mm), so the
    forearm's motion in the lab is not the joint motion: it has to be computed
    relative to the arm.  Frames and conventions: see :mod:`dualkin.demo`.

    Parameters
    ----------
    n_frames : int, default 600
        Number of frames T (≥ 2).
    rate : float, default 100.0
        Sampling rate in Hz.
    axis_direction : array_like, shape (3,)
        Direction of the hinge axis in the arm frame (normalised here); default
        about +z, tilted ~7°.
    axis_point : array_like, shape (3,)
        Any point of the hinge axis in the arm frame, mm; default (6, -150, -40),
        near the elbow.
    pitch : float, default 1.5
        Slide along the axis per radian of flexion, mm/rad (0 for a pure hinge).
    range_deg : (float, float), default (10, 120)
        Smallest and largest flexion angle in degrees; -180 < lo < hi < 180.
    cycles : float, default 2.0
        Number of flexion–extension cycles over the trial (> 0).
    noise_mm : float, default 0.5
        Standard deviation of independent Gaussian noise on every marker
        coordinate, mm (≥ 0).
    gap : (start, stop, label), None or "default"
        Frames ``start:stop`` (half-open) in which marker ``label`` is missing.
        ``"default"``: 20 frames (at most T // 5) of ``ForearmR2`` in the middle of
        the trial — frames 290:310 for T = 600.  None: no gap.
    seed : int or None, default 0
        Seed of the noise; the motion itself is deterministic, so runs with the same
        seed and ``noise_mm = 0`` differ from a noisy run by the noise alone.

    Returns
    -------
    JointDemo
        The markers (lab frame, mm) and the truth.

    Raises
    ------
    ValueError
        For out-of-range arguments or a gap outside the trial.

    Examples
    --------
    >>> import numpy as np
    >>> demo = simulate_joint(n_frames=200, noise_mm=0.0)
    >>> demo.markers
    MarkerData(8 markers x 200 frames at 100 Hz in mm)
    >>> demo.gap
    (90, 110, 'ForearmR2')
    >>> s = demo.relative_poses[50].screw()
    >>> bool(np.allclose(s.direction, demo.axis_direction))
    True
    >>> bool(np.allclose(s.point, demo.axis_point)), round(float(s.pitch), 6)
    (True, 1.5)
    """
    n_frames = int(n_frames)
    if n_frames < 2:
        raise ValueError(f"n_frames must be at least 2, got {n_frames}")
    rate = float(rate)
    if not (np.isfinite(rate) and rate > 0):
        raise ValueError(f"rate must be a positive number of Hz, got {rate!r}")
    lo, hi = (float(a) for a in range_deg)
    if not -180.0 < lo < hi < 180.0:
        raise ValueError(f"range_deg must satisfy -180 < lo < hi < 180, got {range_deg!r}")
    cycles = float(cycles)
    if not (np.isfinite(cycles) and cycles > 0):
        raise ValueError(f"cycles must be positive, got {cycles!r}")
    noise_mm = float(noise_mm)
    if not (np.isfinite(noise_mm) and noise_mm >= 0):
        raise ValueError(f"noise_mm must be >= 0, got {noise_mm!r}")
    pitch = float(pitch)
    if not np.isfinite(pitch):
        raise ValueError(f"pitch must be finite, got {pitch!r}")
    u = np.asarray(axis_direction, dtype=np.float64).reshape(-1)
    p = np.asarray(axis_point, dtype=np.float64).reshape(-1)
    if u.shape != (3,) or p.shape != (3,):
        raise ValueError("axis_direction and axis_point must each have shape (3,)")
    norm = float(np.linalg.norm(u))
    if not (np.isfinite(norm) and norm > 0) or not np.all(np.isfinite(p)):
        raise ValueError("axis_direction must be a finite non-zero vector, axis_point finite")
    u = u / norm
    p = p - np.dot(p, u) * u  # the point closest to the arm-frame origin
    gap_ = _resolve_gap(gap, n_frames)

    t = np.arange(n_frames, dtype=np.float64) / rate
    duration = (n_frames - 1) / rate
    phase = 2.0 * np.pi * cycles * t / duration
    angles = np.radians(lo + (hi - lo) * (1.0 - np.cos(phase)) / 2.0)

    relative = Displacement.from_screw(Screw.from_point_direction(p, u, angles, pitch * angles))
    arm = _arm_motion(t, duration)
    forearm = arm @ relative

    arm_local = _ARM_PLATE - _ARM_PLATE.mean(axis=0)  # arm origin: the arm marker centroid
    forearm_local = _FOREARM_CENTRE + _FOREARM_PLATE - _FOREARM_PLATE.mean(axis=0)
    points = np.concatenate(
        [arm[:, None].apply(arm_local), forearm[:, None].apply(forearm_local)], axis=1
    )
    rng = np.random.default_rng(seed)
    points = points + noise_mm * rng.standard_normal(points.shape)
    labels = ARM_LABELS + FOREARM_LABELS
    if gap_ is not None:
        points[gap_[0]:gap_[1], labels.index(gap_[2])] = np.nan
    markers = MarkerData(labels, points, rate=rate, units="mm")

    return JointDemo(
        markers=markers,
        relative_poses=relative,
        arm_poses=arm,
        forearm_poses=forearm,
        arm_local=_readonly(arm_local),
        forearm_local=_readonly(forearm_local),
        axis_direction=_readonly(u),
        axis_point=_readonly(p + 0.0),
        pitch=pitch,
        angles=_readonly(angles),
        noise_mm=noise_mm,
        gap=gap_,
        seed=seed,
    )


@dataclass(frozen=True, eq=False)
class DemoRun:
    """The demo's analysis of its simulated elbow, against the truth (see :func:`run_demo`).

    Attributes
    ----------
    demo : JointDemo
        The simulated trial and its ground truth.
    rel, axes, uncertainty
        The relative poses, the finite helical axes (≥ 10°) and the bootstrap result
        (whose ``mean`` is the recovered mean axis).
    direction_error_deg, position_error : float
        Angle between the recovered and the true axis, and distance of the true hinge point
        from the recovered axis (mm).
    """

    demo: JointDemo
    rel: Any
    axes: Any
    uncertainty: Any
    direction_error_deg: float
    position_error: float

    @property
    def within_stated_error(self) -> bool:
        """Both errors within the stated 95 % bounds."""
        u = self.uncertainty
        return (self.direction_error_deg <= u.direction_95_deg
                and self.position_error <= u.position_95)

    def summary(self) -> str:
        """The text report of ``dualkin demo``."""
        demo, axes, unc = self.demo, self.axes, self.uncertainty
        mean = unc.mean
        data = demo.markers
        k0 = self.rel.reference_frame
        true_dir, true_pt = demo.axis_in_lab(k0)
        direction = mean.direction * (1.0 if float(mean.direction @ true_dir) >= 0 else -1.0)
        valid = axes.valid
        pitch = np.asarray(axes.pitch)[valid]
        pitch = pitch[np.isfinite(pitch)]
        q1, q3 = np.percentile(pitch, [25, 75]) if pitch.size else (np.nan, np.nan)
        gap = demo.gap
        gap_txt = f"a gap in {gap[2]} frames {gap[0]}–{gap[1] - 1}" if gap else "no gap"

        def vec(v: Any, prec: int = 4) -> str:
            return "(" + ", ".join(f"{float(x):.{prec}f}" for x in v) + ")"

        seg, ref = FOREARM_LABELS, ARM_LABELS
        lines = [
            "dualkin demo: the elbow of a simulated arm (built-in data, no file read)",
            f"  {data.n_frames} frames at {data.rate:g} Hz; arm {', '.join(ref)}; forearm "
            f"{', '.join(seg)}; marker noise {demo.noise_mm} mm; {gap_txt}",
            f"  finite helical axes from frame {k0}, >= 10 deg: {int(valid.sum())} valid of "
            f"{len(axes)}, {int(np.count_nonzero(axes.gap))} touching the gap (reported, not "
            "filled)",
            f"coordinates: the laboratory's with the arm as at frame {k0}, mm; points: the "
            "true hinge point and its nearest point on the recovered axis",
            f"  true axis       direction {vec(true_dir)}  point "
            f"{vec(true_pt, 2)}  pitch {demo.pitch:.3g} mm/rad",
            f"  recovered axis  direction {vec(direction)}  point "
            f"{vec(mean.nearest_point(true_pt), 2)}  "
            f"pitch {np.median(pitch) if pitch.size else np.nan:.3g} "
            f"mm/rad (per-axis scatter {q3 - q1:.2g} mm/rad IQR: the slide is near the noise)",
            f"  error           direction {self.direction_error_deg:.3f} deg, position "
            f"{self.position_error:.3f} mm",
            f"  stated error    direction {unc.direction_95_deg:.3f} deg, position "
            f"{unc.position_95:.3f} mm (95 % bound of the mean axis, parametric bootstrap of "
            f"{unc.n} replicates)",
            f"  one axis        direction "
            f"{float(np.degrees(np.nanmedian(axes.direction_error[valid]))):.3f} deg, position "
            f"{float(np.nanmedian(axes.position_error[valid])):.3f} mm "
            "(median first-order error, Woltring et al. 1985)",
            f"  dispersion      {mean.angular_spread_deg:.3f} deg, {mean.distance_spread:.3f} "
            "mm (RMS)",
            "  verdict         " + ("recovered axis within the stated error"
                                    if self.within_stated_error
                                    else "recovered axis OUTSIDE the stated error"),
        ]
        return "\n".join(lines)


def run_demo(seed: int = 0, n_boot: int = 30) -> DemoRun:
    """Simulate the elbow (:func:`simulate_joint`), recover its axis and compare with the truth.

    Examples
    --------
    >>> run = run_demo(seed=0, n_boot=5)
    >>> bool(run.direction_error_deg < 2.0)
    True
    """
    from .bootstrap import mean_axis_uncertainty
    from .fha import finite_helical_axes
    from .segments import segment_poses

    demo = simulate_joint(seed=seed)
    data = demo.markers
    seg, ref = data.select(list(FOREARM_LABELS)), data.select(list(ARM_LABELS))
    rel = segment_poses(seg, ref)
    axes = finite_helical_axes(rel, mode="reference", min_angle=float(np.radians(10.0)),
                               times=data.times)
    unc = mean_axis_uncertainty(seg, ref, n_boot=n_boot, seed=seed + 1, mode="reference",
                                min_angle=float(np.radians(10.0)))
    true_dir, true_pt = demo.axis_in_lab(rel.reference_frame)
    return DemoRun(demo=demo, rel=rel, axes=axes, uncertainty=unc,
                   direction_error_deg=float(np.degrees(unc.mean.angle_to(true_dir))),
                   position_error=float(unc.mean.distance_to(true_pt)))
