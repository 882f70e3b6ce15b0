"""The scenario's [task] table turned into the end-effector reference poses on the step grid.

Kinds: the paper's `hold`, `reach_plane_x`, `reach_plane_x_and_back` (every end-effector the same
law), and `waypoints`: per end-effector, poses or offsets at times joined by the paper's quintic
path law, or a trajectory sampled in a CSV file. The reference is a world pose per end-effector at
t_k = k dt, k = 0..n (n + 1 rows: step k tracks row k + 1)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation

from ..errors import TipqpError
from ..model.fields import Table
from ..model.planner_config import PlannerConfig
from .csv_table import CsvTable, read_csv, resolve_csv
from .profiles import quintic

KINDS = ["hold", "reach_plane_x", "reach_plane_x_and_back", "waypoints"]
AXES = ["world", "start"]
# A waypoint time up to this much past the duration is the last step's time written in decimal.
TIME_SLACK = 1e-9
POSITION_COLUMNS = ("x", "y", "z")
OFFSET_COLUMNS = ("dx", "dy", "dz")
RPY_COLUMNS = ("roll_deg", "pitch_deg", "yaw_deg")
# As initial.base_pose: beyond this a position reaches the C runtime with no metre left in its sums.
MAX_POSITION_M = 1e6
# Rotation vectors flip near 180 deg: a spline through a flip would turn the hand the long way round.
MAX_SPLINE_ANGLE_DEG = 170.0


@dataclass(frozen=True)
class Waypoint:
    t: float
    what: str  # "position" (a world pose), "offset" (from the start pose) or "hold" (the previous pose)
    xyz: np.ndarray | None = None
    rpy: np.ndarray | None = None  # rad, roll-pitch-yaw about fixed axes (URDF's rpy); None: not given
    axes: str = "world"  # the axes an offset (and its rotation) is expressed in
    source: tuple[Path, str] | None = None  # a CSV row: its file and "row i (line l)", for errors


@dataclass(frozen=True)
class Track:
    """One end-effector's reference: waypoints, or CSV samples (time, xyz, rpy) of one `what`."""

    waypoints: list[Waypoint] = field(default_factory=list)
    samples: list[Waypoint] = field(default_factory=list)


@dataclass(frozen=True)
class TaskSpec:
    kind: str
    gain: float
    relax: float
    target_x: float = 0.0
    period: float = 1.0
    tracks: dict[int, Track] = field(default_factory=dict)  # end-effector index -> its track


def read_task(task: Table, cfg: PlannerConfig, duration: float, path: Path) -> TaskSpec:
    kind = task.string("kind", choices=KINDS)
    gain = task.number("feedback_gain", 1.0, lo=0.0, hi=1.0, lo_open=True)
    # The paper keeps the task a hard equality; a weight > 0 lets the runtime fall back to the
    # task as a penalty when the equality is infeasible (tip-over and joint limits stay hard).
    relax = task.number("relax_weight", 0.0, lo=0.0)
    if kind != "waypoints":
        if task.has("ee"):
            raise TipqpError(path, "task.ee", "per end-effector tables only with kind = 'waypoints'", repr(kind))
        target = task.number("target_x", 0.0)
        period = task.number("period", duration, lo=0.0, lo_open=True)
        task.finish()
        return TaskSpec(kind, gain, relax, target, period)
    for k in ("target_x", "period"):
        if task.has(k):
            raise TipqpError(path, f"task.{k}", "no such key with kind 'waypoints' (times are per waypoint)", "the key")
    tracks: dict[int, Track] = {}
    if task.has("ee"):
        et = task.table("ee")
        names = [e.frame for e in cfg.end_effectors]
        for name in et.data:
            if name not in names:
                raise TipqpError(
                    path, f"task.ee.{name}", f"an end-effector frame of the configuration ({', '.join(names)})", name
                )
            e = names.index(name)
            ee = cfg.end_effectors[e]
            if ee.dim == 0:
                raise TipqpError(
                    path,
                    f"task.ee.{name}",
                    f'an end-effector with a task ({cfg.file} gives {name} task = "none")',
                    name,
                )
            tracks[e] = _read_track(et.table(name), ee.dim, duration, path)
        et.finish()
    task.finish()
    return TaskSpec(kind, gain, relax, tracks=tracks)


def _read_track(tt: Table, dim: int, duration: float, path: Path) -> Track:
    if tt.has("waypoints") == tt.has("csv"):
        raise TipqpError(path, tt.prefix, "either `waypoints` or `csv`", "both" if tt.has("waypoints") else "neither")
    if tt.has("csv"):
        csv_path = resolve_csv(path, f"{tt.prefix}.csv", tt.string("csv"))
        axes = tt.string("axes", "world", choices=AXES)
        tt.finish()
        table = read_csv(csv_path, ["t"], ["t", *POSITION_COLUMNS, *OFFSET_COLUMNS, *RPY_COLUMNS])
        samples = _read_samples(table, dim, axes)
        if tt.has("axes") and samples[0].what == "position":
            raise TipqpError(path, f"{tt.prefix}.axes", "no `axes` with world positions (x, y, z columns)", axes)
        return Track(samples=samples)
    raw = tt.raw("waypoints")
    tt.finish()
    if not isinstance(raw, list) or not raw or not all(isinstance(w, dict) for w in raw):
        raise TipqpError(path, f"{tt.prefix}.waypoints", "a non-empty array of tables", raw)
    wps: list[Waypoint] = []
    for i, w in enumerate(raw):
        wps.append(_read_waypoint(Table(w, path, f"{tt.prefix}.waypoints[{i}]"), dim, duration, wps, path))
    return Track(waypoints=wps)


