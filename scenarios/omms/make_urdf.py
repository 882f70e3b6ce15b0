"""Turn the OMMS parameters of Table I (scenarios/omms/table1.toml) into a URDF.

Usage (a script beside its data, like scenarios/mecanum6/make_urdf.py: the OMMS's own tool, not
part of the generic model package, whose every file is hashed into each robot's manifest)::

    .venv/bin/python scenarios/omms/make_urdf.py scenarios/omms/table1.toml scenarios/omms/omms.urdf

Every choice the paper leaves open is a decision of docs/model.md; the decision ids
(E1..E9, M1..M10) are cited next to the code that implements them. In short:

* root link ``trunk`` = frame C; three ``continuous`` wheel joints ``wheel_i_joint`` whose
  child frames have z along the (radial) wheel axis, centred at ``contact_radius`` in the
  plane z = 0 of C (M3);
* per arm a fixed joint to ``left_base``/``right_base`` (frame L/R at g_cl(0)/g_cr(0)),
  then seven revolute joints. Joint frame i has the orientation of L (R) at zero angles,
  its origin is the point of axis i closest to the previous joint frame's origin (the arm
  base's origin for joint 1), and its axis is ``w_i``. Zero angles of the URDF are zero
  angles of the POE formula (M4);
* link mass centres by the ``link_com`` rule (M5, M6), end-effector frames ``*_ee`` at the
  wrist centre and load frames ``*_load`` at link 7's mass centre (M7), both massless.

The output is byte-deterministic: a fixed element order and floats written with ``repr``.
"""

from __future__ import annotations

import argparse
import math
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tipqp.errors import TipqpError
from tipqp.model import exact, poe

FORMAT = "tipqp-table1/1"
ARM_DOF = 7
EFFORT = 100.0  # URDF <limit effort>: not used by tipqp, required by the URDF format

# Tolerances of the consistency checks on the input.
TOL_EXACT = 1e-9  # unit axes, zero pitch, axes meeting at a point
TOL_ROT_PRINT = 5e-5  # printed 4-digit rotation entries vs the exact rotation used (E9)
TOL_AXIS_PRINT = 5e-4  # printed wheel axes (0.866) vs the exact radial directions (E9)

LINK_COM_RULES = ("shoulder", "mid_shoulder_elbow", "mid_elbow_wrist", "elbow", "wrist", "section5")

_SCHEMA: dict[str, set[str] | None] = {
    "format": None,
    "twist_convention": None,
    "trunk": {"mass", "inertia_diag"},
    "wheels": {
        "mass",
        "inertia_diag",
        "xi_w1",
        "xi_w2",
        "xi_w3",
        "axis_angle_deg",
        "qd_limit_unit_printed",
        "qdd_limit_unit_printed",
        "qd_limit",
        "qdd_limit",
    },
    "left_arm": {
        "g_cl0_printed",
        "g_cl0_yaw_deg",
        "g_cl0_translation",
        *(f"xi_l{i}" for i in range(1, 8)),
        "xi_l2_printed",
        "mass",
        "inertia_diag",
        "q_low_deg",
        "q_high_deg",
        "qd_limit_unit_printed",
        "qdd_limit_unit_printed",
        "qd_limit",
        "qdd_limit",
    },
    "right_arm": {
        "g_cr0_printed",
        "g_cr0_yaw_deg",
        "g_cr0_translation",
        *(f"xi_r{i}" for i in range(1, 8)),
        "mass",
        "inertia_diag",
        "q_low_deg",
        "q_low_deg_printed",
        "q_high_deg",
        "qd_limit_unit_printed",
        "qdd_limit_unit_printed",
        "qd_limit",
        "qdd_limit",
    },
    "initial_configuration": {"q_w_deg", "q_l_deg", "q_r_deg"},
    "section5": {"link7_com_left_C", "link7_com_right_C"},
    "model_decisions": {"trunk_com_C", "wheel_radius", "contact_radius", "link_com"},
}
# Fields that document the print and are not needed to build the model.
_OPTIONAL = {"xi_l2_printed", "q_low_deg_printed", "qd_limit_unit_printed", "qdd_limit_unit_printed"}


