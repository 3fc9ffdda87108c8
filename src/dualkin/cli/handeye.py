"""``dualkin handeye ROBOT CAMERA``: hand-eye calibration from two pose files.

ROBOT holds the gripper's pose in the robot base frame at each station (gripper2base),
CAMERA the calibration target's pose in the camera frame (target2cam); ``--robot-pose``
and ``--camera-pose`` accept the inverse conventions.  Files are 4×4 matrices (``.npy``
(N, 4, 4), or text with 16 or 12 numbers a row) or quaternion rows ``x y z qx qy qz qw``,
optionally time-stamped ``t x y z qx qy qz qw``; two time-stamped streams are aligned
first (:func:`dualkin.align_streams`; ``--time-unit`` for stamps not in seconds,
``--max-offset`` to bound the search) and calibrated at their common times.  The library's
hints are printed in option syntax (:func:`cli_hints`); the JSON output is strict
(:func:`json_ready`: null for non-finite numbers).
"""

from __future__ import annotations

import argparse
import json
import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ..io.tables import json_ready  # the package's one rule: non-finite numbers are null
from ._common import CLIError, check_output, nonnegative_float, number, positive_float, typed

FORMATS = ("auto", "matrix", "tum", "quat")


def add_parser(sub: Any) -> None:
    """Register ``dualkin handeye``."""
    ph = sub.add_parser(
        "handeye", help="hand-eye calibration (AX = XB / AX = ZB) from robot and camera poses",
        description="Hand-eye calibration: the camera's pose on the gripper (eye-in-hand) or in "
        "the robot base (eye-to-hand), and the target's pose, from the robot's and the "
        "camera's poses at N stations, with 95 % bounds, loop residuals, outliers and any "
        "degeneracy of the motions in plain words. Eye-in-hand: X = cam2gripper, Z = "
        "target2base (base<-target = G X C); eye-to-hand: X = cam2base, Z = target2gripper "
        "(G Z = X C). Time-stamped files (t x y z qx qy qz qw) are aligned in time first.",
        epilog="example: dualkin handeye robot.csv camera.csv --camera-pose cam2target "
        "--units m --robust -o calib.json",
    )
    ph.add_argument("robot", help="gripper poses in the base frame, base<-gripper: they map "
                    "gripper coordinates to base coordinates (.npy, .csv, .txt)")
    ph.add_argument("camera", help="target poses in the camera frame, camera<-target: they map "
                    "target coordinates to camera coordinates, as solvePnP gives (.npy, .csv, "
                    ".txt); a file of camera poses in the target/world frame (world<-camera) "
                    "needs --camera-pose cam2target")
    ph.add_argument("--setup", choices=("eye-in-hand", "eye-to-hand"), default="eye-in-hand",
                    help="camera on the gripper (default) or fixed, looking at a target "
                    "held by the gripper")
    ph.add_argument("--robot-format", choices=FORMATS, default="auto",
                    help="matrix: 4x4 rows (16 or 12 numbers) or .npy; tum: t x y z qx qy qz "
                    "qw; quat: x y z qx qy qz qw (default: from the file)")
    ph.add_argument("--camera-format", choices=FORMATS, default="auto",
                    help="as --robot-format, for the camera file")
    ph.add_argument("--robot-pose", choices=("gripper2base", "base2gripper"),
                    default="gripper2base", help="what the robot file holds (default "
                    "gripper2base: gripper coordinates to base coordinates)")
    ph.add_argument("--camera-pose", choices=("target2cam", "cam2target"),
                    default="target2cam", help="what the camera file holds (default "
                    "target2cam = camera<-target, as from solvePnP; cam2target = "
                    "target<-camera, e.g. a camera trajectory in the world frame). Loops that "
                    "do not close are reported with the convention that closes them")
    ph.add_argument("--units", default="m", metavar="UNIT",
                    help="name of the length unit of both files, for the report (default m)")
    ph.add_argument("--robust", action="store_true",
                    help="find and leave out inconsistent stations (wrong detections, late "
                    "robot poses)")
    ph.add_argument("--method", choices=("ml", "dual-tensor"), default="ml",
                    help="ml: maximum likelihood (default); dual-tensor: the closed form only")
    ph.add_argument("--rotation-sigma", type=positive_float, default=None, metavar="DEG",
                    help="rotation noise per axis of every pose (default: estimated)")
    ph.add_argument("--translation-sigma", type=positive_float, default=None, metavar="LEN",
                    help="translation noise per axis of every pose, in --units (default: "
                    "estimated)")
    ph.add_argument("--max-offset", type=nonnegative_float, default=None, metavar="S",
                    help="time-stamped files: largest clock offset searched (seconds); an "
                    "offset found at this bound is an error; 0: the clocks agree (no search)")
    ph.add_argument("--time-unit", choices=tuple(TIME_UNITS), default="s",
                    help="time-stamped files: the unit of the time column of both files "
                    "(default s; ROS/epoch nanosecond stamps: ns)")
    ph.add_argument("--every", type=number(int, 1, strict=False), default=1, metavar="K",
                    help="time-stamped files: use every K-th common time as a station "
                    "(default 1)")
    ph.add_argument("-o", "--output", help="write the calibration as .json")
    ph.add_argument("--force", action="store_true", help="overwrite an existing output")
    ph.set_defaults(func=_cmd_handeye)


