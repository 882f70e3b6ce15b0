"""What `tipqp simulate` reports: the per-row comparison, summary.json, sim.csv and the figure."""

from __future__ import annotations

import numpy as np

from .contacts import edge_distances, first_crossing, spans_area
from .support import csp_inside

# Rows this many contact time constants after a load step are not compared: the soft contacts
# are still taking up the step there (a critically damped response keeps (1 + 10) e^-10 = 5e-4 of
# it after 10 of them), and the planner's ZMP, a rigid-body quantity, has none of that lag.
LAG_TIME_CONSTANTS = 10.0


def analyse(res, csp) -> dict:
    """Per planner row: the CoP (at the row's sample) vs the planner's ZMP, edge margins to the
    planner's CSP and to the polygon of the real contacts, tilt; over the whole trace: the first
    time a contact carries no load and the first time the loaded ones no longer span an area
    (the robot tips; the same instant on three contacts)."""
    cols, log = res.cols, res.log
    support = res.sim.support
    t, F, cop, tilt, _pose = res.sim.trace.arrays(support.points)
    n = int(np.sum(res.sample_index < len(t)))
    idx = res.sample_index[:n]
    zmp = log[:n, [cols.index("zmp_x"), cols.index("zmp_y")]]
    t_rows = log[:n, cols.index("t")]
    # the CoP is the ZMP only while the robot stands: the rows before its loaded contacts first
    # stop spanning an area (after that, a rocking robot may touch down again without standing)
    unloaded = np.flatnonzero(np.any(F <= 0.0, axis=1))
    lost = np.flatnonzero(~spans_area(F, support.points))
    standing = idx < (lost[0] if lost.size else len(t))
    lag_window = LAG_TIME_CONSTANTS * res.sim.contact.time_constant
    since = t[idx][:, None] - np.asarray(res.load_steps, dtype=float)[None, :]
    lagging = np.any((since > -1e-9) & (since < lag_window), axis=1)
    compared = standing & ~lagging
    err = np.linalg.norm(cop[idx] - zmp, axis=1)
    zmp_margin = edge_distances(zmp, csp).min(axis=1)
    cop_d = edge_distances(cop[idx], csp)
    cop_s = edge_distances(cop[idx], support.polygon).min(axis=1)
    zmp_d = edge_distances(zmp, csp)
    t_unload = float(t[unloaded[0]]) if unloaded.size else None
    which = int(np.argmax(F[unloaded[0]] <= 0.0)) + 1 if unloaded.size else None
    crossing = first_crossing(t_rows, zmp_margin)
    # how much nearer an edge the real CoP is than the planner believes (while the robot stands)
    shift = (zmp_d - cop_d)[standing]
    ok = err[compared]
    return {
        "rows": dict(
            t=t_rows,
            cop=cop[idx],
            zmp=zmp,
            err=err,
            standing=standing,
            compared=compared,
            zmp_margin=zmp_margin,
            cop_margin=cop_d.min(axis=1),
            cop_support_margin=cop_s,
            forces=F[idx],
            tilt=tilt[idx],
        ),
        "trace": dict(t=t, forces=F, cop=cop, tilt=tilt),
        "summary": {
            "mode": res.mode,
            "support": support.kind,
            "contacts": support.points.tolist(),
            "csp_inside_support_mm": float(csp_inside(support, csp) * 1e3),
            "planner_status": int(res.status),
            "planner_first_fault_t": res.first_fault_t,
            "rows_standing": int(standing.sum()),
            "rows_compared": int(compared.sum()),
            "load_steps_t": list(res.load_steps),
            "rows_after_load_step": int((standing & lagging).sum()),
            "lag_window_s": lag_window,
            "rows": int(n),
            "max_cop_zmp_mm": float(ok.max() * 1e3) if ok.size else None,
            "median_cop_zmp_mm": float(np.median(ok) * 1e3) if ok.size else None,
            "min_zmp_margin_mm": float(zmp_margin.min() * 1e3),
            "min_cop_margin_mm": float(np.nanmin(cop_d[standing]) * 1e3) if standing.any() else None,
            "min_cop_support_margin_mm": float(np.nanmin(cop_s[standing]) * 1e3) if standing.any() else None,
            "min_contact_force_n": float(F[idx][standing].min()) if standing.any() else None,
            "margin_needed_mm": float(max(shift.max(), 0.0) * 1e3) if shift.size else None,
            "zmp_crossing_t": crossing,
            "first_unload_t": t_unload,
            "first_unloaded_contact": which,
            "support_lost_t": float(t[lost[0]]) if lost.size else None,
            "unload_minus_crossing_ms": (t_unload - crossing) * 1e3
            if t_unload is not None and crossing is not None
            else None,
            "max_tilt_deg": float(np.degrees(tilt.max())),
            "tipped": bool(res.sim.tipped),
            "simulated_s": float(t[-1] - t[0]) if len(t) else 0.0,
        },
    }


def sim_columns(nc: int) -> list[str]:
    return (
        ["t"]
        + [f"f_{i + 1}" for i in range(nc)]
        + [
            "cop_x",
            "cop_y",
            "zmp_x",
            "zmp_y",
            "cop_zmp_mm",
            "zmp_margin_mm",
            "cop_margin_mm",
            "cop_support_margin_mm",
            "tilt_deg",
        ]
    )


def sim_table(a: dict) -> np.ndarray:
    r = a["rows"]
    return np.column_stack(
        [
            r["t"],
            r["forces"],
            r["cop"],
            r["zmp"],
            r["err"] * 1e3,
            r["zmp_margin"] * 1e3,
            r["cop_margin"] * 1e3,
            r["cop_support_margin"] * 1e3,
            np.degrees(r["tilt"]),
        ]
    )


def draw(a: dict, path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tr, r, s = a["trace"], a["rows"], a["summary"]
    fig, ax = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    for i in range(tr["forces"].shape[1]):
        ax[0].plot(tr["t"], tr["forces"][:, i], label=f"contact {i + 1}")
    ax[0].set_ylabel("normal force (N)")
    ax[0].legend(fontsize=8)
    for j, axis in enumerate("xy"):
        ax[1].plot(r["t"], r["zmp"][:, j] * 1e3, "-", lw=2, alpha=0.5, label=f"planner ZMP {axis}")
        ax[1].plot(r["t"], r["cop"][:, j] * 1e3, "--", label=f"simulated CoP {axis}")
    ax[1].set_ylabel("in C (mm)")
    ax[1].legend(fontsize=8)
    ax[2].semilogy(r["t"][r["compared"]], np.maximum(r["err"][r["compared"]] * 1e3, 1e-6))
    ax[2].set_ylabel("|CoP - ZMP| (mm)")
    ax[3].plot(tr["t"], np.degrees(tr["tilt"]))
    ax[3].set_ylabel("trunk tilt (deg)")
    ax[3].set_xlabel("t (s)")
    marks = (
        (s["zmp_crossing_t"], f"ZMP leaves the CSP ({s['zmp_crossing_t']})", ":"),
        (s["first_unload_t"], f"a contact unloads ({s['first_unload_t']})", "-."),
    )
    for t_mark, what, style in marks:
        if t_mark is not None:
            for x in ax:
                x.axvline(t_mark, color="k", ls=style, lw=0.8, label=what if x is ax[3] else None)
    if any(m[0] is not None for m in marks):
        ax[3].legend(fontsize=8)
    fig.suptitle(f"{title}\n({s['mode']}; max |CoP - ZMP| {s['max_cop_zmp_mm']} mm)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
