"""The URDF's kinematic tree read from the XML (standard library), with placements in the root link.

The support checks (model/support_geometry.py) need where the wheel joints sit in frame C, how
they spin, the wheels' collision shapes and where the other links are, before Pinocchio runs.
A wheel joint's frame is composed with mpmath at 256 bits and rounded once, so a wheel contact
that reaches generated code (support.csp = "wheels") is the same double on every CPU
(docs/architecture.md, "Reproducible numbers"); the other links' placements only feed checks and
are composed in doubles. check_urdf_inertials has already made sure the links form one tree.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import mpmath

from ..errors import TipqpError

_BITS = 256


@dataclass(frozen=True)
class TreeJoint:
    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]  # as written (urdfdom's default 1 0 0), normalised on use


@dataclass(frozen=True)
class Shape:
    """One <collision> geometry in its link's frame: kind and sizes as URDF writes them."""

    kind: str  # cylinder, sphere, box, mesh (or another tag: its origin only)
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    radius: float = 0.0
    length: float = 0.0
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass
class UrdfTree:
    file: Path
    root: str
    joints: dict[str, TreeJoint]
    parent_joint: dict[str, str]  # link -> the joint that has it as child
    children: dict[str, list[str]]  # link -> joints that have it as parent
    shapes: dict[str, list[Shape]]
    _cache: dict = field(default_factory=dict, repr=False)

    def chain(self, link: str) -> list[str]:
        """The joints from the root down to link, root first."""
        out = []
        while link in self.parent_joint:
            j = self.parent_joint[link]
            out.append(j)
            link = self.joints[j].parent
        return out[::-1]

    def subtree_links(self, joint: str) -> list[str]:
        """The links joint moves: its child and everything below it."""
        out, stack = [], [self.joints[joint].child]
        while stack:
            link = stack.pop()
            out.append(link)
            stack += [self.joints[j].child for j in self.children.get(link, [])]
        return out

    def link_pose(self, link: str, values: dict[str, float], m, key=None) -> tuple[list, list]:
        """(R, p) of link in the root link in backend m (EXACT or FLOAT), each movable joint at
        values[name] (0 when absent)."""
        key = frozenset(values.items()) if key is None else key
        if (link, key, m.name) not in self._cache:
            if link not in self.parent_joint:
                pose = _identity(m)
            else:
                j = self.joints[self.parent_joint[link]]
                R, p = _compose(*self.link_pose(j.parent, values, m, key), *_origin(m, j.xyz, j.rpy))
                pose = _compose(R, p, *_motion(m, j, values.get(j.name, 0.0))) if j.type != "fixed" else (R, p)
            self._cache[(link, key, m.name)] = pose
        return self._cache[(link, key, m.name)]

    def placement(self, link: str, values: dict[str, float] | None = None) -> tuple[list, list]:
        """(R, p) of link in the root link in double precision (for checks: no byte of generated
        code depends on it, so libm's last bit does not matter and it is fast)."""
        return self.link_pose(link, values or {}, FLOAT)

    def joint_frame(self, joint: str, values: dict[str, float] | None = None) -> tuple[list, list, list]:
        """(R, p, axis) of a joint's frame in the root link and its unit axis there: floats, each
        entry computed exactly (mpmath) and rounded once (a wheel contact reaches generated code)."""
        j = self.joints[joint]
        with mpmath.workprec(_BITS):
            R0, p0 = self.link_pose(j.parent, values or {}, EXACT)
            R, p = _compose(R0, p0, *_origin(EXACT, j.xyz, j.rpy))
            a = _unit(EXACT, j.axis)
            axis = [sum(R[r][c] * a[c] for c in range(3)) for r in range(3)]
            return [[float(v) for v in row] for row in R], [float(v) for v in p], [float(v) for v in axis]


def read_urdf_tree(path: Path, root: ET.Element) -> UrdfTree:
    """Joints (parent, child, origin, axis) and collision shapes of a URDF already checked to be a tree."""
    joints: dict[str, TreeJoint] = {}
    parent_joint: dict[str, str] = {}
    children: dict[str, list[str]] = {}
    for el in root.findall("joint"):
        name = el.get("name") or ""
        where = f"joint {name}"
        origin = el.find("origin")
        axis_el = el.find("axis")
        # check_urdf_inertials has refused a joint without exactly one <parent link> and <child link>
        parent = str(el.find("parent").get("link"))  # type: ignore[union-attr]
        child = str(el.find("child").get("link"))  # type: ignore[union-attr]
        j = TreeJoint(
            name,
            el.get("type") or "",
            parent,
            child,
            _triple(path, f"{where} <origin xyz>", origin, "xyz", "0 0 0"),
            _triple(path, f"{where} <origin rpy>", origin, "rpy", "0 0 0"),
            _triple(path, f"{where} <axis xyz>", axis_el, "xyz", "1 0 0"),
        )
        if j.type != "fixed" and math.fsum(c * c for c in j.axis) < 1e-18:
            raise TipqpError(path, f"{where} <axis xyz>", "a non-zero axis", " ".join(map(str, j.axis)))
        joints[name] = j
        parent_joint[child] = name
        children.setdefault(parent, []).append(name)
    links = [link.get("name") or "" for link in root.findall("link")]
    shapes = {link.get("name") or "": _shapes(path, link) for link in root.findall("link")}
    roots = [n for n in links if n not in parent_joint]
    return UrdfTree(path, roots[0], joints, parent_joint, children, shapes)


