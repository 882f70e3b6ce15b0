"""The DAQP backend wired into the control step (issue 16): `set_backend("daqp")` runs every QP of
the step on DAQP (the main solve warm, the fallback's probes cold), against the OSQP runs of the
same library, the rebuilt QPs' rows, the heap and AddressSanitizer."""

import ctypes
import os
import re
import subprocess

import numpy as np
import pytest

from tipqp import interface as itf
from tipqp.interface import STATUS, is_solved
from tipqp.paths import repo_root
from tipqp.runtime.binding import Planner
from tipqp.runtime.scenario_dump import read_log, write_scenario_dump
from tipqp.scenario.scenario import load_scenario
from tipqp.verify.qp_solutions import check_qp_solutions

SCENARIOS = ("fig7", "fig9_posture", "binding_reach_tpc")
SAN_ENV = {
    **os.environ,
    "ASAN_OPTIONS": "detect_leaks=1:halt_on_error=1:exitcode=99",
    "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1",
}
SAN_MARKERS = ("AddressSanitizer", "LeakSanitizer", "runtime error:", "UndefinedBehaviorSanitizer")


@pytest.fixture(scope="module")
def runs(omms_sym, omms_runtime_lib):
    """name -> (scenario, column index, {backend: log}) from one Planner switched between backends."""
    out = {}
    with Planner(omms_runtime_lib) as p:
        for name in SCENARIOS:
            sc = load_scenario(repo_root() / "scenarios" / f"{name}.toml", fk=omms_sym.fk)
            logs = {}
            for b in itf.BACKENDS:
                p.init()
                p.set_backend(b)
                _, logs[b], cols = p.run_scenario(sc, no_timing=True)
            out[name] = (sc, {c: i for i, c in enumerate(cols)}, logs)
    return out


def _cols(c, prefix):
    return [i for k, i in c.items() if k.startswith(prefix) and k != "u_norm"]


@pytest.mark.parametrize("name, tol", [("fig7", 1e-10), ("fig9_posture", 1e-8)])
def test_no_binding_run_on_daqp_equals_osqp_step_by_step(name, tol, runs):
    """No TPC row binds in experiments 2 and 4: both solve the same equality-constrained QP, OSQP to
    its 1e-10 tolerances, so the closed loops agree to about them (measured in qd / u: fig7 2.9e-13 /
    4.8e-13, fig9_posture, whose posture term OSQP needs 100 iterations for, 2.6e-10 / 9.3e-10)."""
    sc, c, logs = runs[name]
    a, d = logs["osqp"], logs["daqp"]
    assert len(a) == len(d) == sc.n_steps
    np.testing.assert_array_equal(d[:, c["qp_status"]], a[:, c["qp_status"]])
    assert np.all(d[:, c["qp_status"]] == STATUS["OK"])
    np.testing.assert_allclose(d[:, _cols(c, "qd_")], a[:, _cols(c, "qd_")], rtol=0, atol=tol)
    np.testing.assert_allclose(d[:, _cols(c, "u_")], a[:, _cols(c, "u_")], rtol=0, atol=10 * tol)
    # warm-started from the last step's active set: 1 iteration in all but the first steps (OSQP >= 25);
    # the first, cold at lambda = 0 (the eliminated form, H positive definite), took 1 (fig7) and 3
    # (fig9_posture; the diagonal form's proximal path took 4 and 6)
    assert np.median(d[:, c["qp_iter"]]) == 1 and d[:, c["qp_iter"]].max() <= 3 and a[:, c["qp_iter"]].min() >= 25


def test_binding_reach_on_daqp_equals_osqp_until_a_bisection_verdict_differs(runs):
    """With the TPC binding, OSQP's solution sits on its rows tightened by its own margin (5e-10)
    and within its tolerance of the optimum, DAQP's on rows tightened by 2e-11: the commands agree
    to 1e-7 (measured 3.1e-8). Task scaling bisects on s, and a probe at the edge of the feasible s
    can be accepted by one backend and refused by the other (their tightened rows differ): from the
    first step where the two s differ (by at most the bisection's last intervals) the closed loops
    follow different states, and only the statuses are compared from there on."""
    _, c, logs = runs["binding_reach_tpc"]
    a, d = logs["osqp"], logs["daqp"]
    assert len(a) == len(d)
    np.testing.assert_array_equal(d[:, c["qp_status"]], a[:, c["qp_status"]])
    st = a[:, c["qp_status"]]
    assert np.sum(st == STATUS["TASK_SCALED"]) >= 8 and np.sum(~is_solved(st)) >= 1
    ds = np.abs(d[:, c["task_scale"]] - a[:, c["task_scale"]])
    first = int(np.argmax(ds > 0)) if np.any(ds > 0) else len(a)
    assert first >= 240  # the TPC binds from about step 240 and the scaled steps from 243
    assert np.sum(st[:first] == STATUS["TASK_SCALED"]) >= 7  # scaled steps compared in full
    if first < len(a):
        assert ds[first] <= 2.0**-8
    np.testing.assert_allclose(d[:first][:, _cols(c, "qd_")], a[:first][:, _cols(c, "qd_")], rtol=0, atol=1e-7)
    np.testing.assert_allclose(d[:first][:, _cols(c, "u_")], a[:first][:, _cols(c, "u_")], rtol=0, atol=1e-7)


