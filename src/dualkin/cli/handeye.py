"""``dualkin handeye ROBOT CAMERA``: hand-eye calibration from two pose files.

ROBOT holds the gripper's pose in the robot base frame at each station (gripper2base),
CAMERA the calibration target's pose in the camera frame (target2cam); ``--robot-pose``
and ``--camera-pose`` accept the inverse conventions.  Files are 4×4 matrices (``.npy``
(N, 4, 4), or text with 16 or 12 numbers a row) or quaternion rows ``x y z qx qy qz qw``,
optionally time-stamped ``t x y z qx qy qz qw``, read by
:func:`dualkin.io.poses.read_pose_stream`; two time-stamped streams are aligned first
(:func:`dualkin.align_streams`; ``--time-unit`` for stamps not in seconds, ``--max-offset``
to bound the search) and calibrated at their common times.  The parameters the library's
messages name (structured hints, :mod:`dualkin._hints`) are printed in option syntax
(:func:`cli_hints`); the JSON output is strict
(:func:`json_ready`: null for non-finite numbers).
"""

from __future__ import annotations

import argparse
import json
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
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
    ph.add_argument("--time-unit", choices=TIME_UNITS, default="s",
                    help="time-stamped files: the unit of the time column of both files "
                    "(default s; ROS/epoch nanosecond stamps: ns)")
    ph.add_argument("--every", type=number(int, 1, strict=False), default=1, metavar="K",
                    help="time-stamped files: use every K-th common time as a station "
                    "(default 1)")
    ph.add_argument("-o", "--output", help="write the calibration as .json")
    ph.add_argument("--force", action="store_true", help="overwrite an existing output")
    ph.set_defaults(func=_cmd_handeye)


# ---------------------------------------------------------------- reading
#: The time units of ``--time-unit`` (those of :func:`dualkin.io.poses.read_pose_stream`).
TIME_UNITS = ("s", "ms", "us", "ns")


def _read(path_s: str, fmt: str, name: str, time_unit: str = "s") -> Any:
    """A :class:`~dualkin.io.poses.PoseStream` from a pose file; its notes are printed."""
    from ..io.poses import read_pose_stream

    stream = read_pose_stream(path_s, fmt, time_unit=time_unit, what=f"{name} '{path_s}'")
    for note in stream.notes:
        print(note)
    return stream


# ---------------------------------------------------------------- messages
def cli_hints(robot_pose: str = "gripper2base", camera_pose: str = "target2cam",
              file: str = "robot") -> Callable[[Any], str]:
    """How the command line writes a parameter the library names (a
    :class:`dualkin._hints.Hint`): ``robust=True`` → ``--robust`` …

    The inverted conventions the library suggests are relative to the poses it was given,
    i.e. to the ``--robot-pose`` / ``--camera-pose`` in use: "the camera poses inverted" is
    the other ``--camera-pose``; ``file``: which file a reader's hint is about.

    Examples
    --------
    >>> from dualkin._hints import Hint, Hinted
    >>> m = Hinted("look for outliers (", Hint("robust", "robust=True", value=True), "); "
    ...            "with ", Hint("setup", "setup='eye-to-hand'", value="eye-to-hand"))
    >>> m.spell(cli_hints())
    'look for outliers (--robust); with --setup eye-to-hand'
    >>> Hinted(Hint("camera", "the camera poses inverted", form="inverted")).spell(
    ...     cli_hints(camera_pose="cam2target"))
    '--camera-pose target2cam'
    >>> from dualkin import align_streams
    >>> try:
    ...     align_streams([0, 1, 2, 3], np.eye(4)[None].repeat(4, 0), [0, 0, 0, 0],
    ...                   np.eye(4)[None].repeat(4, 0))
    ... except ValueError as e:
    ...     print(spell(e, cli_hints()))
    time alignment: the camera stream times do not increase: all 4 samples are stamped 0
    """
    other_r = "base2gripper" if robot_pose == "gripper2base" else "gripper2base"
    other_c = "cam2target" if camera_pose == "target2cam" else "target2cam"

    def words(h: Any) -> str:
        if h.form == "inverted":
            return {"robot": f"--robot-pose {other_r}", "camera": f"--camera-pose {other_c}",
                    "poses": f"--robot-pose {other_r} --camera-pose {other_c}"}[h.param]
        if h.form == "conventions":
            return "(--robot-pose, --camera-pose, --setup)"
        if h.param == "rotation_sigma" and h.form == "unit":
            return "--rotation-sigma is in degrees"
        if h.form == "where":  # the stream alignment
            return "time alignment"
        if h.form == "stream":
            return {"a": "the robot stream", "b": "the camera stream"}[h.param]
        option = {"fmt": f"--{file}-format"}.get(h.param, "--" + h.param.replace("_", "-"))
        if h.form == "name" or h.value is None:
            return option
        if h.value is True:
            return option
        return f"{option} {h.value}"

    return words


def spell(text: Any, words: Callable[[Any], str]) -> str:
    """A library message (an exception, a warning's message or text) in command-line words."""
    from .._hints import spelled

    if isinstance(text, BaseException) and text.args:
        return spelled(text.args[0], words) if len(text.args) == 1 else str(text)
    return spelled(text, words)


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
    from ..errors import DataFileError, DegenerateMotionWarning
    from ..estimate import align_streams, calibrate_hand_eye
    from ..io import atomic_write_text

    out = check_output(args.output, [args.robot, args.camera], args.force,
                       suffixes=(".json",))
    try:
        rs = _read(args.robot, args.robot_format, "robot", args.time_unit)
    except DataFileError as exc:
        raise CLIError(spell(exc, cli_hints(file="robot"))) from None
    try:
        cs = _read(args.camera, args.camera_format, "camera", args.time_unit)
    except DataFileError as exc:
        raise CLIError(spell(exc, cli_hints(file="camera"))) from None
    t_r, robot, t_c, camera = rs.times, rs.poses, cs.times, cs.poses
    if args.robot_pose == "base2gripper":
        robot = robot.inv()
    if args.camera_pose == "cam2target":
        camera = camera.inv()
    unit = args.units
    words = cli_hints(args.robot_pose, args.camera_pose)
    align = None
    if (t_r is None) != (t_c is None):
        raise CLIError("one file is time-stamped and the other is not; give both with times "
                       "(t x y z qx qy qz qw) or neither")
    if t_r is not None:
        try:
            al = align_streams(t_r, robot, t_c, camera, max_offset=args.max_offset)
        except ValueError as exc:
            raise CLIError(spell(exc, words)) from None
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

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DegenerateMotionWarning)
        try:
            res = calibrate_hand_eye(robot, camera, setup=args.setup, robust=args.robust,
                                     rotation_sigma=rot_sigma,
                                     translation_sigma=args.translation_sigma,
                                     method=args.method)
        except ValueError as exc:  # the library's errors, in option syntax
            raise CLIError(spell(exc, words)) from None
    for w in caught:  # the degeneracy is reported in the summary; other warnings pass on
        if not issubclass(w.category, DegenerateMotionWarning):
            warnings.warn_explicit(spell(w.message, words), w.category, w.filename, w.lineno)
    print(res.summary(unit, spell=words))
    if out is not None:
        doc = json_ready(_as_json(res, unit, align, args, words))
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
    def text(m: Any) -> str:
        return spell(m, hints) if hints is not None else str(m)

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
