"""DAQP on a singular task Jacobian (issue 16): with rank(J) < ntask DAQP refuses task equalities
that the others imply only beyond its primal_tol (DAQP_EXIT_OVERDETERMINED_INITIAL), where OSQP
solves to its tolerance; daqp_glue.c (and the reference's DaqpBackend) re-solve once with the task
rows widened by row_tol / 2. One step of OMMS with both arms at a configuration where the 12 x 17
task Jacobian has rank 11 (smallest singular value 1.4e-16), its twist J v moved off J's range by
eps: eps = 1e-13 and 1e-11 were refused before the re-solve (the step then scaled the task to
s = 0.54 and 0), OSQP solves both."""

import dataclasses
import os
import subprocess

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tipqp import interface as itf
from tipqp.interface import STATUS
from tipqp.paths import repo_root
from tipqp.runtime.binding import Planner
from tipqp.runtime.scenario_dump import read_log, write_scenario_dump
from tipqp.scenario.qp_backends import DAQP_OVERDETERMINED
from tipqp.scenario.reference_planner import ReferencePlanner, casadi_to_csc, qp_at_step
from tipqp.scenario.scenario import load_scenario
from tipqp.verify.qp_solutions import check_qp_solutions

# The left arm (joints 1-7), found by minimising the task Jacobian's smallest singular value within
# the joint ranges; the right arm mirrors it (the signs turn the left arm's motion into the right's
# mirrored in the x-z plane), which makes one combination of the two arms' rows independent of
# the base's three wheels too.
LEFT_ARM = [
    -1.366255279721677,
    1.5707963267948972,
    -8.634619301393393e-16,
    -2.212359289289649,
    0.5611860617914802,
    0.11283744228201273,
    0.8901199999999965,
]
MIRROR = [-1, -1, 1, -1, 1, 1, 1]
EPS = (1e-13, 1e-11)


def _q():
    q = np.zeros(17)
    q[3:10] = LEFT_ARM
    q[10:17] = np.multiply(LEFT_ARM, MIRROR)
    return q


@pytest.fixture(scope="module")
def manifest_settings(omms_cfg):
    from tipqp.generate.manifest import read_manifest
    from tipqp.runtime_build import generated_dir

    return read_manifest(generated_dir(omms_cfg) / "manifest.json")["qp"]["osqp"]["settings"]


@pytest.fixture(scope="module")
def cases(omms_sym, manifest_settings):
    """eps -> a one-step scenario whose twist is J v (|v_j| <= 0.01 rad/s) plus eps along J's left
    null vector, and that twist; both references of the step (rows 0 and 1) are the same pose."""
    fig7 = load_scenario(repo_root() / "scenarios" / "fig7.toml", fk=omms_sym.fk)
    q = _q()
    base = dataclasses.replace(fig7, n_steps=1, q0=q, lam=fig7.lam[:1], load=fig7.load[:1], posture=None)
    ref = ReferencePlanner(omms_sym.functions, fig7.cfg, manifest_settings, backend="daqp")
    data = qp_at_step(omms_sym.functions["qp"], base, 0, q, np.zeros(17), np.zeros(12), base.csp.reshape(-1))
    J = casadi_to_csc(data[2]).toarray()[:12, :17]  # the task rows on the qd columns (x = [qd; s])
    U, s, _ = np.linalg.svd(J)
    assert s[-1] < 1e-14 < 1e-2 < s[-2]  # rank 11, the twelfth direction lost to rounding
    y = U[:, -1]
    t0 = J @ np.random.default_rng(0).uniform(-0.01, 0.01, 17)
    t0 -= (y @ t0) * y
    p_W, R_W = ref.ee_world(q, base.base0)
    dt = fig7.cfg.dt
    out = {}
    for eps in (0.0, *EPS):
        t = (t0 + eps * y).reshape(2, 6)
        ref_p = p_W + dt * t[:, :3]
        ref_R = np.array([Rotation.from_rotvec(dt * t[e, 3:]).as_matrix() @ R_W[e] for e in range(2)])
        sc = dataclasses.replace(base, ee_ref_p=np.stack([ref_p, ref_p]), ee_ref_R=np.stack([ref_R, ref_R]))
        out[eps] = (sc, ref.task_twist(q, base.base0, ref_p, ref_R, sc.task_gain))
    return J, y, out


@pytest.fixture(scope="module")
def compiled(cases, omms_runtime_lib):
    """eps -> {backend: (status, log row, columns)} of the compiled library."""
    _, _, out = cases
    res = {}
    with Planner(omms_runtime_lib) as p:
        for eps, (sc, _) in out.items():
            res[eps] = {}
            for b in itf.BACKENDS:
                p.init()
                p.set_backend(b)
                st, log, cols = p.run_scenario(sc, no_timing=True)
                res[eps][b] = (st, log[0], {c: i for i, c in enumerate(cols)})
    return res


def _qd(row, c):
    return row[[i for k, i in c.items() if k.startswith("qd_")]]


