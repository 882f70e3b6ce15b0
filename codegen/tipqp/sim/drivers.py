"""Replay (the planner's log drives joints and base) and closed loop (the compiled planner reads
q, qd and the base pose from the simulation every step)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..interface import is_solved
from .engine import Simulation
from .mjcf import ContactModel, ModelError
from .reference import MidpointRates, RampRates, base_world_rates
from .support import Support


@dataclass
class SimResult:
    mode: str
    log: np.ndarray  # the planner's log (replay: `tipqp run`'s; closed loop: written here)
    cols: list
    status: int  # the planner's status (first fault, else 0)
    sample_index: np.ndarray  # per log row: the trace index the CoP is compared at
    sim: Simulation
    first_fault_t: float | None = None  # closed loop: the first step without a solved QP
    load_steps: tuple = ()  # the times a load jumps (load_discontinuities)


def _load_fn(sc, scale):
    """The loads at any times, times the model error's scale: the scenario's laws themselves
    (a step switches at its time, not over the step before it, as an interpolation of the
    sampled rows would have it), held at their t = 0 value before the start."""
    laws = sc.load_laws
    nload = np.asarray(sc.load).shape[1]
    if len(laws) != nload:
        raise ValueError("the scenario's load laws do not match its load table")

    def at(ts):
        ts = np.maximum(np.asarray(ts, dtype=float), 0.0)
        if nload == 0:
            return np.zeros((len(ts), 0))
        return scale * np.stack([law.sample(ts, sc.cfg.dt) for law in laws], axis=1)

    return at


def load_discontinuities(sc) -> list[float]:
    """The times in the run at which a load jumps (a step law's switch): the contacts lag it."""
    end = sc.n_steps * sc.cfg.dt
    out = {
        float(law.time)
        for law in sc.load_laws
        if law.law == "step" and law.value != law.initial and 0.0 <= law.time <= end
    }
    return sorted(out)


def _task_errors(r, ref_p, ref_R):
    """The end-effectors' world pose error at the step's start (the planner's log columns)."""
    from scipy.spatial.transform import Rotation

    nee = len(ref_p)
    p_W = r.ee_p.reshape(nee, 3)
    R_W = r.ee_R.reshape(nee, 3, 3).transpose(0, 2, 1)  # column-major blocks
    rot = [np.linalg.norm(Rotation.from_matrix(ref_R[e] @ R_W[e].T).as_rotvec()) for e in range(nee)]
    return np.linalg.norm(ref_p - p_W, axis=1), np.array(rot)


def _col(cols, name):
    return cols.index(name)


def replay(
    sc,
    log: np.ndarray,
    cols: list,
    status: int,
    contact: ContactModel = ContactModel(),
    error: ModelError = ModelError(),
    support: Support | None = None,
) -> SimResult:
    cfg = sc.cfg
    sim = Simulation(cfg, sc.csp, sc.g_C, sc.base0, sc.file, contact, error, support)
    idx = sim.sm.planner_index
    qd = log[:, [_col(cols, f"qd_{s}") for s in cfg.suffixes]]
    base = log[:, [_col(cols, c) for c in ("base_x", "base_y", "base_yaw")]]
    nw = len(cfg.wheel_joints)
    V_C = qd[:, :nw] @ np.asarray(cfg.P).T
    to_servo = sim.servo.to_servo
    s0 = np.concatenate([to_servo(sc.q0[idx]), sc.base0])
    ref = MidpointRates(np.hstack([to_servo(qd[:, idx]), base_world_rates(base, V_C, cfg.dt)]), cfg.dt, s0)
    loads = _load_fn(sc, error.load_scale)
    # the midpoint rates start from rest at -dt/2: begin there, so the acceleration at t = 0 is
    # the planner's qd_0 / dt as well
    lead = int(np.ceil(sim.per_step / 2))  # servo periods from the start to t = 0, at rest until -dt/2
    sim.settle(s0, loads([0.0])[0], t_start=-lead * sim.hold * contact.timestep)
    sim.advance(len(log) * cfg.dt, ref, loads)
    sample = np.arange(len(log)) * sim.per_step + lead
    return SimResult("replay", log, cols, status, sample, sim, load_steps=tuple(load_discontinuities(sc)))


def closed_loop(
    sc,
    planner,
    contact: ContactModel = ContactModel(),
    error: ModelError = ModelError(),
    planner_csp=None,
    support: Support | None = None,
) -> SimResult:
    """planner: a tipqp.runtime.binding.Planner of this robot. The contacts are at support's
    points; planner_csp (default the scenario's CSP) is the polygon the planner is told (a margin
    study gives it a shrunk one). Each step is given the end-effector references at the reference
    time the compiled run() keeps (scenario/ref_time.py), so a scaled task leaves them late as it
    does there."""
    from ..scenario import ref_time
    from ..scenario.reference_planner import log_columns, se2_step

    cfg = sc.cfg
    dt = cfg.dt
    sim = Simulation(cfg, sc.csp, sc.g_C, sc.base0, sc.file, contact, error, support)
    idx = sim.sm.planner_index
    loads_true = _load_fn(sc, error.load_scale)
    to_servo = sim.servo.to_servo
    s0 = np.concatenate([to_servo(sc.q0[idx]), sc.base0])
    ref = RampRates(s0, dt)
    sim.settle(s0, loads_true([0.0])[0])
    brake = cfg.gamma * np.asarray(cfg.qdd_max, dtype=float) * dt
    csp = np.asarray(sc.csp if planner_csp is None else planner_csp, dtype=float).reshape(-1)
    q_cmd = sc.q0.copy()
    cols = log_columns(cfg)
    rows, result, first_fault = [], 0, None
    # run.c's reference time (in steps): a scaled task leaves it late, later steps catch up
    tau = 0.0
    for k in range(sc.n_steps):
        t_k = k * dt
        T = ref_time.target(tau, k, sc.n_steps)
        ref_p, ref_R = ref_time.ref_at(sc.ee_ref_p, sc.ee_ref_R, T)
        q, qd_prev, pose = sim.planner_state(q_cmd)
        r = planner.step(
            q,
            qd_prev,
            pose,
            sc.g_C,
            sc.load[k],
            csp,
            ref_p,
            ref_R.transpose(0, 2, 1).reshape(-1),  # column-major per end-effector
            lam=sc.lam[k],
            tpc_on=bool(sc.tpc_on),
            task_gain=sc.task_gain,
            margin_threshold=sc.margin_threshold,
            brake=brake,
            task_relax_weight=sc.task_relax_weight,
            posture=sc.posture_target,
            posture_weight=sc.posture_weight,
            limit_weight=sc.limit_weight,
        )
        if not is_solved(r.status) and result == 0:
            result, first_fault = r.status, t_k
        pos_err, rot_err = _task_errors(r, *ref_time.ref_at(sc.ee_ref_p, sc.ee_ref_R, tau))
        row = {
            "t": t_k,
            "zmp_x": r.zmp[0],
            "zmp_y": r.zmp[1],
            "zmp_z": r.zmp[2],
            "u_norm": np.linalg.norm(r.u),
            "qp_status": r.status,
            "qp_iter": r.qp_iter,
            "step_us": 0.0,
            "base_x": pose[0],
            "base_y": pose[1],
            "base_yaw": pose[2],
            "prim_res": r.prim_res,
            "dual_res": r.dual_res,
            "margin": r.margin,
        }
        row.update({f"u_{i + 1}": v for i, v in enumerate(r.u)})
        for e, ee in enumerate(cfg.end_effectors):
            row[f"ee_pos_err_{ee.suffix}"], row[f"ee_rot_err_{ee.suffix}"] = pos_err[e], rot_err[e]
        for j, s in enumerate(cfg.suffixes):
            row[f"qd_{s}"], row[f"q_{s}"] = r.qd[j], q[j]
        # any other column of the compiled run's log is a field of the step's output
        if "ref_t" in cols:
            row["ref_t"] = tau * dt
        rows.append([row[c] if c in row else getattr(r, c) for c in cols])
        tau = ref_time.advance(tau, T, r.task_scale)
        q_cmd = q + dt * r.qd
        ref.command(t_k, np.concatenate([to_servo(r.qd[idx]), (se2_step(pose, r.V_C, dt) - pose) / dt]))
        sim.advance(t_k + dt, ref, loads_true)
        if sim.tipped:
            break
    log = np.array(rows)
    n = len(log)
    # the ramp settles the new acceleration within the step: compare mid-step
    sample = np.minimum(np.arange(n) * sim.per_step + sim.per_step // 2, len(sim.trace.t) - 1)
    return SimResult("closed-loop", log, cols, result, sample, sim, first_fault, tuple(load_discontinuities(sc)))
