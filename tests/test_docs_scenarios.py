"""docs/scenarios.md names every key the committed scenarios use (the reference a user reads),
nested ones too (per end-effector tasks, per load frame laws), and every CSV column they read."""

import tomllib

from tipqp.paths import repo_root

ROOT = repo_root()
# Tables keyed by a frame name of the configuration: the docs write the name as <frame>.
NAMED = {("task", "ee"), ("load", "frame")}


def _keys(prefix: tuple, value):
    """Documented spellings of every leaf key under `prefix`: a.b.<frame>.c, arrays of tables as a[].b."""
    if isinstance(value, dict):
        for k, v in value.items():
            name = "<frame>" if prefix[-2:] in NAMED else k
            if prefix[-2:] in NAMED:
                yield ".".join(prefix + (name,))
            yield from _keys(prefix + (name,), v)
    elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
        for v in value:
            yield from _keys(prefix[:-1] + (prefix[-1] + "[]",), v)
    else:
        yield ".".join(prefix)


def _documented(doc: str, key: str) -> bool:
    # A per-frame load table takes the keys of [load]: load.frame.<frame>.rate is load.rate.
    if key.startswith("load.frame.<frame>."):
        return "`load.frame.<frame>`" in doc and f"`load.{key.split('.', 3)[3]}`" in doc
    return f"`{key}`" in doc


def _scenarios():
    return [p for p in (ROOT / "scenarios").rglob("*.toml") if "[scenario]" in p.read_text()]


def test_every_scenario_key_is_documented():
    doc = (ROOT / "docs" / "scenarios.md").read_text()
    files = _scenarios()
    assert len(files) >= 10
    missing = set()
    for p in files:
        for table, body in tomllib.loads(p.read_text()).items():
            for key in body:
                if f"`{table}.{key}`" not in doc:
                    missing.add(f"{p.name}: {table}.{key}")
            for key in _keys((table,), body):
                if not _documented(doc, key):
                    missing.add(f"{p.name}: {key}")
    assert not missing, sorted(missing)


def test_nested_keys_are_spelled_as_the_docs_write_them():
    """The walk itself: a per-hand waypoint key and a per-frame load key come out as documented."""
    data = tomllib.loads(
        '[task.ee.left_ee]\nwaypoints = [{ t = 1.0, offset = [0.1, 0.0, 0.0] }]\n[load.frame.right_load]\nlaw = "none"\n'
    )
    keys = {k for table, body in data.items() for k in _keys((table,), body)}
    assert keys == {
        "task.ee.<frame>",
        "task.ee.<frame>.waypoints[].t",
        "task.ee.<frame>.waypoints[].offset",
        "load.frame.<frame>",
        "load.frame.<frame>.law",
    }


def test_every_csv_column_the_scenarios_read_is_documented():
    doc = (ROOT / "docs" / "scenarios.md").read_text()
    csvs = []
    for p in _scenarios():
        data = tomllib.loads(p.read_text())
        tables = list(data.get("task", {}).get("ee", {}).values()) + [data.get("load", {})]
        tables += list(data.get("load", {}).get("frame", {}).values())
        csvs += [(p.parent / t["csv"]) for t in tables if "csv" in t]
    assert csvs, "no shipped scenario reads a CSV file"
    missing = set()
    for c in csvs:
        header = next(line for line in c.read_text().splitlines() if line.strip() and not line.startswith("#"))
        missing |= {f"{c.name}: {col}" for col in header.split(",") if f"`{col.strip()}`" not in doc}
    assert not missing, sorted(missing)
