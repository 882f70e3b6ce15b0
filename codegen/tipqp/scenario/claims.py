"""The paper's section 5 conclusions, each turned into a numeric test on the run logs.

A Claim records what the paper says, the criterion used here, the measured figure and whether
it holds. Nothing is tuned to make a claim hold: a claim that fails is reported with the reason
found in the log (e.g. which joint bounds contradict each other at a failing step).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..interface import is_solved
from .log_view import Run, centre, margin

TOL_U = 1e-6  # N m s: "u <= 0" allows the QP solver's tolerance
STILL = 1e-3  # rad/s: a joint rate below this counts as "not moving"
EE_TOL = 1e-3  # m: "end-effectors stay still"
FLAT = 0.05  # relative spread of |u| that counts as "nearly constant"


@dataclass
class Claim:
    experiment: str
    claim: str
    criterion: str
    measured: str
    holds: bool
    note: str = ""


def _failure_note(run: Run) -> str:
    if run.completed:
        return ""
    k = run.ok_rows
    text = (
        f"the run stops at t = {run.t[k]:.3f} s (step {k} of {run.sc.n_steps}, status {int(run.col('qp_status')[k])})"
    )
    if run.failure_reason:
        text += ": " + run.failure_reason
    return text


def exp1(r1: Run) -> list[Claim]:
    """Experiment 1: the arms stop once the arms alone cannot meet the task; then |u| nearly constant."""
    arm, wheel, un, t = r1.qd("arm"), r1.qd("wheel"), r1.col("u_norm"), r1.t
    moving = np.abs(arm).max(axis=1) >= STILL
    k_stop = int(np.flatnonzero(moving)[-1] + 1) if moving.any() else 0
    T = r1.sc.n_steps * r1.sc.cfg.dt
    wheel_after = float(np.abs(wheel[k_stop:]).max()) if k_stop < len(t) else 0.0
    stops = moving.any() and k_stop < len(t) and wheel_after > 0.1
    tail = un[k_stop:] if k_stop < len(t) else un[-1:]
    spread = float((tail.max() - tail.min()) / tail.mean())
    # The arm joint that moved most: how far the arms reached before they stopped.
    cfg = r1.sc.cfg
    arm_sfx = [s for j, s in zip(cfg.joints, cfg.suffixes) if j not in set(cfg.wheel_joints)]
    q = r1.cols_of([f"q_{s}" for s in arm_sfx])
    jm = int(np.argmax(np.abs(q[-1] - q[0])))
    reach = (
        f"; the arm joint that moved most, {arm_sfx[jm]}, went from {np.degrees(q[0, jm]):.1f} to "
        f"{np.degrees(q[min(k_stop, len(t) - 1), jm]):.1f} deg"
    )
    return [
        Claim(
            "1 (fig. 6)",
            "the arms stop moving once the task cannot be met by the arms alone; the base carries on",
            f"every arm rate < {STILL} rad/s from some t_stop < T on, while a wheel still turns > 0.1 rad/s",
            f"t_stop = {t[min(k_stop, len(t) - 1)]:.3f} s of T = {T:g} s; largest wheel rate after t_stop "
            f"{wheel_after:.3f} rad/s; largest arm rate before {np.abs(arm).max():.3f} rad/s{reach}",
            bool(stops),
            _failure_note(r1),
        ),
        Claim(
            "1 (fig. 6)",
            "after that, the norm of u stays nearly constant",
            f"(max - min) / mean of |u| over [t_stop, T] < {FLAT:g}",
            f"|u| in [{tail.min():.3f}, {tail.max():.3f}] N m s, relative spread {spread:.4f}",
            spread < FLAT,
        ),
    ]


def exp2_vs_1(r2: Run, r1: Run) -> list[Claim]:
    n = min(r1.ok_rows, r2.ok_rows)
    u1, u2 = r1.col("u_norm")[:n], r2.col("u_norm")[:n]
    c = centre(r2.sc.csp)
    d1 = np.linalg.norm(r1.zmp_xy[:n] - c, axis=1)
    d2 = np.linalg.norm(r2.zmp_xy[:n] - c, axis=1)
    m1, m2 = margin(r1.zmp_xy[:n], r1.sc.csp), margin(r2.zmp_xy[:n], r2.sc.csp)
    umax = float(r2.u[: r2.ok_rows].max())
    return [
        Claim(
            "2 vs 1 (fig. 7 vs 6)",
            "the norm of u is smaller",
            "mean and maximum of |u| over the motion smaller in experiment 2",
            f"mean {u2.mean():.3f} vs {u1.mean():.3f} N m s, max {u2.max():.3f} vs {u1.max():.3f} N m s",
            bool(u2.mean() < u1.mean() and u2.max() < u1.max()),
        ),
        Claim(
            "2 vs 1 (fig. 7 vs 6)",
            "the ZMP stays closer to the CSP's centre",
            f"mean and maximum distance of the ZMP to the CSP centroid ({c[0]:.4f}, {c[1]:.4f}) smaller, "
            "smallest distance to the boundary larger",
            f"mean {d2.mean() * 1e3:.1f} vs {d1.mean() * 1e3:.1f} mm, max {d2.max() * 1e3:.1f} vs {d1.max() * 1e3:.1f} mm; "
            f"boundary distance >= {m2.min() * 1e3:.1f} vs {m1.min() * 1e3:.1f} mm",
            bool(d2.mean() < d1.mean() and d2.max() < d1.max() and m2.min() > m1.min()),
        ),
        Claim(
            "2 (fig. 7)",
            "u <= 0 at every step (the TPC hold)",
            f"max_j u_j <= {TOL_U:g} N m s at every step, all {r2.sc.n_steps} steps solved",
            f"max u_j = {umax:.4f} N m s over {r2.ok_rows} solved steps of {r2.sc.n_steps}",
            bool(umax <= TOL_U and r2.completed),
            _failure_note(r2),
        ),
    ]


def exp3(r3: Run, x7: float, total_mass: float, g: float = 9.81) -> list[Claim]:
    """x7: x in C of the seventh links' mass centres (their projection on the support plane)."""
    n = r3.ok_rows
    qd = r3.cols_of([f"qd_{s}" for s in r3.sc.cfg.suffixes])[:n]
    zx, un, t = r3.col("zmp_x")[:n], r3.col("u_norm")[:n], r3.t[:n]
    dz = np.diff(zx)
    # Static balance of the weight m g at the initial mass-centre projection zx[0] and the two
    # extra loads F(t) at x7: the ZMP is their force-weighted mean (the robot does not move).
    F = r3.sc.load[:n].sum(axis=1)
    pred = (total_mass * g * zx[0] + F * x7) / (total_mass * g + F)
    gap0, gap1 = x7 - zx[0], x7 - zx[-1]
    corr = float(np.corrcoef(zx, un)[0, 1])
    return [
        Claim(
            "3 (fig. 8)",
            "all the joints stay still",
            "max |qd_j| over the run < 1e-9 rad/s",
            f"max |qd_j| = {np.abs(qd).max():.2e} rad/s",
            bool(np.abs(qd).max() < 1e-9),
            _failure_note(r3),
        ),
        Claim(
            "3 (fig. 8)",
            "the ZMP moves monotonically towards the front wheel",
            "ZMP x non-decreasing at every step (to 1e-12 m) and rising",
            f"ZMP x from {zx[0]:.4f} to {zx[-1]:.4f} m, smallest step change {dz.min():+.2e} m",
            bool(dz.min() >= -1e-12 and zx[-1] > zx[0]),
        ),
        Claim(
            "3 (fig. 8)",
            f"at t = 10 s the ZMP approaches the seventh links' mass-centre projection x = {x7:.4f} m",
            "ZMP x at the last step within 5 mm of that projection",
            f"ZMP x = {zx[-1]:.4f} m at t = {t[-1]:.3f} s, {gap1 * 1e3:.1f} mm short (gap at t = 0: {gap0 * 1e3:.1f} mm); "
            f"static balance (m g at x = {zx[0]:.4f}, m = {total_mass:.3f} kg, plus {F[-1]:.0f} N at x7) "
            f"predicts {pred[-1]:.4f} m (max deviation over the run {np.abs(pred - zx).max():.1e} m)",
            bool(abs(gap1) < 5e-3),
            "the ZMP is the force-weighted mean of the robot's weight and the loads; with 2 x 200 t N against "
            f"{total_mass * g:.0f} N of weight it only tends to x7 as t grows (x7 is the asymptote), so at t = 10 s "
            "it is still short; it does move towards x7 all the time (row above)"
            if abs(gap1) >= 5e-3
            else "",
        ),
        Claim(
            "3 (fig. 8)",
            "the norm of u grows as the ZMP nears the boundary",
            "|u| increasing at every step and correlated with ZMP x (Pearson r > 0.9)",
            f"|u| from {un[0]:.3f} to {un[-1]:.3f} N m s, smallest step change {np.diff(un).min():+.2e}, r = {corr:.4f}",
            bool(np.diff(un).min() > 0 and corr > 0.9),
            "the growth is mostly the growing normal force (the loads add 2 x 200 t N): u_j is the support "
            "wrench's moment about edge j times dt, so the rear edge's |u_2| grows with the load even though the "
            "ZMP moves away from that edge",
        ),
    ]


