"""The C runtime built against a toy generated folder (tests/toy_generated.py), checked against
CasADi and desktop OSQP evaluated in Python. Everything is written under pytest's tmp paths."""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import osqp
import pytest
import scipy.linalg
import scipy.sparse as sp
import toy_generated as toy  # noqa: E402
from scipy.spatial.transform import Rotation

from tipqp.build import build_runtime  # noqa: E402
from tipqp.errors import TipqpError  # noqa: E402
from tipqp.generate import osqp_form  # noqa: E402
from tipqp.generate.osqp_code import DEFAULT_SETTINGS, casadi_to_csc, package_sources, write_osqp  # noqa: E402
from tipqp.runtime.binding import STATUS, Planner, PlannerError  # noqa: E402

G = np.array([0.0, 0.0, -9.81])
CSP = toy.CSP.reshape(-1)
FNS = toy.toy_functions()


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    root = tmp_path_factory.mktemp("toy")
    report = toy.write_toy_generated(root / "generated" / "toy")
    lib = build_runtime(root / "generated" / "toy", root / "build", "toy")
    return {"root": root, "gen": root / "generated" / "toy", "lib": lib, "report": report}


@pytest.fixture()
def planner(built):
    p = Planner(built["lib"])
    p.init()  # fresh OSQP state for each test
    yield p
    p.release()  # a failed test's traceback keeps p alive: free the library's slot for the next test


# ---------- Python references ----------


def rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def world_ee(q, base):
    p, R = FNS["fk"](q)
    p, R = np.array(p).ravel(), np.array(R).ravel()
    Rz = rz(base[2])
    pw = [np.array([base[0], base[1], 0]) + Rz @ p[3 * e : 3 * e + 3] for e in range(toy.NEE)]
    Rw = [Rz @ R[9 * e : 9 * e + 9].reshape(3, 3, order="F") for e in range(toy.NEE)]
    return pw, Rw


def task_vel(q, base, ref_p, ref_R, gain):
    pw, Rw = world_ee(q, base)
    Rz, out = rz(base[2]), []
    for e, dim in enumerate(toy.EE_TASK_DIM):
        out.append(Rz.T @ (gain * (ref_p[3 * e : 3 * e + 3] - pw[e]) / toy.DT))
        if dim == 6:
            E = ref_R[9 * e : 9 * e + 9].reshape(3, 3, order="F") @ Rw[e].T
            out.append(Rz.T @ (gain * Rotation.from_matrix(E).as_rotvec() / toy.DT))
    return np.concatenate(out)


def python_qp(q, qd_prev, base, load, ref_p, ref_R, lam, tpc, gain):
    tv = task_vel(q, base, ref_p, ref_R, gain)
    P, qlin, A, lo, hi = FNS["qp"](q, qd_prev, G, load, tv, lam, tpc, CSP, q, 0.0, 0.0)
    s = osqp.OSQP()
    s.setup(
        casadi_to_csc(P),
        np.array(qlin).ravel(),
        casadi_to_csc(A),
        np.array(lo).ravel(),
        np.array(hi).ravel(),
        **DEFAULT_SETTINGS,
    )
    return s.solve(raise_error=False)


def monitor(q, qd_prev, qd, load):
    return [np.array(v).ravel() for v in FNS["monitor"](q, qd_prev, qd, G, load, CSP)]


def se2_expm(pose, vx, vy, wz, dt):
    """Reference: matrix exponential of the se(2) twist, composed with the pose."""
    X = np.array([[np.cos(pose[2]), -np.sin(pose[2]), pose[0]], [np.sin(pose[2]), np.cos(pose[2]), pose[1]], [0, 0, 1]])
    T = X @ scipy.linalg.expm(dt * np.array([[0, -wz, vx], [wz, 0, vy], [0, 0, 0]]))
    return np.array([T[0, 2], T[1, 2], pose[2] + wz * dt])


def random_state(rng):
    q = np.concatenate([rng.uniform(-3, 3, 2), rng.uniform(-1.0, 1.0, 2)])
    qd_prev = rng.uniform(-0.3, 0.3, toy.NQ)
    base = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-np.pi, np.pi)])
    load = np.array([rng.uniform(0, 3), rng.uniform(-0.05, 0.05)])
    pw, Rw = world_ee(q, base)
    ref_p = np.concatenate([p + rng.uniform(-0.003, 0.003, 3) for p in pw])
    ref_R = np.concatenate(
        [(Rotation.from_rotvec(rng.uniform(-0.02, 0.02, 3)).as_matrix() @ R).ravel(order="F") for R in Rw]
    )
    return q, qd_prev, base, load, ref_p, ref_R