def _read_waypoint(w: Table, dim: int, duration: float, before: list[Waypoint], path: Path) -> Waypoint:
    prev = before[-1].t if before else 0.0
    t = w.number("t", lo=0.0, lo_open=True)
    if before and not t > prev:
        raise TipqpError(path, f"{w.prefix}.t", f"a time greater than the previous waypoint's {prev:g} s", t)
    if t > duration * (1.0 + TIME_SLACK):
        raise TipqpError(path, f"{w.prefix}.t", f"a time within scenario.duration = {duration:g} s", t)
    given = [k for k in ("position", "offset", "hold") if w.has(k)]
    if len(given) != 1:
        raise TipqpError(
            path, w.prefix, "exactly one of `position`, `offset`, `hold`", ", ".join(given) if given else "none"
        )
    what = given[0]
    if what == "hold":
        if not w.boolean("hold"):
            raise TipqpError(path, f"{w.prefix}.hold", "true (or no `hold` key)", False)
        w.finish()
        return Waypoint(t, "hold")
    xyz = np.array(w.vector(what, 3, lo=-MAX_POSITION_M, hi=MAX_POSITION_M))
    rpy = None
    if w.has("rpy_deg"):
        if dim != 6:
            raise TipqpError(
                path, f"{w.prefix}.rpy_deg", 'no orientation for a position task (task = "position")', "rpy_deg"
            )
        rpy = np.radians(w.vector("rpy_deg", 3))
    axes = "world"
    if what == "position" and w.has("axes"):
        raise TipqpError(path, f"{w.prefix}.axes", "no `axes` with a world `position` (only with `offset`)", "axes")
    if what == "offset":
        axes = w.string("axes", "world", choices=AXES)
    w.finish()
    return Waypoint(t, what, xyz, rpy, axes)


def _read_samples(table: CsvTable, dim: int, axes: str) -> list[Waypoint]:
    cols = table.columns
    pos = all(c in cols for c in POSITION_COLUMNS)
    off = all(c in cols for c in OFFSET_COLUMNS)
    partial = [c for c in (*POSITION_COLUMNS, *OFFSET_COLUMNS) if c in cols]
    if pos == off or len(partial) != 3:
        raise TipqpError(
            table.file, "header", "the columns t, x, y, z (world positions) or t, dx, dy, dz (offsets)", ", ".join(cols)
        )
    rpy_given = [c for c in RPY_COLUMNS if c in cols]
    if rpy_given and (len(rpy_given) != 3 or dim != 6):
        expected = "all of roll_deg, pitch_deg, yaw_deg" if dim == 6 else "no orientation columns for a position task"
        raise TipqpError(table.file, "header", expected, ", ".join(cols))
    names = POSITION_COLUMNS if pos else OFFSET_COLUMNS
    for c in names:
        big = np.flatnonzero(np.abs(cols[c]) > MAX_POSITION_M)
        if big.size:
            raise TipqpError(
                table.file, table.where(int(big[0]), c), f"a number within +-{MAX_POSITION_M:g} m", cols[c][big[0]]
            )
    xyz = np.stack([cols[c] for c in names], axis=1)
    rpy = np.radians(np.stack([cols[c] for c in RPY_COLUMNS], axis=1)) if rpy_given else None
    what = "position" if pos else "offset"
    return [
        Waypoint(
            float(t), what, xyz[i], None if rpy is None else rpy[i], axes, (table.file, table.where(i, "roll_deg"))
        )
        for i, t in enumerate(cols["t"])
    ]


