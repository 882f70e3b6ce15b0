"""The paper's figure panels (a)-(f) from a log, plus a top view of the ZMP inside the CSP.

Panel (f), the stick-figure snapshots, needs the robot's forward kinematics (a Skeleton from
snapshots.py); without one the figure has panels (a)-(e) and the top view only.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .joint_units import rate_unit  # noqa: E402

ARM_NAMES = {"l": "left arm", "r": "right arm"}

# Step markers of panels (d) and (e): kind -> (legend label, colour). Issue 14: the figure shows
# where the robot was at the edge of stability and what the planner did there.
MARKS = {
    "binding": ("a TPC row binds (max u_j within [-1e-6, 1e-6])", "tab:orange"),
    "outside": ("ZMP outside the CSP (max u_j > 1e-6)", "tab:red"),
    "scaled": ("task scaled (task_scale != 1)", "tab:cyan"),
    "relaxed": ("task relaxed (TASK_RELAXED)", "tab:purple"),
    "fault": ("fault (not solved)", "k"),
}


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) step indices of each run of True."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    d = np.flatnonzero(np.diff(m.astype(int)))
    return [(int(a), int(b) - 1) for a, b in zip(d[::2], d[1::2])]


def marked_steps(log: np.ndarray, cols: list[str]) -> dict[str, np.ndarray]:
    """Per kind of MARKS, the boolean mask of the log's steps it marks (a kind whose log column is
    missing, task_scale for a runtime without task scaling, marks nothing)."""
    from ..interface import STATUS, is_solved
    from .claims import DELTA, TOL_U

    ns = sum(1 for c in cols if c.startswith("u_") and c != "u_norm")
    mu = log[:, [cols.index(f"u_{j + 1}") for j in range(ns)]].max(axis=1)
    st = log[:, cols.index("qp_status")]
    solved = is_solved(st)
    # a scaled task has s != 1 (above 1 where braking as the reference does would tip); a relaxed
    # or faulted step logs s = 0 and is marked as such instead
    scaled = (
        (np.abs(log[:, cols.index("task_scale")] - 1.0) > 1e-12) & solved & (st != STATUS["TASK_RELAXED"])
        if "task_scale" in cols
        else np.zeros(len(log), bool)
    )
    return {
        "binding": solved & (mu >= -DELTA) & (mu <= TOL_U),
        "outside": mu > TOL_U,
        "scaled": scaled,
        "relaxed": st == STATUS["TASK_RELAXED"],
        "fault": ~solved,
    }


def marked_spans(log: np.ndarray, cols: list[str]) -> dict[str, list[tuple[float, float]]]:
    """Per kind, the time intervals [t_first, t_last + dt) its runs of steps cover (step k holds
    the command over [t_k, t_k+1])."""
    t = log[:, cols.index("t")]
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    return {k: [(float(t[a]), float(t[b]) + dt) for a, b in _runs(m)] for k, m in marked_steps(log, cols).items()}


def _mark(axes, log, cols) -> None:
    spans = marked_spans(log, cols)
    st = log[:, cols.index("qp_status")]
    faults = sorted({int(v) for v in st[marked_steps(log, cols)["fault"]]})
    for kind, runs in spans.items():
        label, colour = MARKS[kind]
        if kind == "fault" and faults:
            label = f"fault (status {', '.join(map(str, faults))})"
        for i, ax in enumerate(axes):
            for j, (a, b) in enumerate(runs):
                ax.axvspan(
                    a,
                    b,
                    color=colour,
                    alpha=0.35 if kind == "fault" else 0.2,
                    lw=0,
                    gid=f"mark:{kind}",
                    label=label if (i == len(axes) - 1 and j == 0) else None,
                )


def joint_groups(cfg) -> list[tuple[str, list[str], list[str]]]:
    """(title, suffixes, rate units) of the rate panels: the base's rates, then one group per arm.

    Arms are told apart by the letters their joint suffixes start with (l1..l7, r1..r7,
    a1..a6), so any robot's log fills the panels without a per-robot figure. A prismatic
    joint's rate is m/s, a planar base's (vx, vy) too.
    """
    nb = len(cfg.wheel_joints)
    units = dict(zip(cfg.suffixes, map(rate_unit, cfg.joint_types)))
    base = ("wheel rotation rates" if cfg.base.get("type") != "planar" else "base twist rates", cfg.suffixes[:nb])
    arms: dict[str, list[str]] = {}
    for s in cfg.suffixes[nb:]:
        arms.setdefault(s.rstrip("0123456789") or s, []).append(s)
    named = [base] + [(f"{ARM_NAMES.get(key, f'arm {key}')} joint rates", sfx) for key, sfx in arms.items()]
    return [(title, sfx, [units[s] for s in sfx]) for title, sfx in named]


def _rates(ax, t, log, cols, suffixes, title, units=None):
    """One line per joint; a panel mixing rad/s and m/s says which joint is which in its legend."""
    units = units or ["rad/s"] * len(suffixes)
    mixed = len(set(units)) > 1
    for s, u in zip(suffixes, units):
        ax.plot(t, log[:, cols.index(f"qd_{s}")], lw=1.2, label=f"{s} ({u})" if mixed else s)
    ax.set_title(title, loc="left", fontsize=10)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(", ".join(dict.fromkeys(units)))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="best")


def joint_limits(cfg) -> dict[str, tuple[float, float]]:
    """suffix -> (lower, upper) scaled range (eq. 31) of every joint with two finite limits."""
    return {
        s: (float(lo), float(hi))
        for s, lo, hi in zip(cfg.suffixes, cfg.q_lo, cfg.q_hi)
        if np.isfinite(lo) and np.isfinite(hi) and hi > lo
    }


def range_fractions(log: np.ndarray, cols: list[str], limits: dict) -> dict[str, np.ndarray]:
    """Each joint's angle as a fraction of its scaled range: 0 at the lower limit, 1 at the upper."""
    return {s: (log[:, cols.index(f"q_{s}")] - lo) / (hi - lo) for s, (lo, hi) in limits.items()}


