"""Issue 16 item 4: `tipqp verify --scenario` check 6 for each QP backend, the compiled planner
(Planner.set_backend) against the reference planner (backend=) on the same one, on a scenario
where the TPC binds: the closed loop, the rebuilt QPs' rows and KKT, one set of rows per backend."""

import numpy as np
import pytest

from tipqp.interface import STATUS
from tipqp.paths import repo_root
from tipqp.scenario import run as run_mod
from tipqp.scenario.run import run_compiled
from tipqp.scenario.scenario import load_scenario
from tipqp.verify import closed_loop
from tipqp.verify.closed_loop import compiled_vs_reference

REACH = repo_root() / "scenarios" / "binding_reach_tpc.toml"


@pytest.fixture(scope="module")
def rows(omms_sym, omms_runtime_lib):
    return {b: compiled_vs_reference(REACH, omms_runtime_lib, omms_sym, backend=b) for b in ("osqp", "daqp")}


@pytest.mark.parametrize("backend", ["osqp", "daqp"])
def test_check6_holds_on_each_backend_with_the_tpc_binding(rows, backend):
    by = {r.name: r for r in rows[backend]}
    tag = f"binding_reach_tpc [{backend}]"
    assert all(tag in n for n in by) and len(by) == 9, sorted(by)
    assert all(r.holds for r in by.values()), [r for r in by.values() if not r.holds]
    # every step compared, the fault steps at the end too (continue_on_fault): statuses equal
    assert by[f"closed loop {tag}: steps whose status differs between the planners"].max_error == 0.0
    qd = by[f"closed loop {tag}: compiled vs reference, max |qd| deviation (rad/s)"]
    assert qd.samples == 280 and qd.max_error < 1e-7  # measured 1.7e-9 on both
    # the solved steps' rebuilt QPs: the TPC and the bounds hold with no tolerance
    tpc = by[f"QP solutions {tag}: TPC rows, max(A_T qd - B_T, 0)"]
    assert tpc.samples == 272 and tpc.max_error == 0.0
    assert by[f"QP solutions {tag}: joint bounds (31)-(35), max violation"].max_error == 0.0
    active = int(tpc.detail.split("active in ")[1].split()[0])
    signed = by[f"QP solutions {tag}: active TPC rows, KKT with y >= 0 imposed (relative)"]
    assert active >= 30 and signed.samples == active and signed.max_error < 1e-9, signed  # measured 32
    assert "264 OK, 8 TASK_SCALED" in by[f"QP solutions {tag}: task equality residual |J qd - xdot|"].detail


def test_the_compiled_run_used_the_backend_asked_for(omms_runtime_lib, omms_sym):
    """qp_iter tells the solvers apart: DAQP warm-started needs one active-set iteration in each of
    these steps (measured 1 in all 120: lambda = 0, solved in the eliminated form, where the
    diagonal form's proximal path took a median of 4), OSQP checks its termination every 25
    iterations."""
    sc = load_scenario(REACH, fk=omms_sym.fk, n_steps=120)
    it = {}
    for b in ("osqp", "daqp"):
        st, log, cols = run_compiled(sc, omms_runtime_lib, backend=b)
        assert st == STATUS["OK"]
        it[b] = log[:, cols.index("qp_iter")]
    assert it["daqp"].max() == 1 and np.median(it["osqp"]) >= 25


def test_check6_fails_when_a_backends_compiled_run_diverges_from_its_reference(omms_sym, omms_runtime_lib, monkeypatch):
    """The compiled planner on one backend against the reference on the other: past the TPC's
    binding their task scales and fallback commands differ (the backends' tolerances differ), and
    check 6 must say so."""
    real = run_mod.run_reference

    def other_backend(sc, sym, man, backend=None):
        return real(sc, sym, man, "osqp" if backend == "daqp" else "daqp")

    monkeypatch.setattr(closed_loop, "run_reference", other_backend)
    res = compiled_vs_reference(REACH, omms_runtime_lib, omms_sym, backend="daqp", check_solutions=False)
    by = {r.name: r for r in res}
    qd = by["closed loop binding_reach_tpc [daqp]: compiled vs reference, max |qd| deviation (rad/s)"]
    assert not qd.holds and qd.max_error > 1e-3, qd  # measured 0.021 rad/s at step 271
