"""Issue 12, item 7: a seeded fuzz of the config and URDF parsers.

Each iteration mutates the shipped scenarios/omms/planner.toml or omms.urdf (deleted keys and
elements, changed types, NaN/Inf/huge numbers, odd strings, duplicated keys and elements,
truncation, flipped bytes) and loads it: the load either succeeds or raises TipqpError, never
another exception. When it succeeds, Pinocchio's own URDF parser must see the same total
mass (urdfdom silently drops an <inertial> it cannot read).

Longer runs: TIPQP_FUZZ_PARSER_ITERS=20000 TIPQP_FUZZ_PARSER_SEED=7 pytest tests/test_fuzz_parsers.py
(docs/reliability.md). A failure names the seed and iteration and leaves the inputs in tmp_path.
"""

import copy
import json
import math
import os
import random
import time
import tomllib
import xml.etree.ElementTree as ET

import pinocchio as pin
import pytest

from tipqp.errors import TipqpError
from tipqp.model.planner_config import load_planner_config
from tipqp.model.urdf_inertials import check_urdf_inertials
from tipqp.paths import repo_root

OMMS = repo_root() / "scenarios" / "omms"
URDF_TEXT = (OMMS / "omms.urdf").read_text()
CONFIG_TEXT = (OMMS / "planner.toml").read_text()
ITERS = int(os.environ.get("TIPQP_FUZZ_PARSER_ITERS", "400"))
SEED = int(os.environ.get("TIPQP_FUZZ_PARSER_SEED", "12"))

NUMBERS = [
    0,
    -1,
    1,
    2,
    10**10,
    2**63 - 1,
    -(2**63),
    0.0,
    -0.0,
    1e-300,
    5e-324,
    1e308,
    -1e308,
    1e6,
    1e9,
    math.nan,
    math.inf,
    -math.inf,
    0.025,
    4000,
]
STRINGS = [
    "",
    "abc",
    "ömms",
    "omms_",
    "a__b",
    "a,b",
    'q"x',
    "l\n1",
    "*/",
    "$\\frac$",
    "x" * 300,
    "0.025",
    "nan",
    "left_ee",
    "trunk",
    "wheels",
    "pose",
    "none",
    "omni",
    "fixed",
    "planar",
]
ATTRS = [
    "",
    "abc",
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "-0",
    "1e308",
    "-1e308",
    "1e-320",
    "1 2",
    "0 0 0 0",
    " 60.0 ",
    "6_0",
    "0x10",
    "1e",
    ".5",
    "5.",
    "+3",
    "1,5",
    "\u00e9",
    "0 0 nan",
    "1e3 0 0",
    "continuous",
    "fixed",
    "trunk",
    "left_ee",
    "x" * 300,
]


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a valid TOML basic string (BMP characters only)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def _toml(data: dict) -> str:
    """A small TOML writer: scalars first, then tables and arrays of tables."""
    out = []
    plain = {
        k: v
        for k, v in data.items()
        if not isinstance(v, dict) and not (isinstance(v, list) and v and all(isinstance(x, dict) for x in v))
    }
    out += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in plain.items()]
    for k, v in data.items():
        if k in plain:
            continue
        for t in [v] if isinstance(v, dict) else v:
            out.append(f"[{json.dumps(k)}]" if isinstance(v, dict) else f"[[{json.dumps(k)}]]")
            out += [f"{json.dumps(kk)} = {_toml_value(vv)}" for kk, vv in t.items()]
    return "\n".join(out) + "\n"


def _random_value(rng):
    r = rng.random()
    if r < 0.45:
        return rng.choice(NUMBERS)
    if r < 0.8:
        return rng.choice(STRINGS)
    if r < 0.9:
        return rng.choice([True, False, {}, {"x": 1}, {"left_joint_1": 0.3}])
    return [rng.choice(NUMBERS) for _ in range(rng.randint(0, 4))]


def _slots(node, path=()):
    """Every (container, key) pair of the parsed TOML, depth first."""
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for k, v in list(items):
        yield node, k
        if isinstance(v, (dict, list)):
            yield from _slots(v, path + (k,))


def mutate_config(rng, data: dict) -> dict:
    data = copy.deepcopy(data)
    for _ in range(rng.choice([1, 1, 1, 2, 3])):
        slots = list(_slots(data))
        node, key = rng.choice(slots)
        op = rng.random()
        if op < 0.3:
            del node[key]
        elif op < 0.75:
            node[key] = _random_value(rng)
        elif op < 0.85 and isinstance(node[key], list):
            v = node[key]
            if v and rng.random() < 0.5:
                v.append(copy.deepcopy(rng.choice(v)))  # duplicated element (suffix, joint, table)
            elif not v:
                v.append(_random_value(rng))
            else:
                del v[rng.randrange(len(v)) :]  # truncated array
        elif isinstance(node, dict):
            node[rng.choice(["extra", "sampel", key + "_"])] = _random_value(rng)
        else:
            node.insert(rng.randrange(len(node) + 1), _random_value(rng))
    return data


