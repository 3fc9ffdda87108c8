"""The URDF reader: the path base -> tip of a tree, and hostile or unsupported files, each a
one-line URDFError (a DualkinError) before any large allocation."""

from __future__ import annotations

import numpy as np
import pytest

import dualkin as dk
from dualkin.kinematics.urdf import MAX_BYTES

J = '<joint name="{n}" type="{t}"><parent link="{p}"/><child link="{c}"/>{extra}</joint>'


def urdf(*joints: str, links: str = "a b c d") -> str:
    ls = "".join(f'<link name="{x}"/>' for x in links.split())
    return f'<robot name="r">{ls}{"".join(joints)}</robot>'


def joint(n, p, c, t="revolute", extra='<axis xyz="0 0 1"/><limit lower="-1" upper="1"/>'):
    return J.format(n=n, t=t, p=p, c=c, extra=extra)


def one(*args, **kw) -> str:
    return urdf(joint(*args, **kw), links="a b")


TREE = urdf(joint("j1", "a", "b"), joint("j2", "b", "c"), joint("j3", "b", "d"))


def _one_line(exc: BaseException) -> str:
    text = str(exc)
    assert "\n" not in text and text
    return text


@pytest.mark.parametrize(("text", "match"), [
    ('<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 '
     '"&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">]><robot name="&lol2;"/>',
     "DOCTYPE"),
    ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>'
     '<robot name="&xxe;"><link name="a"/></robot>', "DOCTYPE"),
    (urdf(joint("j1", "a", "b"), joint("j2", "b", "a"), links="a b"), "cycle|two joints"),
    (urdf(joint("j1", "a", "b"), joint("j2", "b", "c"), joint("j3", "c", "b")),
     "two joints|cycle"),
    (one("j1", "a", "b", extra='<axis xyz="0 0 0"/>'), "zero axis"),
    (urdf(joint("j1", "a", "b", extra='<origin xyz="0 nan 0"/><axis xyz="0 0 1"/>')),
     "non-finite"),
    (one("j1", "a", "b", extra='<origin xyz="0 0"/>'), "expected 3 numbers"),
    (one("j1", "ghost", "b"), "parent link 'ghost' is not defined"),
    (one("j1", "a", "b", t="floating"), "floating"),
    (one("j1", "a", "b", t="planar"), "planar"),
    (one("j1", "a", "b", t="screwy"), "unknown type"),
    ('<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r"><xacro:macro name="m"/>'
     '</robot>', "xacro is not parsed"),
    ('<robot name="r"><xacro:include filename="x"/></robot>', "xacro is not parsed"),
    ("<robot><link name='a'>", "not valid XML"),
    ("<sdf><link name='a'/></sdf>", "not <robot>"),
    (urdf(joint("j1", "a", "b", extra='<axis xyz="0 0 1"/><limit lower="1" upper="-1"/>')),
     "lower limit"),
    (urdf(joint("j1", "a", "b", extra='<axis xyz="0 0 1"/><mimic joint="nope"/>'),
          links="a b"), "not a joint"),
])
def test_hostile_urdfs_are_one_line_errors(text, match):
    with pytest.raises(dk.errors.URDFError, match=match) as info:
        dk.Chain.from_urdf(text)
    assert isinstance(info.value, dk.errors.DualkinError) and isinstance(info.value, ValueError)
    _one_line(info.value)


def test_a_gigabyte_file_is_refused_before_reading(tmp_path):
    big = tmp_path / "big.urdf"
    with big.open("wb") as fh:  # sparse: no gigabyte is written
        fh.truncate(1 << 30)
    with pytest.raises(dk.errors.URDFError, match="more than the limit") as info:
        dk.Chain.from_urdf(big)
    _one_line(info.value)
    text = "<robot>" + " " * (MAX_BYTES + 1) + "</robot>"
    with pytest.raises(dk.errors.URDFError, match="larger than the limit"):
        dk.Chain.from_urdf(text)


def test_missing_files_and_xacro_files(tmp_path):
    with pytest.raises(dk.errors.URDFError, match="cannot read"):
        dk.Chain.from_urdf(tmp_path / "none.urdf")
    x = tmp_path / "arm.urdf.xacro"
    x.write_text(TREE)
    with pytest.raises(dk.errors.URDFError, match="xacro"):
        dk.Chain.from_urdf(x)
    with pytest.raises(dk.errors.URDFError, match="not a regular file"):
        dk.Chain.from_urdf(tmp_path)