def exp4_vs_3(r4: Run, r3: Run) -> list[Claim]:
    n = min(r4.ok_rows, r3.ok_rows)
    u3, u4 = r3.col("u_norm")[:n], r4.col("u_norm")[:n]
    m3, m4 = margin(r3.zmp_xy[:n], r3.sc.csp), margin(r4.zmp_xy[:n], r4.sc.csp)
    err = r4.cols_of([f"ee_pos_err_{e.suffix}" for e in r4.sc.cfg.end_effectors])[: r4.ok_rows]
    umax = float(r4.u[: r4.ok_rows].max())
    span = f"over the {n} steps both runs solved (t <= {r4.t[n - 1]:.3f} s)"
    return [
        Claim(
            "4 vs 3 (fig. 9 vs 8)",
            "the norm of u is suppressed",
            f"|u| of experiment 4 <= that of experiment 3 at every step {span}, and smaller at the end",
            f"at t = {r4.t[n - 1]:.3f} s: {u4[-1]:.3f} vs {u3[-1]:.3f} N m s; max over the span {u4.max():.3f} vs {u3.max():.3f}",
            bool(np.all(u4 <= u3 + 1e-9) and u4[-1] < u3[-1]),
        ),
        Claim(
            "4 vs 3 (fig. 9 vs 8)",
            "the ZMP ends farther from the CSP boundary",
            f"distance of the ZMP to the CSP boundary at the last common step larger in experiment 4 ({span})",
            f"{m4[-1] * 1e3:.1f} vs {m3[-1] * 1e3:.1f} mm (ZMP x {r4.col('zmp_x')[n - 1]:.4f} vs {r3.col('zmp_x')[n - 1]:.4f} m)",
            bool(m4[-1] > m3[-1]),
        ),
        Claim(
            "4 (fig. 9)",
            "the end-effectors stay still",
            f"position error < {EE_TOL * 1e3:g} mm at every solved step",
            f"max position error {err.max() * 1e3:.4f} mm over {r4.ok_rows} steps",
            bool(err.max() < EE_TOL),
        ),
        Claim(
            "4 (fig. 9)",
            "u <= 0 at every step",
            f"max_j u_j <= {TOL_U:g} N m s at every solved step",
            f"max u_j = {umax:.4f} N m s over {r4.ok_rows} solved steps",
            bool(umax <= TOL_U),
        ),
        Claim(
            "4 (fig. 9)",
            "the planner keeps the robot safe for the whole 10 s (the paper's fig. 9 spans 0-10 s)",
            f"all {r4.sc.n_steps} QPs solved",
            f"{r4.ok_rows} of {r4.sc.n_steps} solved",
            bool(r4.completed),
            _failure_note(r4),
        ),
    ]