# --------------------------------------------------------------------------------------
# Reading and validating the TOML
# --------------------------------------------------------------------------------------


def _describe(x) -> str:
    if isinstance(x, bool):
        return f"boolean {x}"
    if isinstance(x, (int, float)):
        return f"number {x!r}"
    if isinstance(x, str):
        return f"string {x!r}"
    if isinstance(x, list):
        return f"list of length {len(x)}: {x!r}"
    if isinstance(x, dict):
        return f"table with keys {sorted(x)}"
    return repr(x)


class _Reader:
    """Typed access to the parsed TOML; every failure raises TipqpError(file, field, ...)."""

    def __init__(self, path: Path, data: dict):
        self.path = path
        self.data = data

    def fail(self, fld: str, expected: str, found) -> TipqpError:
        return TipqpError(self.path, fld, expected, found)

    def raw(self, section: str | None, key: str):
        fld = key if section is None else f"{section}.{key}"
        table = self.data if section is None else self.data.get(section)
        if table is None:
            raise self.fail(section, "a table [" + section + "]", "nothing (missing section)")
        if not isinstance(table, dict):
            raise self.fail(section, "a table", _describe(table))
        if key not in table:
            raise self.fail(fld, "a value", "nothing (missing field)")
        return fld, table[key]

    @staticmethod
    def _is_num(x) -> bool:
        return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)

    def string(self, section, key) -> str:
        fld, x = self.raw(section, key)
        if not isinstance(x, str):
            raise self.fail(fld, "a string", _describe(x))
        return x

    def number(self, section, key, *, positive: bool = False) -> float:
        fld, x = self.raw(section, key)
        if not self._is_num(x):
            raise self.fail(fld, "a finite number", _describe(x))
        if positive and not x > 0:
            raise self.fail(fld, "a positive number", _describe(x))
        return float(x)

    def vector(self, section, key, n: int, *, positive: bool = False) -> np.ndarray:
        fld, x = self.raw(section, key)
        if not (isinstance(x, list) and len(x) == n and all(self._is_num(e) for e in x)):
            raise self.fail(fld, f"a list of {n} finite numbers", _describe(x))
        if positive and not all(e > 0 for e in x):
            raise self.fail(fld, f"a list of {n} positive numbers", _describe(x))
        return np.array([float(e) for e in x])

    def matrix(self, section, key, rows: int, cols: int, *, positive: bool = False) -> np.ndarray:
        fld, x = self.raw(section, key)
        ok = (
            isinstance(x, list)
            and len(x) == rows
            and all(isinstance(r, list) and len(r) == cols and all(self._is_num(e) for e in r) for r in x)
        )
        if not ok:
            raise self.fail(fld, f"a list of {rows} lists of {cols} finite numbers", _describe(x))
        if positive and not all(e > 0 for r in x for e in r):
            raise self.fail(fld, f"a list of {rows} lists of {cols} positive numbers", _describe(x))
        return np.array([[float(e) for e in r] for r in x])

    def strings(self, section, key, n: int) -> list[str]:
        fld, x = self.raw(section, key)
        if not (isinstance(x, list) and len(x) == n and all(isinstance(e, str) for e in x)):
            raise self.fail(fld, f"a list of {n} strings", _describe(x))
        return list(x)

    def check_schema(self):
        for key, value in self.data.items():
            if key not in _SCHEMA:
                raise self.fail(key, "one of " + ", ".join(sorted(_SCHEMA)), "an unknown field")
            allowed = _SCHEMA[key]
            if allowed is None:
                continue
            if not isinstance(value, dict):
                raise self.fail(key, "a table", _describe(value))
            for sub in value:
                if sub not in allowed:
                    raise self.fail(
                        f"{key}.{sub}", "no such field (known: " + ", ".join(sorted(allowed)) + ")", "an unknown field"
                    )
        for key, allowed in _SCHEMA.items():
            if key not in self.data:
                raise self.fail(key, "a value" if allowed is None else f"a table [{key}]", "nothing (missing)")
            if allowed is None:
                continue
            for sub in sorted(allowed - _OPTIONAL):
                if sub not in self.data[key]:
                    raise self.fail(f"{key}.{sub}", "a value", "nothing (missing field)")


