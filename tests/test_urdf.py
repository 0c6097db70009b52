"""URDF chains (parsed by yourdfpy) against the closed form and the DH arms."""

import math

import numpy as np
import pytest

from ltsmc import arms
from ltsmc.util.validation import ParameterError
from ltsmc.arms.description import rpy_matrix
from ltsmc.arms.urdf import read_urdf

PLANAR = """<robot name="planar2">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
    <inertia ixx="1e-4" iyy="0.083" izz="0.083" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
    <inertia ixx="1e-4" iyy="0.083" izz="0.083" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tool"><inertial><origin xyz="0 0 0"/><mass value="0.2"/>
    <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
  <joint name="elbow" type="continuous"><parent link="l1"/><child link="l2"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/></joint>
  <joint name="flange" type="fixed"><parent link="l2"/><child link="tool"/>
    <origin xyz="1 0 0"/></joint>
</robot>
"""


def _write(tmp_path, text, name="arm.urdf"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _states(n, count=50, seed=0):
    rng = np.random.default_rng(seed)
    return (rng.uniform(-np.pi, np.pi, (count, n)), rng.uniform(-2, 2, (count, n)),
            rng.uniform(-5, 5, (count, n)))


def test_planar_urdf_matches_the_closed_form_with_the_fixed_tool_folded_in(tmp_path):
    desc = read_urdf(_write(tmp_path, PLANAR))
    desc = type(desc)(desc.name, desc.links, desc.convention, gravity=(0.0, -9.81, 0.0))
    arm = arms.Arm(desc)
    assert arm.n == 2 and arm.joint_names == ("shoulder", "elbow")
    assert desc.effort == (10.0, float("inf"))       # a continuous joint without <limit>
    np.testing.assert_allclose(arm.qlim[0], [-3, 3])
    q, qd, qdd = _states(2)
    # closed form with the 0.2 kg tool at the tip of link 2 (Spong et al. with m2, lc2, I2
    # of link 2 + tool combined)
    m1, l1, lc1, i1 = 1.0, 1.0, 0.5, 0.083
    m2 = 1.2
    lc2 = (1.0 * 0.5 + 0.2 * 1.0) / m2
    i2 = 0.083 + 1.0 * (0.5 - lc2) ** 2 + 1e-4 + 0.2 * (1.0 - lc2) ** 2
    c2 = np.cos(q[:, 1])
    m11 = m1 * lc1**2 + i1 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + i2
    m12 = m2 * (lc2**2 + l1 * lc2 * c2) + i2
    m22 = np.full_like(m12, m2 * lc2**2 + i2)
    M = np.stack([np.stack([m11, m12], -1), np.stack([m12, m22], -1)], -2)
    np.testing.assert_allclose(arm.mass_matrix(q), M, atol=1e-12)
    g, c12 = 9.81, np.cos(q[:, 0] + q[:, 1])
    G = np.stack([(m1 * lc1 + m2 * l1) * g * np.cos(q[:, 0]) + m2 * lc2 * g * c12,
                  m2 * lc2 * g * c12], -1)
    np.testing.assert_allclose(arm.gravity_torque(q), G, atol=1e-12)


def _mdh_to_urdf(desc) -> str:
    """A modified-DH description written as URDF (joint origin Rx(alpha) Tx(a) Rz(offset)
    Tz(d), axis z, the link's inertial at its COM, axes of the link frame)."""
    from ltsmc.arms.urdf import _rpy
    parts = [f'<robot name="{desc.name}">', '<link name="base"/>']
    parent = "base"
    for i, ln in enumerate(desc.links):
        ca, sa = math.cos(ln.alpha), math.sin(ln.alpha)
        R = rpy_matrix(ln.alpha, 0.0, 0.0) @ rpy_matrix(0.0, 0.0, ln.offset)
        xyz = (ln.a, -sa * ln.d, ca * ln.d)
        r, p, y = _rpy(R)
        xx, yy, zz, xy, yz, xz = ln.inertia
        parts.append(f'<link name="l{i}"><inertial><origin xyz="{ln.com[0]!r} {ln.com[1]!r} '
                     f'{ln.com[2]!r}"/><mass value="{ln.mass!r}"/><inertia ixx="{xx!r}" '
                     f'iyy="{yy!r}" izz="{zz!r}" ixy="{xy!r}" iyz="{yz!r}" ixz="{xz!r}"/>'
                     '</inertial></link>')
        parts.append(f'<joint name="{ln.name}" type="revolute"><parent link="{parent}"/>'
                     f'<child link="l{i}"/><origin xyz="{xyz[0]!r} {xyz[1]!r} {xyz[2]!r}" '
                     f'rpy="{r!r} {p!r} {y!r}"/><axis xyz="0 0 1"/>'
                     f'<limit lower="{ln.qlim[0]!r}" upper="{ln.qlim[1]!r}" effort="{ln.effort!r}" '
                     'velocity="1"/></joint>')
        parent = f"l{i}"
    parts.append("</robot>")
    return "\n".join(parts)


def test_panda_as_urdf_equals_the_dh_arm(tmp_path):
    """The URDF path (fixed origins, Rodrigues rotation) against the modified-DH path of
    the same arm: inverse dynamics and mass matrix to 1e-10."""
    dh = arms.load("panda")
    u = arms.load(_write(tmp_path, _mdh_to_urdf(dh.description)))
    assert u.description.convention == "urdf" and u.n == 7
    assert u.description.effort == dh.description.effort       # <limit effort> is read
    q, qd, qdd = _states(7)
    np.testing.assert_allclose(u.mass_matrix(q), dh.mass_matrix(q), rtol=0, atol=1e-10)
    np.testing.assert_allclose(u.inverse_dynamics(q, qd, qdd), dh.inverse_dynamics(q, qd, qdd),
                               rtol=0, atol=1e-10)


def test_urdf_scenario_runs(tmp_path):
    from ltsmc.scenarios.scenario import load_scenario
    _write(tmp_path, PLANAR)
    (tmp_path / "s.toml").write_text(
        'name = "u"\n[simulation]\nduration = 1.0\n[robot]\nurdf = "arm.urdf"\n'
        '[reference]\nfinal = [0.5, 0.2]\ntime = 0.2\n[controller]\ntype = "smc"\n'
        'lam = 5.0\nK = 20.0\n')
    sc = load_scenario(tmp_path / "s.toml")
    # stored resolved: the written scenario runs again from another folder
    assert sc.resolved["robot"] == {"urdf": str((tmp_path / "arm.urdf").resolve())}
    assert sc.run_metrics().final_error.shape == (1, 2)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "scenario.resolved.toml").write_text(sc.to_toml())
    again = load_scenario(elsewhere / "scenario.resolved.toml")
    assert again.controller.model.description.links == sc.controller.model.description.links


