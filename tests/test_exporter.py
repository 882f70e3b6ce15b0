"""The C++ exporter's CasADi Functions against Pinocchio's numeric Python API."""

from __future__ import annotations

import json
import math

import numpy as np
import pinocchio as pin
import pytest

from tipqp.symbolic.exporter import FUNCTIONS, export_rigid_body, exporter_binary

# Free-floating base with two branches: a revolute chain (one aligned, one unaligned axis,
# offset COMs, full inertias) and a continuous wheel carrying a fixed child link.
URDF = """<?xml version="1.0"?>
<robot name="tiny">
  <link name="base_link">
    <inertial><origin xyz="0.05 -0.02 0.10" rpy="0.1 0.2 0.3"/><mass value="12.0"/>
      <inertia ixx="0.40" ixy="0.01" ixz="-0.02" iyy="0.50" iyz="0.03" izz="0.60"/></inertial>
  </link>
  <joint name="arm_1" type="revolute">
    <parent link="base_link"/><child link="arm_link_1"/>
    <origin xyz="0.20 0.10 0.30" rpy="0.0 0.3 -0.2"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.0" velocity="1.5" effort="40"/>
  </joint>
  <link name="arm_link_1">
    <inertial><origin xyz="0.03 0.01 0.12" rpy="0.2 -0.1 0.4"/><mass value="2.0"/>
      <inertia ixx="0.020" ixy="0.002" ixz="0.001" iyy="0.030" iyz="-0.003" izz="0.015"/></inertial>
  </link>
  <joint name="arm_2" type="revolute">
    <parent link="arm_link_1"/><child link="arm_link_2"/>
    <origin xyz="0.0 0.05 0.25" rpy="0.5 0.0 0.1"/><axis xyz="0 0.6 0.8"/>
    <limit lower="-1.0" upper="1.2" velocity="2.0" effort="20"/>
  </joint>
  <link name="arm_link_2">
    <inertial><origin xyz="0.10 -0.02 0.01" rpy="0 0 0"/><mass value="1.2"/>
      <inertia ixx="0.004" ixy="0.0005" ixz="-0.0003" iyy="0.010" iyz="0.0002" izz="0.011"/></inertial>
  </link>
  <joint name="wheel" type="continuous">
    <parent link="base_link"/><child link="wheel_link"/>
    <origin xyz="-0.15 -0.20 -0.05" rpy="1.5707963267948966 0 0.2"/><axis xyz="0 0 1"/>
    <limit velocity="10.0" effort="5"/>
  </joint>
  <link name="wheel_link">
    <inertial><origin xyz="0.001 0.002 -0.003" rpy="0 0 0"/><mass value="0.8"/>
      <inertia ixx="0.003" ixy="0.0001" ixz="0.0" iyy="0.003" iyz="0.0" izz="0.005"/></inertial>
  </link>
  <joint name="wheel_marker_joint" type="fixed">
    <parent link="wheel_link"/><child link="wheel_marker"/>
    <origin xyz="0.07 0.0 0.02" rpy="0 0.4 0"/>
  </joint>
  <link name="wheel_marker">
    <inertial><origin xyz="0.01 0.0 0.0" rpy="0 0 0"/><mass value="0.3"/>
      <inertia ixx="0.0002" ixy="0.00001" ixz="0.00002" iyy="0.0003" iyz="0.00003" izz="0.0004"/></inertial>
  </link>
</robot>
"""
FRAMES = ["arm_link_2", "wheel_marker", "base_link", "wheel_link"]
N_STATES = 120
RTOL = 1e-10


@pytest.fixture(scope="session")
def urdf_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "tiny.urdf"
    path.write_text(URDF)
    return path


@pytest.fixture(scope="session")
def exported(urdf_path, tmp_path_factory):
    return export_rigid_body(urdf_path, FRAMES, tmp_path_factory.mktemp("export"))


@pytest.fixture
def model(urdf_path):  # per test: test_against_pinocchio changes its gravity
    return pin.buildModelFromUrdf(str(urdf_path), pin.JointModelFreeFlyer())


def pin_config(model, q):
    """Exporter q (one angle per joint) -> Pinocchio q with the base at the identity."""
    qp = pin.neutral(model)
    qp[:7] = [0, 0, 0, 0, 0, 0, 1]
    for j in model.joints[2:]:
        angle = q[j.idx_v - 6]
        if j.nq == 1:
            qp[j.idx_q] = angle
        else:  # continuous joint stored as (cos, sin)
            qp[j.idx_q : j.idx_q + 2] = [math.cos(angle), math.sin(angle)]
    return qp


def states(model):
    rng = np.random.default_rng(20240601)
    for _ in range(N_STATES):
        g_dir = rng.normal(size=3)
        yield (
            rng.uniform(-math.pi, math.pi, model.nv - 6),
            rng.normal(size=model.nv),
            rng.normal(size=model.nv),
            9.81 * g_dir / np.linalg.norm(g_dir),
        )