# ---------------------------------------------------------------- reading
#: The time units of ``--time-unit``, in seconds.
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}

#: Time stamps (in seconds) beyond this, or a median step beyond MAX_STEP_S, are not seconds:
#: 1e11 s is 3000 years (epoch milliseconds are about 1.7e12), 1e6 s is 11 days.
MAX_TIME_S = 1e11
MAX_STEP_S = 1e6


def _plausible(t_s: np.ndarray) -> tuple[bool, float, float]:
    big = float(np.max(np.abs(t_s))) if t_s.size else 0.0
    d = np.diff(t_s)
    d = d[d > 0]
    step = float(np.median(d)) if d.size else 0.0
    return big <= MAX_TIME_S and step <= MAX_STEP_S, big, step


def check_time_unit(t_raw: np.ndarray, unit: str, what: str) -> np.ndarray:
    """Time stamps in seconds; a CLIError when they cannot be seconds (ns read as s …).

    The message names the unit that makes them plausible whose median step is
    nearest 30 ms (a pose stream's).
    """
    t_s = t_raw * TIME_UNITS[unit]
    ok, big, step = _plausible(t_s)
    if ok:
        return t_s
    fits = []
    for u, f in TIME_UNITS.items():
        good, _, st = _plausible(t_raw * f)
        if good:
            fits.append((abs(math.log10(st / 0.03)) if st > 0 else math.inf, u))
    hint = (f"; if they are {_UNIT_NAMES[min(fits)[1]]}, give --time-unit {min(fits)[1]}"
            if fits else "")
    raise CLIError(f"{what}: the time stamps do not look like {_UNIT_NAMES[unit]} "
                   f"(--time-unit {unit}): they reach {big:.3g} s, median step {step:.3g} s"
                   f"{hint}")


_UNIT_NAMES = {"s": "seconds", "ms": "milliseconds", "us": "microseconds", "ns": "nanoseconds"}


#: Notes of the readers (sorted or dropped rows), printed with the report.
_NOTES: list[str] = []


#: Rotation blocks of pose files that are orthogonal only to this (numbers printed with
#: few decimals) are projected to the nearest rotation, with a note; worse ones are errors.
TEXT_ROTATION_TOL = 1e-3


def _from_matrices(M: np.ndarray, name: str, path: Path) -> Any:
    """Displacements from 4x4 matrices of a pose file: exact rotations as they are,
    rounded ones (printed with a few decimals) projected to the nearest rotation."""
    from ..errors import NotOrthogonalError
    from ..kinematics import Displacement

    try:
        return Displacement.from_matrix(M)
    except NotOrthogonalError as e:
        exact = e
    M = np.asarray(M, dtype=np.float64)
    Q = M[..., :3, :3]
    dev = np.abs(np.swapaxes(Q, -1, -2) @ Q - np.eye(3)).max(axis=(-2, -1))
    det = np.linalg.det(Q)
    bottom = np.abs(M[..., 3, :] - [0.0, 0.0, 0.0, 1.0]).max(axis=-1)
    ok = (dev <= TEXT_ROTATION_TOL) & (det > 0) & (bottom <= TEXT_ROTATION_TOL)
    if not np.all(ok):
        k = int(np.flatnonzero(~ok)[0])
        raise CLIError(f"{name} '{path}': pose {k + 1} is not a rigid displacement "
                       f"(max|QᵀQ − I| = {dev[k]:.3g}, det Q = {det[k]:.3g}, bottom row off by "
                       f"{bottom[k]:.3g}; {exact})") from exact
    _NOTES.append(f"{name} '{path}': {int((dev > 1e-6).sum())} rotation block(s) orthogonal "
                  f"only to {float(dev.max()):.2g} (numbers rounded in the file): projected to "
                  "the nearest rotations")
    return Displacement.from_matrix(np.where(np.isfinite(M), M, np.nan), project=True)


