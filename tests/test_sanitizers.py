"""Memory safety and determinism of the runtime + generated code (issue 6, part 5).

Every experiment scenario (scenarios/fig*.toml) and the overload scenario run through the C
scenario driver built with AddressSanitizer + UBSan, and through valgrind memcheck; the fuzz
driver of step() runs a short budget under ASan (longer budgets: docs/reliability.md).
The C harnesses read scenario arrays dumped by Python, so no sanitized code is loaded into Python.
"""

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tipqp.interface import is_solved
from tipqp.paths import repo_root
from tipqp.runtime.binding import Planner
from tipqp.runtime.scenario_dump import read_log, write_scenario_dump
from tipqp.scenario.scenario import load_scenario

SCENARIOS = sorted(p.stem for p in (repo_root() / "scenarios").glob("fig*.toml")) + ["overload"]
SAN_ENV = {
    **os.environ,
    "ASAN_OPTIONS": "detect_leaks=1:halt_on_error=1:exitcode=99",
    "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1",
}
SAN_MARKERS = ("AddressSanitizer", "LeakSanitizer", "runtime error:", "UndefinedBehaviorSanitizer")


@pytest.fixture(scope="module")
def dumps(omms_sym, omms_runtime_lib, tmp_path_factory):
    """name -> (dump file, status and log of the normal library through Python)."""
    d = tmp_path_factory.mktemp("dumps")
    out = {}
    for name in SCENARIOS:
        sc = load_scenario(repo_root() / "scenarios" / f"{name}.toml", fk=omms_sym.fk)
        st, log, _ = Planner(omms_runtime_lib).run_scenario(sc, no_timing=True)
        out[name] = (write_scenario_dump(sc, d / f"{name}.bin"), st, log)
    np.asarray(sc.q0, dtype="<f8").tofile(d / "q0.bin")
    return out


def _driver(lib: Path) -> Path:
    return lib.parent / "tipqp_scenario_driver"


def _expected_rc(st: int) -> int:
    return 0 if is_solved(st) else 10 + st


@pytest.mark.parametrize("name", SCENARIOS)
def test_scenario_under_asan_ubsan_matches_normal_build(name, dumps, omms_sanitize_lib, tmp_path):
    dump, st, log = dumps[name]
    r = subprocess.run(
        [str(_driver(omms_sanitize_lib)), str(dump), str(tmp_path / "log.bin")],
        capture_output=True,
        text=True,
        env=SAN_ENV,
        timeout=600,
    )
    assert not any(m in r.stderr for m in SAN_MARKERS), r.stderr[-3000:]
    assert r.returncode == _expected_rc(st), r.stderr[-2000:]
    san = read_log(tmp_path / "log.bin", log.shape[1])
    # same numbers to the last bit: instrumentation must not change what the planner computes
    np.testing.assert_array_equal(san, log)


@pytest.mark.parametrize("name", SCENARIOS)
def test_scenario_under_valgrind_memcheck(name, dumps, omms_runtime_lib, tmp_path):
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed (.ci/run requires it)")
    dump, st, log = dumps[name]
    r = subprocess.run(
        [
            "valgrind",
            "-q",
            "--error-exitcode=99",
            "--leak-check=full",
            "--errors-for-leak-kinds=all",
            "--show-leak-kinds=all",
            str(_driver(omms_runtime_lib)),
            str(dump),
            str(tmp_path / "log.bin"),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == _expected_rc(st), r.stderr[-3000:]
    np.testing.assert_array_equal(read_log(tmp_path / "log.bin", log.shape[1]), log)


def test_fuzz_step_under_asan_short_budget(dumps, omms_sanitize_lib):
    q0 = next(iter(dumps.values()))[0].parent / "q0.bin"
    r = subprocess.run(
        [str(omms_sanitize_lib.parent / "tipqp_fuzz_step"), "1", "1000", str(q0)],
        capture_output=True,
        text=True,
        env=SAN_ENV,
        timeout=600,
    )
    assert r.returncode == 0 and not any(m in r.stderr for m in SAN_MARKERS), r.stderr[-3000:]
    # the budget reached the solver, not only the input checks: solved steps and faults both occurred
    counts = dict(kv.split("=") for kv in r.stdout.split("statuses:")[1].split())
    assert int(counts.get("0", 0)) > 50 and int(counts.get("4", 0)) > 50 and int(counts.get("6", 0)) > 50, r.stdout


def test_driver_runs_are_byte_identical(dumps, omms_runtime_lib, tmp_path):
    dump = dumps["fig7"][0]
    for k in (1, 2):
        subprocess.run([str(_driver(omms_runtime_lib)), str(dump), str(tmp_path / f"log{k}.bin")], check=True)
    assert (tmp_path / "log1.bin").read_bytes() == (tmp_path / "log2.bin").read_bytes()