def assert_close(actual, expected):
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    assert actual.shape == expected.shape
    err = np.max(np.abs(actual - expected))
    assert err <= RTOL * max(1.0, np.max(np.abs(expected))), err


def test_function_signatures(exported, model):
    nj, nv, nf = model.nv - 6, model.nv, len(FRAMES)
    expect = {
        "rnea": ({"q": nj, "v": nv, "a": nv, "g": 3}, {"tau": (nv, 1)}),
        "crba": ({"q": nj}, {"M": (nv, nv)}),
        "com": ({"q": nj}, {"c": (3, 1)}),
        "frames": ({"q": nj}, {"p": (3, nf), "R": (3, 3 * nf)}),
        "jacobians": ({"q": nj}, {"J": (6 * nf, nv)}),
        "bodies": ({"q": nj}, {"p": (3, model.njoints - 1)}),
    }
    assert set(expect) == set(FUNCTIONS)
    for name, (ins, outs) in expect.items():
        f = exported[name]
        assert {f.name_in(i): f.size1_in(i) for i in range(f.n_in())} == ins, name
        assert {f.name_out(i): f.size_out(i) for i in range(f.n_out())} == outs, name


def test_against_pinocchio(exported, model):
    data = model.createData()
    fids = [model.getFrameId(n, pin.BODY) for n in FRAMES]
    for q, v, a, g in states(model):
        qp = pin_config(model, q)
        model.gravity.linear = g
        assert_close(exported["rnea"](q, v, a, g), pin.rnea(model, data, qp, v, a)[:, None])

        M = pin.crba(model, data, qp).copy()
        M = np.triu(M) + np.triu(M, 1).T
        assert_close(exported["crba"](q), M)

        assert_close(exported["com"](q), pin.centerOfMass(model, data, qp)[:, None])

        pin.framesForwardKinematics(model, data, qp)
        p, R = exported["frames"](q)
        assert_close(p, np.column_stack([data.oMf[f].translation for f in fids]))
        assert_close(R, np.hstack([data.oMf[f].rotation for f in fids]))

        J = np.vstack([pin.computeFrameJacobian(model, data, qp, f, pin.LOCAL_WORLD_ALIGNED) for f in fids])
        assert_close(exported["jacobians"](q), J)

        pin.forwardKinematics(model, data, qp)
        assert_close(exported["bodies"](q), np.column_stack([data.oMi[i].translation for i in range(1, model.njoints)]))


def test_mass_matrix_symmetric(exported, model):
    for q, *_ in states(model):
        M = np.array(exported["crba"](q))
        assert np.array_equal(M, M.T)


def test_model_info(exported, model):
    info = exported["model_info"]
    assert info["nv"] == model.nv == 9 and info["nq_pin"] == model.nq == 11 and info["nq"] == 3
    assert info["frames"] == FRAMES
    assert info["bodies"] == ["base_link", "arm_link_1", "arm_link_2", "wheel_link"]
    assert [j["name"] for j in info["joints"]] == ["arm_1", "arm_2", "wheel"]
    assert [j["idx_v"] for j in info["joints"]] == [6, 7, 8]
    assert [j["idx_q"] for j in info["joints"]] == [0, 1, 2]
    assert [(j["lower"], j["upper"], j["velocity"], j["effort"]) for j in info["joints"]] == [
        (-2.5, 2.0, 1.5, 40),
        (-1.0, 1.2, 2.0, 20),
        (None, None, 10.0, 5),
    ]
    assert [j["continuous"] for j in info["joints"]] == [False, False, True]
    assert info["total_mass"] == pytest.approx(12.0 + 2.0 + 1.2 + 0.8 + 0.3, rel=1e-14)


def test_output_is_deterministic(urdf_path, tmp_path):
    export_rigid_body(urdf_path, FRAMES, tmp_path / "a")
    export_rigid_body(urdf_path, FRAMES, tmp_path / "b")
    for name in [f"{n}.casadi" for n in FUNCTIONS] + ["model_info.json"]:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name

    def keys_sorted(obj):
        if isinstance(obj, dict):
            return list(obj) == sorted(obj) and all(keys_sorted(v) for v in obj.values())
        if isinstance(obj, list):
            return all(keys_sorted(v) for v in obj)
        return True

    assert keys_sorted(json.loads((tmp_path / "a" / "model_info.json").read_text()))


def test_cached_binary_is_reused(exported):
    binary = exporter_binary()
    mtime = binary.stat().st_mtime_ns
    assert exporter_binary() == binary and binary.stat().st_mtime_ns == mtime


def test_unknown_frame_is_reported(urdf_path, tmp_path):
    with pytest.raises(RuntimeError, match="no_such_link"):
        export_rigid_body(urdf_path, ["base_link", "no_such_link"], tmp_path)


def test_unreadable_urdf_is_reported(tmp_path):
    with pytest.raises(RuntimeError, match="cannot read URDF"):
        export_rigid_body(tmp_path / "missing.urdf", [], tmp_path / "out")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/>")
    with pytest.raises(RuntimeError):
        export_rigid_body(bad, [], tmp_path / "out2")
