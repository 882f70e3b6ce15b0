"""`python -m tipqp.bench.osqp_settings --docs docs/benchmarks.md`: OSQP's settings measured on the
QPs the Python reference planner solves (issue 16 item 3): the termination-check interval, the
adaptive-rho interval and the Ruiz scaling iterations, each varied from the generated settings,
the QPs of a scenario replayed in order through one warm-started OSQP object as the runtime does
(P, A, q, l, u updated every step, s eliminated as the runtime's OSQP solves them). Per variant: iterations, failures, accuracy against the rows
as the model states them (before the tightening), the distance to the generated settings'
solutions, OSQP's own update + solve clocks, and for the variants named in CALLGRIND the
instructions of osqp_update_data_* + osqp_solve under callgrind. Writes (or replaces) SECTION;
it changes no generated setting (that changes every compiled result: the lead decides)."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import numpy as np

from . import doc_sections

SECTION = "## OSQP settings (measured, not applied)"
COMMAND = "python -m tipqp.bench.osqp_settings --docs docs/benchmarks.md"
SCENARIOS = ("fig7", "fig9", "binding_static_tpc")
# one setting changed at a time from the generated ones, then the combinations the single changes suggest
VARIANTS: tuple[tuple[str, dict], ...] = (
    ("generated", {}),
    ("check_termination 1", {"check_termination": 1}),
    ("check_termination 5", {"check_termination": 5}),
    ("check_termination 10", {"check_termination": 10}),
    ("adaptive_rho_interval 5", {"adaptive_rho_interval": 5}),
    ("adaptive_rho_interval 10", {"adaptive_rho_interval": 10}),
    ("adaptive_rho_interval 50", {"adaptive_rho_interval": 50}),
    ("adaptive_rho off", {"adaptive_rho": 0}),
    ("scaling 0", {"scaling": 0}),
    ("scaling 1", {"scaling": 1}),
    ("scaling 4", {"scaling": 4}),
    ("check_termination 5, adaptive_rho_interval 5", {"check_termination": 5, "adaptive_rho_interval": 5}),
    ("check_termination 5, adaptive_rho_interval 10", {"check_termination": 5, "adaptive_rho_interval": 10}),
    (
        "check_termination 5, adaptive_rho_interval 10, scaling 1",
        {"check_termination": 5, "adaptive_rho_interval": 10, "scaling": 1},
    ),
    (
        "check_termination 5, adaptive_rho_interval 5, scaling 1",
        {"check_termination": 5, "adaptive_rho_interval": 5, "scaling": 1},
    ),
    (
        "check_termination 5, adaptive_rho_interval 10, scaling 4",
        {"check_termination": 5, "adaptive_rho_interval": 10, "scaling": 4},
    ),
)
# counted under callgrind besides the generated settings and the best by iterations: fewer Ruiz
# passes cost less in every update (158k of the update's 208k instructions at scaling 10, issue 16)
ALWAYS_COUNTED = ("scaling 4", "check_termination 5, adaptive_rho_interval 10, scaling 4")
REPS = 5  # native passes per variant for the clocks (iterations and solutions are the same in each)


def replay(npz: Path, settings: dict, layout=None) -> dict:
    """The QPs in order through one warm-started OSQP object, as the reference planner and the
    runtime solve them: each step's diagonal-form QP with s eliminated (generate/osqp_form.py),
    P, A, q, l, u updated; x = [qd; A_T qd - B_T]. layout: nq, ns, nt (default: the npz's own
    "layout" entry). Also the callgrind side (daqp_bench.osqp_replay)."""
    import osqp
    import scipy.sparse as sp

    from ..generate import osqp_form

    z = np.load(npz)
    if layout is None:
        layout = osqp_form.Sizes(*(int(v) for v in z["layout"]))
    P, A = z["P"], z["A"]
    # the structural pattern: every entry that is nonzero in some step (the upper triangle of P)
    pmask = np.triu(np.any(P != 0.0, axis=0))
    amask = np.any(A != 0.0, axis=0)
    Pp, Ap = sp.csc_matrix(pmask.astype(float)), sp.csc_matrix(amask.astype(float))
    pr, pc = Pp.indices, np.repeat(np.arange(Pp.shape[1]), np.diff(Pp.indptr))
    ar, ac = Ap.indices, np.repeat(np.arange(Ap.shape[1]), np.diff(Ap.indptr))
    el_pattern = osqp_form.p_pattern(Pp, Ap, layout)
    st = {k: v for k, v in settings.items() if k != "verbose"}
    s = osqp.OSQP()
    us, it, status, xs = [], [], [], []
    for k in range(len(P)):
        Pk = sp.csc_matrix((P[k][pr, pc], Pp.indices, Pp.indptr), shape=Pp.shape)
        Ak = sp.csc_matrix((A[k][ar, ac], Ap.indices, Ap.indptr), shape=Ap.shape)
        Pe, qe, Ae, le, ue = osqp_form.eliminate(Pk, z["q"][k], Ak, z["l"][k], z["u"][k], layout, el_pattern)
        if k == 0:
            # every structural entry present at setup (a zero of step 0 would drop from the pattern)
            P0 = sp.csc_matrix((np.where(Pe.data == 0.0, 1e-30, Pe.data), Pe.indices, Pe.indptr), shape=Pe.shape)
            A0 = sp.csc_matrix((np.where(Ae.data == 0.0, 1e-30, Ae.data), Ae.indices, Ae.indptr), shape=Ae.shape)
            s.setup(P0, qe, A0, le, ue, verbose=False, **st)
        s.update(q=qe, l=le, u=ue, Px=Pe.data, Ax=Ae.data)
        r = s.solve(raise_error=False)
        # OSQP's own clocks (update_time: every update since the last solve), Python's overhead excluded
        us.append((r.info.update_time + r.info.solve_time) * 1e6)
        it.append(int(r.info.iter))
        status.append(int(r.info.status_val))
        xs.append(np.full(P.shape[1], np.nan) if r.x is None else osqp_form.restore_x(r.x, Ak, z["l"][k], layout))
    return {"us": np.array(us), "iter": np.array(it), "status": np.array(status), "x": np.array(xs)}


def dump(work: Path) -> dict:
    """Each scenario's reference QPs as npz (the matrices, tightened and raw bounds)."""
    from ..model.planner_config import load_planner_config
    from ..paths import repo_root
    from ..runtime_build import generated_dir
    from ..scenario.scenario import load_scenario
    from ..symbolic.model import load_symbolic_model
    from .daqp_qps import reference_qps

    cfg = load_planner_config(repo_root() / "scenarios" / "omms" / "planner.toml")
    sym = load_symbolic_model(cfg, work / "export")
    man = json.loads((generated_dir(cfg) / "manifest.json").read_text())
    settings = man["qp"]["osqp"]["settings"]
    out = {
        "settings": settings,
        "input_hash": man.get("input_hash", "")[:16],
        "nq": cfg.nq,
        "ntask": cfg.ntask,
        "ns": cfg.ns,
        "scenarios": {},
    }
    for name in SCENARIOS:
        sc = load_scenario(repo_root() / "scenarios" / f"{name}.toml", fk=sym.fk)
        qps, status = reference_qps(sc, sym, settings)
        keys = ("P", "q", "A", "l", "u", "l_raw", "u_raw")
        arrays = {key: np.array([getattr(q, key) for q in qps]) for key in keys}
        # the layout, for replay's elimination of s (also in a --replay subprocess)
        np.savez(work / f"{name}.npz", layout=np.array([cfg.nq, cfg.ns, cfg.ntask]), **arrays)
        out["scenarios"][name] = {"qps": len(qps), "status": status}
    return out


