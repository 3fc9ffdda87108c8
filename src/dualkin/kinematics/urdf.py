"""A guarded reader of URDF robot descriptions: the serial path from a base link to a tip link.

Only what the kinematics needs is read: links, joints (``origin``, ``axis``, ``limit``,
``mimic``); ``visual``, ``collision``, ``inertial`` and every other tag are ignored (no
meshes are opened).  The input is bounded before it is parsed (:data:`MAX_BYTES`), and a
document with a DOCTYPE or an entity declaration is refused, so no entity is ever expanded
(no "billion laughs", no external entity).  Xacro sources are refused with a message.
Every problem is a one-line :class:`~dualkin.errors.URDFError`.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._hints import Hint, Hinted
from ..errors import URDFError

__all__ = ["MAX_BYTES", "UrdfJoint", "UrdfPath", "read_urdf"]

#: Largest URDF read (bytes): larger files are refused before a byte is read.
MAX_BYTES = 32 * 1024 * 1024

_MOVING = ("revolute", "continuous", "prismatic")
_REFUSED = ("floating", "planar")
_KNOWN = (*_MOVING, "fixed", *_REFUSED)
_FORBIDDEN = re.compile(rb"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)
_XACRO = re.compile(rb"<\s*xacro:", re.IGNORECASE)


@dataclass(frozen=True)
class UrdfJoint:
    """One moving joint of the path: its frame in the previous moving joint's frame."""

    name: str
    kind: str  # "revolute" | "continuous" | "prismatic"
    rotation: np.ndarray  # (3, 3): the joint frame in the previous one (fixed joints folded in)
    translation: np.ndarray  # (3,)
    axis: np.ndarray  # (3,), unit, in the joint frame
    lower: float
    upper: float
    mimic: tuple[str, float, float] | None  # (joint, multiplier, offset)
    child: str  # the link after the joint along the path (the URDF parent when reversed)
    #: walked from its child link up to its parent (a path through a common ancestor): the
    #: motion is by −θ, and ``link`` (rotation, translation) is the link frame in the frame
    #: after the motion (the inverse of the joint's origin; identity when not reversed)
    reversed: bool = False
    link: tuple[np.ndarray, np.ndarray] | None = None


@dataclass(frozen=True)
class UrdfPath:
    """The serial path base → tip of a URDF tree."""

    robot: str
    base: str
    tip: str
    joints: tuple[UrdfJoint, ...]
    tip_rotation: np.ndarray  # (3, 3): the tip frame in the last moving joint's frame
    tip_translation: np.ndarray
    #: joints off the path that joints on it mimic (a gripper's motor joint on another finger):
    #: variables of the chain that move only through their mimic joints
    sources: tuple[UrdfJoint, ...] = ()


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def _load(source: Any, max_bytes: int) -> tuple[bytes, str]:
    """The document's bytes and a name for messages; the size is checked before reading."""
    if isinstance(source, (bytes, bytearray)):
        data = bytes(source)
        name = "URDF text"
    elif isinstance(source, str) and source.lstrip().lstrip("\ufeff").lstrip().startswith("<"):
        data = source.encode("utf-8")
        name = "URDF text"
    elif isinstance(source, (str, os.PathLike)):
        path = Path(source)
        name = path.name
        try:
            size = path.stat().st_size
        except OSError as exc:
            raise URDFError(f"cannot read URDF {name!r}: {exc.strerror or exc}") from None
        if size > max_bytes:
            raise URDFError(f"URDF {name!r} is {size} bytes, more than the limit of "
                            f"{max_bytes} (robot descriptions are far smaller)")
        if not path.is_file():
            raise URDFError(f"URDF {name!r} is not a regular file")
        try:
            with path.open("rb") as fh:
                data = fh.read(max_bytes + 1)
        except OSError as exc:
            raise URDFError(f"cannot read URDF {name!r}: {exc.strerror or exc}") from None
        if path.suffix == ".xacro" or path.name.endswith(".urdf.xacro"):
            raise URDFError(f"{name!r} is a xacro file: xacro is not parsed; expand it first "
                            "(xacro robot.urdf.xacro > robot.urdf)")
    else:
        raise TypeError(f"from_urdf: expected a path or URDF text, got {type(source).__name__}")
    if len(data) > max_bytes:
        raise URDFError(f"{name} is larger than the limit of {max_bytes} bytes")
    # a byte-order mark and blank lines before the XML declaration (a file read with
    # encoding="utf-8", generated text): expat refuses the declaration after them, the
    # robotics parsers (urdfdom) do not
    data = data.lstrip()
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:].lstrip()
    return data, name


