"""`tipqp generate`: model files -> generated/<robot>/, swapped in only when every stage succeeded."""

from __future__ import annotations

import filecmp
import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..folder_swap import remove_stale, swap_in
from ..model.planner_config import PlannerConfig, load_planner_config
from ..paths import repo_root
from ..symbolic.exporter import export_rigid_body
from ..symbolic.functions import build_functions
from . import casadi_code, osqp_form
from .diff_report import diagnose
from .freshness import file_problems
from .manifest import input_record, read_manifest, sha256_file, write_manifest
from .osqp_code import casadi_to_csc, write_osqp


@dataclass
class GenerateResult:
    robot: str
    outdir: Path
    input_hash: str
    regenerated: bool


def nominal_inputs(cfg: PlannerConfig) -> dict:
    """A representative state for OSQP's fixed data scaling (values only; the pattern is structural)."""
    q = np.clip(np.zeros(cfg.nq), cfg.q_lo, cfg.q_hi)
    return {
        "q": q,
        "qd_prev": np.zeros(cfg.nq),
        "g_C": np.array([0.0, 0.0, -9.81]),
        "load": np.zeros(len(cfg.loads)),
        "task_vel": np.zeros(cfg.ntask),
        "lambda": 1.0,
        "tpc_on": 1.0,
        "csp": cfg.csp.reshape(-1),
        "posture": q,
        "posture_weight": 0.0,
        "limit_weight": 0.0,
    }


def generate_into(cfg: PlannerConfig, record: dict, outdir: Path) -> None:
    # The exporter's serialized functions are an intermediate: they live beside the new code
    # only until the swap, so a test generating into tmp_path writes nothing elsewhere.
    rb = export_rigid_body(cfg.urdf, cfg.frames, outdir.parent / (outdir.name + ".export"), locked=cfg.locked)
    info = rb.pop("model_info")
    functions = build_functions(rb, info, cfg)
    files = []
    files += casadi_code.write_casadi_c(functions, cfg.robot, outdir)
    files += casadi_code.write_function_table(functions, cfg.robot, outdir)
    files += casadi_code.write_robot_header(cfg, functions, record["input_hash"], outdir)
    nom = functions["qp"](**nominal_inputs(cfg))
    # OSQP's workspace holds the QP with s eliminated (osqp_form.py: ADMM stalls on the diagonal
    # form's zero s block at lambda = 0); the runtime converts every step's data to it
    elim = osqp_form.eliminate(
        casadi_to_csc(nom["P"]),
        np.array(nom["qlin"]).ravel(),
        casadi_to_csc(nom["A"]),
        np.array(nom["l"]).ravel(),
        np.array(nom["u"]).ravel(),
        osqp_form.Sizes(cfg.nq, cfg.ns, cfg.ntask),
    )
    qp_info = write_osqp(
        outdir / "osqp",
        *elim,
        # OSQP's settings only: the backend choice reaches robot.h, not OSQP's workspace
        {k: v for k, v in cfg.solver.items() if k != "backend"},
        prefix=f"tipqp_{cfg.robot}_",
    )
    qp = functions["qp"]
    qp_record = {
        # the generated qp function's (diagonal) form, x = [qd; s]
        "n": qp.size1_out("P"),
        "m": qp.size1_out("A"),
        "P_nnz": qp.nnz_out("P"),
        "A_nnz": qp.nnz_out("A"),
        # OSQP's workspace: s eliminated, its n, m, P_nnz, A_nnz under "osqp"
        "osqp_form": "eliminated",
        "osqp": qp_info,
    }
    hashes = {p.relative_to(outdir).as_posix(): sha256_file(p) for p in sorted(outdir.rglob("*")) if p.is_file()}
    sigs = {k: casadi_code.signature(f) for k, f in sorted(functions.items())}
    write_manifest(outdir / "manifest.json", record, sigs, qp_record, hashes)


def is_fresh(outdir: Path, record: dict) -> bool:
    """Generated from these inputs and untouched since (no file changed, gone or added)."""
    man = read_manifest(outdir / "manifest.json")
    if not man or man.get("input_hash") != record["input_hash"]:
        return False
    modified, extra = file_problems(outdir, man)
    return not modified and not extra


def generate(config: Path, out_root: Path | None = None, force: bool = False) -> GenerateResult:
    cfg = load_planner_config(config)
    out_root = Path(out_root) if out_root else repo_root() / "generated"
    outdir = out_root / cfg.robot
    record = input_record(cfg)
    _remove_stale(out_root, cfg.robot)
    if not force and is_fresh(outdir, record):
        return GenerateResult(cfg.robot, outdir, record["input_hash"], False)
    out_root.mkdir(parents=True, exist_ok=True)
    # The pid in the name lets a later generate tell a dead owner's leftovers from a live one's.
    tmp = Path(tempfile.mkdtemp(prefix=f".{cfg.robot}.tmp-{os.getpid()}-", dir=out_root))
    try:
        generate_into(cfg, record, tmp)
        _swap_in(tmp, outdir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        shutil.rmtree(tmp.parent / (tmp.name + ".export"), ignore_errors=True)
    return GenerateResult(cfg.robot, outdir, record["input_hash"], True)


def _swap_in(new: Path, target: Path) -> None:
    """Replace target by new in one renameat2(RENAME_EXCHANGE), so no moment exists without a
    complete copy. Where the kernel or filesystem lacks it, two renames with the previous copy
    at .<robot>.old-<pid>-*: a kill between them leaves no target, and the next generate puts
    that copy back (_remove_stale)."""
    os.chmod(new, 0o755)
    swap_in(new, target, target.with_name(f".{target.name}.old-{os.getpid()}-{new.name[-8:]}"))


STALE_AGE_S = 3600.0


def _remove_stale(out_root: Path, robot: str) -> None:
    """Temp, old and .export folders of a generate that was killed (dead pid) or, for names
    without a pid (older tipqp) or a pid that may have been reused, older than an hour."""
    pattern = re.compile(rf"^\.{re.escape(robot)}\.(?P<kind>tmp|old)-(?:(?P<pid>\d+)(?=-|$))?")
    remove_stale(out_root, pattern, out_root / robot, max_age_s=STALE_AGE_S)


def check(config: Path) -> list[tuple[str, str]]:
    """Regenerate into a temporary folder; (file, diagnosis) for every file that differs from generated/."""
    cfg = load_planner_config(config)
    committed = repo_root() / "generated" / cfg.robot
    with tempfile.TemporaryDirectory() as d:
        res = generate(config, Path(d), force=True)
        fresh = res.outdir
        names = {p.relative_to(fresh).as_posix() for p in fresh.rglob("*") if p.is_file()}
        if committed.exists():
            names |= {p.relative_to(committed).as_posix() for p in committed.rglob("*") if p.is_file()}
        diffs = []
        for n in sorted(names):
            a, b = fresh / n, committed / n
            if not (a.is_file() and b.is_file() and filecmp.cmp(a, b, shallow=False)):
                diffs.append((n, diagnose(a, b)))
        return diffs