@pytest.mark.parametrize("name", SCENARIOS)
def test_daqp_meets_the_untightened_rows_exactly(name, runs, omms_sym, omms_cfg):
    """Every solved step (and the safe commands after a failure) has max_j u_j <= 0 by the compiled
    monitor, and the QP rebuilt from the logged state is met with zero violation of the TPC rows and
    rate bounds and a task residual <= 1e-9."""
    sc, c, logs = runs[name]
    d = logs["daqp"]
    st = d[:, c["qp_status"]]
    u = d[:, _cols(c, "u_")]
    assert u.max() <= 0.0
    n = int(np.argmax(~is_solved(st))) if np.any(~is_solved(st)) else len(d)
    assert n >= 240
    from tipqp.generate.manifest import read_manifest
    from tipqp.runtime_build import generated_dir

    settings = read_manifest(generated_dir(omms_cfg) / "manifest.json")["qp"]["osqp"]["settings"]
    rows = check_qp_solutions(sc, omms_sym, settings, d[:n], list(c))
    by = {r.name.split(": ", 1)[1]: r.max_error for r in rows}
    task = next(v for k, v in by.items() if k.startswith("task equality"))
    tpc = next(v for k, v in by.items() if k.startswith("TPC rows"))
    bounds = next(v for k, v in by.items() if k.startswith("joint bounds"))
    assert task <= 1e-9
    assert tpc == 0.0 and bounds == 0.0
    # the margin's headroom: a solved step leaves its tightened rows by rounding only (row_tol >= 1e-11)
    assert d[:n, c["prim_res"]].max() <= 1e-13


def test_daqp_tolerances_are_the_interface_s():
    """daqp_glue.c's settings and tightening are the numbers the reference planner reads."""
    glue = (repo_root() / "runtime" / "src" / "daqp_glue.c").read_text()
    consts = {m[0]: float(m[1]) for m in re.findall(r"#define (DAQP_\w+) ([0-9.e+-]+)\n", glue)}
    assert consts == {
        "DAQP_PRIMAL_TOL": itf.DAQP_PRIMAL_TOL,
        "DAQP_TOL_ABS": itf.DAQP_TOL_ABS,
        "DAQP_TOL_REL": itf.DAQP_TOL_REL,
        "DAQP_TASK_BAND_MAX": itf.DAQP_TASK_BAND_MAX,
    }
    src = (repo_root() / "runtime" / "src" / "qp_daqp.c").read_text()
    assert f"s->iter_limit = {itf.DAQP_ITER_LIMIT};" in src and "s->dual_tol = DAQP_DEFAULT_DUAL_TOL;" in src
    daqp_h = (repo_root() / ".build" / "daqp" / "include" / "constants.h").read_text()
    assert float(re.search(r"#define DAQP_DEFAULT_DUAL_TOL ([0-9.e+-]+)", daqp_h).group(1)) == itf.DAQP_DUAL_TOL


@pytest.fixture(scope="module")
def dumps(omms_sym, tmp_path_factory):
    d = tmp_path_factory.mktemp("daqp_dumps")
    out = {}
    for name in SCENARIOS:
        sc = load_scenario(repo_root() / "scenarios" / f"{name}.toml", fk=omms_sym.fk)
        out[name] = write_scenario_dump(sc, d / f"{name}.bin")
    np.asarray(sc.q0, dtype="<f8").tofile(d / "q0.bin")
    return out


@pytest.mark.parametrize("name", SCENARIOS)
def test_no_heap_call_in_the_steps_on_daqp(name, dumps, omms_runtime_lib, tmp_path):
    """run() on DAQP, its failed steps' probes included, calls malloc/free zero times (the counting
    driver's self-test sees its own malloc and free)."""
    exe = omms_runtime_lib.parent / "tipqp_scenario_driver_counted"
    r = subprocess.run(
        [str(exe), "--backend", "daqp", str(dumps[name]), str(tmp_path / "log.bin")], capture_output=True, text=True
    )
    # the binding reach ends on primal-infeasible steps (the safe command), exit 10 + 6
    want = {"fig7": 0, "fig9_posture": 0, "binding_reach_tpc": 10 + STATUS["QP_PRIMAL_INFEASIBLE"]}
    assert r.returncode == want[name], r.stderr
    assert "heap calls of the self-test: 2\n" in r.stdout
    assert "heap calls in run(): 0\n" in r.stdout


