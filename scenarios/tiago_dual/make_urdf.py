"""Writes tiago_dual.urdf beside this file from PAL's TIAGo++ URDF in the pinned pip package
example-robot-data (6.0.0, `pip install -e '.[robots]'`), with the mass data tipqp refuses fixed:

    .venv/bin/python scenarios/tiago_dual/make_urdf.py [OUT]

The published URDF is used as it is except for three kinds of <inertial> that tipqp's URDF
check (model/urdf_inertials.py) refuses, each a modelling shortcut rather than a body:
* mass 0 with a zero inertia (base_footprint and the two grasping frames): massless frames,
  written here without an <inertial>, as the check asks;
* the two base antennas: 1 mg with an inertia that is not positive definite (principal moments
  -3.5e-8 .. 9.1e-8 kg m^2): dropped (2 mg of a 70 kg robot);
* point masses (0.1 kg with a zero inertia: the arm tool links and the wrist force-torque
  sensors): given the inertia of a uniform 0.1 kg sphere of radius 1 cm (4e-6 kg m^2).
Nothing else changes (text edits of the original, byte-deterministic). The output is not
committed: .ci/setup writes it after installing the package.
"""

from __future__ import annotations

import importlib.metadata
import re
import sys
from pathlib import Path

PACKAGE = "example-robot-data"
VERSION = "6.0.0"
SOURCE = "cmeel.prefix/share/example-robot-data/robots/tiago_description/robots/tiago_dual.urdf"
MASSLESS = ["base_footprint", "hand_left_grasping_frame", "hand_right_grasping_frame"]
DROPPED = ["base_antenna_left_link", "base_antenna_right_link"]
POINT_MASSES = [
    "arm_left_tool_link",
    "wrist_left_ft_link",
    "wrist_left_ft_tool_link",
    "arm_right_tool_link",
    "wrist_right_ft_link",
    "wrist_right_ft_tool_link",
]
SPHERE_I = "0.000004"  # 2/5 m r^2 for m = 0.1 kg, r = 0.01 m


def source_urdf() -> Path:
    try:
        dist = importlib.metadata.distribution(PACKAGE)
    except importlib.metadata.PackageNotFoundError:
        sys.exit(f"make_urdf.py: {PACKAGE}=={VERSION} is not installed (pip install -e '.[robots]')")
    if dist.version != VERSION:
        sys.exit(f"make_urdf.py: expected {PACKAGE}=={VERSION}, found {dist.version} (constraints.txt pins it)")
    return Path(str(dist.locate_file(SOURCE)))


def _inertial(text: str, link: str) -> re.Match:
    m = re.search(r'<link name="%s">(\s*<inertial>.*?</inertial>)' % re.escape(link), text, re.S)
    if m is None:
        raise SystemExit(f"make_urdf.py: no <inertial> on link {link} in the package's URDF")
    return m


def fixed_urdf(text: str) -> str:
    for link in MASSLESS + DROPPED:
        m = _inertial(text, link)
        if link in MASSLESS and not re.search(r'<mass value="0\.0"\s*/>', m.group(1)):
            raise SystemExit(f"make_urdf.py: link {link} is no longer massless in the package's URDF")
        text = text[: m.start(1)] + text[m.end(1) :]
    for link in POINT_MASSES:
        m = _inertial(text, link)
        block = m.group(1)
        zero = re.search(
            r'<inertia ixx="0(\.0)?" ixy="0(\.0)?" ixz="0(\.0)?" iyy="0(\.0)?" iyz="0(\.0)?" izz="0(\.0)?"', block
        )
        if zero is None:
            raise SystemExit(f"make_urdf.py: link {link} has an inertia now; nothing to fix")
        sphere = f'<inertia ixx="{SPHERE_I}" ixy="0.0" ixz="0.0" iyy="{SPHERE_I}" iyz="0.0" izz="{SPHERE_I}"'
        text = text[: m.start(1)] + block.replace(zero.group(0), sphere) + text[m.end(1) :]
    return text


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else Path(__file__).with_name("tiago_dual.urdf")
    out.write_text(fixed_urdf(source_urdf().read_text()))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