def reference(n, q0, base0, amp=0.05, period=0.5):
    """World references t_0..t_n: the tool oscillates sideways and both frames drift forward."""
    pw, Rw = world_ee(q0, base0)
    ts = np.arange(n + 1) * toy.DT
    drift = np.outer(0.1 * ts, [np.cos(base0[2]), np.sin(base0[2]), 0.0])
    side = np.outer(amp * np.sin(2 * np.pi * ts / period), [-np.sin(base0[2]), np.cos(base0[2]), 0.0])
    refp = np.hstack([pw[0] + drift + side, pw[1] + drift])
    refR = np.tile(np.concatenate([Rw[0].ravel(order="F"), Rw[1].ravel(order="F")]), (n + 1, 1))
    return refp, refR


def scenario(n=200, amp=0.02):
    q0, base0 = np.array([0.0, 0.0, 0.3, 0.6]), np.array([0.5, -0.2, 0.4])
    refp, refR = reference(n, q0, base0, amp)
    return dict(
        q0=q0,
        base0=base0,
        g_C=G,
        csp=CSP,
        lam=np.full(n, 1.0),
        load=np.tile([2.0, 0.02], (n, 1)),
        ee_ref_p=refp,
        ee_ref_R=refR,
    )


# ---------- OSQP code generation ----------


def test_osqp_codegen_is_deterministic_and_clean(tmp_path):
    P, q, A, lo, hi = toy.nominal_qp(FNS)
    r1 = write_osqp(tmp_path / "a" / "osqp", P, q, A, lo, hi, None, "tipqp_toy_")
    r2 = write_osqp(tmp_path / "b" / "osqp", P, q, A, lo, hi, None, "tipqp_toy_")
    assert r1 == r2  # same files, same sha256
    # the folder holds the toy's workspace only; OSQP's own sources are the package's, by sha256
    assert r1["files"] == ["osqp_configure.h", "tipqp_osqp_config.h", "tipqp_toy_workspace.c", "tipqp_toy_workspace.h"]
    assert r1["sources"]["sha256"] == package_sources() and "src/osqp_api.c" in r1["sources"]["sha256"]
    for junk in ("emosqp.c", "Makefile", "setup.py", "bindings.cpp", "CMakeLists.txt"):
        assert junk not in r1["files"]
    for f in r1["files"]:
        text = (tmp_path / "a" / "osqp" / f).read_text()
        assert "autogenerated by OSQP on" not in text and str(tmp_path) not in text
    # regenerating in place replaces the folder
    r3 = write_osqp(tmp_path / "a" / "osqp", P, q, A, lo, hi, None, "tipqp_toy_")
    assert r3 == r1


def test_osqp_pattern_is_the_casadi_pattern(built):
    # OSQP's workspace holds the QP with s eliminated (osqp_form): n = nq, rows [task; TPC; rates]
    P, _, A, _, _ = toy.nominal_qp(FNS)
    assert (A.data == 0).sum() > 0  # structural entries that are 0 at the nominal point
    _, _, Ae, _, _ = toy.osqp_qp(FNS)
    assert (Ae.data == 0).sum() > 0  # kept in the eliminated A as well
    lay = osqp_form.Sizes(toy.NQ, toy.NS, toy.NTASK)
    rep = built["report"]
    assert (rep["n"], rep["m"]) == (toy.NQ, toy.NTASK + toy.NS + toy.NQ)
    assert (rep["P_nnz"], rep["A_nnz"]) == (osqp_form.p_pattern(P, A, lay).nnz, int(osqp_form.a_pattern(A, lay).sum()))
    assert rep["settings"]["polishing"] is False and rep["settings"]["eps_abs"] == DEFAULT_SETTINGS["eps_abs"]