def test_urdf_arm_in_two_blocks_equals_the_reference(tmp_path):
    """A URDF chain (fixed origins, Rodrigues rotation: the branch that once compiled
    wrongly under a larger inlining budget) in the lane-blocked kernel: 70 runs, two
    blocks, equal to the numpy loop to the bit."""
    from ltsmc import simulate
    from ltsmc.controllers import SMC
    from ltsmc.plant.disturbances import BandLimitedWhiteNoise
    from ltsmc.plant.references import Step
    arm = arms.load(_write(tmp_path, PLANAR))
    kw = dict(duration=0.1, batch=70, seed=2, disturbance=BandLimitedWhiteNoise(rms=0.5),
              reference=Step(final=(0.5, 0.2), time=0.02, joints=2))
    a = simulate(SMC(model=arm, lam=5.0, K=20.0), engine_name="reference", **kw)
    b = simulate(SMC(model=arm, lam=5.0, K=20.0), **kw)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.diagnostics["S"], b.diagnostics["S"])


@pytest.mark.parametrize("change, msg", [
    (('<link name="l1"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>', '<link name="l1">'
      '<inertial><origin xyz="0.5 0 0"/><mass value="-1"/>'), "link 'l1' has a non-positive "
     "mass"),
    (('iyy="0.083" izz="0.083" ixy="0" ixz="0" iyz="0"/></inertial></link>\n  <link name="l2">',
      'iyy="0.083" izz="0.083" ixy="1" ixz="0" iyz="0"/></inertial></link>\n  <link name="l2">'),
     "link 'l1' has an inertia tensor that is not positive semi-definite"),
    (('type="continuous"', 'type="prismatic"'), "joint 'elbow' is prismatic and has no "
     "<limit lower upper>"),
    (('type="continuous"', 'type="floating"'), "joint 'elbow' is 'floating'"),
])
def test_bad_urdf_names_the_link_or_joint(tmp_path, change, msg):
    text = PLANAR.replace(*change)
    assert text != PLANAR
    with pytest.raises(ParameterError, match=msg):
        read_urdf(_write(tmp_path, text))