def test_branches_need_a_tip_and_names_are_listed():
    with pytest.raises(dk.errors.URDFError,
                       match=r"tip is ambiguous: 2 leaf links below 'a' \(c, d\)"):
        dk.Chain.from_urdf(TREE)
    with pytest.raises(dk.errors.URDFError, match=r"no link named 'e' \(tip\); links: a, b, c, d"):
        dk.Chain.from_urdf(TREE, tip="e")
    with pytest.raises(dk.errors.URDFError, match=r"no link below 'c': the base is a leaf"):
        dk.Chain.from_urdf(TREE, base="c")
    with pytest.raises(dk.errors.URDFError, match="no link named 'z' \\(base\\)"):
        dk.Chain.from_urdf(TREE, base="z", tip="c")
    # between two branches the path climbs to their common ancestor: j2 walked up, j3 down
    across = dk.Chain.from_urdf(TREE, base="c", tip="d")
    assert across.joint_names == ("j2", "j3") and across.link_names == ("b", "d", "d")
    q = np.array([0.3, -0.8])
    to_c = dk.Chain.from_urdf(TREE, base="b", tip="c").fk(q[:1])
    to_d = dk.Chain.from_urdf(TREE, base="b", tip="d").fk(q[1:])
    assert across.fk(q).allclose(to_c.inv() @ to_d)
    two = urdf(joint("j1", "a", "b"), joint("j2", "c", "d"))
    with pytest.raises(dk.errors.URDFError, match="in different trees"):
        dk.Chain.from_urdf(two, base="b", tip="d")
    ch = dk.Chain.from_urdf(TREE, tip="d")
    assert ch.joint_names == ("j1", "j3") and ch.link_names == ("b", "d", "d")  # + the tip
    ch2 = dk.Chain.from_urdf(TREE, base="b", tip="c")
    assert ch2.joint_names == ("j2",)


def test_fixed_joints_fold_and_tags_are_ignored():
    text = urdf(
        joint("f0", "a", "b", t="fixed",
              extra='<origin xyz="1 0 0" rpy="0 0 1.5707963267948966"/>'),
        joint("j1", "b", "c", extra='<origin xyz="0 1 0"/><axis xyz="0 0 2"/>'
              '<limit lower="-1" upper="1"/><visual><geometry><mesh filename="x.stl"/>'
              '</geometry></visual>'),
        joint("f1", "c", "d", t="fixed", extra='<origin xyz="0 0 3"/>'))
    ch = dk.Chain.from_urdf(text)
    assert ch.dof == 1 and ch.tip == "d" and ch.base == "a"
    np.testing.assert_allclose(ch.fk([0.0]).translation, [0.0, 0.0, 3.0], atol=1e-15)
    np.testing.assert_allclose(ch.screws.real, [[0, 0, 1]], atol=1e-15)  # axis normalised
    np.testing.assert_allclose(ch.screws.dual, [[0, 0, 0]], atol=1e-15)  # through (0, 0, z)


def test_continuous_joints_have_no_limits():
    text = urdf(joint("j1", "a", "b", t="continuous", extra='<axis xyz="1 0 0"/>'), links="a b")
    ch = dk.Chain.from_urdf(text)
    assert ch.kinds == ("continuous",) and np.all(np.isinf(ch.limits))
    assert ch.limits[0, 0] < 0 < ch.limits[0, 1]


def test_mimic_of_a_joint_off_the_path_makes_it_a_variable():
    # a gripper's finger mimics the motor joint of the other finger: that joint is a variable
    # of the chain, moving the tip only through its mimic joint
    text = urdf(joint("j1", "a", "b"), joint("j2", "a", "c"),
                joint("j3", "c", "d", extra='<axis xyz="0 1 0"/><limit lower="-2" upper="2"/>'
                      '<mimic joint="j1" multiplier="2" offset="0.1"/>'))
    ch = dk.Chain.from_urdf(text, tip="d")
    assert ch.joint_names == ("j2", "j1") and ch.moving_names == ("j2", "j3")
    # j1's own limits [-1, 1], narrowed by j3's: 2 q + 0.1 in [-2, 2] needs q <= 0.95
    assert ch.limits.tolist() == [[-1.0, 1.0], [-1.0, 0.95]]
    direct = dk.Chain.from_urdf(urdf(joint("j2", "a", "c"), joint(
        "j3", "c", "d", extra='<axis xyz="0 1 0"/><limit lower="-2" upper="2"/>'),
        links="a c d"), tip="d")
    q = np.array([0.4, -0.3])
    assert ch.fk(q).allclose(direct.fk([0.4, 2 * -0.3 + 0.1]))
    J, Jd = ch.jacobian(q, "body").as_array(), direct.jacobian([0.4, -0.5], "body").as_array()
    np.testing.assert_allclose(J, Jd * [1.0, 2.0], atol=1e-15)
    fixed = urdf(joint("j1", "a", "b", t="fixed", extra=""),
                 joint("j3", "b", "c", extra='<axis xyz="0 0 1"/><mimic joint="j1"/>'),
                 links="a b c")
    with pytest.raises(dk.errors.URDFError, match="'j1' is mimicked but is fixed"):
        dk.Chain.from_urdf(fixed)