@pytest.mark.parametrize("eps", EPS)
def test_daqp_alone_refuses_the_dependent_task_rows(eps, cases, omms_sym, manifest_settings):
    """The case is the one the re-solve is for: DAQP, the task rows its equalities, exits -6."""
    J, _, out = cases
    sc, task = out[eps]
    ref = ReferencePlanner(omms_sym.functions, sc.cfg, manifest_settings, backend="daqp")
    data = qp_at_step(omms_sym.functions["qp"], sc, 0, sc.q0, np.zeros(17), task, sc.csp.reshape(-1))
    P, qlin, A, l, u = (*data[:3], *ref.tightened(data[2], data[3], data[4]))
    ref.solver.update(P=casadi_to_csc(P), qlin=np.array(qlin).ravel(), A=casadi_to_csc(A), l=l, u=u)
    hi, lo, eq = ref.solver._daqp_rows()
    assert ref.solver._solve_rows(hi, lo, eq).info.status_val == DAQP_OVERDETERMINED
    widened = ref.solver.solve()
    assert widened.info.status_val == 1
    # w = row_tol / 2 where a widened row is active, w and DAQP's primal_tol where it is not: 5.0e-12
    # and 5.6e-12 of row_tol 1.0e-11 measured
    assert 0.5 * ref.row_tol * (1 - 1e-6) <= np.abs(J @ widened.x[:17] - task).max() <= ref.row_tol


@pytest.mark.parametrize("eps", (0.0, *EPS))
def test_singular_task_solved_on_daqp_as_on_osqp(eps, cases, compiled, omms_sym, manifest_settings):
    """Both backends solve the step (TIPQP_OK, task scale 1); DAQP meets the task rows within
    row_tol (5.0e-12, 5.6e-12 measured of 1.0e-11; the consistent twist in 4 iterations,
    no re-solve), the TPC rows and rate bounds of the rebuilt QP with zero violation; qd of the two
    backends agree to OSQP's tolerance (the singular direction leaves the cost's optimum alone)."""
    J, _, out = cases
    sc, task = out[eps]
    for b in itf.BACKENDS:
        st, row, c = compiled[eps][b]
        assert st == STATUS["OK"], b
        assert row[c["qp_status"]] == STATUS["OK"] and row[c["task_scale"]] == 1.0, b
    st, row, c = compiled[eps]["daqp"]
    qd = _qd(row, c)
    assert np.abs(J @ qd - task).max() <= 1.0e-11
    # the re-solve ran exactly when eps > 0: the consistent twist takes 4 iterations (fig7's lambda = 0
    # at its first step: DAQP's proximal path), the refused ones 17 and 15 (the -6 exit, then cold)
    assert (row[c["qp_iter"]] <= 4) == (eps == 0.0), row[c["qp_iter"]]
    rows = check_qp_solutions(sc, omms_sym, manifest_settings, row[None, :], list(c))
    by = {r.name.split(": ", 1)[1]: r.max_error for r in rows}
    assert next(v for k, v in by.items() if k.startswith("TPC rows")) == 0.0
    assert next(v for k, v in by.items() if k.startswith("joint bounds")) == 0.0
    assert next(v for k, v in by.items() if k.startswith("task equality")) <= 1e-9
    np.testing.assert_allclose(qd, _qd(*compiled[eps]["osqp"][1:]), rtol=0, atol=1e-8)


@pytest.mark.parametrize("eps", EPS)
def test_compiled_and_reference_daqp_agree(eps, cases, compiled, omms_sym, manifest_settings):
    """The Python reference re-solves as daqp_glue.c does: the same status, the same iteration count
    (the first solve's refusal plus the widened cold solve), qd to 1e-12."""
    _, _, out = cases
    sc, _ = out[eps]
    st_r, log_r, cols_r = ReferencePlanner(omms_sym.functions, sc.cfg, manifest_settings, backend="daqp").run(sc)
    st, row, c = compiled[eps]["daqp"]
    cr = {k: i for i, k in enumerate(cols_r)}
    assert st_r == st == STATUS["OK"]
    assert log_r[0, cr["qp_iter"]] == row[c["qp_iter"]] > 1
    np.testing.assert_allclose(_qd(log_r[0], cr), _qd(row, c), rtol=0, atol=1e-12)


def test_singular_step_on_daqp_allocates_nothing(cases, omms_runtime_lib, tmp_path):
    """run() of the step with the re-solve calls malloc/free zero times (the counting driver)."""
    _, _, out = cases
    dump = write_scenario_dump(out[EPS[0]][0], tmp_path / "singular.bin")
    exe = omms_runtime_lib.parent / "tipqp_scenario_driver_counted"
    r = subprocess.run(
        [str(exe), "--backend", "daqp", str(dump), str(tmp_path / "log.bin")], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert "heap calls of the self-test: 2\n" in r.stdout
    assert "heap calls in run(): 0\n" in r.stdout


def test_singular_step_on_daqp_under_asan_matches_the_normal_build(cases, compiled, omms_sanitize_lib, tmp_path):
    """The re-solve under ASan+UBSan: no report, and the step's log row equal to the last bit to the
    normal library's."""
    _, _, out = cases
    eps = EPS[0]
    dump = write_scenario_dump(out[eps][0], tmp_path / "singular.bin")
    env = {
        **os.environ,
        "ASAN_OPTIONS": "detect_leaks=1:halt_on_error=1:exitcode=99",
        "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1",
    }
    exe = omms_sanitize_lib.parent / "tipqp_scenario_driver"
    r = subprocess.run(
        [str(exe), "--backend", "daqp", str(dump), str(tmp_path / "log.bin")],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    assert not any(m in r.stderr for m in ("AddressSanitizer", "LeakSanitizer", "runtime error:")), r.stderr[-3000:]
    _, row, c = compiled[eps]["daqp"]
    log = read_log(tmp_path / "log.bin", len(c))
    row, log = row.copy(), log[0].copy()
    row[c["step_us"]] = log[c["step_us"]] = 0.0  # the compiled rows' timing is off (no_timing), the driver's on
    np.testing.assert_array_equal(log, row)