def test_osqp_rejects_polishing_and_lower_triangle(tmp_path):
    P, q, A, lo, hi = toy.nominal_qp(FNS)
    with pytest.raises(ValueError, match="polishing"):
        write_osqp(tmp_path / "o", P, q, A, lo, hi, {"polishing": True}, "x_")
    with pytest.raises(ValueError, match="upper"):
        write_osqp(tmp_path / "o", sp.csc_matrix(P.toarray() + P.toarray().T), q, A, lo, hi, None, "x_")


# ---------- library and memory contract ----------


def test_only_public_api_is_exported(built):
    lib = ctypes.CDLL(str(built["lib"]))
    for name in ("memory_size", "init", "release", "step", "run", "log_cols", "dims", "status_str", "version", "abi"):
        assert hasattr(lib, f"tipqp_toy_{name}")
    for hidden in ("osqp_solve", "osqp_update_data_mat", "tipqp_toy_qp", "tipqp_toy_priv_fallback", "QDLDL_factor"):
        assert not hasattr(lib, hidden)


def test_memory_contract(planner):
    size = planner.memory_size
    with pytest.raises(PlannerError) as e:
        planner.init(size - 1 - 16)  # below what any alignment can fit
    assert e.value.status == STATUS["MEM_TOO_SMALL"]
    # any alignment of the caller's pointer works with memory_size() bytes
    buf = np.zeros(size + 16, dtype=np.uint8)
    out = ctypes.c_void_p()
    for off in range(16):
        st = planner._init(ctypes.c_void_p(buf.ctypes.data + off), size, ctypes.byref(out))
        assert st == 0 and out.value is not None
        assert planner._release(out) == 0
    assert planner._init(None, size, ctypes.byref(out)) == STATUS["NULL_ARG"]
    assert planner._init(ctypes.c_void_p(buf.ctypes.data), size, None) == STATUS["NULL_ARG"]
    planner.init()
    d = planner.dims
    assert (d.nq, d.ns, d.nee, d.ntask, d.nload, d.robot) == (4, 3, 2, 9, 2, b"toy")


def test_step_and_run_reject_null_and_uninitialised(planner):
    assert planner._step(None, None, None) == STATUS["NULL_ARG"]
    fake = np.zeros(planner.memory_size, dtype=np.uint8)  # never passed to init: no magic
    q, qd_prev, base, load, ref_p, ref_R = random_state(np.random.default_rng(0))
    good = planner._p
    planner._p = ctypes.c_void_p(fake.ctypes.data)
    assert planner.step(q, qd_prev, base, G, load, CSP, ref_p, ref_R).status == STATUS["NULL_ARG"]
    planner._p = good
    assert planner.step(q, qd_prev, base, G, load, CSP, ref_p, ref_R).status == 0


# ---------- step: numerics ----------


def test_step_matches_python_osqp_and_casadi(planner):
    rng = np.random.default_rng(7)
    for _ in range(25):
        q, qd_prev, base, load, ref_p, ref_R = random_state(rng)
        lam, tpc, gain = rng.uniform(0.5, 2.0), int(rng.integers(0, 2)), rng.uniform(0.1, 1.0)
        r = planner.step(q, qd_prev, base, G, load, CSP, ref_p, ref_R, lam, tpc, gain)
        ref = python_qp(q, qd_prev, base, load, ref_p, ref_R, lam, tpc, gain)
        assert ref.info.status == "solved", ref.info.status
        assert r.status == 0, r.status_str
        np.testing.assert_allclose(r.qd, ref.x[: toy.NQ], atol=1e-7, rtol=0)  # x = [qd; s]: the command is qd
        assert r.max_viol <= 1e-9
        u, F_S, zmp, V_C = monitor(q, qd_prev, r.qd, load)
        for got, want in ((r.u, u), (r.F_S, F_S), (r.zmp, zmp), (r.V_C, V_C)):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
        pw, Rw = world_ee(q, base)
        np.testing.assert_allclose(r.ee_p, np.concatenate(pw), atol=1e-12)
        np.testing.assert_allclose(r.ee_R, np.concatenate([R.ravel(order="F") for R in Rw]), atol=1e-12)
        assert r.osqp_status == 1 and r.qp_iter > 0 and r.prim_res < 1e-8


