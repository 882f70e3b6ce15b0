"""The physical claims (docs/simulation.md), measured by replaying the planner's own logs in MuJoCo.

`tipqp report` adds them to its table of claims (cli passes `report_claims` to the report: the
scenario layer does not import the simulator), the suite asserts them
(tests/test_simulate_claims.py). Each claim is computed from replays (simulate.run's dicts):

1. experiments 1-4 on the robot's wheels: the CoP of the contact forces within 0.1 mm of the
   planner's ZMP on every row, every contact loaded;
2. experiment 3's load law on the small CSP without the TPC, the robot standing on exactly that
   polygon (support "csp"): a contact unloads within 5 ms of the time the ZMP leaves it;
3. the binding scenarios with the TPC on the robot's wheels: no contact unloads, and the CoP
   stays in the CSP (to 0.1 mm) on the rows the planner solved; the twins without the TPC show
   that this is the TPC's doing (their CoP leaves the CSP).
"""

from __future__ import annotations

import numpy as np

from ..interface import is_solved
from ..scenario.claims import Claim
from .engine import TIPPED_RAD
from .simulate import Prepared, run

COP_ZMP_MM = 0.1
UNLOAD_MS = 5.0
CSP_TOL_MM = 0.1

# keys of `tipqp report`'s runs (scenario/report.py EXPERIMENTS)
EXPERIMENT_KEYS = ("fig6", "fig7", "fig8", "fig9")
SMALL_CSP_KEY = "static_no_tpc"
BINDING_TWINS = {"static_tpc": "static_no_tpc", "reach_tpc": "reach_no_tpc"}  # with the TPC: without

WHO = "physics (MuJoCo, own)"


def replay_logged(sc, lib, input_hash: str, status: int, log, cols, support: str | None = None) -> dict:
    """A replay of a log the planner has already written (no second planner run)."""
    return run(Prepared(sc, lib, input_hash), "replay", support=support, log=(status, log, cols))


def _num(v, fmt: str) -> str:
    """A summary figure, or 'none' where no row was compared."""
    return "none" if v is None else format(v, fmt)


def shifted_mm(a: dict) -> float:
    """The CoP of row k against the ZMP of row k + 1 (mm): how far a planner one step off would be."""
    r = a["rows"]
    n = int(r["standing"].sum())
    return float(np.linalg.norm(r["cop"][: n - 1] - r["zmp"][1:n], axis=1).max() * 1e3) if n > 1 else 0.0


def cop_zmp(replays: dict) -> Claim:
    """Claim 1 on replays of experiments 1-4 (name -> simulate.run's dict)."""
    parts, ok = [], True
    for name, a in replays.items():
        s = a["summary"]
        every_row = s["rows_compared"] == s["rows"] and s["first_unload_t"] is None
        ok = ok and every_row and s["max_cop_zmp_mm"] is not None and s["max_cop_zmp_mm"] < COP_ZMP_MM
        loaded = f"{s['rows_compared']}/{s['rows']} rows with every contact loaded"
        parts.append(
            f"{name}: {_num(s['max_cop_zmp_mm'], '.4f')} mm ({loaded}; the log shifted by one row "
            f"{shifted_mm(a):.2f} mm)"
        )
    return Claim(
        WHO,
        "the centre of pressure of the simulated contact forces is the planner's ZMP (experiments 1-4, replayed)",
        f"max |CoP - ZMP| < {COP_ZMP_MM:g} mm on every row, no contact unloading; the robot on its wheels",
        "; ".join(parts),
        bool(ok and replays),
    )


def unload_at_crossing(a: dict) -> Claim:
    """Claim 2 on the replay of the small-CSP overload without the TPC, support "csp"."""
    s = a["summary"]
    cross, unload = s["zmp_crossing_t"], s["first_unload_t"]
    ok = cross is not None and unload is not None and abs(unload - cross) * 1e3 < UNLOAD_MS
    measured = (
        f"the ZMP leaves the CSP at t = {cross:.5f} s; contact {s['first_unloaded_contact']} unloads at "
        f"{unload:.4f} s ({(unload - cross) * 1e3:+.2f} ms); CoP vs ZMP before it {_num(s['max_cop_zmp_mm'], '.4f')} mm; "
        + (
            f"then it tips over (tilt {TIPPED_RAD:g} rad)"
            if s["tipped"]
            else f"then it rocks (max tilt {s['max_tilt_deg']:.2f} deg)"
        )
        if cross is not None and unload is not None
        else f"ZMP crossing {cross}, first unload {unload}"
    )
    return Claim(
        WHO,
        "experiment 3's load on the small CSP without the TPC: the robot tips when the planner's ZMP leaves the CSP",
        f"a contact unloads within {UNLOAD_MS:g} ms of the ZMP's crossing (the robot standing on the CSP's vertices)",
        measured,
        bool(ok),
    )