def _floats(text: str | None, count: int, default: tuple[float, ...], what: str) -> np.ndarray:
    if text is None:
        return np.array(default, dtype=float)
    parts = text.split()
    if len(parts) != count:
        raise URDFError(f"{what}: expected {count} numbers, got {text.strip()[:60]!r}")
    try:
        vals = np.array([float(v) for v in parts])
    except ValueError:
        raise URDFError(f"{what}: not numbers: {text.strip()[:60]!r}") from None
    if not np.all(np.isfinite(vals)):
        raise URDFError(f"{what}: non-finite value in {text.strip()[:60]!r}")
    return vals


def _float(text: str | None, default: float, what: str) -> float:
    if text is None:
        return default
    try:
        v = float(text)
    except ValueError:
        raise URDFError(f"{what}: not a number: {text.strip()[:60]!r}") from None
    if math.isnan(v):
        raise URDFError(f"{what}: NaN")
    return v


def _names(names: Any, limit: int = 60) -> str:
    names = sorted(names)
    shown = ", ".join(names[:limit])
    return shown + (f" … ({len(names)} in all)" if len(names) > limit else "")


def _parse_joint(el: Any) -> tuple[Any, ...]:
    """(origin rotation, origin xyz, unit axis, lower, upper, mimic) of a joint element."""
    jn, kind = el.get("name"), el.get("type")
    o = el.find("origin")
    xyz = _floats(o.get("xyz") if o is not None else None, 3, (0, 0, 0),
                  f"joint {jn!r} origin xyz")
    rpy = _floats(o.get("rpy") if o is not None else None, 3, (0, 0, 0),
                  f"joint {jn!r} origin rpy")
    if kind not in _MOVING:
        return _rpy(*rpy), xyz, None, 0.0, 0.0, None
    a_el = el.find("axis")
    axis = _floats(a_el.get("xyz") if a_el is not None else None, 3, (1, 0, 0),
                   f"joint {jn!r} axis")
    norm = float(np.linalg.norm(axis))
    if norm < 1e-12:
        raise URDFError(f"joint {jn!r} has a zero axis")
    axis = axis / norm
    lower, upper = -math.inf, math.inf
    lim = el.find("limit")
    if kind != "continuous" and lim is not None:
        lower = _float(lim.get("lower"), 0.0, f"joint {jn!r} limit lower")
        upper = _float(lim.get("upper"), 0.0, f"joint {jn!r} limit upper")
        if lower > upper:
            raise URDFError(f"joint {jn!r}: lower limit {lower} > upper limit {upper}")
    mimic = None
    m_el = el.find("mimic")
    if m_el is not None:
        src = m_el.get("joint")  # checked when the chain uses the joint (see _path), so that
        # a broken mimic elsewhere in the file (another hand's finger) blocks no other chain
        mimic = (src, _float(m_el.get("multiplier"), 1.0, f"joint {jn!r} mimic multiplier"),
                 _float(m_el.get("offset"), 0.0, f"joint {jn!r} mimic offset"))
        if not (math.isfinite(mimic[1]) and math.isfinite(mimic[2])):
            raise URDFError(f"joint {jn!r}: non-finite mimic multiplier or offset")
    return _rpy(*rpy), xyz, axis, lower, upper, mimic


