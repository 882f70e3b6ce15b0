"""QPs dumped by the C bench, solved cold by OSQP (Python, tipqp's settings, with and without
polishing) and by active-set solvers from PyPI (DAQP, proxsuite's PROXQP dense), each timed by
the solver's own clock (setup + solve, Python conversion excluded) and checked for accuracy."""

from __future__ import annotations

import importlib.util

import numpy as np
import scipy.sparse as sp

from .stats import summary


def qp_matrices(meta: dict, qps: dict, k: int):
    """Step k's QP as (P upper CSC, q, A CSC, l, u) from the dumped values and CasADi patterns."""
    Pp, Ap = meta["P"], meta["A"]
    P = sp.csc_matrix((qps["Px"][k], (Pp["row"], Pp["col"])), shape=tuple(Pp["shape"]))
    A = sp.csc_matrix((qps["Ax"][k], (Ap["row"], Ap["col"])), shape=tuple(Ap["shape"]))
    return P, qps["q"][k], A, qps["l"][k], qps["u"][k]


def accuracy(x, A, l, u, ntask: int, ns: int) -> dict:
    """Violations of the task equality rows, the TPC rows and the joint bound rows at x."""
    ax = A @ x
    viol = np.maximum(np.maximum(l - ax, ax - u), 0.0)
    return {
        "task_eq": float(np.abs(ax[:ntask] - u[:ntask]).max()) if ntask else 0.0,
        "tpc": float(viol[ntask : ntask + ns].max()) if ns else 0.0,
        "bounds": float(viol[ntask + ns :].max()),
    }


def _osqp(P, q, A, l, u, settings: dict, polish: bool):
    import osqp

    s = osqp.OSQP()
    st = {k: v for k, v in settings.items() if k not in ("verbose", "polishing", "polish")}
    s.setup(P, q, A, l, u, verbose=False, polishing=polish, **st)
    r = s.solve(raise_error=False)
    t = r.info.setup_time + r.info.solve_time + (r.info.polish_time if polish else 0.0)
    return r.x, t * 1e6, int(r.info.status_val) == 1, int(r.info.iter)


def _daqp(P, q, A, l, u):
    import daqp

    H = (P + sp.triu(P, 1).T).toarray()
    Ad = np.ascontiguousarray(A.toarray())
    big = 1e20
    bu, bl = np.minimum(u, big), np.maximum(l, -big)
    sense = np.where(np.abs(u - l) <= 0.0, 5, 0).astype(np.int32)
    x, _f, flag, info = daqp.solve(H, np.asarray(q, float), Ad, bu, bl, sense)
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
        "osqp": lambda *a: _osqp(*a, osqp_settings, False),
        "osqp_polish": lambda *a: _osqp(*a, osqp_settings, True),
        "daqp": _daqp,
        "proxqp_dense": lambda *a: _proxqp(*a, float(osqp_settings.get("eps_abs", 1e-9))),
    }
    names = available_solvers()
    res = {n: {"t": [], "fail": 0, "iter": [], "task_eq": 0.0, "tpc": 0.0, "bounds": 0.0, "dx": 0.0} for n in names}
    res["embedded"] = {"task_eq": 0.0, "tpc": 0.0, "bounds": 0.0}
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
            "max_violation": {"task_eq": r["task_eq"], "tpc": r["tpc"], "bounds": r["bounds"]},
            "max_abs_dx_vs_active_set": r["dx"],
        }
    return out