def _read(path_s: str, fmt: str, name: str, time_unit: str = "s"
          ) -> tuple[np.ndarray | None, Any]:
    """(times in seconds or None, Displacement batch) from a pose file."""
    from ..io import read_poses
    from ..io._common import check_values
    from ..io.poses import matrix_rows, read_number_rows
    from ..kinematics import Displacement

    path = Path(path_s)
    suffix = path.suffix.lower()
    if suffix not in (".npy", ".csv", ".txt"):
        raise CLIError(f"{name} '{path}': unknown pose file type {suffix or '(none)'!r}; "
                       "use .npy, .csv or .txt")
    if suffix == ".npy":
        if fmt in ("tum", "quat"):
            raise CLIError(f"{name} '{path}': a .npy file holds 4x4 matrices, not {fmt} rows")
        return None, _from_matrices(read_poses(path), name, path)
    rows, lines = read_number_rows(path)
    width = rows.shape[1]
    if fmt == "auto":
        fmt = {16: "matrix", 12: "matrix", 8: "tum", 7: "quat"}.get(width, "")
        if not fmt:
            raise CLIError(f"{name} '{path}': rows of {width} numbers; expected 16 or 12 (4x4 "
                           "matrix), 8 (t x y z qx qy qz qw) or 7 (x y z qx qy qz qw)")
    if fmt == "matrix":
        return None, _from_matrices(matrix_rows(rows, lines, f"cannot read '{path}' as poses"),
                                    name, path)
    need = 8 if fmt == "tum" else 7
    if width != need:
        raise CLIError(f"{name} '{path}': --{name}-format {fmt} needs {need} numbers a row, the "
                       f"file has {width}")
    t = rows[:, 0] if fmt == "tum" else None
    if t is not None and np.any(np.diff(t) < 0):
        # recordings replayed from bags repeat rows: sort by time, drop exact duplicates
        order = np.argsort(t, kind="stable")
        rows, lines = rows[order], lines[order]
        same = np.concatenate([[False], (rows[1:] == rows[:-1]).all(axis=1)])
        n_back = int((np.diff(t) < 0).sum())
        rows, lines = rows[~same], lines[~same]
        t = rows[:, 0]
        _NOTES.append(f"{name} '{path}': {n_back} time step(s) go backwards; rows sorted by "
                      f"time and {int(same.sum())} exact duplicate row(s) dropped")
    check_values(rows[:, width - 7:], f"cannot read '{path}' as poses", lines.tolist())
    if t is not None:
        if not np.all(np.isfinite(t)):
            k = int(np.flatnonzero(~np.isfinite(t))[0])
            raise CLIError(f"{name} '{path}': line {int(lines[k])} has no finite time "
                           f"({t[k]})")
        t = check_time_unit(t, time_unit, f"{name} '{path}'")
    xyz = rows[:, width - 7: width - 4]
    q = rows[:, width - 4:]
    norm = np.linalg.norm(q, axis=1)
    bad = ~(np.isfinite(norm) & (norm > 0.5) & (norm < 1.5))
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise CLIError(f"{name} '{path}': line {int(lines[k])} does not hold a unit quaternion "
                       f"(norm {norm[k]:.3g})")
    return t, Displacement.from_quaternion_translation(q / norm[:, None], xyz,
                                                       scalar_first=False)


