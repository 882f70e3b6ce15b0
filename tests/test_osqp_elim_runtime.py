"""The compiled OSQP backend on the QP with s eliminated (runtime/src/osqp_glue.c).

The rest of the runtime poses the diagonal form x = [qd; s]; osqp_glue.c substitutes
s = A_T qd - B_T on every update and returns x = [qd; A_T qd - B_T]. binding_static_tpc
(lambda = 0, the TPC binding) is where OSQP on the diagonal form stalled: P's s block is 0 there
and ADMM stopped at max_iter 4000 in 96-98 of its 400 QPs. Init compares OSQP's generated
workspace with the patterns osqp_glue.c computes from the CasADi ones, so a workspace written
without the fill struct(A_T)' struct(A_T) of P_el is refused."""

import shutil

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
from tipqp.runtime_build import generated_dir
from tipqp.scenario.run import run_compiled
from tipqp.scenario.scenario import load_scenario
from tipqp.verify.qp_solutions import check_qp_solutions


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
