"""How far inside the CSP the planner must keep the ZMP when its model is wrong.

Closed loop on a scenario where the TPC binds: the contacts stay at the scenario's CSP (the
robot stands on exactly that polygon: support "csp"), the planner is given that CSP moved
inwards by m, and m is bisected to the smallest value for which every contact keeps a load over
the whole run. Run as

    python -m tipqp.sim.robustness scenarios/binding_static_tpc.toml --steps 120

(docs/simulation.md, "Robustness": the table it prints and how to choose support.csp_margin or
scenario.margin_threshold from it).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass

import numpy as np

from .mjcf import ContactModel, ModelError

CASES = {
    "nominal": (ContactModel(), ModelError()),
    "payload +20 %": (ContactModel(), ModelError(load_scale=1.2)),
    "trunk mass centre 2 cm forward": (ContactModel(), ModelError(trunk_com_shift=(0.02, 0.0, 0.0))),
    "soft contacts (10 ms)": (ContactModel(time_constant=0.01), ModelError()),
}


def shrink(csp: np.ndarray, m: float) -> np.ndarray:
    """The convex CSP (counter-clockwise) with every edge moved m inwards (vertices: where
    neighbouring moved edges meet)."""
    v = np.asarray(csp, dtype=float)
    p = v[:, :2]
    e = np.roll(p, -1, axis=0) - p
    e /= np.linalg.norm(e, axis=1)[:, None]
    n = np.stack([-e[:, 1], e[:, 0]], axis=1)  # inward normals
    out = v.copy()
    for i in range(len(p)):
        j = i - 1  # the edges meeting at vertex i: j (from i-1) and i
        A = np.array([n[j], n[i]])
        b = np.array([n[j] @ p[j] + m, n[i] @ p[i] + m])
        out[i, :2] = np.linalg.solve(A, b)
    return out


GRID_MM = (0.0, 0.25, 0.5, 1.0, 2.0, 4.0, 6.0, 8.0, 9.0)
TOL_MM = 0.25


@dataclass
class Margin:
    case: str
    needed_mm: float | None  # smallest margin (to TOL_MM) with every contact loaded; None: none found
    unload_at_zero: float | None  # with the planner given the true CSP: when a contact unloads (s)
    shift_mm: float | None  # at that margin: how much nearer an edge the CoP came than the planner's ZMP
    limit_mm: float | None = None  # when none is found: the largest margin the planner held without a fault


def outcome(prep, contact, error, m_mm) -> tuple[str, dict]:
    """'loaded' (every contact keeps load, the planner solves every step), 'unloads' (a contact
    unloads before any planner fault) or 'planner' (the planner faulted first: the margin is
    more than this scenario's task can keep)."""
    from .simulate import run

    a = run(prep, "closed-loop", contact, error, planner_csp=shrink(prep.sc.csp, m_mm * 1e-3), support="csp")
    s = a["summary"]
    unload, fault = s["first_unload_t"], s["planner_first_fault_t"]
    if unload is not None and (fault is None or unload < fault):
        return "unloads", s
    if fault is not None:
        return "planner", s
    return ("unloads" if s["tipped"] else "loaded"), s


def margin_needed(prep, contact, error, name="") -> Margin:
    """Walk GRID_MM up to the first margin that keeps every contact loaded, then bisect between
    it and the last one that did not, to TOL_MM."""
    last_bad, zero = None, None
    for m in GRID_MM:
        kind, s = outcome(prep, contact, error, m)
        if m == 0.0:
            zero = s["first_unload_t"]
        if kind == "loaded":
            hi, best = m, s
            break
        if kind == "planner":
            return Margin(name, None, zero, None, limit_mm=last_bad)
        last_bad = m
    else:
        return Margin(name, None, zero, None, limit_mm=GRID_MM[-1])
    lo = last_bad if last_bad is not None else hi
    while hi - lo > TOL_MM:
        mid = 0.5 * (lo + hi)
        kind, s = outcome(prep, contact, error, mid)
        if kind == "loaded":
            hi, best = mid, s
        else:
            lo = mid
    return Margin(name, hi, zero, best["margin_needed_mm"])


def main(argv=None) -> int:
    from .simulate import prepare

    ap = argparse.ArgumentParser(prog="python -m tipqp.sim.robustness", description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--steps", type=int, help="only the first N control steps")
    ap.add_argument("--json", help="also write the results here")
    args = ap.parse_args(argv)
    prep = prepare(args.scenario, args.steps)
    rows = [margin_needed(prep, c, e, name=name) for name, (c, e) in CASES.items()]
    print(
        "| case | margin needed (mm) | planner given the true CSP: first unload (s) | CoP nearer an edge than the ZMP at that margin (mm) |"
    )
    print("|---|---|---|---|")
    for r in rows:
        need = (
            f"{r.needed_mm:.2f}"
            if r.needed_mm is not None
            else f"more than the scenario allows (a contact unloads at {r.limit_mm:g} mm, the planner fails further in)"
        )
        shift = f"{r.shift_mm:.3f}" if r.shift_mm is not None else "-"
        print(f"| {r.case} | {need} | {r.unload_at_zero if r.unload_at_zero is not None else 'none'} | {shift} |")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump([r.__dict__ for r in rows], fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