# ---------------------------------------------------------------- messages
def cli_hints(text: str, robot_pose: str = "gripper2base", camera_pose: str = "target2cam"
              ) -> str:
    """The library's hints in command-line words: ``robust=True`` → ``--robust`` …

    The inverted conventions the library suggests are relative to the poses it was
    given, i.e. to the ``--robot-pose`` / ``--camera-pose`` in use: "the camera poses
    inverted" is the other ``--camera-pose``.

    Examples
    --------
    >>> cli_hints("check the setup (setup='eye-to-hand') and look for outliers (robust=True)")
    'check the setup (--setup eye-to-hand) and look for outliers (--robust)'
    >>> cli_hints("with the camera poses inverted (cam2target instead of target2cam) they "
    ...           "close best", camera_pose="cam2target")
    'with --camera-pose target2cam they close best'
    """
    other_r = "base2gripper" if robot_pose == "gripper2base" else "gripper2base"
    other_c = "cam2target" if camera_pose == "target2cam" else "target2cam"
    for old, new in (
        ("the camera poses inverted (cam2target instead of target2cam)",
         f"--camera-pose {other_c}"),
        ("the robot poses inverted (base2gripper instead of gripper2base)",
         f"--robot-pose {other_r}"),
        ("both inverted", f"--robot-pose {other_r} --camera-pose {other_c}"),
        ("(robot: gripper2base, camera: target2cam, the setup)",
         "(--robot-pose, --camera-pose, --setup)"),
        ("setup='eye-to-hand'", "--setup eye-to-hand"),
        ("setup='eye-in-hand'", "--setup eye-in-hand"),
        ("robust=True", "--robust"),
        ("rotation_sigma is in radians", "--rotation-sigma is in degrees"),
        ("method='dual-tensor'", "--method dual-tensor"),
        ("rotation_sigma=", "--rotation-sigma"),
        ("translation_sigma=", "--translation-sigma"),
    ):
        text = text.replace(old, new)
    return text


def align_words(text: str) -> str:
    """An :func:`~dualkin.align_streams` message in command-line words.

    Examples
    --------
    >>> align_words("align_streams: stream b times do not increase; give a larger "
    ...             "max_offset (max_offset = 0.1 s)")
    'time alignment: the camera stream times do not increase; give a larger --max-offset \
(--max-offset 0.1 s)'
    """
    for old, new in (("align_streams:", "time alignment:"), ("stream a", "the robot stream"),
                     ("stream b", "the camera stream"), ("max_offset = ", "--max-offset "),
                     ("max_offset", "--max-offset")):
        text = text.replace(old, new)
    return text


# ---------------------------------------------------------------- command
@dataclass(frozen=True)
class HandEyeArgs:
    """The options of ``dualkin handeye``."""

    robot: str
    camera: str
    setup: Literal["eye-in-hand", "eye-to-hand"]
    robot_format: str
    camera_format: str
    robot_pose: str
    camera_pose: str
    units: str
    robust: bool
    method: Literal["ml", "dual-tensor"]
    rotation_sigma: float | None
    translation_sigma: float | None
    max_offset: float | None
    time_unit: str
    every: int
    output: str | None
    force: bool


def _cmd_handeye(ns: argparse.Namespace) -> int:
    args = typed(HandEyeArgs, ns)
    from ..errors import DegenerateMotionWarning
    from ..estimate import align_streams, calibrate_hand_eye
    from ..io import atomic_write_text

    out = check_output(args.output, [args.robot, args.camera], args.force,
                       suffixes=(".json",))
    t_r, robot = _read(args.robot, args.robot_format, "robot", args.time_unit)
    t_c, camera = _read(args.camera, args.camera_format, "camera", args.time_unit)
    for note in _NOTES:
        print(note)
    _NOTES.clear()
    if args.robot_pose == "base2gripper":
        robot = robot.inv()
    if args.camera_pose == "cam2target":
        camera = camera.inv()
    unit = args.units
    align = None
    if (t_r is None) != (t_c is None):
        raise CLIError("one file is time-stamped and the other is not; give both with times "
                       "(t x y z qx qy qz qw) or neither")
    if t_r is not None:
        try:
            al = align_streams(t_r, robot, t_c, camera, max_offset=args.max_offset)
        except ValueError as exc:
            raise CLIError(align_words(str(exc))) from None
        robot, camera = al.a[:: args.every], al.b[:: args.every]
        align = al
        if args.max_offset == 0:
            print(f"time alignment: none (--max-offset 0: the clocks agree; correlation of "
                  f"the angular speeds {al.correlation:.3f}); {robot.shape[0]} stations at "
                  "common times")
        else:
            print(f"time alignment: the camera's clock {al.offset:+.4f} s = the robot's clock "
                  f"(± {al.offset_std:.4f} s, correlation of the angular speeds "
                  f"{al.correlation:.3f}); {robot.shape[0]} stations at common times")
    else:
        if args.every != 1 or args.max_offset is not None or args.time_unit != "s":
            raise CLIError("--every, --max-offset and --time-unit apply to time-stamped "
                           "streams (t x y z qx qy qz qw rows); these files have no times")
        if robot.shape[0] != camera.shape[0]:
            raise CLIError(f"the robot file has {robot.shape[0]} poses but the camera file has "
                           f"{camera.shape[0]}; they must be the same stations")
        finite = (np.isfinite(np.asarray(robot.rotation)).all(axis=(1, 2))
                  & np.isfinite(np.asarray(robot.translation)).all(axis=1)
                  & np.isfinite(np.asarray(camera.rotation)).all(axis=(1, 2))
                  & np.isfinite(np.asarray(camera.translation)).all(axis=1))
        if not finite.all():
            print(f"left out {int((~finite).sum())} station(s) with NaN poses")
            robot, camera = robot[finite], camera[finite]
    rot_sigma = None if args.rotation_sigma is None else math.radians(args.rotation_sigma)

    def hints(text: str) -> str:
        return cli_hints(text, args.robot_pose, args.camera_pose)

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DegenerateMotionWarning)
        try:
            res = calibrate_hand_eye(robot, camera, setup=args.setup, robust=args.robust,
                                     rotation_sigma=rot_sigma,
                                     translation_sigma=args.translation_sigma,
                                     method=args.method)
        except ValueError as exc:  # the library's errors, in option syntax
            raise CLIError(hints(str(exc))) from None
    for w in caught:  # the degeneracy is reported in the summary; other warnings pass on
        if not issubclass(w.category, DegenerateMotionWarning):
            warnings.warn_explicit(hints(str(w.message)), w.category, w.filename, w.lineno)
    print(hints(res.summary(unit)))
    if out is not None:
        doc = json_ready(_as_json(res, unit, align, args, hints))
        atomic_write_text(out, json.dumps(doc, indent=1, allow_nan=False) + "\n",
                          force=args.force)
        print(f"wrote {out}")
    return 0