def centre_seeking(rc: Run, zmp_rest, settle_s: float = 0.5) -> list[Claim]:
    """Section 4: minimising u^T u drives the ZMP towards the CSP's centre (own scenario).

    zmp_rest: the ZMP at rest in the initial configuration (mass-centre projection), the start
    of the motion; the logged ZMP of step 0 already contains the first command's inertial shift."""
    n = rc.ok_rows
    c = centre(rc.sc.csp)
    d = np.linalg.norm(rc.zmp_xy[:n] - c, axis=1)
    d_rest = float(np.linalg.norm(np.asarray(zmp_rest)[:2] - c))
    m = margin(rc.zmp_xy[:n], rc.sc.csp)
    m_rest = float(margin(np.asarray(zmp_rest)[None, :2], rc.sc.csp)[0])
    k0 = min(int(round(settle_s / rc.sc.cfg.dt)), n - 1)
    dd = np.diff(d[k0:])
    return [
        Claim(
            "section 4 (own scenario)",
            "minimising u^T u drives the ZMP towards the CSP's centre",
            f"ZMP distance to the centroid ({c[0]:.4f}, {c[1]:.4f}) at the end >= 5 mm smaller than at rest before "
            f"the motion, and non-increasing (to 1e-6 m per step) after the first {settle_s:g} s",
            f"{d_rest * 1e3:.1f} mm at rest -> {d[0] * 1e3:.1f} mm after step 0 -> {d[-1] * 1e3:.1f} mm at "
            f"t = {rc.t[n - 1]:.3f} s; largest step increase after {settle_s:g} s {dd.max() * 1e3:+.4f} mm; "
            f"boundary distance {m_rest * 1e3:.1f} mm at rest -> {m[-1] * 1e3:.1f} mm",
            bool(d_rest - d[-1] >= 5e-3 and dd.max() <= 1e-6),
            _failure_note(rc),
        ),
    ]