def test_missing_inertial_and_branching_name_the_link(tmp_path):
    text = PLANAR.replace('<link name="l2"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>\n'
                          '    <inertia ixx="1e-4" iyy="0.083" izz="0.083" ixy="0" ixz="0" '
                          'iyz="0"/></inertial></link>', '<link name="l2"/>')
    assert text != PLANAR
    # l2 carries the tool: it has a body; without the tool's mass it has none
    assert read_urdf(_write(tmp_path, text)).links[1].mass == pytest.approx(0.2)
    text = text.replace('<mass value="0.2"/>', '<mass value="0"/>').replace(
        'ixx="1e-4" iyy="1e-4" izz="1e-4"', 'ixx="0" iyy="0" izz="0"')
    with pytest.raises(ParameterError, match="link 'l2' moves \\(joint 'elbow'\\) but has no "
                       "mass, nor has anything attached to it"):
        read_urdf(_write(tmp_path, text))
    branch = PLANAR.replace("</robot>", '<link name="side"/><joint name="j" type="fixed">'
                            '<parent link="l1"/><child link="side"/></joint></robot>')
    with pytest.raises(ParameterError, match="tip_link: is needed: link 'l1' branches into "
                       "'l2', 'side'; the chain could end at 'side', 'tool'"):
        read_urdf(_write(tmp_path, branch))
    assert read_urdf(_write(tmp_path, branch), tip_link="tool").n == 2


# a gripper on the planar arm's tool: one revolute finger (mimicked by a second), a
# massless sensor frame, and the tool itself
GRIPPER = PLANAR.replace("</robot>", """
  <link name="sensor"/>
  <joint name="sensor_mount" type="fixed"><parent link="tool"/><child link="sensor"/>
    <origin xyz="0.05 0 0"/></joint>
  <link name="finger_a"><inertial><origin xyz="0.1 0 0"/><mass value="0.3"/>
    <inertia ixx="1e-4" iyy="2e-4" izz="3e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="finger_b"><inertial><origin xyz="0.1 0 0"/><mass value="0.3"/>
    <inertia ixx="1e-4" iyy="2e-4" izz="3e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="finger_a_joint" type="revolute"><parent link="tool"/><child link="finger_a"/>
    <origin xyz="0.1 0.05 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="finger_b_joint" type="revolute"><parent link="tool"/><child link="finger_b"/>
    <origin xyz="0.1 -0.05 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
    <mimic joint="finger_a_joint" multiplier="-1"/></joint>
</robot>""")


def _fixed_at(text: str, angles: dict) -> str:
    """The same robot with each named revolute joint made fixed, rotated by its angle
    about its z axis (the hand-made equivalent of locking it)."""
    import re
    for name, q in angles.items():
        pat = re.compile(r'<joint name="%s" type="revolute">(.*?)<origin xyz="([^"]*)"/>'
                         r'(.*?)</joint>' % name, re.S)
        text = pat.sub(lambda m: f'<joint name="{name}" type="fixed">{m.group(1)}'
                       f'<origin xyz="{m.group(2)}" rpy="0 0 {q!r}"/></joint>', text)
    return text