def test_rotation_task_near_pi(planner):
    """Large rotation errors exercise every branch of the runtime's SO(3) log."""
    rng = np.random.default_rng(3)
    q, qd_prev, base, load, ref_p, _ = random_state(rng)
    _, Rw = world_ee(q, base)
    for angle in (1e-7, 0.5, 2.9, 3.05, np.pi - 1e-6):
        axis = rng.normal(size=3)
        dR = Rotation.from_rotvec(angle * axis / np.linalg.norm(axis)).as_matrix()
        ref_R = np.concatenate([Rw[0].ravel(order="F"), (dR @ Rw[1]).ravel(order="F")])
        r = planner.step(q, qd_prev, base, G, load, CSP, ref_p, ref_R, 1.0, 0, 0.01)
        ref = python_qp(q, qd_prev, base, load, ref_p, ref_R, 1.0, 0, 0.01)
        assert r.status == 0 and ref.info.status == "solved"
        np.testing.assert_allclose(r.qd, ref.x[: toy.NQ], atol=1e-7, rtol=0)  # x = [qd; s]: the command is qd


# ---------- step: statuses ----------


def _finite_outputs(r):
    return all(np.all(np.isfinite(getattr(r, k))) for k in ("qd", "u", "zmp", "F_S", "V_C", "ee_p", "ee_R"))


def test_nonfinite_and_out_of_range_inputs(planner):
    q, qd_prev, base, load, ref_p, ref_R = random_state(np.random.default_rng(1))
    for bad in ("q", "base", "ref_R", "load", "csp"):
        args = dict(q=q.copy(), base=base.copy(), ref_R=ref_R.copy(), load=load.copy(), csp=CSP.copy())
        args[bad][0] = np.nan if bad != "load" else np.inf
        r = planner.step(args["q"], qd_prev, args["base"], G, args["load"], args["csp"], ref_p, args["ref_R"])
        assert r.status == STATUS["NONFINITE_INPUT"] and _finite_outputs(r)
        assert np.all(r.qd == 0)
    r = planner.step(q, qd_prev, base, G, load, CSP, ref_p, ref_R, 1.0, 1, float("nan"))
    assert r.status == STATUS["NONFINITE_INPUT"]
    for gain, tpc in ((0.0, 1), (1.5, 1), (0.5, 2)):
        r = planner.step(q, qd_prev, base, G, load, CSP, ref_p, ref_R, 1.0, tpc, gain)
        assert r.status == STATUS["INPUT_RANGE"] and _finite_outputs(r)


def test_infeasible_qp_then_recovery(planner):
    q, qd_prev, base, load, ref_p, ref_R = random_state(np.random.default_rng(2))
    far = ref_p + 10.0  # |task twist| ~ 1000 m/s: outside the task band for any feasible rate
    ref = python_qp(q, qd_prev, base, load, far, ref_R, 1.0, 1, 1.0)
    assert ref.info.status == "primal infeasible"
    # the runtime then scales the task (planner.h): no speed towards the far reference is within the
    # bounds, and s = 0 is, so the end-effectors are held where they are: the QP whose reference is
    # their present pose
    r = planner.step(q, qd_prev, base, G, load, CSP, far, ref_R, 1.0, 1, 1.0)
    assert r.status == STATUS["TASK_SCALED"] and r.task_scale == 0.0 and _finite_outputs(r)
    _, _, A, lo, hi = FNS["qp"](q, qd_prev, G, load, np.zeros(toy.NTASK), 1.0, 1, CSP, q, 0.0, 0.0)
    # x = [qd; s], s = A_T qd - B_T the tip-over indicators: the monitor's u (to rounding)
    Ax = casadi_to_csc(A) @ np.concatenate([r.qd, r.u])
    lo, hi = np.array(lo).ravel(), np.array(hi).ravel()
    t, b0 = toy.NTASK, toy.NTASK + toy.NS  # coupling rows [t, b0); from b0 on: the bounds of qd and s
    assert np.abs(Ax[:t]).max() <= 1e-9  # J qd = 0: the end-effectors held
    assert np.abs(Ax[t:b0] - lo[t:b0]).max() <= 1e-9  # the coupling equalities
    assert np.all(Ax[b0:] <= hi[b0:]) and np.all(Ax[b0:] >= lo[b0:])  # rate bounds and u <= 0, exactly
    np.testing.assert_allclose(r.u, monitor(q, qd_prev, r.qd, load)[0], rtol=1e-12, atol=1e-12)
    r = planner.step(q, qd_prev, base, G, load, CSP, ref_p, ref_R, 1.0, 1, 0.5)
    assert r.status == 0