def exp4_relaxed(rr: Run) -> list[Claim]:
    """tipqp's addition: experiment 4 with the task-relaxing fallback (task.relax_weight > 0)."""
    st = rr.col("qp_status")
    n = rr.ok_rows
    relaxed = np.flatnonzero(st[:n] == 13)
    pos = rr.cols_of([f"ee_pos_err_{e.suffix}" for e in rr.sc.cfg.end_effectors])[:n].max()
    umax = float(rr.u[:n].max())
    where = (
        f"steps {relaxed[0]}-{relaxed[-1]} (t = {rr.t[relaxed[0]]:.3f}-{rr.t[relaxed[-1]]:.3f} s)"
        if relaxed.size
        else "no step"
    )
    return [
        Claim(
            "4 + fallback (own addition)",
            "with the task relaxed only where it and the TPC cannot both hold, the robot stays safe for the whole 10 s",
            "every step's QP solved (hard task, or the task as a penalty), max_j u_j <= 1e-06 N m s and end-effector position error < 1 mm at every step",
            f"{n} of {rr.sc.n_steps} steps solved; {relaxed.size} relaxed: {where}; max u_j = {umax:.4f} N m s; "
            f"max position error {pos * 1e3:.3f} mm",
            bool(rr.completed and umax <= TOL_U and pos < EE_TOL),
            _failure_note(rr),
        ),
    ]


def exp4_posture(rp: Run, r3: Run, r4: Run) -> list[Claim]:
    """tipqp's addition: experiment 4 with the posture term (docs/model.md M13), task still hard."""
    n = rp.ok_rows
    st = rp.col("qp_status")[:n]
    pos = rp.cols_of([f"ee_pos_err_{e.suffix}" for e in rp.sc.cfg.end_effectors])[:n].max()
    umax = float(rp.u[:n].max())
    cfg = rp.sc.cfg
    q_end = rp.cols_of([f"q_{s}" for s in cfg.suffixes])[n - 1]
    shoulders = [j for j, s in enumerate(cfg.suffixes) if s in ("l1", "r1")]
    gap = min(min(q_end[j] - cfg.q_lo[j], cfg.q_hi[j] - q_end[j]) for j in shoulders)
    m = min(n, r3.ok_rows)
    up, u3 = rp.col("u_norm")[:m], r3.col("u_norm")[:m]
    mp, m3 = margin(rp.zmp_xy[:m], rp.sc.csp), margin(r3.zmp_xy[:m], r3.sc.csp)
    w = rp.sc.posture_weight
    return [
        Claim(
            "4 + posture term (own addition)",
            f"with the posture term (weight {w:g}) the hard-task experiment 4 stays safe for the whole 10 s",
            f"all {rp.sc.n_steps} QPs solved with the task as an equality (status 0 at every step), max_j u_j <= {TOL_U:g} N m s, "
            f"end-effector position error < {EE_TOL * 1e3:g} mm",
            f"{int(np.sum(st == 0))} of {rp.sc.n_steps} steps with status 0; max u_j = {umax:.4f} N m s; max position error "
            f"{pos * 1e3:.4f} mm; shoulders (l1, r1) end {np.degrees(gap):.2f} deg from their range limit",
            bool(rp.completed and np.all(st == 0) and umax <= TOL_U and pos < EE_TOL),
            _failure_note(rp),
        ),
        Claim(
            "4 + posture term (own addition)",
            "the stability term still suppresses u against experiment 3",
            f"|u| <= that of experiment 3 at every step and the ZMP ends farther from the CSP boundary (over {m} steps)",
            f"|u| at the end {up[-1]:.3f} vs {u3[-1]:.3f} N m s; ZMP boundary distance at the end {mp[-1] * 1e3:.1f} vs "
            f"{m3[-1] * 1e3:.1f} mm (experiment 4 without the term: {r4.ok_rows} of {r4.sc.n_steps} steps solved)",
            bool(np.all(up <= u3 + 1e-9) and mp[-1] > m3[-1]),
        ),
    ]