def test_a_gripper_is_locked_and_its_bodies_ride_on_the_last_link(tmp_path):
    """Joints off the chain are locked (a mimic follows its leader) and their bodies are
    attached to the link they hang from: M(q) and the bias equal those of the same robot
    with the finger joints made fixed at those angles by hand; a massless frame is no
    body; what was done is in the notes."""
    locked = read_urdf(_write(tmp_path, GRIPPER), tip_link="tool",
                       lock={"finger_a_joint": 0.4})
    by_hand = read_urdf(_write(tmp_path, _fixed_at(GRIPPER, {"finger_a_joint": 0.4,
                                                            "finger_b_joint": -0.4}), "h.urdf"),
                        tip_link="tool")
    assert locked.n == by_hand.n == 2
    assert "locked 'finger_b_joint' at -0.4" in locked.notes and \
        "frame 'sensor' (no mass)" in locked.notes
    a, b = arms.Arm(locked), arms.Arm(by_hand)
    q, qd, qdd = _states(2)
    np.testing.assert_allclose(a.mass_matrix(q), b.mass_matrix(q), rtol=0, atol=1e-13)
    np.testing.assert_allclose(a.inverse_dynamics(q, qd, qdd), b.inverse_dynamics(q, qd, qdd),
                               rtol=0, atol=1e-12)
    # the fingers' 0.6 kg ride on link 2: its mass is 1 + 0.2 + 0.6
    assert locked.links[1].mass == pytest.approx(1.8, rel=1e-15)
    neutral = read_urdf(_write(tmp_path, GRIPPER), tip_link="tool")
    assert not np.allclose(arms.Arm(neutral).mass_matrix(q), a.mass_matrix(q))


def test_bad_lock_and_joint_lists_name_the_key(tmp_path):
    path = _write(tmp_path, GRIPPER)
    with pytest.raises(ParameterError, match=r"robot.lock.thumb: is not a joint of the URDF"):
        read_urdf(path, tip_link="tool", lock={"thumb": 0.1})
    with pytest.raises(ParameterError, match=r"robot.lock.elbow: is a joint that moves"):
        read_urdf(path, tip_link="tool", lock={"elbow": 0.1})
    with pytest.raises(ParameterError, match=r"robot.joints: must lie on one path from the "
                       r"base.*not a chain"):
        read_urdf(path, joints=["finger_a_joint", "finger_b_joint"])
    with pytest.raises(ParameterError, match=r"robot.joints: is not a joint of the URDF"):
        read_urdf(path, joints=["shoulder", "wrist"])
    three = ["shoulder", "elbow", "finger_a_joint"]
    with pytest.raises(ParameterError, match=r"joint 'finger_b_joint' mimics "
                       r"'finger_a_joint', which moves \(a coupled joint is not a serial "
                       r"chain\): lock the leader too, or give 'finger_b_joint' a position"):
        read_urdf(path, joints=three)
    desc = read_urdf(path, joints=three, lock={"finger_b_joint": 0.1})
    assert desc.joint_names == tuple(three) and "locked 'finger_b_joint' at 0.1" in desc.notes
    assert desc.velocity == (5.0, float("inf"), 1.0) and desc.effort[2] == 1.0


def test_a_long_chain_has_no_joint_cap(tmp_path):
    """Ten revolute joints load and give a symmetric positive-definite mass matrix."""
    n = 10
    links = "".join(f'<link name="l{i}"><inertial><origin xyz="0.05 0 0"/><mass value="0.5"/>'
                    f'<inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/>'
                    f'</inertial></link>' for i in range(1, n + 1))
    joints = "".join(f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/>'
                     f'<child link="l{i}"/><origin xyz="0.1 0 0" rpy="{0.3 * i} 0 0"/>'
                     f'<axis xyz="0 {i % 2} {1 - i % 2}"/>'
                     f'<limit lower="-2" upper="2" effort="5" velocity="2"/></joint>'
                     for i in range(1, n + 1))
    desc = read_urdf(_write(tmp_path, f'<robot name="long"><link name="l0"/>{links}{joints}'
                                      '</robot>'))
    assert desc.n == n
    M = arms.Arm(desc).mass_matrix(_states(n, 5)[0])
    np.testing.assert_allclose(M, np.swapaxes(M, 1, 2), atol=1e-15)
    assert np.linalg.eigvalsh(M).min() > 0


