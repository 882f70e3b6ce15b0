"""docs/scenarios.md names every key the committed scenarios use (the reference a user reads)."""

import tomllib

from tipqp.paths import repo_root

ROOT = repo_root()


def test_every_scenario_key_is_documented():
    doc = (ROOT / "docs" / "scenarios.md").read_text()
    files = [p for p in (ROOT / "scenarios").rglob("*.toml") if "[scenario]" in p.read_text()]
    assert len(files) >= 10
    missing = set()
    for p in files:
        for table, body in tomllib.loads(p.read_text()).items():
            for key in body:
                if f"`{table}.{key}`" not in doc:
                    missing.add(f"{p.name}: {table}.{key}")
    assert not missing, sorted(missing)
