"""A scenario file (scenarios/*.toml) turned into the per-step arrays the planners consume."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import TipqpError
from ..model.fields import Table, load_toml
from ..model.planner_config import PlannerConfig, load_planner_config
from ..model.polygon import check_csp
from ..model.support_geometry import check_scenario_csp
from .frames import rz
from .joint_units import check_in_range, read_joint_vector
from .loads import LoadLaw, load_table, read_load_laws
from .profiles import lambda_profile
from .tasks import TaskSpec, read_task, task_reference

# A bound on the per-step arrays (about 0.7 GB of log for the OMMS at this size): a typo in
# duration must not try to allocate hundreds of GiB.
MAX_STEPS = 1_000_000
# Beyond these the pose reaches the C runtime as a number whose sums lose every metre/radian.
MAX_BASE_XY_M = 1e6
MAX_BASE_YAW_RAD = 1e3
MIN_GRAVITY_NORMAL = 1e-3  # m/s^2


@dataclass
class Scenario:
    file: Path
    name: str
    cfg: PlannerConfig
    n_steps: int
    q0: np.ndarray
    base0: np.ndarray  # x, y, yaw of C in the world
    g_C: np.ndarray
    tpc_on: bool
    task_gain: float
    csp: np.ndarray  # ns x 3
    lam: np.ndarray  # n_steps
    load: np.ndarray  # n_steps x nload
    ee_ref_p: np.ndarray  # (n_steps + 1) x nee x 3 (world)
    ee_ref_R: np.ndarray  # (n_steps + 1) x nee x 3 x 3
    title: str = ""
    margin_threshold: float = 0.0  # N m s; > 0: a step whose tip-over margin is below it reports MARGIN_LOW
    continue_on_fault: bool = False  # keep running (fallback command) after a failed step
    task_relax_weight: float = 0.0  # > 0: an infeasible task is re-solved as a penalty (TASK_RELAXED)
    posture: np.ndarray | None = None  # nominal positions (rad or m) of the posture term (None: q0)
    posture_weight: float = 0.0  # > 0: the posture term of docs/model.md M13; 0: the paper's cost
    limit_weight: float = 0.0  # > 0: the limit weighting of docs/model.md M14; 0: the paper's cost
    # the laws behind `load`, one per load frame: the simulator applies them between the rows too
    load_laws: tuple[LoadLaw, ...] = ()

    @property
    def posture_target(self) -> np.ndarray:
        return self.q0 if self.posture is None else self.posture

    @property
    def t(self) -> np.ndarray:
        return np.arange(self.n_steps) * self.cfg.dt


@dataclass(frozen=True)
class ParsedScenario:
    """A scenario file read and checked in full, its task not yet anchored at the start pose: the
    anchor needs the forward kinematics, which a compiled run has only once the library is built."""

    fields: dict[str, Any]  # Scenario's fields but the task reference
    task: TaskSpec
    times: np.ndarray  # the n_steps + 1 sample times of the task reference


def load_scenario(path: Path, fk=None, n_steps: int | None = None) -> Scenario:
    """fk(q) -> (ee_p (nee,3), ee_R (nee,3,3)) in C; needed to anchor the task at the start pose."""
    return anchor_scenario(parse_scenario(path, n_steps), fk)


def parse_scenario(path: Path, n_steps: int | None = None) -> ParsedScenario:
    """Every check of the scenario file; nothing here needs the model's kinematics."""
    path = Path(path).resolve()
    top = Table(load_toml(path), path)
    sc = top.table("scenario")
    cfg = load_planner_config((path.parent / sc.string("model")).resolve())
    title = sc.string("title", "")
    duration = sc.number("duration", lo=0.0, lo_open=True)
    tpc = sc.boolean("tpc")
    margin_threshold = sc.number("margin_threshold", 0.0, lo=0.0)
    continue_on_fault = sc.boolean("continue_on_fault", False)
    sc.finish()
    dt = cfg.dt
    check_steps(n_steps)
    ratio = duration / dt  # may be inf for duration 1e300 and a tiny sample time
    total = int(round(ratio)) if ratio <= MAX_STEPS else MAX_STEPS + 1
    if total < 1:
        raise TipqpError(
            path,
            "scenario.duration",
            f"a duration that holds at least one control step of {dt:g} s (control.sample_time in {cfg.file})",
            duration,
        )
    if total > MAX_STEPS:
        raise TipqpError(
            path,
            "scenario.duration",
            f"at most {MAX_STEPS} control steps ({MAX_STEPS * dt:g} s at sample time {dt:g} s; "
            "longer runs are chunks of the soak driver)",
            duration,
        )
    n = total if n_steps is None else min(n_steps, total)

    ini = top.table("initial")
    q0, q0_field = read_joint_vector(ini, "q", cfg, required=True)
    base0 = np.array(ini.vector("base_pose", 3, [0.0, 0.0, 0.0]))
    g_C = np.array(ini.vector("gravity", 3, [0.0, 0.0, -9.81]))
    ini.finish()
    for i, (v, lim, unit) in enumerate(zip(base0, (MAX_BASE_XY_M, MAX_BASE_XY_M, MAX_BASE_YAW_RAD), ("m", "m", "rad"))):
        if abs(v) > lim:
            raise TipqpError(path, f"initial.base_pose[{i}]", f"a number within +-{lim:g} {unit}", float(v))
    # Without gravity towards the support plane the support force has no normal part: no ZMP.
    g_n = -float(g_C @ cfg.normal)
    if not g_n >= MIN_GRAVITY_NORMAL:
        raise TipqpError(
            path,
            "initial.gravity",
            f"gravity with a component of at least {MIN_GRAVITY_NORMAL:g} m/s^2 towards the support plane "
            f"(normal {list(map(float, cfg.normal))}; without it the ZMP is undefined)",
            [float(x) for x in g_C],
        )
    check_in_range(cfg, q0, path, q0_field)

    csp = cfg.csp
    if top.has("support"):
        sup = top.table("support")
        csp = check_csp(sup.raw("csp"), cfg.normal, path, "support.csp")
        sup.finish()
        if len(csp) != cfg.ns:
            raise TipqpError(path, "support.csp", f"{cfg.ns} vertices (the generated code's edge count)", len(csp))
        check_scenario_csp(path, "support.csp", csp, cfg)

    t = np.arange(n) * dt
    lt = top.table("lambda")
    kind = lt.string("profile", choices=["none", "constant", "bell", "ramp"])
    lam_period = lt.number("period", duration, lo=0.0, lo_open=True)
    # repeat = true: the profile restarts every period (a bounded lambda for periodic soak tasks)
    t_lam = np.mod(t, lam_period) if lt.boolean("repeat", False) else t
    lam = lambda_profile(
        kind,
        t_lam,
        lambda_m=lt.number("lambda_m", 0.0, lo=0.0),
        period=lam_period,
        value=lt.number("value", 0.0, lo=0.0),
        rate=lt.number("rate", 0.0, lo=0.0),
    )
    lt.finish()

    laws = read_load_laws(top.table("load"), [ld.frame for ld in cfg.loads], path)
    load = load_table(laws, t, dt)

    task = read_task(top.table("task"), cfg, duration, path)

    posture, posture_weight = None, 0.0
    if top.has("posture"):
        pt = top.table("posture")
        posture_weight = pt.number("weight", lo=0.0)
        posture, posture_field = read_joint_vector(pt, "target", cfg, required=False)
        if posture is not None:
            check_in_range(cfg, posture, path, posture_field)
        pt.finish()
    limit_weight = 0.0
    if top.has("limit_avoidance"):
        la = top.table("limit_avoidance")
        limit_weight = la.number("weight", lo=0.0)
        la.finish()
    top.finish()

    fields = dict(
        file=path,
        name=path.stem,
        cfg=cfg,
        n_steps=n,
        q0=q0,
        base0=base0,
        g_C=g_C,
        tpc_on=tpc,
        task_gain=task.gain,
        csp=csp,
        lam=lam,
        load=load,
        load_laws=tuple(laws),
        title=title,
        margin_threshold=margin_threshold,
        continue_on_fault=continue_on_fault,
        task_relax_weight=task.relax,
        posture=posture,
        posture_weight=posture_weight,
        limit_weight=limit_weight,
    )
    return ParsedScenario(fields, task, np.arange(n + 1) * dt)


def anchor_scenario(parsed: ParsedScenario, fk) -> Scenario:
    """The task reference from the end-effectors' start pose, fk(q0), placed at initial.base_pose."""
    if fk is None:
        raise ValueError("load_scenario needs the forward kinematics to anchor the task")
    q0, base0 = parsed.fields["q0"], parsed.fields["base0"]
    p_C, R_C = fk(q0)
    Rz = rz(base0[2])
    p0 = np.array([base0[0], base0[1], 0.0]) + p_C @ Rz.T
    R0 = np.einsum("ij,ejk->eik", Rz, R_C)
    ref_p, ref_R = task_reference(parsed.task, p0, R0, parsed.times)
    return Scenario(**parsed.fields, ee_ref_p=ref_p, ee_ref_R=ref_R)


def check_steps(n_steps) -> None:
    """--steps: None (the whole scenario) or at least one step."""
    if n_steps is not None and (isinstance(n_steps, bool) or not isinstance(n_steps, int) or n_steps < 1):
        raise TipqpError(None, "--steps", "an integer >= 1", n_steps)