def task_reference(spec: TaskSpec, p0: np.ndarray, R0: np.ndarray, tk: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(len(tk), nee, 3) world positions and (len(tk), nee, 3, 3) rotations from the start poses p0, R0."""
    n1 = len(tk)
    ref_p = np.repeat(p0[None], n1, axis=0)
    ref_R = np.repeat(R0[None], n1, axis=0)
    if spec.kind in ("reach_plane_x", "reach_plane_x_and_back"):
        goal = p0.copy()
        goal[:, 0] = spec.target_x
        if spec.kind == "reach_plane_x":
            s = quintic(tk / spec.period)
        else:
            # out to the plane in one period, back to the start in the next; then held (a closed path)
            s = quintic(tk / spec.period) - quintic(tk / spec.period - 1.0)
        ref_p = p0[None] + s[:, None, None] * (goal - p0)[None]
    for e, track in spec.tracks.items():
        ref_p[:, e], ref_R[:, e] = _track_reference(track, p0[e], R0[e], tk)
    return ref_p, ref_R


def _pose(w: Waypoint, p0: np.ndarray, R0: np.ndarray, prev: tuple[np.ndarray, np.ndarray]):
    if w.what == "hold":
        return prev
    assert w.xyz is not None  # _read_waypoint and _read_samples give every non-hold waypoint its xyz
    R_w = None if w.rpy is None else Rotation.from_euler("xyz", w.rpy).as_matrix()
    if w.what == "position":
        return w.xyz.copy(), R0 if R_w is None else R_w
    if w.axes == "start":
        return p0 + R0 @ w.xyz, R0 if R_w is None else R0 @ R_w
    return p0 + w.xyz, R0 if R_w is None else R_w @ R0


def _track_reference(track: Track, p0: np.ndarray, R0: np.ndarray, tk: np.ndarray):
    if track.samples:
        return _sampled_reference(track.samples, p0, R0, tk)
    return _waypoint_reference(track.waypoints, p0, R0, tk)


def _waypoint_reference(waypoints: list[Waypoint], p0: np.ndarray, R0: np.ndarray, tk: np.ndarray):
    """Knots from the start pose at t = 0, joined by the quintic: zero velocity and acceleration at
    each waypoint, so a hold or a turn of direction needs no jump in the joint rates."""
    times, ps, Rs = [0.0], [p0], [R0]
    for w in waypoints:
        p, R = _pose(w, p0, R0, (ps[-1], Rs[-1]))
        times.append(w.t)
        ps.append(p)
        Rs.append(R)
    out_p = np.repeat(ps[-1][None], len(tk), axis=0)
    out_R = np.repeat(Rs[-1][None], len(tk), axis=0)
    # each step's segment: the last knot at or before it (held after the last knot)
    seg = np.searchsorted(np.array(times), tk, side="right") - 1
    for i in range(len(times) - 1):
        sel = seg == i
        if not sel.any():
            continue
        s = quintic((tk[sel] - times[i]) / (times[i + 1] - times[i]))
        out_p[sel] = ps[i] + s[:, None] * (ps[i + 1] - ps[i])
        out_R[sel] = _slerp(Rs[i], Rs[i + 1], s)
    return out_p, out_R


def _sampled_reference(samples: list[Waypoint], p0: np.ndarray, R0: np.ndarray, tk: np.ndarray):
    """A cubic spline through the start pose (t = 0; a row at t = 0 replaces it) and every row, at rest
    at both ends (clamped): it passes through each sample with continuous velocity and acceleration.
    Joining the rows by straight lines would step the velocity at every row, a jump in the joint rates
    the acceleration bounds refuse (measured: 10 of 280 steps task-scaled on mecanum6_csv.toml).
    Rotations are splined as rotation vectors relative to the first knot's."""
    times, ps, Rs = [0.0], [p0], [R0]
    for w in samples:
        p, R = _pose(w, p0, R0, (ps[-1], Rs[-1]))
        if w.t == 0.0:
            ps[0], Rs[0] = p, R
            continue
        times.append(w.t)
        ps.append(p)
        Rs.append(R)
    if len(times) == 1:
        return np.repeat(ps[0][None], len(tk), axis=0), np.repeat(Rs[0][None], len(tk), axis=0)
    T = np.array(times)
    rv = np.array([Rotation.from_matrix(Rs[0].T @ R).as_rotvec() for R in Rs])
    angle = np.degrees(np.linalg.norm(rv, axis=1))
    for i in np.flatnonzero(angle > MAX_SPLINE_ANGLE_DEG):
        rows = [w for w in samples if w.t > 0.0]
        file, where = rows[i - 1].source or (None, f"sample at t = {times[i]:g} s")
        raise TipqpError(
            file,
            where.replace("column 'roll_deg'", "columns roll_deg, pitch_deg, yaw_deg"),
            f"an orientation within {MAX_SPLINE_ANGLE_DEG:g} deg of the trajectory's first (rotations are splined "
            "as rotation vectors from it; split the motion into waypoints)",
            f"{angle[i]:.6g} deg",
        )
    tc = np.clip(tk, 0.0, T[-1])  # held after the last row
    out_p = CubicSpline(T, np.array(ps), bc_type="clamped")(tc)
    if not rv.any():
        return out_p, np.repeat(Rs[0][None], len(tk), axis=0)
    rel = Rotation.from_rotvec(CubicSpline(T, rv, bc_type="clamped")(tc)).as_matrix()
    return out_p, np.einsum("ij,sjk->sik", Rs[0], rel)


def _slerp(Ra: np.ndarray, Rb: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Ra exp(s log(Ra^T Rb)): the rotation about one fixed axis, by the path parameter s."""
    if np.array_equal(Ra, Rb):
        return np.repeat(Ra[None], len(s), axis=0)
    rv = Rotation.from_matrix(Ra.T @ Rb).as_rotvec()
    return np.einsum("ij,sjk->sik", Ra, Rotation.from_rotvec(s[:, None] * rv[None]).as_matrix())