@pytest.mark.parametrize("name", ["fig9_posture", "binding_reach_tpc"])
def test_scenario_on_daqp_under_asan_matches_the_normal_build(name, runs, dumps, omms_sanitize_lib, tmp_path):
    """The scenario driver of the ASan+UBSan build on DAQP: no report, and the log equal to the last
    bit to the normal library's DAQP run (the binding reach runs the whole fallback sequence)."""
    _, c, logs = runs[name]
    r = subprocess.run(
        [
            str(omms_sanitize_lib.parent / "tipqp_scenario_driver"),
            "--backend",
            "daqp",
            str(dumps[name]),
            str(tmp_path / "log.bin"),
        ],
        capture_output=True,
        text=True,
        env=SAN_ENV,
        timeout=600,
    )
    assert not any(m in r.stderr for m in SAN_MARKERS), r.stderr[-3000:]
    np.testing.assert_array_equal(read_log(tmp_path / "log.bin", len(c)), logs["daqp"])


def test_fuzz_step_on_daqp_under_asan(dumps, omms_sanitize_lib):
    """DAQP's own files compiled with ASan+UBSan into the library (runtime/cmake/tipqp_daqp.cmake)."""
    q0 = dumps["fig7"].parent / "q0.bin"
    r = subprocess.run(
        [str(omms_sanitize_lib.parent / "tipqp_fuzz_step"), "2", "400", str(q0), "daqp"],
        capture_output=True,
        text=True,
        env=SAN_ENV,
        timeout=600,
    )
    assert r.returncode == 0 and not any(m in r.stderr for m in SAN_MARKERS), r.stderr[-3000:]
    assert "backend daqp" in r.stdout
    counts = {int(k): int(v) for k, v in (kv.split("=") for kv in r.stdout.split("statuses:")[1].split())}
    assert counts.get(0, 0) > 20 and counts.get(6, 0) > 20 and counts.get(4, 0) > 20, r.stdout


def test_set_backend_switches_and_refuses_an_unknown_one(omms_runtime_lib, omms_cfg):
    with Planner(omms_runtime_lib) as p:
        assert p.backend == omms_cfg.solver["backend"]  # robot.h TIPQP_QP_BACKEND_DEFAULT
        p.set_backend("daqp")
        assert p.backend == "daqp"
        with pytest.raises(ValueError, match=r"backend: expected one of 'osqp', 'daqp', found 'qpoases'"):
            p.set_backend("qpoases")
        assert p.backend == "daqp"
        f = p.lib.tipqp_omms_set_backend
        f.restype, f.argtypes = ctypes.c_int, [ctypes.c_void_p, ctypes.c_int]
        g = p.lib.tipqp_omms_backend
        g.restype, g.argtypes = ctypes.c_int, [ctypes.c_void_p]
        assert f(p._p, 2) == STATUS["INPUT_RANGE"] and f(p._p, -1) == STATUS["INPUT_RANGE"]
        assert g(p._p) == itf.BACKEND["daqp"]
        assert f(None, 0) == STATUS["NULL_ARG"] and g(None) == itf.BACKEND["osqp"]
        p.init()  # a re-init selects the default again
        assert p.backend == omms_cfg.solver["backend"]


def test_a_build_without_daqp_fails_in_one_line(omms_cfg, tmp_path, monkeypatch):
    """DAQP is required: the runtime's CMake refuses a tree without .build/daqp, and tipqp build's
    error line carries CMake's message (TIPQP_DAQP_DIR and the command that builds it)."""
    import shutil

    import tipqp.build
    from tipqp.errors import TipqpError
    from tipqp.runtime_build import generated_dir

    root = tmp_path / "root"
    shutil.copytree(repo_root() / "runtime", root / "runtime")
    shutil.copy(repo_root() / "pyproject.toml", root / "pyproject.toml")
    (root / ".build").mkdir()  # no daqp/ in it
    monkeypatch.setattr(tipqp.build, "repo_root", lambda: root)
    with pytest.raises(TipqpError) as exc:
        tipqp.build.build_runtime(generated_dir(omms_cfg), tmp_path / "build", omms_cfg.robot)
    line = str(exc.value).splitlines()[0]
    assert f"TIPQP_DAQP_DIR='{root / '.build' / 'daqp'}' lacks" in line and "run `bash .ci/build-daqp`" in line


def test_the_library_exports_only_the_public_api(omms_runtime_lib):
    """DAQP's daqp_* and the backend's tipqp_daqp_* are linked in but stay local (the version
    script), like OSQP's, so they cannot interpose with another DAQP in the process (Python's)."""
    out = subprocess.run(
        ["nm", "-D", "--defined-only", str(omms_runtime_lib)], check=True, capture_output=True, text=True
    )
    names = {ln.split()[-1] for ln in out.stdout.splitlines() if ln.split()[1:2] == ["T"]}
    public = "memory_size init release step dims status_str version abi run log_cols fk fk_work set_backend backend"
    assert names == {f"tipqp_omms_{n}" for n in public.split()}
    local = subprocess.run(["nm", str(omms_runtime_lib)], check=True, capture_output=True, text=True).stdout
    assert " t daqp_solve" in local and " t tipqp_daqp_solve" in local  # linked in, local
