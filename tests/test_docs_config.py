"""docs/model.md's configuration reference names every key load_planner_config reads."""

import ast
import re

from tipqp.model import fields, joint_locking, planner_config
from tipqp.model.planner_config import load_planner_config
from tipqp.paths import repo_root

ROOT = repo_root()
READERS = {"raw", "has", "table", "tables", "string", "boolean", "number", "integer", "vector", "strings"}


def _reference() -> str:
    """The two configuration tables of docs/model.md (the OMMS file and the fields for other robots)."""
    doc = (ROOT / "docs" / "model.md").read_text()
    start = doc.index("## Planner configuration")
    return doc[start : doc.index("### M11", start)]


def test_every_key_the_committed_configs_read_is_documented(monkeypatch):
    read = set()
    real = fields.Table.raw

    def recording(self, key, default=...):
        # every read goes through raw(), also those of an absent optional key
        read.add(re.sub(r"\[\d+\]", "", self._name(key)))
        return real(self, key, default)

    monkeypatch.setattr(fields.Table, "raw", recording)
    files = sorted((ROOT / "scenarios").glob("*/planner.toml"))
    assert len(files) >= 2
    for f in files:
        load_planner_config(f)
    assert {"robot.urdf", "joints.suffixes", "end_effector.frame", "load.suffix"} <= read
    doc = _reference()
    # a table read as a whole (`robot`, `solver`) is documented by any of its fields
    missing = sorted(
        k
        for k in read
        if f"`{k}`" not in doc
        and f"`{k}." not in doc
        and f"`{k}.*`" not in doc
        and not re.search(rf"`{re.escape(k)} =", doc)
    )
    assert not missing, f"add these keys to docs/model.md's configuration reference: {missing}"


def test_every_key_named_in_the_reader_is_documented():
    """Also the keys of base types no committed robot uses (differential, planar, fixed)."""
    # joint_locking reads the joints table's locking keys for planner_config
    trees = [ast.parse(open(m.__file__).read()) for m in (planner_config, joint_locking)]
    keys = {
        node.args[0].value
        for tree in trees
        for node in ast.walk(tree)
        if isinstance(node, ast.Call)
        and isinstance(node.func, ast.Attribute)
        and node.func.attr in READERS
        and node.args
        and isinstance(node.args[0], ast.Constant)
        and isinstance(node.args[0].value, str)
    }
    assert {"track_width", "rate_names", "csp_margin", "urdf", "lock_unplanned"} <= keys
    doc = _reference()
    missing = sorted(k for k in keys if not re.search(rf"`(?:[a-z_]+\.)?{re.escape(k)}(?:[.`]| =)", doc))
    assert not missing, f"add these keys to docs/model.md's configuration reference: {missing}"