def _as_json(res: Any, unit: str, align: Any, args: Any,
             hints: Any = None) -> dict[str, Any]:
    """The calibration as a JSON document (keys described in docs/hand-eye.md)."""
    def tf(T: Any, cov: np.ndarray, which: str) -> dict[str, Any]:
        q, t = T.as_quaternion_translation(scalar_first=False)
        rot, trans = res.bounds(which)
        return {
            "matrix": np.asarray(T.as_matrix()),
            "translation": np.asarray(t),
            "quaternion_xyzw": np.asarray(q),
            "covariance": np.asarray(cov),
            "rotation_bound_95_deg": np.degrees(rot),
            "translation_bound_95": np.asarray(trans),
        }

    def pair(v: Any) -> dict[str, float]:
        r, c = np.asarray(v, dtype=np.float64).tolist()
        return {"robot": r, "camera": c}

    names = (("cam2gripper", "target2base") if res.setup == "eye-in-hand"
             else ("cam2base", "target2gripper"))
    text = hints or (lambda m: m)
    doc: dict[str, Any] = {
        "setup": res.setup,
        "units": unit,
        "robot": str(args.robot),
        "camera": str(args.camera),
        "X": {"is": names[0], **tf(res.X, res.X_covariance, "X")},
        "Z": {"is": names[1], **tf(res.Z, res.Z_covariance, "Z")},
        "covariance_coordinates": "xi = log(T_true T_est^-1) as (rotation rad, dual part "
                                  "length); left perturbation",
        "stations": res.n_stations,
        "inliers": res.inliers.astype(bool),
        "rotation_residuals_deg": np.degrees(res.rotation_residuals),
        "translation_residuals": np.asarray(res.translation_residuals),
        "rotation_sigma_deg": pair(np.degrees(res.rotation_sigma)),
        "translation_sigma": pair(res.translation_sigma),
        "noise_estimated": {"rotation": bool(res.noise_estimated[0]),
                            "translation": bool(res.noise_estimated[1])},
        "degenerate": bool(res.degenerate),
        "unobservable": np.asarray(res.unobservable),
        "messages": [text(m) for m in res.messages],
        "covariance_method": res.covariance_method,
        "block_dispersion": np.asarray(res.block_dispersion),
        "effective_stations": float(res.effective_stations),
    }
    if align is not None:
        doc["time_offset_s"] = float(align.offset)
        doc["time_offset_std_s"] = float(align.offset_std)
        doc["time_correlation"] = float(align.correlation)
        doc["times"] = np.asarray(align.times[:: args.every])
    return doc