@dataclass
class Arm:
    side: str  # "left" | "right"
    letter: str  # "l" | "r"
    base_frame: str  # "L" | "R"
    g_c0: np.ndarray  # 4x4, base frame in C (exact rotation, E9)
    yaw: float  # rad, rotation of g_c0 about z
    twists: np.ndarray  # 7x6, in the base frame
    mass: np.ndarray  # 7
    inertia: np.ndarray  # 7x3 diagonals
    q_low: np.ndarray  # 7, rad
    q_high: np.ndarray  # 7, rad
    qd_limit: np.ndarray  # 7, rad/s
    qdd_limit: np.ndarray  # 7, rad/s^2
    q0: np.ndarray  # 7, rad: initial configuration of section 5
    link7_com_C: np.ndarray  # 3: section 5
    # Derived geometry, in the base frame at zero angles (filled by _arm_geometry):
    origins: np.ndarray = field(default=None)  # 7x3 joint-frame origins
    shoulder: np.ndarray = field(default=None)
    elbow: np.ndarray = field(default=None)
    wrist: np.ndarray = field(default=None)
    com: np.ndarray = field(default=None)  # 7x3 link mass centres
    c7_local: np.ndarray = field(default=None)  # link 7 mass centre in link 7's frame


@dataclass
class Table1:
    path: Path
    trunk_mass: float
    trunk_inertia: np.ndarray
    trunk_com: np.ndarray
    wheel_mass: np.ndarray
    wheel_inertia: np.ndarray
    wheel_angles: np.ndarray  # rad
    wheel_radius: float
    contact_radius: float
    wheel_qd_limit: float
    wheel_qdd_limit: float
    q_w0: np.ndarray
    link_com: list[str]
    left: Arm
    right: Arm

    @property
    def arms(self) -> tuple[Arm, Arm]:
        return (self.left, self.right)

    def total_mass(self) -> float:
        return float(self.trunk_mass + self.wheel_mass.sum() + self.left.mass.sum() + self.right.mass.sum())


def _check_inertia(r: _Reader, fld: str, diag: np.ndarray):
    a, b, c = diag
    if not (a <= b + c and b <= a + c and c <= a + b):
        raise r.fail(
            fld,
            "a physically consistent inertia (each diagonal entry at most the sum of the other two)",
            list(map(float, diag)),
        )


def _check_revolute(r: _Reader, fld: str, xi: np.ndarray):
    w = xi[3:]
    if abs(float(np.linalg.norm(w)) - 1.0) > TOL_EXACT:
        raise r.fail(fld, "a revolute twist [-w x p; w] with a unit axis w", f"|w| = {float(np.linalg.norm(w))!r}")
    if abs(float(w @ xi[:3])) > TOL_EXACT:
        raise r.fail(fld, "a revolute twist [-w x p; w] (zero pitch: w . v = 0)", f"w . v = {float(w @ xi[:3])!r}")