# Issue 14: the scenarios where the TPC binds (scenarios/binding_*.toml, fig8_small_csp_no_tpc.toml).
DELTA = TOL_U  # N m s: a tip-over row counts as active (binding) when u_j >= -DELTA
MIN_STRETCH = 10  # steps (0.25 s): "binds for a stretch" means at least this many in a row
ZMP_ON_EDGE = 1e-6  # m: an active row's ZMP within this of the CSP boundary


def tpc_active(u: np.ndarray, delta: float = DELTA) -> np.ndarray:
    """Per step: some tip-over row within delta of its bound or beyond it (max_j u_j >= -delta)."""
    return np.asarray(u).max(axis=1) >= -delta


def longest_stretch(mask: np.ndarray) -> tuple[int, int]:
    """(first index, length) of the longest run of True in mask; (0, 0) when there is none."""
    best, start = (0, 0), None
    for k, m in enumerate(list(np.asarray(mask, bool)) + [False]):
        if m and start is None:
            start = k
        elif not m and start is not None:
            if k - start > best[1]:
                best = (start, k - start)
            start = None
    return best


def zmp_exit(run: Run):
    """The first step whose ZMP is outside the CSP (max_j u_j > 0), or None.

    Returns (k, t_cross, zmp_xy, edge): t_cross interpolates max_j u_j linearly to 0 between
    steps k-1 and k (u is affine in the load, and the load is linear in t), edge is 1-based."""
    mu = run.u.max(axis=1)
    out = np.flatnonzero(mu > 0.0)
    if not out.size:
        return None
    k = int(out[0])
    t = run.t
    if k > 0:
        a, b = mu[k - 1], mu[k]
        t_cross = float(t[k - 1] + (t[k] - t[k - 1]) * (-a) / (b - a))
    else:
        t_cross = float(t[0])
    return k, t_cross, run.zmp_xy[k], int(np.argmax(run.u[k])) + 1


def _exit_text(run: Run, ex) -> str:
    if ex is None:
        return f"the ZMP never leaves the CSP (max_j u_j = {run.u.max():.4f} N m s over {len(run.log)} steps)"
    k, tc, z, edge = ex
    return (
        f"first outside at step {k} (t = {run.t[k]:.3f} s), crossing edge {edge} at t = {tc:.3f} s (interpolated); "
        f"ZMP there ({z[0]:.4f}, {z[1]:.4f}) m, largest ZMP x over the run {run.col('zmp_x').max():.4f} m"
    )


def binding_no_tpc(
    label: str, r: Run, t_expected: float | None = None, static_u: np.ndarray | None = None
) -> list[Claim]:
    """Without the TPC the ZMP leaves the CSP; t_expected: an independent model's crossing time;
    static_u: per step, max_j u_j of the logged configuration at rest with its load (the same q,
    qd = qd_prev = 0), to tell the acceleration's push from the load's."""
    ex = zmp_exit(r)
    dt = r.sc.cfg.dt
    if t_expected is not None:
        crit = (
            f"some step has max_j u_j > 0 (the ZMP outside), the crossing within one step ({dt * 1e3:g} ms) of "
            f"t = {t_expected:g} s (issue 14's independent model)"
        )
        holds = ex is not None and abs(ex[1] - t_expected) <= dt
    else:
        crit = "some step has max_j u_j > 0 (the ZMP outside the CSP)"
        holds = ex is not None
    claims = [
        Claim(label, "without the TPC the ZMP leaves the CSP", crit, _exit_text(r, ex), bool(holds), _failure_note(r))
    ]
    if static_u is not None:
        outside = r.u.max(axis=1) > 0.0
        worst = float(static_u[outside].max()) if outside.any() else float("nan")
        claims.append(
            Claim(
                label,
                "the acceleration, not the static load, pushes the ZMP out",
                "at every step with the ZMP outside, the same configuration at rest with the same load has max_j u_j < 0",
                (
                    f"{int(outside.sum())} steps outside; at rest their max_j u_j is at most {worst:.4f} N m s "
                    f"(the run's largest at rest {float(static_u.max()):.4f}, moving {float(r.u.max()):.4f})"
                )
                if outside.any()
                else "the ZMP never leaves the CSP",
                bool(outside.any() and worst < 0.0),
            )
        )
    return claims