def test_a_mimic_joints_own_limits_narrow_its_source_variable():
    """IK never leaves the limits: of the variables, and of the joints that follow them."""
    lim = '<limit lower="-1" upper="1"/>'
    text = urdf(joint("j1", "a", "b", extra=f'<axis xyz="0 0 1"/>{lim}'),
                joint("j2", "b", "c", extra='<axis xyz="0 1 0"/><limit lower="0" upper="0.5"/>'
                      '<mimic joint="j1" multiplier="-2" offset="0.1"/>'), links="a b c")
    ch = dk.Chain.from_urdf(text, tip="c")
    # -2 q + 0.1 in [0, 0.5]  <=>  q in [-0.2, 0.05]
    np.testing.assert_allclose(ch.limits, [[-0.2, 0.05]], rtol=0, atol=1e-16)
    target = ch.fk([0.7])  # reachable by j1 alone, not within j2's limits
    sol = ch.ik(target, seed=0)
    assert not sol.success and -0.2 <= sol.q[0] <= 0.05
    bad = urdf(joint("j1", "a", "b", extra=f'<axis xyz="0 0 1"/>{lim}'),
               joint("j2", "b", "c", extra='<axis xyz="0 1 0"/><limit lower="3" upper="4"/>'
                     '<mimic joint="j1"/>'), links="a b c")
    with pytest.raises(dk.errors.ChainError, match=r"'j2' mimics 'j1'.*allow no value"):
        dk.Chain.from_urdf(bad, tip="c")


def test_deeply_nested_xml_is_an_error_or_harmless():
    text = "<robot name='r'>" + "<a>" * 50000 + "</a>" * 50000 + "<link name='x'/></robot>"
    with pytest.raises(dk.errors.URDFError):
        dk.Chain.from_urdf(text)  # one link, no joint: no moving joint between x and x


@pytest.mark.slow
def test_a_path_between_two_deep_branches_is_found_in_linear_time():
    """Two branches of 40 000 fixed joints each (an 8 MB file, within the size limit): the
    common ancestor of base and tip is found with one set of the base's ancestors, not one
    per step (that was quadratic: ~100 s here, hours at the 32 MB limit)."""
    import time

    n = 40000
    parts = ['<robot name="deep"><link name="r"/>']
    for br in "ab":
        parts += [f'<link name="{br}{i}"/>' for i in range(n)]
        parts.append(f'<joint name="j{br}0" type="revolute"><parent link="r"/><child '
                     f'link="{br}0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1"/></joint>')
        parts += [f'<joint name="j{br}{i}" type="fixed"><parent link="{br}{i - 1}"/><child '
                  f'link="{br}{i}"/></joint>' for i in range(1, n)]
    parts.append("</robot>")
    t0 = time.process_time()
    chain = dk.Chain.from_urdf("".join(parts), base=f"a{n - 1}", tip=f"b{n - 1}")
    assert chain.joint_names == ("ja0", "jb0")
    assert time.process_time() - t0 < 30.0  # ~4 s; a guard against the quadratic search


def test_a_broken_mimic_elsewhere_blocks_no_other_chain():
    """One hand's finger mimicking a joint that does not exist (a real robot file has one)
    leaves the arm usable; a chain through that finger is an error naming it."""
    text = urdf(joint("j1", "a", "b"), joint("j2", "b", "c"),
                joint("j3", "b", "d", extra='<axis xyz="0 1 0"/><mimic joint="nope"/>'))
    arm = dk.Chain.from_urdf(text, tip="c")
    assert arm.joint_names == ("j1", "j2")
    with pytest.raises(dk.errors.URDFError, match="joint 'j3' mimics 'nope', which is not a"):
        dk.Chain.from_urdf(text, tip="d")


GRIPPER = """<robot name="g"><link name="base"/><link name="palm"/><link name="f1"/>
  <link name="f2"/><link name="pad"/>
  <joint name="wrist" type="revolute"><parent link="base"/><child link="palm"/>
    <origin xyz="0 0 0.3" rpy="0.2 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1"/></joint>
  <joint name="finger1" type="prismatic"><parent link="palm"/><child link="f1"/>
    <origin xyz="0.1 0 0"/><axis xyz="0 1 0"/><limit lower="-0.5" upper="0.5"/></joint>
  <joint name="finger2" type="prismatic"><parent link="palm"/><child link="f2"/>
    <origin xyz="0.1 0 0"/><axis xyz="0 -1 0"/><limit lower="-0.5" upper="0.5"/>
    <mimic joint="finger1" multiplier="1" offset="0.02"/></joint>
  <joint name="pad_joint" type="fixed"><parent link="f2"/><child link="pad"/>
    <origin xyz="0.05 0 0" rpy="0 0 0.4"/></joint>
</robot>"""


