"""Base pose drift of a soak run (docs/reliability.md, section 6), checked offline.

    python runtime/tools/soak_drift.py PLANNER.toml TRACE.bin STATS.txt [--json OUT.json]

TRACE.bin is written by `tipqp_scenario_driver SCENARIO.bin --soak N STATS.txt TRACE.bin`: per
applied step the wheel rates and the base pose (x, y, yaw) the runtime integrated at t_k. The
reference re-integrates the same commands independently: the body twist V_C = P qd_w with P from
the planner config (not from the generated code), each step the exact SE(2) exponential, the
whole sum in long double (64-bit mantissa) and vectorised (cumulative sums), so it shares no code
with the runtime's integrator. The difference is the runtime's accumulated round-off.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def exact_poses(P: np.ndarray, qd_w: np.ndarray, pose0, dt: float) -> np.ndarray:
    """Poses at t_0..t_N (N+1 rows) for the commands qd_w (N x nwheel), in long double."""
    ld = np.longdouble
    V = qd_w.astype(ld) @ P.astype(ld).T  # N x 6, linear first
    vx, vy, wz = V[:, 0], V[:, 1], V[:, 5]
    th = wz * ld(dt)
    small = np.abs(th) < ld(1e-4)
    safe = np.where(small, ld(1.0), wz)
    # sin(th)/wz and (1 - cos th)/wz; series where th is tiny (first dropped term ~ th^4 dt / 120)
    sx = np.where(small, ld(dt) * (1 - th * th / 6), np.sin(th) / safe)
    cx = np.where(small, ld(dt) * th * (ld(0.5) - th * th / 24), (1 - np.cos(th)) / safe)
    dx, dy = sx * vx - cx * vy, cx * vx + sx * vy  # displacement in the frame at t_k
    yaw = ld(pose0[2]) + np.concatenate([[ld(0.0)], np.cumsum(th)])
    c, s = np.cos(yaw[:-1]), np.sin(yaw[:-1])
    x = ld(pose0[0]) + np.concatenate([[ld(0.0)], np.cumsum(c * dx - s * dy)])
    y = ld(pose0[1]) + np.concatenate([[ld(0.0)], np.cumsum(s * dx + c * dy)])
    return np.stack([x, y, yaw], axis=1)


def drift(planner_toml: Path, trace: Path, stats: Path) -> dict:
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "codegen"))
    from tipqp.model.planner_config import load_planner_config

    cfg = load_planner_config(planner_toml)
    nw = len(cfg.wheel_joints)
    rows = np.fromfile(trace, dtype=np.float64).reshape(-1, nw + 3)
    st = dict(line.split(" ", 1) for line in stats.read_text().splitlines())
    final = np.array([float(v) for v in st["final_base"].split()])
    logged = np.vstack([rows[:, nw:], final[None]])  # runtime's poses at t_0..t_N
    ref = exact_poses(np.asarray(cfg.P), rows[:, :nw], rows[0, nw:], cfg.dt)
    err = (logged.astype(np.longdouble) - ref).astype(np.float64)
    pos = np.hypot(err[:, 0], err[:, 1])
    path = np.sum(np.hypot(np.diff(ref[:, 0]), np.diff(ref[:, 1])).astype(np.float64))
    return {
        "steps": int(len(rows)),
        "path_length_m": float(path),
        "total_turn_rad": float(np.sum(np.abs(np.diff(ref[:, 2]))).astype(np.float64)),
        "max_position_error_m": float(pos.max()),
        "final_position_error_m": float(pos[-1]),
        "max_yaw_error_rad": float(np.abs(err[:, 2]).max()),
        "final_pose_runtime": final.tolist(),
        "final_pose_exact": [float(v) for v in ref[-1]],
        "start_pose": rows[0, nw:].tolist(),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("planner", type=Path)
    ap.add_argument("trace", type=Path)
    ap.add_argument("stats", type=Path)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    out = drift(a.planner, a.trace, a.stats)
    text = json.dumps(out, indent=1)
    print(text)
    if a.json:
        a.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