def _read_arm(r: _Reader, side: str) -> Arm:
    sec = f"{side}_arm"
    letter = side[0]
    base = letter.upper()
    gname = f"g_c{letter}0"
    printed = r.matrix(sec, f"{gname}_printed", 4, 4)
    yaw_deg = r.number(sec, f"{gname}_yaw_deg")
    trans = r.vector(sec, f"{gname}_translation", 3)
    yaw = math.radians(yaw_deg)
    g = poe.transform(poe.rot_z(yaw), trans)
    dev = float(np.max(np.abs(g[:3, :3] - printed[:3, :3])))
    if dev > TOL_ROT_PRINT:
        raise r.fail(
            f"{sec}.{gname}_yaw_deg",
            f"a rotation about z matching {sec}.{gname}_printed to {TOL_ROT_PRINT} (erratum E9)",
            f"{yaw_deg!r} deg, largest deviation {dev:.3g}",
        )
    if (
        float(np.max(np.abs(printed[:3, 3] - trans))) > TOL_EXACT
        or float(np.max(np.abs(printed[3] - np.array([0.0, 0.0, 0.0, 1.0])))) > 0.0
    ):
        raise r.fail(
            f"{sec}.{gname}_translation",
            f"the translation column of {sec}.{gname}_printed (and a last row [0, 0, 0, 1] there)",
            list(map(float, trans)),
        )
    twists = np.zeros((ARM_DOF, 6))
    for i in range(ARM_DOF):
        key = f"xi_{letter}{i + 1}"
        twists[i] = r.vector(sec, key, 6)
        _check_revolute(r, f"{sec}.{key}", twists[i])
    mass = r.vector(sec, "mass", ARM_DOF, positive=True)
    inertia = r.matrix(sec, "inertia_diag", ARM_DOF, 3, positive=True)
    for i in range(ARM_DOF):
        _check_inertia(r, f"{sec}.inertia_diag[{i}]", inertia[i])
    q_low_deg = r.vector(sec, "q_low_deg", ARM_DOF)
    q_high_deg = r.vector(sec, "q_high_deg", ARM_DOF)
    for i in range(ARM_DOF):
        if not q_low_deg[i] < q_high_deg[i]:
            raise r.fail(
                f"{sec}.q_low_deg[{i}]",
                f"a value below {sec}.q_high_deg[{i}] = {float(q_high_deg[i])!r}",
                float(q_low_deg[i]),
            )
    qd = r.vector(sec, "qd_limit", ARM_DOF, positive=True)
    qdd = r.vector(sec, "qdd_limit", ARM_DOF, positive=True)
    q0_deg = r.vector("initial_configuration", f"q_{letter}_deg", ARM_DOF)
    for i in range(ARM_DOF):
        if not q_low_deg[i] <= q0_deg[i] <= q_high_deg[i]:
            raise r.fail(
                f"initial_configuration.q_{letter}_deg[{i}]",
                f"a value within [{sec}.q_low_deg[{i}], {sec}.q_high_deg[{i}]] = "
                f"[{float(q_low_deg[i])!r}, {float(q_high_deg[i])!r}]",
                float(q0_deg[i]),
            )
    c7 = r.vector("section5", f"link7_com_{side}_C", 3)
    return Arm(
        side=side,
        letter=letter,
        base_frame=base,
        g_c0=g,
        yaw=yaw,
        twists=twists,
        mass=mass,
        inertia=inertia,
        q_low=np.radians(q_low_deg),
        q_high=np.radians(q_high_deg),
        qd_limit=qd,
        qdd_limit=qdd,
        q0=np.radians(q0_deg),
        link7_com_C=c7,
    )