@pytest.mark.parametrize(("base", "tip"), [
    ("base", "f2"),  # the tip is the link of the last joint: its name was written twice
    ("f1", "base"),  # walked up to the root: the last joint's link is the tip, too
    ("base", "pad"),  # a mimic offset (finger2 = finger1 + 0.02) was dropped: 0.02 off
    ("pad", "f1"),  # across the two fingers: finger2 and finger1 on one variable
    ("f2", "base"),  # finger2 (variable finger1) first, but the variables are (wrist, finger1)
])
def test_to_urdf_reads_back_with_the_same_kinematics(base, tip):
    chain = dk.Chain.from_urdf(GRIPPER, base=base, tip=tip)
    try:
        again = dk.Chain.from_urdf(chain.to_urdf(), base=base, tip=tip)
    except dk.errors.DualkinError as exc:  # the refusals: finger2 is not finger1's only joint
        assert (base, tip) in {("pad", "f1"), ("f2", "base")}, exc  # or not in its place
        assert "finger2 is a mimic joint of finger1" in _one_line(exc)
        return
    assert (base, tip) not in {("pad", "f1"), ("f2", "base")}
    assert again.joint_names == chain.joint_names and again.kinds == chain.kinds
    np.testing.assert_array_equal(again.limits, chain.limits)
    assert len(set(again.link_names)) == len(again.link_names) and again.tip == tip
    q = np.random.default_rng(3).uniform(-0.5, 0.5, (7, chain.dof))
    np.testing.assert_allclose(again.fk(q).as_matrix(), chain.fk(q).as_matrix(), atol=1e-14)


def test_to_urdf_refuses_two_joints_on_one_variable():
    """A joint mimicking one before it on the path (a 1:1 coupled pair): an error, not an
    IndexError, naming the mimic joint."""
    text = urdf(joint("j1", "a", "b"),
                joint("j2", "b", "c", extra='<origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>'
                      '<limit lower="-1" upper="1"/><mimic joint="j1"/>'), links="a b c")
    chain = dk.Chain.from_urdf(text, tip="c")
    assert chain.dof == 1 and chain.moving_names == ("j1", "j2")
    with pytest.raises(dk.errors.DualkinError, match="j2 is a mimic joint of j1") as info:
        chain.to_urdf()
    _one_line(info.value)



def test_to_urdf_near_gimbal_lock_reads_back_to_rounding():
    """Allegro's thumb seen from its index finger, pitched 9e-10 from 90°: the roll comes
    from two entries of size cos p, ill-conditioned, and the yaw written from two others left
    the pose 4e-10 off; the yaw of what remains once roll and pitch are undone makes up."""
    from robots import robot_path

    chain = dk.Chain.from_urdf(robot_path("allegro_hand_description/urdf/allegro_left_hand.urdf"),
                               base="link_1.0", tip="link_12.0")
    M = chain.fk(np.zeros(chain.dof)).rotation
    assert 1e-10 < np.hypot(M[2, 1], M[2, 2]) < 1e-8  # the case: near gimbal lock
    again = dk.Chain.from_urdf(chain.to_urdf(), base="link_1.0", tip="link_12.0")
    q = np.random.default_rng(5).uniform(-0.2, 0.2, (5, chain.dof))
    np.testing.assert_allclose(again.fk(q).as_matrix(), chain.fk(q).as_matrix(), rtol=0,
                               atol=1e-14)


def test_a_byte_order_mark_and_blank_lines_before_the_declaration(tmp_path):
    """Text read with encoding="utf-8" keeps a file's byte-order mark (it was taken for a
    file name: "cannot read URDF ...: File name too long"); blank lines before the XML
    declaration were "not valid XML" (urdfdom and Pinocchio read both)."""
    text = '<?xml version="1.0" encoding="utf-8"?>\n' + TREE
    want = dk.Chain.from_urdf(text, tip="c")
    sources = ["\ufeff" + text, "\ufeff\n" + text, "\n\n  " + text, " \ufeff" + text,
               ("\ufeff\n" + text).encode("utf-8"), b"\r\n" + text.encode("utf-8")]
    for k, data in enumerate(sources[-2:]):
        (tmp_path / f"r{k}.urdf").write_bytes(data)
        sources.append(tmp_path / f"r{k}.urdf")
    for source in sources:
        chain = dk.Chain.from_urdf(source, tip="c")
        assert chain.joint_names == want.joint_names
        np.testing.assert_array_equal(chain.fk([0.3, -0.2]).as_matrix(),
                                      want.fk([0.3, -0.2]).as_matrix())
