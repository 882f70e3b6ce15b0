"""QPs dumped by the C bench, solved cold by OSQP (Python, tipqp's settings, with and without
polishing, on the QP with s eliminated as the runtime's OSQP solves it) and by active-set solvers from PyPI (DAQP, proxsuite's PROXQP dense), each timed by
the solver's own clock (setup + solve, Python conversion excluded) and checked for accuracy."""

from __future__ import annotations

import importlib.util

import numpy as np
import scipy.sparse as sp

from ..generate import osqp_form
from ..interface import DAQP_ETA_PROX
from ..scenario.qp_layout import QPLayout
from .stats import summary


def qp_matrices(meta: dict, qps: dict, k: int):
    """Step k's QP as (P upper CSC, q, A CSC, l, u) from the dumped values and CasADi patterns."""
    Pp, Ap = meta["P"], meta["A"]
    P = sp.csc_matrix((qps["Px"][k], (Pp["row"], Pp["col"])), shape=tuple(Pp["shape"]))
    A = sp.csc_matrix((qps["Ax"][k], (Ap["row"], Ap["col"])), shape=tuple(Ap["shape"]))
    return P, qps["q"][k], A, qps["l"][k], qps["u"][k]


def accuracy(x, A, l, u, ntask: int, ns: int) -> dict:
    """Violations at x = [qd; s] (QPLayout.violations): the task equality rows, the coupling rows,
    the TPC (s over its bound, or the command's own u = A_T qd - B_T) and the joint bound rows."""
    layout = QPLayout(nq=A.shape[1] - ns, ns=ns, nt=ntask)
    return layout.violations(A, l, u, x)


def _osqp(P, q, A, l, u, settings: dict, polish: bool, layout: QPLayout):
    """OSQP on the QP with s eliminated (generate/osqp_form.py), as the runtime and the reference
    planner solve it; x = [qd; A_T qd - B_T]. The conversion is not timed (OSQP's clocks only)."""
    import osqp

    s = osqp.OSQP()
    st = {k: v for k, v in settings.items() if k not in ("verbose", "polishing", "polish")}
    s.setup(*osqp_form.eliminate(P, q, A, l, u, layout), verbose=False, polishing=polish, **st)
    r = s.solve(raise_error=False)
    t = r.info.setup_time + r.info.solve_time + (r.info.polish_time if polish else 0.0)
    x = None if r.x is None else osqp_form.restore_x(r.x, A, l, layout)
    return x, t * 1e6, int(r.info.status_val) == 1, int(r.info.iter)


def _daqp(P, q, A, l, u):
    import daqp

    H = (P + sp.triu(P, 1).T).toarray()
    Ad = np.ascontiguousarray(A.toarray())
    big = 1e20
    bu, bl = np.minimum(u, big), np.maximum(l, -big)
    sense = np.where(np.abs(u - l) <= 0.0, 5, 0).astype(np.int32)
    # H is singular where lambda = 0 (no cost on s): DAQP's proximal path at the runtime's stopping
    # test, else it stops microradians per second from the optimum the others are measured against
    x, _f, flag, info = daqp.solve(H, np.asarray(q, float), Ad, bu, bl, sense, eta_prox=DAQP_ETA_PROX)
    return np.asarray(x), (info["setup_time"] + info["solve_time"]) * 1e6, flag == 1, int(info["iterations"])


def _proxqp(P, q, A, l, u, eps: float):
    from proxsuite import proxqp

    H = (P + sp.triu(P, 1).T).toarray()
    Ad = A.toarray()
    eq = np.abs(u - l) <= 0.0
    big = 1e20
    r = proxqp.dense.solve(
        H,
        np.asarray(q, float),
        Ad[eq],
        u[eq],
        Ad[~eq],
        np.maximum(l[~eq], -big),
        np.minimum(u[~eq], big),
        eps_abs=eps,
        eps_rel=0.0,
        compute_timings=True,
    )
    ok = r.info.status == proxqp.QPSolverOutput.PROXQP_SOLVED
    return np.asarray(r.x), r.info.setup_time + r.info.solve_time, bool(ok), int(r.info.iter)


def available_solvers() -> list[str]:
    names = ["osqp", "osqp_polish"]
    if importlib.util.find_spec("daqp"):
        names.append("daqp")
    if importlib.util.find_spec("proxsuite"):
        names.append("proxqp_dense")
    return names


def compare(meta: dict, qps: dict, osqp_settings: dict, ntask: int, ns: int, ks, runtime_failed=()) -> dict:
    """Each solver on the QPs of steps ks; times (us), failures and worst violations.
    runtime_failed: steps whose QP the runtime itself rejected (its x is then not a solution)."""
    solvers = {
        "osqp": lambda P, *a: _osqp(P, *a, osqp_settings, False, QPLayout(nq=P.shape[0] - ns, ns=ns, nt=ntask)),
        "osqp_polish": lambda P, *a: _osqp(P, *a, osqp_settings, True, QPLayout(nq=P.shape[0] - ns, ns=ns, nt=ntask)),
        "daqp": _daqp,
        "proxqp_dense": lambda *a: _proxqp(*a, float(osqp_settings.get("eps_abs", 1e-9))),
    }
    names = available_solvers()
    rows = ("task_eq", "coupling", "tpc", "bounds")
    res = {n: {"t": [], "fail": 0, "iter": [], **dict.fromkeys(rows, 0.0), "dx": 0.0} for n in names}
    res["embedded"] = dict.fromkeys(rows, 0.0)
    for k in ks:
        P, q, A, l, u = qp_matrices(meta, qps, k)
        xs = {}
        for n in names:
            r = res[n]
            try:
                x, t, ok, it = solvers[n](P, q, A, l, u)
            except Exception:  # noqa: BLE001 - e.g. OSQP rejects data with l > u at setup: a failure, not a crash
                r["fail"] += 1
                continue
            if not ok or x is None or not np.all(np.isfinite(x)):
                r["fail"] += 1  # e.g. the infeasible QP of a step the runtime rejected too
                continue
            r["t"].append(t)  # times and iterations of successful solves only
            r["iter"].append(it)
            xs[n] = x
            for key, v in accuracy(x, A, l, u, ntask, ns).items():
                r[key] = max(r[key], v)
        emb = qps["x"][k]
        if k in runtime_failed:
            continue
        for key, v in accuracy(emb, A, l, u, ntask, ns).items():
            res["embedded"][key] = max(res["embedded"][key], v)
        # distance to the active-set solution, the most exact one when it succeeded
        ref = xs.get("daqp", xs.get("proxqp_dense"))
        if ref is not None:
            for n, x in xs.items():
                res[n]["dx"] = max(res[n]["dx"], float(np.abs(x - ref).max()))
            res["embedded"]["dx"] = max(res["embedded"].get("dx", 0.0), float(np.abs(emb - ref).max()))
    out = {"qps": len(list(ks)), "embedded_osqp_c": dict(res.pop("embedded"), runtime_failed=len(runtime_failed))}
    for n, r in res.items():
        out[n] = {
            "time": summary(r["t"]),
            "failures": r["fail"],
            "iter_median": float(np.median(r["iter"])),
            "max_violation": {k: r[k] for k in rows},
            "max_abs_dx_vs_active_set": r["dx"],
        }
    return out
