"""The compiled OSQP backend on the QP with s eliminated (runtime/src/osqp_glue.c).

The rest of the runtime poses the diagonal form x = [qd; s]; osqp_glue.c substitutes
s = A_T qd - B_T on every update and returns x = [qd; A_T qd - B_T]. binding_static_tpc
(lambda = 0, the TPC binding) is where OSQP on the diagonal form stalled: P's s block is 0 there
and ADMM stopped at max_iter 4000 in 96-98 of its 400 QPs. Init compares OSQP's generated
workspace with the patterns osqp_glue.c computes from the CasADi ones, so a workspace written
without the fill struct(A_T)' struct(A_T) of P_el is refused."""

import os
import shutil
import subprocess

import numpy as np
import pytest

from tipqp.build import build_runtime
from tipqp.generate import osqp_form
from tipqp.generate.manifest import read_manifest
from tipqp.generate.osqp_code import casadi_to_csc, write_osqp
from tipqp.generate.pipeline import nominal_inputs
from tipqp.interface import STATUS
from tipqp.paths import repo_root
from tipqp.runtime.binding import Planner, PlannerError
from tipqp.runtime.scenario_dump import write_scenario_dump
from tipqp.runtime_build import generated_dir
from tipqp.scenario.run import run_compiled
from tipqp.scenario.scenario import load_scenario
from tipqp.verify.qp_solutions import check_qp_solutions

SAN_ENV = {
    **os.environ,
    "ASAN_OPTIONS": "detect_leaks=1:halt_on_error=1:exitcode=99",
    "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1",
}
SAN_MARKERS = ("AddressSanitizer", "LeakSanitizer", "runtime error:", "UndefinedBehaviorSanitizer")
# the binding reach ends on primal-infeasible steps answered by the safe command: exit 10 + 6
EXIT = {"binding_static_tpc": 0, "binding_reach_tpc": 10 + STATUS["QP_PRIMAL_INFEASIBLE"]}


@pytest.fixture(scope="module")
def dumps(omms_sym, tmp_path_factory):
    d = tmp_path_factory.mktemp("osqp_dumps")
    return {
        n: write_scenario_dump(load_scenario(repo_root() / "scenarios" / f"{n}.toml", fk=omms_sym.fk), d / f"{n}.bin")
        for n in EXIT
    }


def test_binding_static_tpc_solves_every_step_on_osqp(omms_sym, omms_runtime_lib):
    sc = load_scenario(repo_root() / "scenarios" / "binding_static_tpc.toml", fk=omms_sym.fk)
    st, log, cols = run_compiled(sc, omms_runtime_lib, backend="osqp")
    status = log[:, cols.index("qp_status")].astype(int)
    it = log[:, cols.index("qp_iter")]
    assert st == STATUS["OK"] and len(status) == 400 and np.all(status == STATUS["OK"])
    # measured: median 75, max 175 iterations (the old form 75 / 150); the diagonal form hit 4000
    assert np.median(it) <= 100 and it.max() < 1000, (np.median(it), it.max())
    u = log[:, [cols.index(f"u_{i + 1}") for i in range(sc.cfg.ns)]]
    assert u.max() <= 0.0 and u.max() > -1e-6, u.max()  # the TPC binds, and holds (measured -3.8e-9)
    settings = read_manifest(generated_dir(sc.cfg) / "manifest.json")["qp"]["osqp"]["settings"]
    rows = {r.name: r for r in check_qp_solutions(sc, omms_sym, settings, log, cols)}
    tpc = next(r for n, r in rows.items() if "TPC rows, max(A_T qd - B_T, 0)" in n)
    bounds = next(r for n, r in rows.items() if "joint bounds" in n)
    task = next(r for n, r in rows.items() if "task equality" in n)
    assert tpc.max_error == 0.0 and bounds.max_error == 0.0, (tpc, bounds)
    assert task.max_error < 1e-9, task


def test_init_refuses_an_osqp_workspace_without_the_coupling_fill(omms_cfg, omms_sym, tmp_path):
    """OSQP's P written with struct(P[qd, qd]) alone, as the diagonal form's qd block: the
    elimination's A_T' diag(D) A_T would have no room, and init says PATTERN_MISMATCH."""
    cfg = omms_cfg
    nom = omms_sym.functions["qp"](**nominal_inputs(cfg))
    P, A = casadi_to_csc(nom["P"]), casadi_to_csc(nom["A"])
    qlin, lo, hi = (np.array(nom[k]).ravel() for k in ("qlin", "l", "u"))
    lay = osqp_form.Sizes(cfg.nq, len(cfg.csp), cfg.ntask)
    _, qe, Ae, le, ue = osqp_form.eliminate(P, qlin, A, lo, hi, lay)
    Pq = P[: cfg.nq, : cfg.nq].tocsc()  # slicing keeps the stored zeros of the CSC it starts from
    Pq.sort_indices()
    assert Pq.nnz < osqp_form.p_pattern(P, A, lay).nnz  # the fill is there on OMMS (104 vs 153)
    gen = tmp_path / "omms"
    shutil.copytree(generated_dir(cfg), gen)
    settings = read_manifest(gen / "manifest.json")["qp"]["osqp"]["settings"]
    write_osqp(gen / "osqp", Pq, qe, Ae, le, ue, settings, prefix=f"tipqp_{cfg.robot}_")
    lib = build_runtime(gen, tmp_path / "build", cfg.robot)
    with pytest.raises(PlannerError) as e:
        Planner(lib)
    assert e.value.status == STATUS["PATTERN_MISMATCH"]


@pytest.mark.parametrize("name", sorted(EXIT))
def test_osqp_steps_make_no_heap_call_and_run_clean_under_asan(
    name, dumps, omms_runtime_lib, omms_sanitize_lib, tmp_path
):
    """The elimination's scratch is carved from the planner's block: run() on OSQP (the binding
    reach's task-scaling probes, safe command and least-tip bisection included) calls malloc/free
    zero times, and the ASan + UBSan build reports nothing and logs the same numbers to the last bit."""
    counted = subprocess.run(
        [
            str(omms_runtime_lib.parent / "tipqp_scenario_driver_counted"),
            "--backend",
            "osqp",
            str(dumps[name]),
            str(tmp_path / "counted.bin"),
        ],
        capture_output=True,
        text=True,
    )
    assert counted.returncode == EXIT[name], counted.stderr
    assert "heap calls of the self-test: 2\n" in counted.stdout and "heap calls in run(): 0\n" in counted.stdout
    runs = {}
    for tag, lib, env in (("normal", omms_runtime_lib, None), ("san", omms_sanitize_lib, SAN_ENV)):
        r = subprocess.run(
            [
                str(lib.parent / "tipqp_scenario_driver"),
                "--backend",
                "osqp",
                str(dumps[name]),
                str(tmp_path / f"{tag}.bin"),
            ],
            capture_output=True,
            text=True,
            env=env,
            timeout=600,
        )
        assert r.returncode == EXIT[name] and not any(m in r.stderr for m in SAN_MARKERS), r.stderr[-3000:]
        runs[tag] = np.fromfile(tmp_path / f"{tag}.bin", dtype="<f8")
    assert runs["normal"].size > 0
    np.testing.assert_array_equal(runs["san"], runs["normal"])
    np.testing.assert_array_equal(np.fromfile(tmp_path / "counted.bin", dtype="<f8"), runs["normal"])