def read_urdf(source: Any, base: str | None = None, tip: str | None = None, *,
              max_bytes: int = MAX_BYTES) -> UrdfPath:
    """Read the serial path ``base`` → ``tip`` of a URDF (a path or the XML text).

    ``base`` defaults to the tree's root, ``tip`` to its only leaf (a tree with several
    leaves needs ``tip``).  Fixed joints are folded into the next moving joint's frame
    (or into the tip frame).  Raises :class:`~dualkin.errors.URDFError` (one line).
    """
    import xml.etree.ElementTree as ET

    data, name = _load(source, max_bytes)
    if _FORBIDDEN.search(data):
        raise URDFError(f"{name}: DOCTYPE and ENTITY declarations are refused "
                        "(entities are never expanded)")
    xacro = URDFError(f"{name} is xacro: xacro is not parsed; expand it first "
                      "(xacro robot.urdf.xacro > robot.urdf)")
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        if _XACRO.search(data):
            raise xacro from None
        raise URDFError(f"{name} is not valid XML: {exc}") from None
    except (ValueError, RecursionError) as exc:
        raise URDFError(f"{name} is not valid XML: {type(exc).__name__}") from None
    if any(str(el.tag).startswith(("{http://www.ros.org/wiki/xacro}", "xacro:"))
           for el in root.iter()):
        raise xacro
    if root.tag != "robot":
        raise URDFError(f"{name}: the root element is <{str(root.tag)[:40]}>, not <robot>")
    robot = root.get("name", "")
    raw = [el.get("name") for el in root.findall("link")]
    if any(n is None for n in raw):
        raise URDFError(f"{name}: a <link> without a name")
    links: list[str] = [str(n) for n in raw]
    link_set = set(links)
    if len(link_set) != len(links):
        from collections import Counter

        dup = sorted(n for n, k in Counter(links).items() if k > 1)
        raise URDFError(f"{name}: duplicate link names: {_names(dup)}")
    if not links:
        raise URDFError(f"{name}: no links")

    parent_of: dict[str, tuple[str, Any]] = {}  # child link -> (parent link, joint element)
    joint_names: set[str] = set()
    joints_by_name: dict[str, Any] = {}
    for el in root.findall("joint"):
        jn = el.get("name")
        if jn is None:
            raise URDFError(f"{name}: a <joint> without a name")
        if jn in joint_names:
            raise URDFError(f"{name}: duplicate joint name {jn!r}")
        joint_names.add(jn)
        joints_by_name[jn] = el
        kind = el.get("type")
        if kind not in _KNOWN:
            raise URDFError(f"joint {jn!r}: unknown type {kind!r} "
                            f"(known: {', '.join(_KNOWN)})")
        p_el, c_el = el.find("parent"), el.find("child")
        parent = p_el.get("link") if p_el is not None else None
        child = c_el.get("link") if c_el is not None else None
        if parent is None or child is None:
            raise URDFError(f"joint {jn!r} has no {'parent' if parent is None else 'child'} "
                            "link")
        for role, ln in (("parent", parent), ("child", child)):
            if ln not in link_set:
                raise URDFError(f"joint {jn!r}: its {role} link {ln!r} is not defined")
        if child in parent_of:
            raise URDFError(f"link {child!r} is the child of two joints "
                            f"({parent_of[child][1].get('name')!r} and {jn!r}): not a tree")
        if child == parent:
            raise URDFError(f"joint {jn!r} connects link {child!r} to itself (a cycle)")
        parent_of[child] = (parent, el)
    parsed = {jn: _parse_joint(el) for jn, el in joints_by_name.items()}

    # cycles: every link must reach a root
    state: dict[str, int] = {}
    for start in links:
        walk: list[str] = []
        ln = start
        while ln in parent_of and state.get(ln) is None:
            state[ln] = 1  # on the current walk
            walk.append(ln)
            ln = parent_of[ln][0]
            if state.get(ln) == 1:
                raise URDFError(f"the joints form a cycle through link {ln!r}: not a tree")
        for w in walk:
            state[w] = 2
    roots = [ln for ln in links if ln not in parent_of]

    if base is None:
        if len(roots) != 1:
            raise URDFError(Hinted(f"{name} has {len(roots)} root links ({_names(roots)}): "
                                   "give ", Hint("base", "base=", form="name")))
        base = roots[0]
    elif base not in link_set:
        raise URDFError(f"no link named {base!r} (base); links: {_names(links)}")
    if tip is None:
        children: dict[str, list[str]] = {}
        for c, (p, _) in parent_of.items():
            children.setdefault(p, []).append(c)
        stack: list[str] = [base]
        leaves: list[str] = []
        while stack:
            ln = stack.pop()
            kids = children.get(ln, [])
            if not kids and ln != base:
                leaves.append(ln)
            stack.extend(kids)
        if not leaves:
            raise URDFError(f"no link below {base!r}: the base is a leaf of the tree "
                            f"(links: {_names(links)})")
        if len(leaves) != 1:
            raise URDFError(Hinted(f"tip is ambiguous: {len(leaves)} leaf links below {base!r} "
                                   f"({_names(leaves)}): give ", Hint("tip", "tip=",
                                                                        form="name")))
        tip = leaves[0]
    elif tip not in link_set:
        raise URDFError(f"no link named {tip!r} (tip); links: {_names(links)}")

    def up_from(ln: str) -> list[str]:  # ln, its parent, …, the root
        chain_ = [ln]
        while ln in parent_of:
            ln = parent_of[ln][0]
            chain_.append(ln)
        return chain_

    above_base = up_from(base)
    above_tip = up_from(tip)
    base_side = set(above_base)  # (once: a set per step would be quadratic in the depth)
    common = next((ln for ln in above_tip if ln in base_side), None)
    if common is None:
        raise URDFError(f"base {base!r} and tip {tip!r} are in different trees (roots "
                        f"{above_base[-1]!r} and {above_tip[-1]!r}): no path joins them")
    # the path: up from the base to the common ancestor (joints walked from child to
    # parent), then down to the tip
    up = [parent_of[ln][1] for ln in above_base[:above_base.index(common)]]
    down = [parent_of[ln][1] for ln in above_tip[:above_tip.index(common)]][::-1]

    acc_Q, acc_p = np.eye(3), np.zeros(3)
    out: list[UrdfJoint] = []
    for el, rev in [*((e, True) for e in up), *((e, False) for e in down)]:
        jn, kind = el.get("name"), el.get("type")
        if kind in _REFUSED:
            raise URDFError(f"joint {jn!r} is {kind}: floating and planar joints are not "
                            "supported in a chain")
        Qo, xyz, axis, lower, upper, mimic = parsed[jn]
        if rev:  # child → parent: (X R(θ))⁻¹ = R(−θ) X⁻¹, X⁻¹ = (Qoᵀ, −Qoᵀ xyz)
            Xi_Q, Xi_p = Qo.T, -(Qo.T @ xyz)
            if kind == "fixed":
                acc_p = acc_p + acc_Q @ Xi_p
                acc_Q = acc_Q @ Xi_Q
                continue
            out.append(UrdfJoint(jn, kind, acc_Q, acc_p, axis, lower, upper, mimic,
                                 el.find("parent").get("link"), True, (Xi_Q, Xi_p)))
            acc_Q, acc_p = Xi_Q, Xi_p
            continue
        acc_p = acc_p + acc_Q @ xyz
        acc_Q = acc_Q @ Qo
        if kind == "fixed":
            continue
        out.append(UrdfJoint(jn, kind, acc_Q, acc_p, axis, lower, upper, mimic,
                             el.find("child").get("link")))
        acc_Q, acc_p = np.eye(3), np.zeros(3)
    on_path = {j.name for j in out}
    sources: dict[str, UrdfJoint] = {}
    todo = [(j.name, j.mimic[0]) for j in out if j.mimic is not None]
    while todo:
        who, jn = todo.pop(0)
        if jn in on_path or jn in sources:
            continue
        src_el = joints_by_name.get(jn)
        if src_el is None:
            raise URDFError(f"joint {who!r} mimics {jn!r}, which is not a joint")
        kind = src_el.get("type")
        if kind not in _MOVING:
            raise URDFError(f"joint {jn!r} is mimicked but is {kind}: not a joint variable")
        _, _, axis, lower, upper, mimic = parsed[jn]
        sources[jn] = UrdfJoint(jn, kind, np.eye(3), np.zeros(3), axis, lower, upper, mimic,
                                src_el.find("child").get("link"))
        if mimic is not None:
            todo.append((jn, mimic[0]))
    return UrdfPath(robot, base, tip, tuple(out), acc_Q, acc_p, tuple(sources.values()))
