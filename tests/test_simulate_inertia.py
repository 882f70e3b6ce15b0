"""The MuJoCo model of a URDF whose moving link is a point mass (zero inertia about its centre,
accepted by tipqp's URDF rules, refused by MuJoCo: 'inertia must have positive eigenvalues'):
mjcf.py gives it MIN_INERTIA, which leaves the mass and the mass centre as they are."""

import shutil

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco", reason="MuJoCo is the optional extra sim: pip install -e '.[sim]'")

from tipqp.model.planner_config import load_planner_config  # noqa: E402
from tipqp.paths import repo_root  # noqa: E402
from tipqp.sim.mjcf import MIN_INERTIA, build_mjcf  # noqa: E402

# left_link_1's (the right arm's link 1 has the same): a point mass on joint 1's axis moves no
# inertia of its own, but the links beyond it do, so tipqp's mass-matrix rule accepts it
LINK_INERTIA = '<inertia ixx="0.019" ixy="0.0" ixz="0.0" iyy="0.019" iyz="0.0" izz="0.0076"/>'
POINT_MASS = '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>'


def _omms_with(tmp_path, inertia: str):
    folder = tmp_path / "omms"
    shutil.copytree(repo_root() / "scenarios" / "omms", folder)
    urdf = folder / "omms.urdf"
    text = urdf.read_text()
    assert text.count(LINK_INERTIA) == 2 and text.index(LINK_INERTIA) < text.index("right_link_1")
    urdf.write_text(text.replace(LINK_INERTIA, inertia, 1))  # left_link_1 only
    return load_planner_config(folder / "planner.toml")


def test_a_point_mass_link_gets_a_negligible_positive_inertia(tmp_path):
    cfg = _omms_with(tmp_path, POINT_MASS)
    m = mujoco.MjModel.from_xml_string(build_mjcf(cfg, cfg.csp).xml)  # refused before the lift
    link = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "left_joint_1")
    assert np.allclose(m.body_inertia[link], MIN_INERTIA, rtol=1e-9, atol=0.0)
    nominal = _omms_with(tmp_path / "ref", LINK_INERTIA)
    ref = mujoco.MjModel.from_xml_string(build_mjcf(nominal, nominal.csp).xml)
    # the mass and its centre are the URDF's; only that link's inertia differs
    assert m.body_mass.sum() == ref.body_mass.sum()
    assert np.array_equal(m.body_ipos, ref.body_ipos)
    other = [b for b in range(m.nbody) if b != link]
    assert np.array_equal(m.body_inertia[other], ref.body_inertia[other])


def test_a_rod_keeps_its_two_moments_and_gets_a_third(tmp_path):
    rod = '<inertia ixx="0.019" ixy="0" ixz="0" iyy="0.019" iyz="0" izz="0"/>'
    cfg = _omms_with(tmp_path, rod)
    m = mujoco.MjModel.from_xml_string(build_mjcf(cfg, cfg.csp).xml)
    link = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "left_joint_1")
    assert sorted(m.body_inertia[link]) == pytest.approx([MIN_INERTIA, 0.019, 0.019], rel=1e-9, abs=1e-18)