def _shapes(path: Path, link: ET.Element) -> list[Shape]:
    out = []
    for k, col in enumerate(link.findall("collision")):
        where = f"link {link.get('name')} <collision> #{k + 1}"
        origin = col.find("origin")
        xyz = _triple(path, f"{where} <origin xyz>", origin, "xyz", "0 0 0")
        rpy = _triple(path, f"{where} <origin rpy>", origin, "rpy", "0 0 0")
        geom = col.find("geometry")
        shape = None if geom is None or len(geom) == 0 else geom[0]
        if shape is None:
            continue
        if shape.tag == "cylinder":
            out.append(
                Shape(
                    "cylinder",
                    xyz,
                    rpy,
                    radius=_positive(path, f"{where} <cylinder radius>", shape.get("radius")),
                    length=_positive(path, f"{where} <cylinder length>", shape.get("length")),
                )
            )
        elif shape.tag == "sphere":
            out.append(
                Shape("sphere", xyz, rpy, radius=_positive(path, f"{where} <sphere radius>", shape.get("radius")))
            )
        elif shape.tag == "box":
            size = _triple(path, f"{where} <box size>", shape, "size", None)
            out.append(Shape("box", xyz, rpy, size=size))
        else:
            out.append(Shape(shape.tag, xyz, rpy))
    return out


def _triple(path: Path, field_name: str, el, attr: str, default: str | None) -> tuple[float, float, float]:
    text = el.get(attr, default) if el is not None else default
    if text is None:
        raise TipqpError(path, field_name, "three numbers", "no such attribute")
    parts = text.split()
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise TipqpError(path, field_name, "three finite numbers", repr(text))
    return values  # type: ignore[return-value]


def _positive(path: Path, field_name: str, text) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise TipqpError(path, field_name, "a positive number", repr(text)) from None
    if not (math.isfinite(value) and value > 0.0):
        raise TipqpError(path, field_name, "a positive number", repr(text))
    return value


# ---- rigid transforms, in one of two number backends ----


@dataclass(frozen=True)
class _Backend:
    name: str
    num: object
    cos: object
    sin: object
    sqrt: object


EXACT = _Backend("exact", mpmath.mpf, mpmath.cos, mpmath.sin, mpmath.sqrt)  # within mpmath.workprec(_BITS)
FLOAT = _Backend("float", float, math.cos, math.sin, math.sqrt)


def _identity(m):
    one, zero = m.num(1), m.num(0)
    return [[one if r == c else zero for c in range(3)] for r in range(3)], [zero, zero, zero]


def _matmul(A, B):
    return [[A[r][0] * B[0][c] + A[r][1] * B[1][c] + A[r][2] * B[2][c] for c in range(3)] for r in range(3)]


def _compose(R, p, R2, p2):
    """(R, p) * (R2, p2)."""
    q = [p[r] + (R[r][0] * p2[0] + R[r][1] * p2[1] + R[r][2] * p2[2]) for r in range(3)]
    return _matmul(R, R2), q


def _rot(m, axis: int, angle):
    c, s = m.cos(angle), m.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R, _ = _identity(m)
    R[i][i], R[i][j], R[j][i], R[j][j] = c, -s, s, c
    return R


def _origin(m, xyz, rpy):
    """URDF's <origin>: R = Rz(yaw) Ry(pitch) Rx(roll), then the translation."""
    r, p, y = (m.num(v) for v in rpy)
    R = _matmul(_rot(m, 2, y), _matmul(_rot(m, 1, p), _rot(m, 0, r)))
    return R, [m.num(v) for v in xyz]


def _unit(m, v):
    v = [m.num(c) for c in v]
    n = m.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return [c / n for c in v]


def _motion(m, j: TreeJoint, value: float):
    """The joint's own motion at value: a rotation about its axis (Rodrigues) or a slide along it."""
    a = _unit(m, j.axis)
    R, p = _identity(m)
    if j.type == "prismatic":
        return R, [m.num(value) * c for c in a]
    if j.type in ("revolute", "continuous"):
        c, s = m.cos(m.num(value)), m.sin(m.num(value))
        zero = m.num(0)
        K = [[zero, -a[2], a[1]], [a[2], zero, -a[0]], [-a[1], a[0], zero]]
        K2 = _matmul(K, K)
        return [[R[r][k] + s * K[r][k] + (1 - c) * K2[r][k] for k in range(3)] for r in range(3)], p
    # floating and planar joints: tipqp refuses them before placements are needed
    return R, p
