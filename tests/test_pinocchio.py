"""Real robots as they ship, cross-checked against Pinocchio.

The URDFs are example-robot-data's (the maintained collection the Pinocchio and Crocoddyl
projects use), read by ltsmc's reader with its choice of moving chain; Pinocchio builds the
full tree from the same file and reduces it with ``buildReducedModel``, locking every other
joint at the position ltsmc locked it.  The mass matrix (CRBA), the bias (RNEA at zero
acceleration: Coriolis, centrifugal and gravity) and the forward dynamics (ABA) must agree
to 1e-10 at random states.  Needs the test extra (``pin``, ``example-robot-data``).
"""

from pathlib import Path

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio", reason="Pinocchio (pip install pin) is in the test "
                          "extra: pip install -e '.[test]'")
pytest.importorskip("yourdfpy", reason="the URDF reader needs ltsmc[urdf]")

from ltsmc import arms  # noqa: E402
from ltsmc.arms.urdf import read_urdf  # noqa: E402


def _robots_dir() -> Path:
    from ltsmc.util.validation import ParameterError
    from ltsmc.arms.urdf import robot_data_dir
    try:
        return robot_data_dir()
    except ParameterError:
        pytest.skip("example-robot-data is in the test extra: pip install -e '.[test]'")


#: (id, file under robots/, base_link, tip_link, joints that move: n)
ROBOTS = [
    # a prismatic joint that moves: the first finger slides, the second (its mimic) is
    # locked half open
    ("panda-arm-and-a-sliding-finger", "panda_description/urdf/panda.urdf", None,
     {"joints": [f"panda_joint{i}" for i in range(1, 8)] + ["panda_finger_joint1"],
      "lock": {"panda_finger_joint2": 0.02}}, 8),
    ("ur3", "ur_description/urdf/ur3_robot.urdf", None, "tool0", 6),
    ("ur5", "ur_description/urdf/ur5_robot.urdf", None, "tool0", 6),
    ("ur10", "ur_description/urdf/ur10_robot.urdf", None, "tool0", 6),
    ("panda-hand-fingers-locked", "panda_description/urdf/panda.urdf", None, "panda_hand", 7),
    ("kinova-j2s6s200", "kinova_description/robots/kinova.urdf", None,
     "j2s6s200_end_effector", 6),
    # torso (2), left arm (7) and gripper (1) of the humanoid; head, right arm, right
    # gripper and legs locked with their bodies
    ("talos-torso-left-arm-10", "talos_data/robots/talos_reduced.urdf", None,
     "gripper_left_motor_double_link", 10),
]


def _read(path: Path, base, tip):
    """ltsmc's chain of the file: to ``tip`` (a link name), or by ``joints`` and ``lock``."""
    if isinstance(tip, dict):
        return read_urdf(path, base, None, **tip)
    return read_urdf(path, base, tip)


def _chain_args(tip) -> tuple[str, list[str]]:
    """The same choice as scenario [robot] lines and as ``ltsmc arm show`` options."""
    if isinstance(tip, dict):
        lock = ", ".join(f"{k} = {v!r}" for k, v in tip["lock"].items())
        joints = ", ".join(f'"{j}"' for j in tip["joints"])
        return (f"joints = [{joints}]\nlock = {{ {lock} }}\n",
                ["--joints", ",".join(tip["joints"]),
                 *[a for k, v in tip["lock"].items() for a in ("--lock", f"{k}={v}")]])
    return f'tip_link = "{tip}"\n', ["--tip-link", tip]


def _pin_reduced(path: Path, desc, q_lock: dict):
    """Pinocchio's model of the same file with every joint but ``desc``'s locked where
    ltsmc locked it."""
    full = pin.buildModelFromUrdf(str(path))
    q_ref = pin.neutral(full)
    lock_ids = []
    for jid in range(1, full.njoints):
        name = full.names[jid]
        if name in desc.joint_names:
            continue
        lock_ids.append(jid)
        j = full.joints[jid]
        if j.nq == 1:
            q_ref[j.idx_q] = q_lock.get(name, 0.0)
    model = pin.buildReducedModel(full, lock_ids, q_ref)
    assert tuple(model.names[1:]) == desc.joint_names
    return model


def _pin_q(model, q: np.ndarray) -> np.ndarray:
    """Pinocchio's configuration of joint angles ``q`` (a continuous joint is cos, sin)."""
    out = np.empty(model.nq)
    for k, j in enumerate(model.joints[1:]):
        if j.nq == 2:
            out[j.idx_q:j.idx_q + 2] = np.cos(q[k]), np.sin(q[k])
        else:
            out[j.idx_q] = q[k]
    return out


def _locks(desc) -> dict:
    out = {}
    for note in desc.notes:
        if note.startswith("locked "):
            name, _, value = note[len("locked "):].rpartition(" at ")
            out[name.strip("'")] = float(value)
    return out


