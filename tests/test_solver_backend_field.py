"""Issue 16: planner.toml's `[solver] backend` chooses the QP solver ("osqp" | "daqp"); a wrong value
is one line naming the file, the field, both choices and what was found."""

import subprocess
import sys

import pytest

from tipqp.errors import TipqpError
from tipqp.model.planner_config import load_planner_config
from tipqp.paths import repo_root

OMMS = repo_root() / "scenarios" / "omms"
SHIPPED = (OMMS / "planner.toml").read_text().replace('urdf = "omms.urdf"', f'urdf = "{OMMS / "omms.urdf"}"')
# the shipped config names its backend; the tests below start from a [solver] table without one
CONFIG = SHIPPED.replace('backend = "daqp"\n', "")
SOLVER = "[solver]\n"


def _config(tmp_path, text):
    p = tmp_path / "planner.toml"
    p.write_text(text)
    return p


def _with_backend(tmp_path, value: str):
    assert CONFIG.count(SOLVER) == 1
    return _config(tmp_path, CONFIG.replace(SOLVER, f"{SOLVER}backend = {value}\n"))


def test_default_is_daqp_with_and_without_a_solver_table(tmp_path):
    assert SHIPPED.count('\nbackend = "daqp"\n') == 1 and "\nbackend" not in CONFIG
    assert load_planner_config(_config(tmp_path, CONFIG)).solver["backend"] == "daqp"
    head, _, tail = CONFIG.partition(SOLVER)
    # drop the whole [solver] table: its keys run until the next table header or the end
    rest = tail.split("\n[", 1)
    without = head + ("[" + rest[1] if len(rest) == 2 else "")
    assert "max_iter" not in without
    cfg = load_planner_config(_config(tmp_path, without))
    assert cfg.solver == {"backend": "daqp"}


@pytest.mark.parametrize("name", ["osqp", "daqp"])
def test_both_backends_load(tmp_path, name):
    cfg = load_planner_config(_with_backend(tmp_path, f'"{name}"'))
    assert cfg.solver["backend"] == name
    # OSQP's settings are read whatever the backend (the runtime builds both)
    assert cfg.solver["eps_abs"] == 1e-10 and cfg.solver["max_iter"] == 4000


@pytest.mark.parametrize("value,found", [('"DAQP"', "DAQP"), ('"qpoases"', "qpoases"), ('""', ""), ("1", "1")])
def test_wrong_backend_is_one_clear_error(tmp_path, value, found):
    p = _with_backend(tmp_path, value)
    with pytest.raises(TipqpError) as info:
        load_planner_config(p)
    e = info.value
    assert e.file == str(p) and e.field == "solver.backend"
    if value.startswith('"'):
        assert e.expected == "one of 'osqp', 'daqp'" and e.found == found, str(e)
    else:
        assert e.expected == "a string" and e.found == 1, str(e)


def test_cli_wrong_backend_exit_2_one_line(tmp_path):
    p = _with_backend(tmp_path, '"qpoases"')
    r = subprocess.run(
        [sys.executable, "-m", "tipqp", "generate", "--config", str(p), "--out", str(tmp_path / "g")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert str(p) in r.stderr and "field 'solver.backend'" in r.stderr
    assert "expected one of 'osqp', 'daqp', found qpoases" in r.stderr
    assert not (tmp_path / "g").exists()


def test_the_choices_are_the_runtimes_backends():
    # planner.toml's names are planner.h's tipqp_backend in its order (robot.h TIPQP_QP_BACKEND_DEFAULT)
    from tipqp.interface import BACKENDS
    from tipqp.model import planner_config

    assert planner_config.BACKENDS == BACKENDS == ("osqp", "daqp")