def _arm_geometry(r: _Reader, arm: Arm, link_com: list[str]):
    """Joint-frame origins (decision M4), shoulder/elbow/wrist points and link mass centres (M5, M6)."""
    sec = f"{arm.side}_arm"
    xs = arm.twists
    # M4: origin of joint frame i = point of axis i closest to the previous origin.
    origins = np.zeros((ARM_DOF, 3))
    prev = np.zeros(3)
    for i in range(ARM_DOF):
        origins[i] = poe.closest_point_on_axis(xs[i], prev)
        prev = origins[i]

    def meet(i, j, k, what):
        try:
            a, b = poe.axes_closest_points(xs[i], xs[j])
        except ValueError:
            raise r.fail(
                f"{sec}.xi_{arm.letter}{j + 1}",
                f"axes of joints {i + 1}, {j + 1}, {k + 1} meeting at one point ({what})",
                f"axes {i + 1} and {j + 1} parallel",
            ) from None
        gap = float(np.linalg.norm(a - b))
        if gap > TOL_EXACT:
            raise r.fail(
                f"{sec}.xi_{arm.letter}{j + 1}",
                f"axes of joints {i + 1}, {j + 1}, {k + 1} meeting at one point ({what})",
                f"axes {i + 1} and {j + 1} {gap:.6g} m apart",
            )
        p = 0.5 * (a + b)
        off = float(np.linalg.norm(poe.closest_point_on_axis(xs[k], p) - p))
        if off > TOL_EXACT:
            raise r.fail(
                f"{sec}.xi_{arm.letter}{k + 1}",
                f"axes of joints {i + 1}, {j + 1}, {k + 1} meeting at one point ({what})",
                f"axis {k + 1} {off:.6g} m from the meeting point of axes {i + 1} and {j + 1}",
            )
        return p

    shoulder = meet(0, 1, 2, "spherical shoulder")
    wrist = meet(4, 5, 6, "spherical wrist")
    elbow = poe.closest_point_on_axis(xs[3], shoulder)
    points = {
        "shoulder": shoulder,
        "elbow": elbow,
        "wrist": wrist,
        "mid_shoulder_elbow": 0.5 * (shoulder + elbow),
        "mid_elbow_wrist": 0.5 * (elbow + wrist),
    }
    com = np.zeros((ARM_DOF, 3))
    for i, rule in enumerate(link_com):
        if rule == "section5":
            continue
        com[i] = points[rule]
    # M6: link 7's mass centre from section 5: c7_local = g_{C,link7}(q0)^-1 p_target.
    g_c_j = poe.fk_poe(arm.g_c0, xs, arm.q0, poe.transform(None, origins[6]))
    p_local = exact.matmul_float(poe.inverse(g_c_j), np.append(arm.link7_com_C, 1.0))
    c7_local = p_local[:3]
    com[6] = origins[6] + c7_local
    arm.origins = origins
    arm.shoulder = shoulder
    arm.elbow = elbow
    arm.wrist = wrist
    arm.com = com
    arm.c7_local = c7_local


