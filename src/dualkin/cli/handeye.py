"""``dualkin handeye ROBOT CAMERA``: hand-eye calibration from two pose files.

ROBOT holds the gripper's pose in the robot base frame at each station (gripper2base),
CAMERA the calibration target's pose in the camera frame (target2cam); ``--robot-pose``
and ``--camera-pose`` accept the inverse conventions.  Files are 4×4 matrices (``.npy``
(N, 4, 4), or text with 16 or 12 numbers a row) or quaternion rows ``x y z qx qy qz qw``,
optionally time-stamped ``t x y z qx qy qz qw``; two time-stamped streams are aligned
first (:func:`dualkin.align_streams`) and calibrated at their common times.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ._common import CLIError, check_output, nonnegative_float, number, positive_float, typed

_SEP = re.compile(r"[\s,;]+")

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
                    help="time-stamped files: largest clock offset searched (seconds)")
    ph.add_argument("--every", type=number(int, 1, strict=False), default=1, metavar="K",
                    help="time-stamped files: use every K-th common time as a station "
                    "(default 1)")
    ph.add_argument("-o", "--output", help="write the calibration as .json")
    ph.add_argument("--force", action="store_true", help="overwrite an existing output")
    ph.set_defaults(func=_cmd_handeye)


# ---------------------------------------------------------------- reading
def _numeric_rows(path: Path, name: str) -> np.ndarray:
    from ..io._common import check_readable, read_text

    check_readable(path)
    text = read_text(path, "pose")
    rows: list[list[float]] = []
    width = None
    seen = False
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        cells = [c for c in _SEP.split(s) if c]
        try:
            vals = [float(c) for c in cells]
        except ValueError:
            if not seen:  # a header
                seen = True
                continue
            raise CLIError(f"{name} '{path}': line {lineno} holds something that is not a "
                           "number") from None
        seen = True
        if width is None:
            width = len(vals)
        elif len(vals) != width:
            raise CLIError(f"{name} '{path}': line {lineno} has {len(vals)} numbers but earlier "
                           f"lines have {width}")
        rows.append(vals)
    if not rows:
        raise CLIError(f"{name} '{path}': the file holds no poses")
    return np.array(rows, dtype=np.float64)


#: Notes of the readers (sorted or dropped rows), printed with the report.
_NOTES: list[str] = []


def _read(path_s: str, fmt: str, name: str) -> tuple[np.ndarray | None, Any]:
    """(times or None, Displacement batch) from a pose file."""
    from ..io import read_poses
    from ..kinematics import Displacement

    path = Path(path_s)
    suffix = path.suffix.lower()
    if suffix not in (".npy", ".csv", ".txt"):
        raise CLIError(f"{name} '{path}': unknown pose file type {suffix or '(none)'!r}; "
                       "use .npy, .csv or .txt")
    if suffix == ".npy" or fmt == "matrix":
        if fmt in ("tum", "quat") and suffix == ".npy":
            raise CLIError(f"{name} '{path}': a .npy file holds 4x4 matrices, not {fmt} rows")
        T = read_poses(path)
        return None, Displacement.from_matrix(T)
    rows = _numeric_rows(path, name)
    width = rows.shape[1]
    if fmt == "auto":
        fmt = {16: "matrix", 12: "matrix", 8: "tum", 7: "quat"}.get(width, "")
        if not fmt:
            raise CLIError(f"{name} '{path}': rows of {width} numbers; expected 16 or 12 (4x4 "
                           "matrix), 8 (t x y z qx qy qz qw) or 7 (x y z qx qy qz qw)")
    if fmt == "matrix":
        T = read_poses(path)
        return None, Displacement.from_matrix(T)
    need = 8 if fmt == "tum" else 7
    if width != need:
        raise CLIError(f"{name} '{path}': --{name}-format {fmt} needs {need} numbers a row, the "
                       f"file has {width}")
    t = rows[:, 0] if fmt == "tum" else None
    if t is not None and np.any(np.diff(t) < 0):
        # recordings replayed from bags repeat rows: sort by time, drop exact duplicates
        order = np.argsort(t, kind="stable")
        rows = rows[order]
        same = np.concatenate([[False], (rows[1:] == rows[:-1]).all(axis=1)])
        n_back = int((np.diff(t) < 0).sum())
        rows = rows[~same]
        t = rows[:, 0]
        _NOTES.append(f"{name} '{path}': {n_back} time step(s) go backwards; rows sorted by "
                      f"time and {int(same.sum())} exact duplicate row(s) dropped")
    xyz = rows[:, width - 7: width - 4]
    q = rows[:, width - 4:]
    norm = np.linalg.norm(q, axis=1)
    bad = ~(np.isfinite(norm) & (norm > 0.5) & (norm < 1.5))
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise CLIError(f"{name} '{path}': row {k + 1} does not hold a unit quaternion "
                       f"(norm {norm[k]:.3g})")
    return t, Displacement.from_quaternion_translation(q / norm[:, None], xyz,
                                                       scalar_first=False)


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
    t_r, robot = _read(args.robot, args.robot_format, "robot")
    t_c, camera = _read(args.camera, args.camera_format, "camera")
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
        al = align_streams(t_r, robot, t_c, camera, max_offset=args.max_offset)
        robot, camera = al.a[:: args.every], al.b[:: args.every]
        align = al
        for note in _NOTES:
            print(note)
        _NOTES.clear()
        print(f"time alignment: the camera's clock {al.offset:+.4f} s = the robot's clock "
              f"(± {al.offset_std:.4f} s, correlation of the angular speeds "
              f"{al.correlation:.3f}); {robot.shape[0]} stations at common times")
    else:
        if args.every != 1 or args.max_offset is not None:
            raise CLIError("--every and --max-offset apply to time-stamped streams "
                           "(t x y z qx qy qz qw rows); these files have no times")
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
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DegenerateMotionWarning)
        res = calibrate_hand_eye(robot, camera, setup=args.setup, robust=args.robust,
                                 rotation_sigma=rot_sigma,
                                 translation_sigma=args.translation_sigma,
                                 method=args.method)
    for w in caught:  # the degeneracy is reported in the summary; other warnings pass on
        if not issubclass(w.category, DegenerateMotionWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    print(res.summary(unit))
    if out is not None:
        atomic_write_text(out, json.dumps(_as_json(res, unit, align, args), indent=1) + "\n",
                          force=args.force)
        print(f"wrote {out}")
    return 0


def _as_json(res: Any, unit: str, align: Any, args: Any) -> dict[str, Any]:
    def tf(T: Any, cov: np.ndarray, which: str) -> dict[str, Any]:
        q, t = T.as_quaternion_translation(scalar_first=False)
        rot, trans = res.bounds(which)
        return {
            "matrix": np.asarray(T.as_matrix()).tolist(),
            "translation": np.asarray(t).tolist(),
            "quaternion_xyzw": np.asarray(q).tolist(),
            "covariance": np.asarray(cov).tolist(),
            "rotation_bound_95_deg": np.degrees(rot).tolist(),
            "translation_bound_95": np.asarray(trans).tolist(),
        }

    names = (("cam2gripper", "target2base") if res.setup == "eye-in-hand"
             else ("cam2base", "target2gripper"))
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
        "inliers": res.inliers.astype(bool).tolist(),
        "rotation_residuals_deg": np.degrees(res.rotation_residuals).tolist(),
        "translation_residuals": np.asarray(res.translation_residuals).tolist(),
        "rotation_sigma_deg": np.degrees(res.rotation_sigma).tolist(),
        "translation_sigma": np.asarray(res.translation_sigma).tolist(),
        "noise_estimated": list(res.noise_estimated),
        "degenerate": bool(res.degenerate),
        "unobservable": np.asarray(res.unobservable).tolist(),
        "messages": list(res.messages),
        "covariance_method": res.covariance_method,
        "block_dispersion": np.asarray(res.block_dispersion).tolist(),
    }
    if align is not None:
        doc["time_offset_s"] = float(align.offset)
        doc["time_offset_std_s"] = float(align.offset_std)
        doc["times"] = np.asarray(align.times[:: args.every]).tolist()
    return doc
