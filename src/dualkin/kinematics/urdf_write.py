"""Writing a chain as URDF (the calibrated model back to the tools that read URDF)."""

from __future__ import annotations

import math
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np

from ..errors import DualkinError

__all__ = ["chain_to_urdf"]


def _f(x: float) -> str:
    return repr(float(x)) if x != 0 else "0"


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF's fixed-axis roll, pitch, yaw: R = Rz(y) Ry(p) Rx(r)."""
    p = math.atan2(-R[2, 0], math.hypot(R[2, 1], R[2, 2]))
    if math.hypot(R[2, 1], R[2, 2]) < 1e-12:  # gimbal lock: roll folded into yaw
        return 0.0, p, math.atan2(-R[0, 1], R[1, 1])
    return math.atan2(R[2, 1], R[2, 2]), p, math.atan2(R[1, 0], R[0, 0])


def chain_to_urdf(chain: Any, name: str | None = None) -> str:
    """URDF text of a chain: its product of exponentials as joints with axes in base axes.

    Each joint's frame is parallel to the base frame and sits on its axis (the point nearest
    the previous joint's point); the tip is a fixed joint.  ``Chain.from_urdf`` of the text
    gives the same forward kinematics to rounding (17 significant digits are written).

    Raises
    ------
    DualkinError
        For a joint screw URDF cannot express (a pitch, or a speed ratio other than 1:
        mimic joints and ``model="twists"`` calibrations).
    """
    S = chain.screws
    w, v = np.asarray(S.real, dtype=float), np.asarray(S.dual, dtype=float)
    n = w.shape[0]
    kinds = chain.kinds
    links = list(chain.link_names)
    base = chain.base
    out = ['<?xml version="1.0"?>', f"<robot name={quoteattr(name or chain.name or 'chain')}>",
           f"  <link name={quoteattr(base)}/>"]
    out += [f"  <link name={quoteattr(link)}/>" for link in links]
    prev = np.zeros(3)
    for j in range(n):
        if kinds[j] == "prismatic":
            nv = np.linalg.norm(v[j])
            if np.linalg.norm(w[j]) > 1e-12 or abs(nv - 1) > 1e-9:
                raise DualkinError(f"chain_to_urdf: joint {chain.joint_names[j]} is not a unit "
                                   "translation (URDF has no speed ratios)")
            axis, point = v[j] / nv, prev
        else:
            nw = np.linalg.norm(w[j])
            u = w[j] / nw
            if abs(nw - 1) > 1e-9 or abs(u @ v[j]) > 1e-9 * max(1.0, float(np.linalg.norm(v[j]))):
                raise DualkinError(f"chain_to_urdf: joint {chain.joint_names[j]} has a pitch or "
                                   "a speed ratio other than 1, which URDF cannot express")
            c = np.cross(u, v[j])  # the axis point nearest the origin
            point = c + ((prev - c) @ u) * u  # … nearest the previous joint's point
            axis = u
        d = point - prev
        parent = base if j == 0 else links[j - 1]
        lo, hi = chain.limits[j]
        typ = kinds[j] if kinds[j] != "revolute" or np.isfinite([lo, hi]).all() else \
            "continuous"
        if typ == "prismatic" and not np.isfinite([lo, hi]).all():
            lo, hi = max(lo, -1e9), min(hi, 1e9)
        out.append(f"  <joint name={quoteattr(chain.joint_names[j])} type=\"{typ}\">")
        out.append(f"    <parent link={quoteattr(parent)}/><child link={quoteattr(links[j])}/>")
        out.append(f"    <origin xyz=\"{_f(d[0])} {_f(d[1])} {_f(d[2])}\" rpy=\"0 0 0\"/>")
        out.append(f"    <axis xyz=\"{_f(axis[0])} {_f(axis[1])} {_f(axis[2])}\"/>")
        if typ != "continuous":
            out.append(f"    <limit lower=\"{_f(lo)}\" upper=\"{_f(hi)}\" effort=\"0\" "
                       "velocity=\"0\"/>")
        out.append("  </joint>")
        prev = point
    M = chain.home
    d = np.asarray(M.translation) - prev
    r, p, y = _rpy(np.asarray(M.rotation))
    out.append(f"  <joint name={quoteattr(links[-1] + '_fixed')} type=\"fixed\">")
    out.append(f"    <parent link={quoteattr(links[-2] if n else base)}/>"
               f"<child link={quoteattr(links[-1])}/>")
    out.append(f"    <origin xyz=\"{_f(d[0])} {_f(d[1])} {_f(d[2])}\" "
               f"rpy=\"{_f(r)} {_f(p)} {_f(y)}\"/>")
    out.append("  </joint>")
    out.append("</robot>")
    return "\n".join(out) + "\n"