def _violations(z, x: np.ndarray, layout) -> dict:
    """Over all QPs, against the untightened rows (QPLayout.violations; 0: met exactly): the task
    equality residual, the coupling rows' residual, the excess of s or of the command's own u over
    the TPC's bound, and of qd over a joint bound."""
    per = [layout.violations(A, l, u, xk) for A, l, u, xk in zip(z["A"], z["l_raw"], z["u_raw"], x, strict=True)]
    keys = ("task_eq", "coupling", "tpc", "bounds")
    return {k: float(max((v[k] for v in per), default=0.0)) for k in keys}


def measure(work: Path, callgrind_variants: set[str], reps: int = REPS, n_best: int = 3) -> dict:
    from ..scenario.qp_layout import QPLayout
    from .daqp_bench import OSQP_TOGGLES, callgrind

    res = dump(work)
    layout = QPLayout(nq=res["nq"], ns=res["ns"], nt=res["ntask"])
    base = res["settings"]
    solved = 1  # OSQP's status_val for "solved"
    x0 = {}
    res["variants"] = {}
    for label, change in VARIANTS:
        st = dict(base, **change)
        row: dict = {"settings": change, "scenarios": {}}
        for name in SCENARIOS:
            npz = work / f"{name}.npz"
            runs = [replay(npz, st) for _ in range(reps)]
            r = runs[0]
            ok = r["status"] == solved
            if label == "generated":
                x0[name] = r["x"]
            z = np.load(npz)
            row["scenarios"][name] = {
                "qps": int(len(ok)),
                "failures": int((~ok).sum()),
                "iter_median": float(np.median(r["iter"])),
                "iter_max": int(r["iter"].max()),
                "us_median": float(np.median(np.concatenate([q["us"] for q in runs]))),
                "violation": _violations({k: z[k][ok] for k in ("A", "l_raw", "u_raw")}, r["x"][ok], layout),
                "dx_vs_generated": float(np.nanmax(np.abs(r["x"][ok] - x0[name][ok]))) if ok.any() else None,
            }
        res["variants"][label] = row
        print(f"osqp_settings: {label} done", file=sys.stderr, flush=True)
    if shutil.which("valgrind"):
        for label in ["generated", *best(res, n_best), *ALWAYS_COUNTED, *sorted(callgrind_variants)]:
            row = res["variants"][label]
            if "instructions_per_qp" in row:
                continue
            st = dict(base, **row["settings"])
            cmd = [sys.executable, "-m", "tipqp.bench.osqp_settings", "--replay", json.dumps(st)]
            cmd += [str(work / f"{s}.npz") for s in SCENARIOS]
            ins = callgrind(cmd, OSQP_TOGGLES, work / "cg.out")
            row["instructions_per_qp"] = ins / sum(row["scenarios"][s]["qps"] for s in SCENARIOS)
            print(f"osqp_settings: {label} counted", file=sys.stderr, flush=True)
    return res


