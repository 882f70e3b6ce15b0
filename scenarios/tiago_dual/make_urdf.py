"""Writes tiago_dual.urdf beside this file from PAL's TIAGo++ URDF in the pinned pip package
example-robot-data (6.0.0, `pip install -e '.[robots]'`), with the mass data tipqp refuses removed:

    .venv/bin/python scenarios/tiago_dual/make_urdf.py [OUT]

The published URDF is used as it is except for the <inertial> of the two base antennas, which
tipqp's URDF check (model/urdf_inertials.py) refuses: 1 mg with an inertia that is not positive
semi-definite (principal moments -3.5e-8 .. 9.1e-8 kg m^2, no rigid body has a negative one, and
-3.5e-8 is far beyond round-off), a modelling shortcut rather than a body. Both are dropped (2 mg
of a 98 kg robot), which makes the antennas massless frames. The published file's other
shortcuts are legal: mass-0 links with a zero inertia (base_footprint, the grasping frames) are
massless links, and 0.1 kg with a zero inertia (the tool links, the wrist force-torque sensors)
is a point mass. Nothing else changes (a text edit of the original, byte-deterministic). The
output is not committed: .ci/setup writes it after installing the package.
"""

from __future__ import annotations

import importlib.metadata
import re
import sys
from pathlib import Path

PACKAGE = "example-robot-data"
VERSION = "6.0.0"
SOURCE = "cmeel.prefix/share/example-robot-data/robots/tiago_description/robots/tiago_dual.urdf"
DROPPED = ["base_antenna_left_link", "base_antenna_right_link"]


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
    for link in DROPPED:
        m = _inertial(text, link)
        text = text[: m.start(1)] + text[m.end(1) :]
    return text


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else Path(__file__).with_name("tiago_dual.urdf")
    out.write_text(fixed_urdf(source_urdf().read_text()))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