# ---------- run: the scenario loop ----------


def test_run_log_layout_integration_and_errors(planner):
    sc = scenario(n=150)
    st, log, names = planner.run(tpc_on=True, task_gain=0.3, joint_suffixes=toy.JOINTS, ee_suffixes=toy.EES, **sc)
    assert st == 0 and log.shape == (150, planner.dims.log_cols) and len(names) == log.shape[1]
    c = {n: i for i, n in enumerate(names)}
    assert names[:8] == ["t", "zmp_x", "zmp_y", "zmp_z", "u_norm", "u_1", "u_2", "u_3"]
    assert names[8:12] == ["ee_pos_err_t", "ee_pos_err_c", "ee_rot_err_t", "ee_rot_err_c"]
    assert names[-8:] == ["base_x", "base_y", "base_yaw", "prim_res", "dual_res", "margin", "task_scale", "ref_t"]
    np.testing.assert_array_equal(log[:, c["task_scale"]], 1.0)  # every step met its task: no scaling,
    np.testing.assert_array_equal(log[:, c["ref_t"]], log[:, c["t"]])  # so the reference ran on time
    np.testing.assert_allclose(log[:, c["t"]], np.arange(150) * toy.DT, atol=1e-15)
    qcols = [c[f"q_{j}"] for j in toy.JOINTS]
    qdcols = [c[f"qd_{j}"] for j in toy.JOINTS]
    bcols = [c["base_x"], c["base_y"], c["base_yaw"]]
    np.testing.assert_array_equal(log[0, qcols], sc["q0"])
    np.testing.assert_array_equal(log[0, bcols], sc["base0"])
    wz_seen = []
    for k in range(149):
        q, qd = log[k, qcols], log[k, qdcols]
        np.testing.assert_allclose(log[k + 1, qcols], q + toy.DT * qd, rtol=0, atol=1e-15)
        V = toy.PW @ qd[:2]
        wz_seen.append(abs(V[5]))
        np.testing.assert_allclose(
            log[k + 1, bcols], se2_expm(log[k, bcols], V[0], V[1], V[5], toy.DT), rtol=0, atol=1e-13
        )
        # errors at t_k against the reference at t_k
        pw, Rw = world_ee(q, log[k, bcols])
        assert abs(log[k, c["ee_pos_err_t"]] - np.linalg.norm(sc["ee_ref_p"][k, :3] - pw[0])) < 1e-12
        E = sc["ee_ref_R"][k, 9:].reshape(3, 3, order="F") @ Rw[1].T
        assert abs(log[k, c["ee_rot_err_c"]] - Rotation.from_matrix(E).magnitude()) < 1e-9
        # u columns are the monitor's u for (q_k, qd_{k-1}, qd_k)
        qd_prev = log[k - 1, qdcols] if k else np.zeros(4)
        u = monitor(q, qd_prev, qd, sc["load"][k])[0]
        np.testing.assert_allclose(log[k, [c["u_1"], c["u_2"], c["u_3"]]], u, rtol=1e-12, atol=1e-12)
    assert max(wz_seen) > 1e-3  # the rotating branch of the SE(2) step was used
    assert np.all(log[:, c["qp_status"]] == 0) and np.all(log[:, c["qp_iter"]] > 0)
    # tip-over rows hold in the log (<= 1e-9 beyond their bound 0)
    assert log[:, [c["u_1"], c["u_2"], c["u_3"]]].max() <= 1e-9
    med = float(np.median(log[:, c["step_us"]]))
    print(f"\ntoy median step time: {med:.1f} us, median OSQP iterations {np.median(log[:, c['qp_iter']]):.0f}")


def test_run_tpc_binds_and_holds(planner):
    """A sweep the robot cannot follow without tipping: TPC off gives u > 0, TPC on keeps u <= 1e-9."""
    sc = scenario(n=300, amp=0.1)
    st_off, log_off, names = planner.run(tpc_on=False, task_gain=0.2, **sc)
    ucols = [names.index(f"u_{j}") for j in (1, 2, 3)]
    planner.init()
    st_on, log_on, _ = planner.run(tpc_on=True, task_gain=0.2, **sc)
    assert st_off == 0 and st_on == 0
    assert log_off[:, ucols].max() > 0.1  # tips over without the constraint
    assert log_on[:, ucols].max() <= 1e-9
    assert np.sum(log_on[:, ucols].max(axis=1) > -1e-6) > 10  # rows actually active