def _ranges(ax, t, fractions: dict):
    for s, v in fractions.items():
        ax.plot(t, v, lw=1.2, label=s)
    for y in (0.0, 1.0):
        ax.axhline(y, color="tab:red", ls="--", lw=1)
    ax.set_title("(c) joint angles within their scaled ranges (0: lower limit, 1: upper)", loc="left", fontsize=10)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("fraction of range")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="best")


def draw_figure(
    log: np.ndarray,
    cols: list[str],
    csp: np.ndarray,
    out: Path,
    title: str = "",
    skeleton=None,
    suffixes=None,
    groups=None,
    limits=None,
) -> None:
    """groups: joint_groups(cfg); by default the OMMS's wheels, left and right arm. limits:
    joint_limits(cfg); a robot with one arm then shows its joints' range use in panel (c)."""
    fig = build_figure(log, cols, csp, title, skeleton, suffixes, groups, limits)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def build_figure(
    log: np.ndarray,
    cols: list[str],
    csp: np.ndarray,
    title: str = "",
    skeleton=None,
    suffixes=None,
    groups=None,
    limits=None,
):
    """draw_figure's matplotlib Figure, not saved (the caller closes it)."""
    t = log[:, cols.index("t")]
    fig = plt.figure(figsize=(20, 9.5) if skeleton is not None else (15, 8.5), constrained_layout=True)
    if skeleton is not None:
        gs = fig.add_gridspec(2, 4)
        a, b, c, d = (fig.add_subplot(gs[0, i]) for i in range(4))
        e, f = fig.add_subplot(gs[1, 0]), fig.add_subplot(gs[1, 1])
        from .snapshots import draw_snapshots

        draw_snapshots(fig.add_subplot(gs[1, 2:], projection="3d"), skeleton, log, cols, csp, suffixes)
    else:
        gs = fig.add_gridspec(2, 3)
        a, b, c, d, e, f = (fig.add_subplot(gs[i // 3, i % 3]) for i in range(6))
    if groups is None:
        pick = lambda p: [c.removeprefix("qd_") for c in cols if c.startswith("qd_" + p)]  # noqa: E731
        groups = [
            ("wheel rotation rates", pick("w")),
            ("left arm joint rates", pick("l")),
            ("right arm joint rates", pick("r")),
        ]
    # (title, suffixes) from a caller that predates units: rad/s, as the OMMS's joints
    groups = [(g[0], list(g[1]), list(g[2]) if len(g) > 2 else ["rad/s"] * len(g[1])) for g in groups]
    if len(groups) > 3:
        # more than two arms share panel (c), and its axis label names every unit in it
        rest = groups[2:]
        groups = groups[:2] + [
            (" + ".join(g[0] for g in rest), sum((g[1] for g in rest), []), sum((g[2] for g in rest), []))
        ]
    for ax, label, (name, sfx, units) in zip((a, b, c), "abc", groups):
        _rates(ax, t, log, cols, sfx, f"({label}) {name}", units)
    # A robot with fewer than two arms uses panel (c) for how close its joints come to their
    # limits (what ends a run when the task cannot be held).
    if len(groups) < 3:
        if limits:
            _ranges(c, t, range_fractions(log, cols, limits))
        else:
            c.set_axis_off()

    d.plot(t, log[:, cols.index("u_norm")], color="k", lw=1.4)
    d.set_title("(d) norm of the virtual power vector u", loc="left", fontsize=10)
    d.set_xlabel("t (s)")
    d.set_ylabel("|u| (N m s)")
    d.grid(alpha=0.3)
    if "task_scale" in cols:
        ds = d.twinx()
        ds.plot(t, log[:, cols.index("task_scale")], color="tab:cyan", lw=1.2, gid="task_scale", label="task scale s")
        ds.set_ylim(-0.05, 1.05)
        ds.set_ylabel("task scale s")
        ds.legend(fontsize=8, loc="lower right")

    zx = log[:, cols.index("zmp_x")]
    e.plot(t, zx, color="tab:blue", lw=1.4, label="ZMP x")
    e.axhline(csp[:, 0].max(), color="tab:red", ls="--", lw=1, label="CSP extent in x")
    e.axhline(csp[:, 0].min(), color="tab:red", ls="--", lw=1)
    e.set_title("(e) x coordinate of the ZMP in frame C", loc="left", fontsize=10)
    e.set_xlabel("t (s)")
    e.set_ylabel("m")
    e.grid(alpha=0.3)
    _mark((d, e), log, cols)
    e.legend(fontsize=8)

    poly = np.vstack([csp[:, :2], csp[:1, :2]])
    f.plot(poly[:, 0], poly[:, 1], color="tab:red", lw=1.2, label="CSP")
    zy = log[:, cols.index("zmp_y")]
    f.plot(zx, zy, color="tab:blue", lw=1.2, label="ZMP path")
    f.plot(zx[:1], zy[:1], "o", color="tab:green", label="start")
    f.plot(zx[-1:], zy[-1:], "s", color="tab:purple", label="end")
    f.set_aspect("equal", adjustable="datalim")
    f.set_title("ZMP in frame C, top view", loc="left", fontsize=10)
    f.set_xlabel("x (m)")
    f.set_ylabel("y (m)")
    f.grid(alpha=0.3)
    f.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


def write_csv(log: np.ndarray, cols: list[str], out: Path) -> None:
    """Floats with repr precision so a rerun of the same scenario gives the same bytes."""
    ints = {"qp_status", "qp_iter"}
    with open(out, "w") as fh:
        fh.write(",".join(cols) + "\n")
        for row in log:
            fh.write(",".join(str(int(v)) if c in ints else repr(float(v)) for c, v in zip(cols, row)) + "\n")


def read_csv(path: Path) -> tuple[np.ndarray, list[str]]:
    with open(path) as fh:
        cols = fh.readline().strip().split(",")
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2), cols