def binding_tpc(label: str, r: Run) -> list[Claim]:
    """With the TPC: a row binds for a stretch, u_j in [-DELTA, 0] there with the ZMP on the edge,
    the hands on their path; and the first step (if any) where no command met task and TPC."""
    n = r.ok_rows
    st = r.col("qp_status")
    solved = is_solved(st)
    u = r.u
    mu = u.max(axis=1)
    act = tpc_active(u) & solved
    k0, length = longest_stretch(act)
    m = margin(r.zmp_xy, r.sc.csp)
    err = r.cols_of([f"ee_pos_err_{e.suffix}" for e in r.sc.cfg.end_effectors]).max(axis=1)
    umax_solved = float(mu[solved].max())
    edge_gap = float(np.abs(m[act]).max()) if act.any() else float("nan")
    binds = length >= MIN_STRETCH and umax_solved <= TOL_U and edge_gap <= ZMP_ON_EDGE
    span = (
        (
            f"{int(act.sum())} solved steps with a row active, the longest stretch {length} steps "
            f"(t = {r.t[k0]:.3f}-{r.t[k0 + length - 1]:.3f} s)"
        )
        if length
        else "no solved step with a row active"
    )
    rows_active = sorted({int(j) + 1 for k in np.flatnonzero(act) for j in np.flatnonzero(u[k] >= -DELTA)})
    claims = [
        Claim(
            label,
            "with the TPC a tip-over row binds and holds the ZMP on the CSP's edge",
            f"at least {MIN_STRETCH} consecutive solved steps with max_j u_j in [-{DELTA:g}, {TOL_U:g}] N m s; the ZMP "
            f"within {ZMP_ON_EDGE:g} m of the boundary at those steps; max_j u_j <= {TOL_U:g} at every solved step",
            f"{span}, rows {rows_active}; max_j u_j over the solved steps {umax_solved:.3e} N m s"
            + (f"; ZMP at most {edge_gap:.2e} m from the boundary while a row is active" if act.any() else ""),
            bool(binds),
        ),
        Claim(
            label,
            "u_j <= 0 exactly (no solver tolerance left in the output: the TPC rows are tightened by it)",
            "max_j u_j <= 0 at every solved step",
            f"max_j u_j = {umax_solved:.3e} N m s over {int(solved.sum())} solved steps",
            bool(umax_solved <= 0.0),
            "a solved step left u_j above 0: the tightening of the TPC rows by the solver tolerance "
            "(runtime/src/step.c tighten_rows) did not cover OSQP's residual"
            if umax_solved > 0.0
            else "",
        ),
        Claim(
            label,
            "the hands stay on their path while the TPC binds",
            f"end-effector position error < {EE_TOL * 1e3:g} mm at every solved step",
            f"max position error {float(err[solved].max()) * 1e3:.4f} mm over the solved steps, "
            f"{float(err[act].max()) * 1e3:.4f} mm while a row is active"
            if act.any()
            else f"max position error {float(err[solved].max()) * 1e3:.4f} mm over the solved steps",
            bool(err[solved].max() < EE_TOL),
        ),
    ]
    if n < len(r.log):
        out_after = float(mu[n:].max())
        k_out = n + np.flatnonzero(mu[n:] > TOL_U)
        lp = (
            "an LP finds no rate along the path at any speed there"
            if r.no_path_motion
            else "but an LP finds a rate along the path there"
        )
        measured = (
            f"no command meets the task and the TPC from step {n} (t = {r.t[n]:.3f} s, status {int(st[n])}): "
            f"{r.failure_reason or 'reason not diagnosed'}; {lp}; {int((~solved).sum())} of {len(r.log)} steps "
            f"not solved; after it max_j u_j = {out_after:.3e} N m s"
            + (
                f", the ZMP outside from t = {r.t[k_out[0]]:.3f} s (ZMP x up to {r.col('zmp_x').max():.4f} m)"
                if k_out.size
                else ""
            )
        )
    else:
        measured = f"all {len(r.log)} steps solved: an admissible command existed at every step of the {r.t[-1] + r.sc.cfg.dt:g} s"
    claims.append(
        Claim(
            label,
            "the planner keeps the ZMP inside for as long as an admissible motion exists, and says when none does",
            "every step solved (the task hard or scaled along its path), or at the first failing step an LP "
            "finds no rate within the bounds that keeps the TPC and follows the path at any speed; "
            f"max_j u_j <= {TOL_U:g} N m s at every step (fallback commands included)",
            measured,
            bool((n == len(r.log) or r.no_path_motion) and mu.max() <= TOL_U),
        )
    )
    return claims