def test_run_is_reproducible_after_init(planner):
    sc = scenario(n=60)
    _, a, names = planner.run(task_gain=0.3, **sc)
    planner.init()
    _, b, _ = planner.run(task_gain=0.3, **sc)
    keep = [i for i, n in enumerate(names) if n != "step_us"]
    np.testing.assert_array_equal(a[:, keep], b[:, keep])


def test_run_stops_at_first_failure(planner):
    sc = scenario(n=50)
    sc["ee_ref_p"] = sc["ee_ref_p"].copy()
    sc["ee_ref_p"][21, 0] = np.nan  # used by step 20
    st, log, names = planner.run(task_gain=0.3, **sc)
    assert st == STATUS["NONFINITE_INPUT"] and log.shape[0] == 21
    assert log[20, names.index("qp_status")] == STATUS["NONFINITE_INPUT"] and np.all(
        log[:20, names.index("qp_status")] == 0
    )
    assert np.all(np.isfinite(log[20, [names.index(f"qd_{i}") for i in range(1, 5)]]))
    with pytest.raises(ValueError):
        planner.run(task_gain=0.3, **{**sc, "ee_ref_p": sc["ee_ref_p"][:-1]})


# ---------- build variants ----------


@pytest.mark.parametrize("variant", ["zeros_dropped", "diagonal_form"])
def test_pattern_mismatch_is_detected(built, tmp_path, variant):
    gen = tmp_path / "gen"
    shutil.copytree(built["gen"], gen)
    if variant == "zeros_dropped":
        P, q, A, lo, hi = toy.osqp_qp(FNS)
        A = A.copy()
        A.eliminate_zeros()  # an OSQP pattern that dropped CasADi's structural zeros
    else:
        P, q, A, lo, hi = toy.nominal_qp(FNS)  # the workspace of x = [qd; s], s not eliminated
    write_osqp(gen / "osqp", P, q, A, lo, hi, None, "tipqp_toy_")
    lib = build_runtime(gen, tmp_path / "build", "toy")
    with pytest.raises(PlannerError) as e:
        Planner(lib)
    assert e.value.status == STATUS["PATTERN_MISMATCH"]


def test_build_errors_are_clear(built, tmp_path):
    with pytest.raises(TipqpError, match="robot.h"):
        build_runtime(tmp_path / "nothing", tmp_path / "b0", "toy")
    gen = tmp_path / "gen"
    shutil.copytree(built["gen"], gen)
    with open(gen / "functions.c", "a") as f:
        f.write("\nthis is not C;\n")
    with pytest.raises(TipqpError, match="compiling the runtime failed") as e:
        build_runtime(gen, tmp_path / "b1", "toy")
    assert "functions.c" in str(e.value)


def _asan_runtime():
    out = subprocess.run(["gcc", "-print-file-name=libasan.so"], capture_output=True, text=True).stdout.strip()
    return out if os.path.isabs(out) and os.path.exists(out) else None


@pytest.mark.skipif(_asan_runtime() is None, reason="libasan not available")
def test_sanitized_build_runs_clean(built, tmp_path):
    lib = build_runtime(built["gen"], tmp_path / "asan", "toy", sanitize=True)
    script = f"""
import sys, numpy as np
sys.path.insert(0, {str(Path(__file__).parent)!r})
from test_runtime_toy import scenario, random_state, G, CSP
from tipqp.runtime.binding import Planner
p = Planner({str(lib)!r})
q, qdp, base, load, rp, rR = random_state(np.random.default_rng(0))
assert p.step(q, qdp, base, G, load, CSP, rp, rR).status == 0
q[0] = np.nan
assert p.step(q, qdp, base, G, load, CSP, rp, rR).status == 4
st, log, _ = p.run(task_gain=0.3, **scenario(n=40))
assert st == 0 and log.shape[0] == 40
print("ok")
"""
    env = dict(
        os.environ,
        LD_PRELOAD=_asan_runtime(),
        ASAN_OPTIONS="detect_leaks=0",
        UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1",
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0 and "ok" in proc.stdout, proc.stderr[-3000:]