def mutate_text(rng, text: str) -> str:
    op = rng.random()
    if op < 0.4:
        return text[: rng.randrange(len(text))]  # truncated
    lines = text.splitlines(keepends=True)
    if op < 0.7:
        i = rng.randrange(len(lines))
        lines.insert(i, lines[i])  # duplicated key or element
        return "".join(lines)
    b = bytearray(text.encode())
    for _ in range(rng.randint(1, 4)):
        b[rng.randrange(len(b))] = rng.randrange(256)
    return (
        b.decode("utf-8", errors="surrogateescape")
        .encode("utf-8", errors="surrogateescape")
        .decode("utf-8", errors="replace")
    )


def mutate_urdf(rng, root: ET.Element) -> ET.Element:
    root = copy.deepcopy(root)
    for _ in range(rng.choice([1, 1, 2, 3])):
        parents = [(p, c) for p in root.iter() for c in p]
        parent, el = rng.choice(parents)
        op = rng.random()
        if op < 0.2:
            parent.remove(el)
        elif op < 0.35:
            parent.append(copy.deepcopy(el))
        elif el.attrib and op < 0.55:
            del el.attrib[rng.choice(sorted(el.attrib))]
        elif el.attrib:
            el.set(rng.choice(sorted(el.attrib)), rng.choice(ATTRS))
        else:
            el.set(rng.choice(["value", "xyz", "name"]), rng.choice(ATTRS))
    return root


def _pinocchio_mass(urdf) -> float | None:
    try:
        return pin.computeTotalMass(pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer()))
    except Exception:  # noqa: BLE001 - Pinocchio refusing the file is fine here; the exporter reports it in one line
        return None


# a numpy overflow warning means a huge number reached arithmetic before a check refused it
@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_config_and_urdf_parsers_raise_only_tipqp_errors(tmp_path):
    rng = random.Random(SEED)
    base_cfg = tomllib.loads(CONFIG_TEXT)
    base_urdf = ET.fromstring(URDF_TEXT)
    urdf = tmp_path / "robot.urdf"
    cfg = tmp_path / "planner.toml"
    counts = {"loaded": 0, "TipqpError": 0}
    t0 = time.perf_counter()
    for it in range(ITERS):
        which = rng.random()
        data = copy.deepcopy(base_cfg)
        data["robot"]["urdf"] = "robot.urdf"
        config_text = _toml(data)
        urdf_text = URDF_TEXT
        if which < 0.45:
            config_text = _toml(mutate_config(rng, data))
        elif which < 0.55:
            config_text = mutate_text(rng, config_text)
        elif which < 0.9:
            urdf_text = ET.tostring(mutate_urdf(rng, base_urdf), encoding="unicode")
        else:
            urdf_text = mutate_text(rng, URDF_TEXT)
        cfg.write_text(config_text, encoding="utf-8")
        urdf.write_text(urdf_text, encoding="utf-8")
        try:
            load_planner_config(cfg)
        except TipqpError as e:
            counts["TipqpError"] += 1
            assert "\n" not in str(e).split("\n  hint:")[0], f"seed {SEED} iteration {it}: multi-line {e}"
            continue
        except Exception as e:  # noqa: BLE001 - exactly what this test is looking for
            pytest.fail(f"seed {SEED} iteration {it}: {type(e).__name__}: {e} (inputs in {tmp_path})")
        counts["loaded"] += 1
        if urdf_text is not URDF_TEXT:
            ours = sum(check_urdf_inertials(urdf, ET.fromstring(urdf_text)).values())
            theirs = _pinocchio_mass(urdf)
            assert theirs is None or math.isclose(theirs, ours, rel_tol=1e-12), (
                f"seed {SEED} iteration {it}: Pinocchio sees {theirs} kg, tipqp {ours} kg (inputs in {tmp_path})"
            )
    elapsed = time.perf_counter() - t0
    print(f"parser fuzz: seed {SEED}, {ITERS} iterations in {elapsed:.1f} s: {counts}")
    # Both outcomes must occur, or the mutations are not reaching the checks.
    assert counts["loaded"] > 0 and counts["TipqpError"] > ITERS // 4, counts
