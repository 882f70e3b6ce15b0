"""The name rules: names read from files end up in C identifiers, CasADi function names, CSV
headers, figure labels, file names and command lines, so each is checked once, at load.

robot.name prefixes every C symbol (`tipqp_<robot>_qp`), CasADi function names and the file
names of generated/<robot>/ (`tipqp_<robot>_casadi.c`). Its rule is the intersection of those
rules: ASCII lower case, digits and single inner underscores (CasADi refuses a trailing or
double underscore, and non-ASCII letters that Python's isidentifier accepts), starting with a
letter, at most ROBOT_NAME_MAX characters (far from any file-name limit).

Suffixes (joints.suffixes, end_effector.suffix, load.suffix) become log column names (`q_<s>`,
`ee_pos_err_<s>`) and figure labels, never C identifiers: ASCII letters, digits, '_', '-' and
'.', starting with a letter or digit. That excludes everything that breaks a CSV header
(comma, quote, newline), a C comment (`*/`), matplotlib's mathtext ('$', backslash) or a
shell word. Within one kind they must be distinct (two equal joint suffixes are two equal
log columns).
"""

from __future__ import annotations

import re
from pathlib import Path

from ..errors import TipqpError

ROBOT_NAME_MAX = 32
SUFFIX_MAX = 32
_ROBOT_NAME = re.compile(r"[a-z][a-z0-9]*(?:_[a-z0-9]+)*\Z")
_SUFFIX = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*\Z")


def check_robot_name(name: str, file: Path, field: str = "robot.name") -> str:
    expected = (
        f"a robot name of 1-{ROBOT_NAME_MAX} ASCII characters a-z, 0-9 and single inner '_', "
        "starting with a letter (it prefixes every C symbol and generated file name)"
    )
    if len(name) > ROBOT_NAME_MAX:
        raise TipqpError(file, field, expected, f"{len(name)} characters")
    if not _ROBOT_NAME.match(name):
        raise TipqpError(file, field, expected, repr(name))
    return name


def check_suffixes(suffixes: list[str], file: Path, field: str, item: str = "") -> list[str]:
    """Each suffix valid, all distinct; entry i is reported as f"{field}[{i}]{item}"."""
    seen: dict[str, str] = {}
    for i, s in enumerate(suffixes):
        name = f"{field}[{i}]{item}"
        check_suffix(s, file, name)
        if s in seen:
            raise TipqpError(file, name, f"a suffix distinct from {seen[s]}'s (each names log columns)", repr(s))
        seen[s] = name
    return suffixes


def check_suffix(s: str, file: Path, field: str) -> str:
    expected = (
        f"a suffix of 1-{SUFFIX_MAX} ASCII letters, digits, '_', '-' or '.', starting with a letter or "
        "digit (it names log columns)"
    )
    if len(s) > SUFFIX_MAX:
        raise TipqpError(file, field, expected, f"{len(s)} characters")
    if not _SUFFIX.match(s):
        raise TipqpError(file, field, expected, repr(s))
    return s