@pytest.mark.parametrize("robot", ROBOTS, ids=[r[0] for r in ROBOTS])
def test_mass_matrix_bias_and_forward_dynamics_equal_pinocchio(robot):
    _, rel, base, tip, n = robot
    path = _robots_dir() / rel
    desc = _read(path, base, tip)
    assert desc.n == n
    arm = arms.Arm(desc)
    model = _pin_reduced(path, desc, _locks(desc))
    data = model.createData()
    rng = np.random.default_rng(7)
    for _ in range(20):
        lo, hi = np.maximum(arm.qlim[:, 0], -np.pi), np.minimum(arm.qlim[:, 1], np.pi)
        q = rng.uniform(lo, hi)              # (a prismatic joint's range is in metres)
        qd = rng.uniform(-2.0, 2.0, n)
        tau = rng.uniform(-5.0, 5.0, n)
        qp = _pin_q(model, q)
        M_pin = pin.crba(model, data, qp)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        np.testing.assert_allclose(arm.mass_matrix(q[None])[0], M_pin, rtol=1e-10, atol=1e-10)
        bias = pin.rnea(model, data, qp, qd, np.zeros(n))
        np.testing.assert_allclose(arm.inverse_dynamics(q[None], qd[None], np.zeros((1, n)))[0],
                                   bias, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(arm.forward_dynamics(q[None], qd[None], tau[None])[0],
                                   pin.aba(model, data, qp, qd, tau), rtol=1e-10, atol=1e-10)


def test_the_panda_hand_and_fingers_ride_on_link_7():
    """Panda to panda_hand: the two prismatic fingers (one mimics the other) are locked at
    their neutral position; every body of the file but the base's is carried by a moving
    joint (the hand and fingers by joint 7), and massless frames carry nothing."""
    import yourdfpy
    path = _robots_dir() / "panda_description/urdf/panda.urdf"
    desc = read_urdf(path, tip_link="panda_hand")
    assert "locked 'panda_finger_joint1' at 0" in desc.notes
    assert "locked 'panda_finger_joint2' at 0" in desc.notes
    robot = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False,
                               build_collision_scene_graph=False,
                               load_collision_meshes=False).robot
    mass = {ln.name: (ln.inertial.mass if ln.inertial is not None else 0.0)
            for ln in robot.links}
    moved = sum(m for name, m in mass.items() if name != "panda_link0")
    assert sum(ln.mass for ln in desc.links) == pytest.approx(moved, rel=1e-14)
    hand = mass["panda_link7"] + mass["panda_hand"] + mass["panda_leftfinger"] \
        + mass["panda_rightfinger"]
    assert desc.links[-1].mass == pytest.approx(hand, rel=1e-14) and hand > mass["panda_link7"]


@pytest.mark.parametrize("robot", ROBOTS, ids=[r[0] for r in ROBOTS])
def test_each_robot_runs_smc_and_computed_torque_from_a_scenario_and_is_drawn(robot, tmp_path):
    """From a scenario file naming the URDF (the reference engine, a short run: the physics
    is checked above, the compiled engine on other arms), both laws track a small step;
    ``ltsmc arm show`` draws the chain."""
    from ltsmc.cli import main
    from ltsmc.records.trajectory import Trajectory
    name, rel, base, tip, n = robot
    arm = arms.Arm(_read(_robots_dir() / rel, base, tip))
    lo, hi = arm.qlim[:, 0], arm.qlim[:, 1]
    mid = np.clip(0.0, lo + 0.25 * (hi - lo), hi - 0.25 * (hi - lo))
    step = np.minimum(0.05, 0.1 * (hi - lo))
    robot_lines, show_args = _chain_args(tip)
    for law, gains in (("smc", 'lam = 20.0\nK = 5.0\nphi = 0.05\ngain_units = "acceleration"'),
                       ("computed-torque", "Kp = 400.0\nKv = 40.0")):
        (tmp_path / f"{law}.toml").write_text(
            f'name = "{name}-{law}"\n[simulation]\nduration = 0.05\n[robot]\n'
            f'urdf = "{_robots_dir() / rel}"\n{robot_lines}[reference]\n'
            f"initial = {mid.tolist()}\nfinal = {(mid + step).tolist()}\ntime = 0.0\n"
            f'[controller]\ntype = "{law}"\n{gains}\n')
        out = tmp_path / law
        assert main(["run", str(tmp_path / f"{law}.toml"), "--engine", "reference",
                     "--no-figure", "--out", str(out)]) == 0
        tr = Trajectory.load(out / "trajectory.npz")
        err = np.abs(tr.e[0])
        assert np.isfinite(tr.q).all() and (err[-1] < err[1]).all(), (law, err[[1, -1]])
    png = tmp_path / "chain.png"
    assert main(["arm", "show", str(_robots_dir() / rel), *show_args, "--out", str(png)]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG"
