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
    r = math.atan2(R[2, 1], R[2, 2])  # at gimbal lock (both 0) 0: the yaw takes it all
    # the yaw of what remains, R Rx(r)ᵀ Ry(p)ᵀ = Rz(y): near gimbal lock r is ill-conditioned
    # (from two entries of size cos p: off by 1e-8 at cos p = 1e-8) and this yaw makes up
    # for it (the yaw from R alone left R off by 4e-10 on an Allegro hand path)
    cr, sr, cp, sp = math.cos(r), math.sin(r), math.cos(p), math.sin(p)
    a = R[0, 1] * sr + R[0, 2] * cr  # (R Rx(r)ᵀ)[0, 2]
    b = R[1, 1] * sr + R[1, 2] * cr
    return r, p, math.atan2(R[1, 0] * cp + b * sp, R[0, 0] * cp + a * sp)


def chain_to_urdf(chain: Any, name: str | None = None) -> str:
    """URDF text of a chain: its product of exponentials as joints with axes in base axes.

    Each joint's frame is parallel to the base frame and sits on its axis (the point nearest
    the previous joint's point); the tip is a fixed joint.  ``Chain.from_urdf`` of the text
    gives the same forward kinematics to rounding (17 significant digits are written).

    A link name the chain uses twice (the tip is the link of the last joint) or that is the
    base's is written with the suffix ``_joint`` for the joint's frame; the tip keeps its name.
    Mimic offsets are folded into the joint lines (the chain's lines at q = 0).

    Raises
    ------
    DualkinError
        For a joint screw URDF cannot express (a pitch, or a speed ratio other than 1:
        ``model="twists"`` calibrations) and for mimic joints other than the only joint of
        their variable moving 1:1 with it, in the order of the variables (URDF joints without
        ``<mimic>`` have one variable each).
    """
    n = chain.dof
    src, mult, rev = np.asarray(chain._src), np.asarray(chain._mult), np.asarray(chain._rev)
    # URDF joints without <mimic>: one variable each, in the order of the joints
    mimics = [(jn, chain.joint_names[k], abs(abs(float(m)) - 1.0) > 1e-9)
              for jn, k, m in zip(chain.moving_names, src.tolist(), mult, strict=True)
              if jn != chain.joint_names[k]]
    if len(src) != n or np.any(src != np.arange(len(src))) or any(r for *_, r in mimics) or any(
            bool(rev[j]) != (chain.kinds[j] != "prismatic") for j in range(n)):
        jn, var, _ = mimics[0] if mimics else (chain.moving_names[0], chain.joint_names[0], 0)
        raise DualkinError(
            f"chain_to_urdf: joint {jn} is a mimic joint of {var}: the URDF written has one "
            "variable per joint, each moving its own joint, in the order of the variables")
    # the product of exponentials at q = 0, where mimic offsets are folded in (θ = q + o:
    # exp(θ S) = exp(q S) exp(o S)): the spatial Jacobian's columns and the tip's pose
    zero = np.zeros(n)
    S = chain.jacobian(zero, "spatial")
    M = chain.fk(zero)
    w, v = np.asarray(S.real, dtype=float), np.asarray(S.dual, dtype=float)
    kinds = chain.kinds
    base = chain.base
    # one name per link: the tip is often the link of the last joint (a URDF tip without a
    # fixed frame after it), whose frame here is the joint's, not the tip's
    used = {base, chain.tip}
    links = []
    for ln in chain.link_names[:-1]:
        cand, k = ln, 1
        while cand in used:
            cand, k = f"{ln}_joint" + (str(k) if k > 1 else ""), k + 1
        used.add(cand)
        links.append(cand)
    links.append(chain.tip)
    tip_joint, k = links[-1] + "_fixed", 1
    while tip_joint in chain.joint_names:
        tip_joint, k = f"{links[-1]}_fixed{k}", k + 1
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
    d = np.asarray(M.translation) - prev
    r, p, y = _rpy(np.asarray(M.rotation))
    out.append(f"  <joint name={quoteattr(tip_joint)} type=\"fixed\">")
    out.append(f"    <parent link={quoteattr(links[-2] if n else base)}/>"
               f"<child link={quoteattr(links[-1])}/>")
    out.append(f"    <origin xyz=\"{_f(d[0])} {_f(d[1])} {_f(d[2])}\" "
               f"rpy=\"{_f(r)} {_f(p)} {_f(y)}\"/>")
    out.append("  </joint>")
    out.append("</robot>")
    return "\n".join(out) + "\n"
