"""The URDF's mass data, checked before Pinocchio sees it.

urdfdom drops a whole <inertial> whose mass does not parse ("abc", "nan") and only prints a
warning, so the robot would be planned with a body missing (issue 12: 91.27 -> 31.27 kg,
exit 0). Zero, negative, absurd or non-physical masses and inertias pass urdfdom too. This
module reads the XML itself (standard library) and refuses all of that, naming link and
attribute.

Rules (docs/model.md, "What the URDF and the names must satisfy"):
* every number of an <inertial> (<origin xyz rpy>, <mass value>, <inertia ixx..izz>) is a
  plain finite decimal number; `xyz` and `rpy` hold three of them;
* 0 <= mass <= MASS_MAX; |inertia entries| <= INERTIA_MAX; |origin xyz| <= ORIGIN_MAX;
* mass 0 (the URDF spec allows it) is a massless link and needs a zero inertia: a body cannot
  have rotational inertia without mass;
* the inertia is positive semi-definite (a zero inertia with a mass is a point mass) and its
  principal moments satisfy the triangle inequalities I1 + I2 >= I3, both up to a tolerance
  relative to the inertia's scale (PSD_RTOL, TRIANGLE_RTOL of inertia_scale()): published
  URDFs carry round-off (-2e-22 kg m^2 beside 3e-6) and zeros computed as 2^-64 (iCub), while
  a moment that is negative or breaks the triangle beyond that is no rigid body;
* a link without <inertial> (or of mass 0) is a massless frame (tool, mount, load point); that
  is allowed, but the root body (the root link and what is fixed to it) and everything a
  movable joint moves must have mass, otherwise an <inertial> is missing rather than massless
  by design. With point masses allowed that no longer makes the planned joints' mass matrix
  positive definite: model/mass_matrix.py checks that once the config says what is planned.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..errors import TipqpError

MASS_MAX = 1e6  # kg
INERTIA_MAX = 1e6  # kg m^2
ORIGIN_MAX = 1e3  # m
PSD_RTOL = 1e-9  # of inertia_scale(): how negative a principal moment may be (round-off)
TRIANGLE_RTOL = 1e-6  # of inertia_scale(): a thin disc written to 7 significant digits stays inside
SCALE_LENGTH = 1e-3  # m: a point mass's inertia is judged against m * (1 mm)^2, not its own trace
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\Z")
_INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def check_urdf_inertials(path: Path, root: ET.Element) -> dict[str, float]:
    """Check every link's <inertial> and the tree's mass distribution; return link -> mass."""
    masses: dict[str, float] = {}
    for link in root.findall("link"):
        name = link.get("name") or ""
        if name in masses:
            raise TipqpError(path, f"link {name}", "distinct link names", "a second link of that name")
        inertials = link.findall("inertial")
        if len(inertials) > 1:
            raise TipqpError(path, f"link {name} <inertial>", "at most one <inertial>", f"{len(inertials)}")
        masses[name] = _inertial(path, name, inertials[0]) if inertials else 0.0
    _check_mass_placement(path, root, masses)
    return masses


def _inertial(path: Path, link: str, el: ET.Element) -> float:
    where = f"link {link} <inertial>"
    origin = _one(path, where, el, "origin", required=False)
    if origin is not None:
        xyz = _vector(path, f"{where}<origin xyz>", origin.get("xyz", "0 0 0"))
        _vector(path, f"{where}<origin rpy>", origin.get("rpy", "0 0 0"))
        if max(abs(v) for v in xyz) > ORIGIN_MAX:
            raise TipqpError(
                path,
                f"{where}<origin xyz>",
                f"a mass centre within {ORIGIN_MAX:g} m of the link frame",
                origin.get("xyz"),
            )
    mass_el = _one(path, where, el, "mass", required=True)
    mass = _number(path, f"{where}<mass value>", mass_el.get("value"))
    if not 0.0 <= mass <= MASS_MAX:
        raise TipqpError(
            path,
            f"{where}<mass value>",
            f"a mass >= 0 and <= {MASS_MAX:g} kg (0: a massless link)",
            mass_el.get("value"),
        )
    inertia_el = _one(path, where, el, "inertia", required=True)
    I = {k: _number(path, f"{where}<inertia {k}>", inertia_el.get(k)) for k in _INERTIA}
    for k, v in I.items():
        if abs(v) > INERTIA_MAX:
            raise TipqpError(path, f"{where}<inertia {k}>", f"|{k}| <= {INERTIA_MAX:g} kg m^2", inertia_el.get(k))
    if mass == 0.0:
        if any(I.values()):
            nonzero = next(k for k, v in I.items() if v)
            raise TipqpError(
                path,
                f"{where}<inertia {nonzero}>",
                "0 on a link of mass 0 (a massless link has no rotational inertia either)",
                inertia_el.get(nonzero),
            )
        return mass
    M = np.array([[I["ixx"], I["ixy"], I["ixz"]], [I["ixy"], I["iyy"], I["iyz"]], [I["ixz"], I["iyz"], I["izz"]]])
    moments = np.linalg.eigvalsh(M)  # ascending
    scale = inertia_scale(mass, moments)
    found = "principal moments " + ", ".join(f"{m:.6g}" for m in moments) + " kg m^2"
    if moments[0] < -PSD_RTOL * scale:
        raise TipqpError(
            path,
            f"{where}<inertia>",
            f"a positive semi-definite inertia (moments >= -{PSD_RTOL:g} x {scale:.6g}, round-off)",
            found,
        )
    if moments[0] + moments[1] < moments[2] - TRIANGLE_RTOL * scale:
        raise TipqpError(
            path,
            f"{where}<inertia>",
            f"principal moments with I1 + I2 >= I3 to {TRIANGLE_RTOL:g} x {scale:.6g} (triangle inequality: "
            "I1 + I2 - I3 = 2 x the body's second moment along the third axis, never negative)",
            found,
        )
    return mass


def inertia_scale(mass: float, moments) -> float:
    """What an inertia's round-off is measured against: its trace, or for a point mass (a trace
    that is itself round-off) the inertia of its mass spread over SCALE_LENGTH."""
    return max(float(sum(moments)), mass * SCALE_LENGTH**2)


def _one(path: Path, where: str, el: ET.Element, tag: str, *, required: bool):
    found = el.findall(tag)
    if len(found) > 1 or (required and not found):
        raise TipqpError(
            path, f"{where}<{tag}>", f"{'exactly' if required else 'at most'} one <{tag}>", f"{len(found)}"
        )
    return found[0] if found else None


def _number(path: Path, field: str, text) -> float:
    # Stricter than float(): urdfdom refuses " 60.0 " (and then drops the whole <inertial>),
    # and reads "nan", "1_0" or hex differently, so only plain decimals pass.
    if text is None:
        raise TipqpError(path, field, "a finite number", "no such attribute")
    if not _NUMBER.match(text):
        raise TipqpError(path, field, "a finite number", repr(text))
    value = float(text)
    if not math.isfinite(value):
        raise TipqpError(path, field, "a finite number", repr(text))
    return value


def _vector(path: Path, field: str, text: str) -> list[float]:
    # urdfdom splits on spaces only (a tab stays inside a number and fails it).
    parts = [p for p in text.split(" ") if p]
    if len(parts) != 3:
        raise TipqpError(path, field, "three finite numbers", repr(text))
    return [_number(path, field, p) for p in parts]


def _check_mass_placement(path: Path, root: ET.Element, masses: dict[str, float]) -> None:
    """A tree of links; the root body and every movable joint's subtree carry mass."""
    children: dict[str, list[tuple[str, str, str]]] = {name: [] for name in masses}
    parent_of: dict[str, str] = {}
    for i, j in enumerate(root.findall("joint")):
        name = j.get("name") or f"#{i + 1}"
        ends = []
        for tag in ("parent", "child"):
            el = j.findall(tag)
            link = el[0].get("link") if len(el) == 1 else None
            if link not in masses:
                raise TipqpError(
                    path, f"joint {name} <{tag} link>", "one link of this URDF", link if link else f"{len(el)} <{tag}>"
                )
            ends.append(link)
        parent, child = ends
        if child in parent_of:
            raise TipqpError(
                path,
                f"joint {name} <child link>",
                "a link that no other joint has as child",
                f"{child} (also child of {parent_of[child]})",
            )
        parent_of[child] = name
        children[parent].append((name, j.get("type") or "", child))
    roots = [name for name in masses if name not in parent_of]
    if len(roots) != 1:
        raise TipqpError(
            path,
            "<link>",
            "one root link (a tree)",
            f"{len(roots)} roots" + (f": {', '.join(sorted(roots)[:3])}" if roots else " (a loop)"),
        )

    subtree: dict[str, float] = {}
    order, stack = [], [roots[0]]
    while stack:
        link = stack.pop()
        order.append(link)
        stack += [c for _, _, c in children[link]]
    if len(order) != len(masses):
        raise TipqpError(path, "<joint>", "joints forming one tree", "links in a loop, disconnected from the root")
    fixed: dict[str, float] = {}  # a link and what is fixed to it: one body for Pinocchio
    for link in reversed(order):
        subtree[link] = masses[link] + sum(subtree[c] for _, _, c in children[link])
        fixed[link] = masses[link] + sum(fixed[c] for _, t, c in children[link] if t == "fixed")
    if not fixed[roots[0]] > 0.0:
        raise TipqpError(
            path,
            f"link {roots[0]} <inertial>",
            "mass on the root body (the root link or a link fixed to it)",
            "no <inertial> there",
        )
    for link in order:
        for joint, jtype, child in children[link]:
            if jtype != "fixed" and not subtree[child] > 0.0:
                raise TipqpError(
                    path,
                    f"link {child} <inertial>",
                    f"mass on some link moved by joint {joint} (only frames may be massless)",
                    "no <inertial> on any of them",
                )
