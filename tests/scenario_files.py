"""Scenario files written under a test's tmp_path: experiment 2's scenario plus extra TOML."""

from pathlib import Path

import pytest

from tipqp.errors import TipqpError
from tipqp.paths import repo_root
from tipqp.scenario.scenario import load_scenario

SCEN = repo_root() / "scenarios"


def fig7_plus(tmp_path: Path, extra: str) -> Path:
    """scenarios/fig7.toml with its model path made absolute and `extra` appended."""
    text = (
        (SCEN / "fig7.toml")
        .read_text()
        .replace('model = "omms/planner.toml"', f'model = "{SCEN / "omms" / "planner.toml"}"')
    )
    path = tmp_path / "s.toml"
    path.write_text(text + "\n" + extra)
    return path


def assert_refused(path: Path, sym, field: str, expected: str) -> None:
    """Loading the scenario fails with a one-line error naming `field` and `expected`."""
    with pytest.raises(TipqpError) as e:
        load_scenario(path, fk=sym.fk)
    assert field in str(e.value) and expected in str(e.value), str(e.value)