def load_table1(path) -> Table1:
    """Read and validate scenarios/omms/table1.toml; raises TipqpError on any problem."""
    path = Path(path)
    try:
        text = path.read_bytes()
    except OSError as e:
        raise TipqpError(path, None, "a readable TOML file", e.strerror or str(e)) from None
    try:
        data = tomllib.loads(text.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise TipqpError(path, None, "UTF-8 text", str(e)) from None
    except tomllib.TOMLDecodeError as e:
        raise TipqpError(path, None, "valid TOML", str(e)) from None
    r = _Reader(path, data)
    r.check_schema()
    fmt = r.string(None, "format")
    if fmt != FORMAT:
        raise r.fail("format", repr(FORMAT), fmt)
    conv = r.string(None, "twist_convention")
    if conv != "linear_first":
        raise r.fail("twist_convention", "'linear_first' (xi = [-w x p; w], decision M1)", conv)

    trunk_mass = r.number("trunk", "mass", positive=True)
    trunk_inertia = r.vector("trunk", "inertia_diag", 3, positive=True)
    _check_inertia(r, "trunk.inertia_diag", trunk_inertia)

    wheel_mass = r.vector("wheels", "mass", 3, positive=True)
    wheel_inertia = r.vector("wheels", "inertia_diag", 3, positive=True)
    _check_inertia(r, "wheels.inertia_diag", wheel_inertia)
    angles_deg = r.vector("wheels", "axis_angle_deg", 3)
    angles = np.radians(angles_deg)
    for i in range(3):
        key = f"xi_w{i + 1}"
        xi = r.vector("wheels", key, 6)
        if float(np.max(np.abs(xi[:3]))) > TOL_EXACT or abs(xi[5]) > TOL_EXACT:
            raise r.fail(
                f"wheels.{key}", "a horizontal axis through the origin of C: [0, 0, 0, wx, wy, 0]", list(map(float, xi))
            )
        a = np.array([math.cos(angles[i]), math.sin(angles[i]), 0.0])
        dev = float(np.max(np.abs(a - xi[3:])))
        if dev > TOL_AXIS_PRINT:
            raise r.fail(
                f"wheels.axis_angle_deg[{i}]",
                f"the direction of wheels.{key} (to {TOL_AXIS_PRINT}, erratum E9)",
                f"{float(angles_deg[i])!r} deg, deviation {dev:.3g}",
            )
    wheel_qd = r.number("wheels", "qd_limit", positive=True)
    wheel_qdd = r.number("wheels", "qdd_limit", positive=True)
    q_w0 = np.radians(r.vector("initial_configuration", "q_w_deg", 3))

    trunk_com = r.vector("model_decisions", "trunk_com_C", 3)
    wheel_radius = r.number("model_decisions", "wheel_radius", positive=True)
    contact_radius = r.number("model_decisions", "contact_radius", positive=True)
    link_com = r.strings("model_decisions", "link_com", ARM_DOF)
    for i, rule in enumerate(link_com):
        allowed = ("section5",) if i == ARM_DOF - 1 else tuple(x for x in LINK_COM_RULES if x != "section5")
        if rule not in allowed:
            raise r.fail(f"model_decisions.link_com[{i}]", "one of " + ", ".join(repr(a) for a in allowed), rule)

    left = _read_arm(r, "left")
    right = _read_arm(r, "right")
    for arm in (left, right):
        _arm_geometry(r, arm, link_com)
    return Table1(
        path=path,
        trunk_mass=trunk_mass,
        trunk_inertia=trunk_inertia,
        trunk_com=trunk_com,
        wheel_mass=wheel_mass,
        wheel_inertia=wheel_inertia,
        wheel_angles=angles,
        wheel_radius=wheel_radius,
        contact_radius=contact_radius,
        wheel_qd_limit=wheel_qd,
        wheel_qdd_limit=wheel_qdd,
        q_w0=q_w0,
        link_com=link_com,
        left=left,
        right=right,
    )


# --------------------------------------------------------------------------------------
# Writing the URDF
# --------------------------------------------------------------------------------------


def _f(x: float) -> str:
    """Lossless float text (``repr``), with -0.0 written as 0.0."""
    x = float(x)
    if x == 0.0:
        x = 0.0
    return repr(x)


def _v(xs) -> str:
    return " ".join(_f(x) for x in xs)


def _link(name: str, mass: float | None = None, com=None, inertia_diag=None) -> list[str]:
    if mass is None:
        return [f'  <link name="{name}"/>']
    ixx, iyy, izz = inertia_diag
    return [
        f'  <link name="{name}">',
        "    <inertial>",
        f'      <origin xyz="{_v(com)}" rpy="0.0 0.0 0.0"/>',
        f'      <mass value="{_f(mass)}"/>',
        f'      <inertia ixx="{_f(ixx)}" ixy="0.0" ixz="0.0" iyy="{_f(iyy)}" iyz="0.0" izz="{_f(izz)}"/>',
        "    </inertial>",
        "  </link>",
    ]


def _joint(name: str, jtype: str, parent: str, child: str, xyz, rpy, axis=None, limit: str | None = None) -> list[str]:
    out = [
        f'  <joint name="{name}" type="{jtype}">',
        f'    <parent link="{parent}"/>',
        f'    <child link="{child}"/>',
        f'    <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>',
    ]
    if axis is not None:
        out.append(f'    <axis xyz="{_v(axis)}"/>')
    if limit is not None:
        out.append(f"    {limit}")
    out.append("  </joint>")
    return out


def build_urdf(t: Table1, source_name: str = "table1.toml") -> str:
    """The URDF text for a validated Table1 (deterministic)."""
    L: list[str] = [
        '<?xml version="1.0"?>',
        f"<!-- Generated by scenarios/omms/make_urdf.py from {source_name}. Do not edit:",
        "     change the TOML and regenerate. Decisions: docs/model.md. -->",
        '<robot name="omms">',
        "  <!-- Trunk: frame C, root of the tree (decision M2 for the mass centre). -->",
    ]
    L += _link("trunk", t.trunk_mass, t.trunk_com, t.trunk_inertia)
    L.append("  <!-- Wheels: z of each wheel frame along its radial axis, centre at contact_radius (M3). -->")
    for i in range(3):
        th = float(t.wheel_angles[i])
        s_th, c_th = exact.sin_cos(th)  # written into the URDF: no libm/SIMD variant may change it
        centre = (t.contact_radius * c_th, t.contact_radius * s_th, 0.0)
        L += _joint(
            f"wheel_{i + 1}_joint",
            "continuous",
            "trunk",
            f"wheel_{i + 1}",
            centre,
            (0.0, math.pi / 2.0, th),
            axis=(0.0, 0.0, 1.0),
            limit=f'<limit effort="{_f(EFFORT)}" velocity="{_f(t.wheel_qd_limit)}"/>',
        )
        L += _link(f"wheel_{i + 1}", float(t.wheel_mass[i]), (0.0, 0.0, 0.0), t.wheel_inertia)
    for arm in t.arms:
        s = arm.side
        L.append(
            f"  <!-- {s.capitalize()} arm: base frame {arm.base_frame} at g_c{arm.letter}(0); "
            f"joint frames keep {arm.base_frame}'s orientation at zero angles (M4). -->"
        )
        L += _joint(f"{s}_base_joint", "fixed", "trunk", f"{s}_base", arm.g_c0[:3, 3], (0.0, 0.0, arm.yaw))
        L += _link(f"{s}_base")
        parent = f"{s}_base"
        prev = np.zeros(3)
        for i in range(ARM_DOF):
            child = f"{s}_link_{i + 1}"
            lim = (
                f'<limit lower="{_f(arm.q_low[i])}" upper="{_f(arm.q_high[i])}" '
                f'effort="{_f(EFFORT)}" velocity="{_f(arm.qd_limit[i])}"/>'
            )
            L += _joint(
                f"{s}_joint_{i + 1}",
                "revolute",
                parent,
                child,
                arm.origins[i] - prev,
                (0.0, 0.0, 0.0),
                axis=arm.twists[i][3:],
                limit=lim,
            )
            L += _link(child, float(arm.mass[i]), arm.com[i] - arm.origins[i], arm.inertia[i])
            parent = child
            prev = arm.origins[i]
        L.append(f"  <!-- {s}_ee: the wrist centre; {s}_load: link 7's mass centre (M7). Massless. -->")
        L += _joint(f"{s}_ee_joint", "fixed", parent, f"{s}_ee", arm.wrist - arm.origins[6], (0.0, 0.0, 0.0))
        L += _link(f"{s}_ee")
        L += _joint(f"{s}_load_joint", "fixed", parent, f"{s}_load", arm.c7_local, (0.0, 0.0, 0.0))
        L += _link(f"{s}_load")
    L.append("</robot>")
    return "\n".join(L) + "\n"


def write_urdf(table_path, urdf_path) -> Table1:
    """Validate ``table_path`` and write the URDF to ``urdf_path``; returns the parsed table."""
    t = load_table1(table_path)
    text = build_urdf(t, Path(table_path).name)
    Path(urdf_path).write_bytes(text.encode("utf-8"))
    return t


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="scenarios/omms/make_urdf.py", description="Write the OMMS URDF from Table I (scenarios/omms/table1.toml)."
    )
    ap.add_argument("table1", help="input TOML, e.g. scenarios/omms/table1.toml")
    ap.add_argument("urdf", help="output URDF, e.g. scenarios/omms/omms.urdf")
    args = ap.parse_args(argv)
    try:
        write_urdf(args.table1, args.urdf)
    except TipqpError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