def accurate(res: dict, row: dict) -> bool:
    """As many solved QPs as the generated settings, rows met exactly, the task to 1e-9 (the issue's accuracy)."""
    gen = res["variants"]["generated"]["scenarios"]
    return all(
        v["failures"] <= gen[n]["failures"]
        and v["violation"]["tpc"] == 0.0
        and v["violation"]["bounds"] == 0.0
        and v["violation"]["task_eq"] <= 1e-9
        for n, v in row["scenarios"].items()
    )


def best(res: dict, n: int) -> list[str]:
    """The n accurate variants with the least total of median iterations over the scenarios, other than the generated one."""
    ok = [(sum(v["iter_median"] for v in row["scenarios"].values()), label) for label, row in res["variants"].items()]
    ok = [(t, label) for t, label in ok if label != "generated" and accurate(res, res["variants"][label])]
    return [label for _t, label in sorted(ok)[:n]]


def _f(x) -> str:
    if x is None:
        return "n/a"
    if x == 0:
        return "0"
    return f"{x:.3g}" if abs(x) >= 1000 or abs(x) < 0.01 else f"{x:.2f}"


def markdown(res: dict, recommendation: str = "") -> str:
    s = res["settings"]
    qp_counts = ", ".join(f"{k} {v['qps']}" for k, v in res["scenarios"].items())
    L = [
        SECTION,
        "",
        f"Measured with `{COMMAND}` (replaces this section only). The QPs the Python reference planner solves "
        f"(generated code `{res['input_hash']}`; {qp_counts} "
        "QPs), replayed in order through one warm-started OSQP object of the pinned osqp wheel (the "
        "runtime's embedded OSQP is the same algorithm), P, A, q, l, u updated every step. The generated "
        f"settings: check_termination {s['check_termination']}, adaptive_rho {s['adaptive_rho']} every "
        f"{s['adaptive_rho_interval']} iterations, scaling {s['scaling']}, eps_abs = eps_rel = {s['eps_abs']}, "
        f"rho {s['rho']}, alpha {s['alpha']}, max_iter {s['max_iter']}; each variant changes only what its "
        "label says. Violations are maxima over the solved QPs against the rows as the model states them "
        "(before the tightening by the tolerance margin): task equality residual, excess over the TPC "
        "(of s over its bound or of the command's own u = A_T qd - B_T) and over a joint bound (0 = met "
        "exactly). `dx` = max |x - x(generated settings)|. Instructions "
        "(callgrind, osqp_update_data_* + osqp_solve, per QP over all three scenarios) for the variants "
        "that have them; times are OSQP's own update + solve clocks, median, on the shared machine.",
        "",
        "| settings | scenario | failures | iter median / max | task eq | TPC | bounds | dx | us median | "
        "instructions / QP |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, row in res["variants"].items():
        ins = row.get("instructions_per_qp")
        for name, v in row["scenarios"].items():
            vi = v["violation"]
            L.append(
                f"| {label} | {name} | {v['failures']} | {v['iter_median']:.0f} / {v['iter_max']} | "
                f"{_f(vi['task_eq'])} | {_f(vi['tpc'])} | {_f(vi['bounds'])} | {_f(v['dx_vs_generated'])} | "
                f"{_f(v['us_median'])} | {'-' if ins is None else f'{ins / 1e3:.1f}k'} |"
            )
    L.append("")
    if recommendation:
        L += [recommendation, ""]
    return "\n".join(L)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tipqp.bench.osqp_settings", description=__doc__.split("\n\n")[0])
    ap.add_argument("--docs", help="Markdown file whose OSQP-settings section is written (docs/benchmarks.md)")
    ap.add_argument("--json", help="write the measurements as JSON")
    ap.add_argument("--work", help="scratch folder (default .build/osqp-settings)")
    ap.add_argument("--callgrind", action="append", default=[], help="also count this variant (repeatable)")
    ap.add_argument("--from-json", help="render the section from an earlier --json instead of measuring")
    ap.add_argument("--recommendation", help=argparse.SUPPRESS)  # a paragraph file appended to the section
    ap.add_argument("--replay", help=argparse.SUPPRESS)  # settings JSON, then npz files: the callgrind side
    a, rest = ap.parse_known_args(argv)
    if a.replay:
        for npz in rest:
            replay(Path(npz), json.loads(a.replay))
        return 0
    from ..paths import repo_root

    work = Path(a.work) if a.work else repo_root() / ".build" / "osqp-settings"
    work.mkdir(parents=True, exist_ok=True)
    res = json.loads(Path(a.from_json).read_text()) if a.from_json else measure(work, set(a.callgrind))
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1, default=float) + "\n")
    rec = Path(a.recommendation).read_text().strip() if a.recommendation else ""
    text = markdown(res, rec)
    if a.docs:
        replace_section(Path(a.docs), text)
    else:
        print(text)
    return 0


def replace_section(path: Path, text: str) -> None:
    """SECTION of the Markdown file replaced by text (appended when absent); the rest kept."""
    doc_sections.replace_section(path, SECTION, text)


def kept_section(path: Path) -> str:
    """The file's SECTION as it is ('' when absent): `tipqp bench --docs` rewrites the rest."""
    return doc_sections.kept_section(path, SECTION)


if __name__ == "__main__":
    raise SystemExit(main())