def test_arm_show_prints_the_chain_and_draws_it(tmp_path, capsys):
    from ltsmc.cli import main
    path = _write(tmp_path, GRIPPER)
    png = tmp_path / "chain.png"
    assert main(["arm", "show", str(path), "--tip-link", "tool", "--lock",
                 "finger_a_joint=0.4", "--out", str(png)]) == 0
    out = capsys.readouterr().out
    assert "| 1 | shoulder | 1 | -3 … 3 | 10 | 5 |" in out
    assert "| 2 | elbow | 1.8 |" in out                   # link 2 + tool + fingers
    assert "- locked 'finger_b_joint' at -0.4" in out and "- frame 'sensor' (no mass)" in out
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert main(["arm", "show", str(path), "--lock", "finger_a_joint"]) == 2
    assert main(["arm", "show", "puma560", "--no-figure"]) == 2
    assert "explicit PUMA model has no link chain" in capsys.readouterr().err


def test_the_files_a_urdf_tuning_writes_run_again_from_another_folder(tmp_path):
    """tuned/<law>.toml and scenario.resolved.toml of a URDF scenario store the URDF's
    resolved path: copied elsewhere, they load and run."""
    import shutil

    from ltsmc.cli import main
    from ltsmc.scenarios.scenario import load_scenario
    from ltsmc.tuning.run import run_tuning
    _write(tmp_path, PLANAR)
    (tmp_path / "base.toml").write_text(
        'name = "u"\n[simulation]\nduration = 0.2\n[robot]\nurdf = "arm.urdf"\n'
        '[reference]\nfinal = [0.5, 0.2]\ntime = 0.05\n[controller]\ntype = "smc"\n'
        'lam = 5.0\nK = 20.0\n')
    (tmp_path / "t.toml").write_text(
        'name = "ut"\nbase = "base.toml"\n[tune]\nlaws = ["smc"]\nbudget = 8\npopulation = 4\n'
        'seeds = 1\neval_seeds = 1\n[objective]\nitae = 1.0\n[space.smc]\n'
        'lam = { low = 1.0, high = 20.0 }\nK = { low = 5.0, high = 50.0 }\n')
    run_tuning(str(tmp_path / "t.toml"), tmp_path / "out", quiet=True)
    assert main(["run", str(tmp_path / "base.toml"), "--out", str(tmp_path / "run"),
                 "--no-figure"]) == 0
    away = tmp_path / "elsewhere"
    away.mkdir()
    for src in (tmp_path / "out" / "tuned" / "smc.toml",
                tmp_path / "run" / "scenario.resolved.toml"):
        shutil.copy(src, away / src.name)
        sc = load_scenario(away / src.name)
        assert sc.plant.n == 2 and sc.run_metrics().final_error.shape == (1, 2)


CART_POLE = """<robot name="cartpole">
  <link name="rail"/>
  <link name="cart"><inertial><origin xyz="0 0 0"/><mass value="2.0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="pole"><inertial><origin xyz="0.5 0 0"/><mass value="0.3"/>
    <inertia ixx="1e-4" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="slide" type="prismatic"><parent link="rail"/><child link="cart"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-2" upper="2" effort="50" velocity="3"/></joint>
  <joint name="hinge" type="continuous"><parent link="cart"/><child link="pole"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/></joint>
</robot>
"""