def _inside(m_mm: float) -> str:
    """The CoP's smallest distance into the CSP (mm, negative outside) in words."""
    return f"at least {m_mm:.3f} mm inside" if m_mm >= 0.0 else f"up to {-m_mm:.3f} mm outside"


def cop_csp_margin_solved(a: dict) -> float:
    """The CoP's smallest distance inside the CSP (mm) over the rows before the planner's first
    unsolved step and before any contact unloads."""
    r, res = a["rows"], a["result"]
    status = res.log[: len(r["t"]), res.cols.index("qp_status")]
    bad = np.flatnonzero(~is_solved(status))
    upto = int(bad[0]) if bad.size else len(status)
    keep = r["standing"][:upto]
    return float(np.min(r["cop_margin"][:upto][keep]) * 1e3) if keep.any() else float("nan")


def binding_loaded(with_tpc: dict, without: dict | None = None) -> Claim:
    """Claim 3 on replays (on the wheels) of the binding scenarios with the TPC (name -> dict),
    and of their twins without it (named in the measured text: the CoP then leaves the CSP)."""
    parts, ok = [], bool(with_tpc)
    for name, a in with_tpc.items():
        s = a["summary"]
        m = cop_csp_margin_solved(a)
        ok = ok and s["first_unload_t"] is None and not s["tipped"] and m > -CSP_TOL_MM
        parts.append(
            f"{name}: "
            + (
                "every contact loaded"
                if s["first_unload_t"] is None
                else f"a contact unloads at {s['first_unload_t']} s"
            )
            + f" (smallest force {_num(s['min_contact_force_n'], '.0f')} N, CoP >= "
            f"{_num(s['min_cop_support_margin_mm'], '.1f')} mm inside the support), the CoP {_inside(m)} "
            "the CSP on the solved rows"
        )
    for name, a in (without or {}).items():
        parts.append(f"without the TPC ({name}): the CoP {_inside(a['summary']['min_cop_margin_mm'])} the CSP")
    return Claim(
        WHO,
        "every binding scenario keeps all contacts loaded with the TPC on",
        "replayed on the wheels: no contact unloads; the CoP within the CSP up to "
        f"{CSP_TOL_MM:g} mm on the rows the planner solved",
        "; ".join(parts),
        bool(ok),
    )


ON_CSP = "@csp"  # suffix of a replay key: the robot standing on the CSP's vertices (support "csp")


def report_replays(runs: dict, lib, input_hash: str) -> dict:
    """The replays the claims need, from `tipqp report`'s runs (scenario.log_view.Run by key):
    key -> simulate.run's dict, on the wheels; SMALL_CSP_KEY + ON_CSP on the CSP's vertices."""

    def replay(key, support=None):
        r = runs[key]
        return replay_logged(r.sc, lib, input_hash, r.status, r.log, r.cols, support)

    keys = [*EXPERIMENT_KEYS, *BINDING_TWINS, *BINDING_TWINS.values()]
    out = {k: replay(k) for k in dict.fromkeys(keys)}
    out[SMALL_CSP_KEY + ON_CSP] = replay(SMALL_CSP_KEY, "csp")
    return out


def claims_from(replays: dict, more_binding: dict | None = None) -> list[Claim]:
    """The three claims from report_replays' dict; more_binding: replays of binding scenarios
    with the TPC beyond the report's (name -> dict)."""
    return [
        cop_zmp({k: replays[k] for k in EXPERIMENT_KEYS}),
        unload_at_crossing(replays[SMALL_CSP_KEY + ON_CSP]),
        binding_loaded(
            {**{k: replays[k] for k in BINDING_TWINS}, **(more_binding or {})},
            {v: replays[v] for v in BINDING_TWINS.values()},
        ),
    ]


def report_claims(runs: dict, lib, input_hash: str) -> list[Claim]:
    """`tipqp report`'s physical claims from its runs."""
    return claims_from(report_replays(runs, lib, input_hash))
