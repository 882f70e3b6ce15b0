"""The package's layers import one way: model -> symbolic -> generate -> runtime -> scenario ->
verify / bench / sim -> cli (docs/architecture.md, "Layers"), and no module imports another's
private names. Read from the source with ast, so an import inside a function counts too."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# the import package `tipqp` is assembled from two folders (pyproject.toml's package-dir)
PACKAGE_DIRS = {"tipqp": ROOT / "codegen" / "tipqp", "tipqp.runtime": ROOT / "runtime" / "python"}

# Rank of each first-level part of tipqp: a module may import its own part and lower ranks.
# Parts of one rank above 0 are independent of each other (verify, bench and sim do not
# import each other); rank 0 holds helpers every layer may use.
RANK = {
    "": 0,
    "paths": 0,
    "errors": 0,
    "folder_swap": 0,
    "interface": 0,
    "cmake_build": 0,
    "model": 1,
    "symbolic": 2,
    "generate": 3,
    "runtime": 4,
    "build": 4,
    "runtime_build": 4,
    "osqp_sources": 4,
    "scenario": 5,
    "verify": 6,
    "bench": 6,
    "sim": 6,
    "tools": 6,
    "cli": 7,
    "__main__": 7,
}
# parts of one rank that form one layer (the runtime's Python side and its three build helpers)
SAME_LAYER = [{"runtime", "build", "runtime_build", "osqp_sources"}, {"cli", "__main__"}]


def modules() -> dict[str, Path]:
    out = {}
    for pkg, d in PACKAGE_DIRS.items():
        for p in sorted(d.rglob("*.py")):
            parts = p.relative_to(d).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join((pkg, *parts))] = p
    return out


def part(module: str) -> str:
    """tipqp.scenario.run -> scenario; tipqp -> ''."""
    bits = module.split(".")
    return bits[1] if len(bits) > 1 else ""


def may_import(me: str, other: str) -> bool:
    if me == "tipqp":
        # the package root is the user's facade (tipqp.Planner, loaded lazily on first use);
        # the layers import it only for __version__
        return True
    a, b = part(me), part(other)
    if a == b or any({a, b} <= group for group in SAME_LAYER):
        return True
    return RANK[b] < RANK[a] or RANK[b] == RANK[a] == 0


def violations(module: str, source: str, is_package: bool, known: set[str]) -> list[str]:
    """Imports of `module` (its source text) that go up a layer or take another module's
    private name. known: every module name of the package (to tell a submodule from a name)."""
    pkg = module if is_package else module.rpartition(".")[0]
    out = []
    aliases = {}  # local name -> tipqp module it is bound to
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target != "tipqp" and not target.startswith("tipqp."):
                continue
            for a in node.names:
                sub = f"{target}.{a.name}"
                imported = sub if sub in known else target
                if sub in known:
                    aliases[a.asname or a.name] = sub
                if not may_import(module, imported):
                    out.append(f"{module}:{node.lineno} imports {imported} from a higher layer")
                if a.name.startswith("_") and not a.name.startswith("__") and target != module:
                    out.append(f"{module}:{node.lineno} imports the private name {target}.{a.name}")
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name == "tipqp" or a.name.startswith("tipqp."):
                    aliases[a.asname or a.name] = a.name
                    if not may_import(module, a.name):
                        out.append(f"{module}:{node.lineno} imports {a.name} from a higher layer")
    for node in ast.walk(ast.parse(source)):
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in aliases
            and node.attr.startswith("_")
            and not node.attr.startswith("__")
            and aliases[node.value.id] != module
        ):
            out.append(f"{module}:{node.lineno} uses the private name {aliases[node.value.id]}.{node.attr}")
    return out


def test_every_part_of_the_package_has_a_layer():
    unplaced = sorted({part(m) for m in modules()} - set(RANK))
    assert not unplaced, f"give these parts of tipqp a rank in RANK (and in docs/architecture.md): {unplaced}"


def test_imports_go_one_way_and_private_names_stay_home():
    mods = modules()
    found = []
    for name, path in mods.items():
        found += violations(name, path.read_text(), path.name == "__init__.py", set(mods))
    assert not found, "\n".join(found)


def test_the_walker_sees_what_it_must_refuse():
    known = {
        "tipqp.scenario",
        "tipqp.scenario.snapshots",
        "tipqp.verify",
        "tipqp.verify.numeric_model",
        "tipqp.build",
        "tipqp.scenario.sweep",
        "tipqp.scenario.report",
    }
    up = "def f():\n    from ..verify.numeric_model import build_reduced_model\n"
    assert violations("tipqp.scenario.snapshots", up, False, known) == [
        "tipqp.scenario.snapshots:2 imports tipqp.verify.numeric_model from a higher layer"
    ]
    assert violations("tipqp.scenario.snapshots", "from .. import verify\n", False, known)
    assert violations("tipqp.scenario.snapshots", "import tipqp.verify.numeric_model\n", False, known)
    private = "from .sweep import _stop\n"
    assert violations("tipqp.scenario.report", private, False, known) == [
        "tipqp.scenario.report:1 imports the private name tipqp.scenario.sweep._stop"
    ]
    attr = "from . import sweep\nx = sweep._stop\n"
    assert violations("tipqp.scenario.report", attr, False, known) == [
        "tipqp.scenario.report:2 uses the private name tipqp.scenario.sweep._stop"
    ]
    allowed = "from ..build import generated_sources\nfrom .sweep import table_rows\nfrom ..model import exact\n"
    assert violations("tipqp.scenario.report", allowed, False, known) == []
    assert violations("tipqp.verify.checks", "from ..scenario.run import run_scenario\n", False, known) == []
    assert violations("tipqp.bench.driver", "from ..verify.checks import x\n", False, known)


def test_architecture_md_draws_every_part():
    doc = (ROOT / "docs" / "architecture.md").read_text()
    section = doc[doc.index("## Layers") : doc.index("## Conventions fixed here")]
    names = {p: (f"{p}/" if (PACKAGE_DIRS["tipqp"] / p).is_dir() else f"{p}.py") for p in RANK if p}
    names["runtime"] = "runtime/python"
    missing = sorted(n for n in names.values() if n not in section)
    assert not missing, f"docs/architecture.md's Layers drawing lacks {missing}"