def test_a_prismatic_joint_moves_cart_pole_against_the_closed_form(tmp_path):
    """A cart on a rail (prismatic) with a pole (revolute): M(q) and the gravity torque
    equal the closed form, and the compiled kernel equals the numpy loop bit for bit."""
    from ltsmc import simulate
    from ltsmc.controllers import SMC
    from ltsmc.plant.references import Step
    desc = read_urdf(_write(tmp_path, CART_POLE))
    assert [ln.prismatic for ln in desc.links] == [True, False]
    desc = type(desc)(desc.name, desc.links, desc.convention, gravity=(0.0, -9.81, 0.0))
    arm = arms.Arm(desc)
    q = np.column_stack([np.linspace(-1, 1, 7), np.linspace(-3, 3, 7)])
    mc, mp, l, izz = 2.0, 0.3, 0.5, 0.02
    th = q[:, 1]
    M = np.zeros((7, 2, 2))
    M[:, 0, 0] = mc + mp
    M[:, 0, 1] = M[:, 1, 0] = -mp * l * np.sin(th)
    M[:, 1, 1] = mp * l * l + izz
    np.testing.assert_allclose(arm.mass_matrix(q), M, rtol=0, atol=1e-13)
    G = np.column_stack([np.zeros(7), mp * 9.81 * l * np.cos(th)])
    np.testing.assert_allclose(arm.gravity_torque(q), G, rtol=0, atol=1e-12)
    kw = dict(reference=Step(final=(0.3, 0.5), time=0.0, joints=2), duration=0.1, batch=70,
              seed=1)
    ctrl = SMC(model=arms.load(_write(tmp_path, CART_POLE)), lam=5.0, K=5.0,
               gain_units="acceleration")
    a = simulate(ctrl, engine_name="reference", **kw)
    b = simulate(ctrl, **kw)
    np.testing.assert_array_equal(a.q, b.q)


_NO_L2 = ('<link name="l2"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>\n    <inertia '
          'ixx="1e-4" iyy="0.083" izz="0.083" ixy="0" ixz="0" iyz="0"/></inertial></link>',
          '<link name="l2"/>')
_NO_TOOL = ('<mass value="0.2"/>\n    <inertia ixx="1e-4" iyy="1e-4" izz="1e-4"',
            '<mass value="0"/>\n    <inertia ixx="0" iyy="0" izz="0"')
_NOT_PSD = ('ixx="1e-4" iyy="0.083" izz="0.083" ixy="0" ixz="0" iyz="0"/></inertial></link>\n  '
            '<link name="l2">', 'ixx="1e-4" iyy="0.083" izz="0.083" ixy="1" ixz="0" iyz="0"/>'
            '</inertial></link>\n  <link name="l2">')


@pytest.mark.parametrize("changes, args, msg", [
    ((_NO_L2, _NO_TOOL), [], "link 'l2' moves (joint 'elbow') but has no mass"),
    ((_NOT_PSD,), [], "link 'l1' has an inertia tensor that is not positive semi-definite"),
    ((), ["--lock", "thumb=0.1"], "robot.lock.thumb: is not a joint of the URDF"),
    ((), ["--joints", "elbow,shoulder"], "robot.joints: must lie on one path"),
], ids=["no-mass-on-a-moving-link", "not-psd", "unknown-lock", "not-a-chain"])
def test_bad_urdfs_exit_2_with_one_line_naming_the_link_or_key(tmp_path, capsys, changes,
                                                                 args, msg):
    from ltsmc.cli import main
    text = PLANAR
    for old, new in changes:
        assert old in text
        text = text.replace(old, new)
    assert main(["arm", "show", str(_write(tmp_path, text)), "--no-figure", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and msg in err, err


def test_a_urdf_of_example_robot_data_is_named_by_the_package_and_kept_so(tmp_path):
    """``urdf = "example-robot-data:<path>"`` reads the installed package's file and the
    resolved scenario keeps the name (it runs on another machine); a wrong path or a missing
    package is one line naming the key."""
    pytest.importorskip("yourdfpy")
    from importlib.metadata import PackageNotFoundError, distribution

    from ltsmc.arms.urdf import urdf_path
    from ltsmc.scenarios.scenario import load_scenario, shipped_scenario_path
    try:
        distribution("example-robot-data")
    except PackageNotFoundError:
        with pytest.raises(ParameterError, match="needs the example-robot-data package"):
            urdf_path("example-robot-data:ur_description/urdf/ur5_robot.urdf")
        return
    sc = load_scenario(shipped_scenario_path("ur5-real-quintic"))
    assert sc.resolved["robot"]["urdf"] == "example-robot-data:ur_description/urdf/ur5_robot.urdf"
    assert sc.plant.n == 6
    assert arms.load("example-robot-data:ur_description/urdf/ur5_robot.urdf",
                     tip_link="tool0").n == 6                      # the library call too
    with pytest.raises(ParameterError, match="robot.urdf: no such file in example-robot-data"):
        sc.replace({"robot.urdf": "example-robot-data:nope/robot.urdf"})
