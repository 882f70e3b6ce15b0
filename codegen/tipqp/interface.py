"""The C/Python interface of the tipqp runtime, described once.

runtime/include/tipqp/planner.h (and tools.h) are written by hand for readers; this module is the
description both sides are held to: tests/test_interface.py parses the headers and fails on any
difference in status numbers and names, struct field order and types, ABI version and the order
of the generated functions' ports (against internal.h and each robot's manifest.json). The
ctypes binding (tipqp.runtime.binding) builds its Structures and status table from here, and
every Python log (the compiled run(), the reference planner) is named by `log_columns`.

Sizes are C expressions in robot.h's macros (TIPQP_NQ, ...); `size_of` evaluates one for a
given robot.
"""

from __future__ import annotations

import keyword
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

#: Bumped whenever a public struct, enum value or function signature of planner.h/tools.h changes;
#: the binding refuses a library that reports another one (planner.h: TIPQP_ABI_VERSION).
ABI_VERSION = 4

#: planner.h's tipqp_backend, by planner.toml's [solver] backend name, in the enum's order.
BACKENDS: tuple[str, ...] = ("osqp", "daqp")
BACKEND: dict[str, int] = {name: i for i, name in enumerate(BACKENDS)}

#: DAQP's settings and the tolerance tol = DAQP_TOL_ABS + DAQP_TOL_REL S of the DAQP backend's
#: tightening (2 tol on the rate bounds, 3 tol on the s bounds; row_tol = tol), as
#: runtime/src/daqp_glue.c and qp_daqp.c set them (the reference planner uses the same;
#: tests/test_backend_daqp_step.py holds the C to these numbers).
DAQP_PRIMAL_TOL = 1e-12
#: DAQP's stopping test of its semi-proximal path (eta_prox), taken where H is singular. At lambda = 0
#: both planners give DAQP the eliminated form (H positive definite); the diagonal form is singular for
#: DAQP still where 2 lambda > 0 is below its zero_tol beside P's qd diagonal (lambda = 1e-14) or the
#: reverse (lambda = 1e12). DAQP's default stopped up to 2.4e-6 rad/s from the optimum on
#: binding_static_tpc at lambda = 0 in the diagonal form; 1e-14 stopped within 1.9e-11.
DAQP_ETA_PROX = 1e-14
DAQP_DUAL_TOL = 1e-12
DAQP_ITER_LIMIT = 1000
DAQP_TOL_ABS = 1e-11
DAQP_TOL_REL = 1e-13
#: The widest band [t - w, t + w] DAQP's re-solve of dependent task rows gives them (w = row_tol / 2
#: at most this): a step it solves meets its task within 1e-9 whatever the data's scale.
DAQP_TASK_BAND_MAX = 5e-10


@dataclass(frozen=True)
class Status:
    number: int
    c_name: str
    meaning: str
    solved: bool  # the output command came from a solved QP (valid, safe to apply)

    @property
    def name(self) -> str:
        """The short name: TIPQP_ERR_EVAL -> EVAL, TIPQP_WARN_MARGIN_LOW -> MARGIN_LOW."""
        return re.sub(r"^TIPQP_(ERR_|WARN_)?", "", self.c_name)


STATUSES: tuple[Status, ...] = (
    Status(0, "TIPQP_OK", "ok", True),
    Status(1, "TIPQP_ERR_NULL_ARG", "a required pointer is NULL, or the planner is not initialised", False),
    Status(2, "TIPQP_ERR_MEM_TOO_SMALL", "memory block or log buffer smaller than required", False),
    Status(3, "TIPQP_ERR_PATTERN_MISMATCH", "generated function shapes/sparsity differ from robot.h or OSQP's", False),
    Status(4, "TIPQP_ERR_NONFINITE_INPUT", "NaN or Inf in a step input", False),
    Status(5, "TIPQP_ERR_EVAL", "a generated function failed or returned NaN/Inf data", False),
    Status(6, "TIPQP_ERR_QP_PRIMAL_INFEASIBLE", "QP primal infeasible (also l > u in the QP data)", False),
    Status(7, "TIPQP_ERR_QP_DUAL_INFEASIBLE", "QP dual infeasible", False),
    Status(8, "TIPQP_ERR_QP_MAX_ITER", "QP not solved to tolerance within max_iter", False),
    Status(9, "TIPQP_ERR_QP_NONFINITE", "QP solution not finite", False),
    Status(10, "TIPQP_ERR_QP_OTHER", "any other OSQP failure", False),
    Status(11, "TIPQP_ERR_INPUT_RANGE", "finite input out of its range", False),
    Status(12, "TIPQP_WARN_MARGIN_LOW", "solved, but the tip-over margin is below the threshold: re-plan", True),
    Status(13, "TIPQP_WARN_TASK_RELAXED", "task infeasible, solved as a penalty: command valid, task not met", True),
    Status(14, "TIPQP_ERR_ALREADY_INITIALISED", "another planner of this library is live (release it first)", False),
    Status(
        15,
        "TIPQP_WARN_TASK_SCALED",
        "task and TPC could not both hold: solved with J qd = s xdot, s < 1 (on the path, late)",
        True,
    ),
    Status(
        16,
        "TIPQP_ERR_TIP_UNAVOIDABLE",
        "no rate within the bounds keeps every u_j <= 0: the command minimises max_j u_j",
        False,
    ),
)
STATUS_COUNT = len(STATUSES)
STATUS: dict[str, int] = {s.name: s.number for s in STATUSES}
STATUS_NAMES: tuple[str, ...] = tuple(s.name for s in STATUSES)
SOLVED: tuple[int, ...] = tuple(s.number for s in STATUSES if s.solved)


def is_solved(status):
    """True where the command came from a solved QP (OK, MARGIN_LOW, TASK_RELAXED, TASK_SCALED).

    A number gives a bool; an array (a log's qp_status column) gives a bool array."""
    a = np.asarray(status)
    return bool(np.isin(a, SOLVED)) if a.ndim == 0 else np.isin(a, SOLVED)


@dataclass(frozen=True)
class Field:
    name: str  # C member name
    ctype: str  # C type as written in the header, e.g. "const double *", "double[3]", "int"
    size: str | None  # elements behind a pointer (a C expression in robot.h macros); None for scalars
    meaning: str

    @property
    def py_name(self) -> str:
        """The ctypes attribute name (a Python keyword gets a trailing underscore: lambda_)."""
        return self.name + "_" if keyword.iskeyword(self.name) else self.name


def _f(name: str, ctype: str, size: str | None, meaning: str) -> Field:
    return Field(name, ctype, size, meaning)


DIMS: tuple[Field, ...] = tuple(
    [
        _f(n, "int", None, m)
        for n, m in (
            ("nq", "joints (TIPQP_NQ)"),
            ("nwheel", "wheel joints"),
            ("ns", "CSP edges = tip-over indicators"),
            ("nee", "end-effectors"),
            ("ntask", "task rows"),
            ("nload", "load parameters"),
            ("qp_n", "QP variables"),
            ("qp_m", "QP constraint rows"),
            ("p_nnz", "nonzeros of P"),
            ("a_nnz", "nonzeros of A"),
            ("log_cols", "doubles per row of run()'s log"),
        )
    ]
    + [
        _f("dt", "double", None, "control period (s)"),
        _f("robot", "const char *", None, "robot name"),
        _f("manifest_hash", "const char *", None, "input hash of the generated code the library was built from"),
    ]
)

STEP_INPUT: tuple[Field, ...] = (
    _f("q", "const double *", "TIPQP_NQ", "joint angles at t_k"),
    _f("qd_prev", "const double *", "TIPQP_NQ", "rates applied over [t_{k-1}, t_k]"),
    _f("base_pose", "const double *", "3", "x, y, yaw of frame C in the world (odometry)"),
    _f("g_C", "const double *", "3", "gravity expressed in C"),
    _f("load", "const double *", "TIPQP_NLOAD", "load parameters (NULL allowed when TIPQP_NLOAD == 0)"),
    _f("csp", "const double *", "3*TIPQP_NS", "support polygon vertices in C, counter-clockwise"),
    _f("ee_ref_p", "const double *", "3*TIPQP_NEE", "world end-effector positions wanted at t_{k+1}"),
    _f("ee_ref_R", "const double *", "9*TIPQP_NEE", "world end-effector rotations wanted at t_{k+1}, column-major"),
    _f("lambda", "double", None, ">= 0, cost weight of the generated qp function"),
    _f("tpc_on", "int", None, "1: tip-over constraint rows active, 0: off"),
    _f("task_gain", "double", None, "in (0, 1]; 1 = reach the reference in one step"),
    _f("margin_threshold", "double", None, ">= 0; with tpc_on, margin below it -> MARGIN_LOW; 0 = off"),
    _f("brake", "const double *", "TIPQP_NQ", ">= 0, the fallback's largest rate change per step; NULL: stop at once"),
    _f("task_relax_weight", "double", None, ">= 0; > 0: an infeasible task is re-solved as a penalty"),
    _f(
        "posture", "const double *", "TIPQP_NQ", "posture term's nominal angles (NULL allowed when posture_weight == 0)"
    ),
    _f("posture_weight", "double", None, ">= 0, weight of the posture term (docs/model.md M13)"),
    _f("limit_weight", "double", None, ">= 0, weight of the limit weighting (docs/model.md M14)"),
)

STEP_OUTPUT: tuple[Field, ...] = (
    _f("qd", "double *", "TIPQP_NQ", "command over [t_k, t_{k+1}] (the fallback command on a fault)"),
    _f("u", "double *", "TIPQP_NS", "tip-over indicators A_T qd - B_T"),
    _f("zmp", "double *", "3", "ZMP on the support plane, in C"),
    _f("F_S", "double *", "6", "support wrench in C (linear first)"),
    _f("V_C", "double *", "6", "trunk body twist produced by qd (linear first)"),
    _f("ee_p", "double *", "3*TIPQP_NEE", "world end-effector positions at t_k"),
    _f("ee_R", "double *", "9*TIPQP_NEE", "world end-effector rotations at t_k, column-major"),
    _f("qp_iter", "int", None, "the backend's iterations over the step's solves (0 if no QP was solved)"),
    _f("osqp_status", "int", None, "the backend's raw status: OSQP status_val or DAQP exit flag (0: none)"),
    _f("prim_res", "double", None, "OSQP primal residual; DAQP: max row violation of its solution"),
    _f("dual_res", "double", None, "OSQP dual residual; DAQP: 0"),
    _f("max_viol", "double", None, "largest violation of l <= A x <= u (x = [qd; s]) on the CasADi data"),
    _f("margin", "double", None, "-max_j u_j of the output command (> 0: ZMP strictly inside the CSP)"),
    _f("task_scale", "double", None, "s of J qd = s xdot: 1 task met, < 1 scaled, 0 when no task row held"),
)

SCENARIO: tuple[Field, ...] = (
    _f("n_steps", "size_t", None, "number of steps n"),
    _f("q0", "const double *", "TIPQP_NQ", "angles at t_0"),
    _f("qd0", "const double *", "TIPQP_NQ", "rates before t_0; NULL = at rest"),
    _f("base0", "double[3]", None, "x, y, yaw of C at t_0"),
    _f("g_C", "double[3]", None, "gravity in C"),
    _f("csp", "const double *", "3*TIPQP_NS", "support polygon vertices in C"),
    _f("lambda", "const double *", "n", "per step"),
    _f("load", "const double *", "n*TIPQP_NLOAD", "per step"),
    _f("ee_ref_p", "const double *", "(n+1)*3*TIPQP_NEE", "reference at t_0..t_n"),
    _f("ee_ref_R", "const double *", "(n+1)*9*TIPQP_NEE", "reference at t_0..t_n, column-major"),
    _f("tpc_on", "int", None, "for every step"),
    _f("task_gain", "double", None, "for every step"),
    _f("margin_threshold", "double", None, "for every step"),
    _f("brake", "const double *", "TIPQP_NQ", "for every step, or NULL"),
    _f("continue_on_fault", "int", None, "1: apply the fallback command and go on"),
    _f("no_timing", "int", None, "1: 0 in the step_us column"),
    _f("task_relax_weight", "double", None, "for every step"),
    _f("posture", "const double *", "TIPQP_NQ", "for every step; NULL = q0"),
    _f("posture_weight", "double", None, "for every step"),
    _f("limit_weight", "double", None, "for every step"),
)

ABI: tuple[Field, ...] = (
    _f("abi_version", "int", None, "TIPQP_ABI_VERSION of the library"),
    _f("status_count", "int", None, "TIPQP_STATUS_COUNT"),
    _f("sizeof_abi", "size_t", None, "sizeof(tipqp_abi)"),
    _f("sizeof_dims", "size_t", None, "sizeof(tipqp_dims)"),
    _f("sizeof_step_input", "size_t", None, "sizeof(tipqp_step_input)"),
    _f("sizeof_step_output", "size_t", None, "sizeof(tipqp_step_output)"),
    _f("sizeof_scenario", "size_t", None, "sizeof(tipqp_scenario)"),
)

#: The public structs by their C typedef name.
STRUCTS: dict[str, tuple[Field, ...]] = {
    "tipqp_dims": DIMS,
    "tipqp_step_input": STEP_INPUT,
    "tipqp_step_output": STEP_OUTPUT,
    "tipqp_scenario": SCENARIO,
    "tipqp_abi": ABI,
}

#: Ports of the generated CasADi functions, in their argument order (manifest.json "functions";
#: internal.h's TIPQP_<FN>_IN_*/OUT_* indices). Sizes as above; "sparse" for P and A.
FUNCTION_PORTS: dict[str, dict[str, tuple[tuple[str, str], ...]]] = {
    "qp": {
        "inputs": (
            ("q", "TIPQP_NQ"),
            ("qd_prev", "TIPQP_NQ"),
            ("g_C", "3"),
            ("load", "TIPQP_NLOAD"),
            ("task_vel", "TIPQP_NTASK"),
            ("lambda", "1"),
            ("tpc_on", "1"),
            ("csp", "3*TIPQP_NS"),
            ("posture", "TIPQP_NQ"),
            ("posture_weight", "1"),
            ("limit_weight", "1"),
        ),
        "outputs": (("P", "sparse"), ("qlin", "TIPQP_QP_N"), ("A", "sparse"), ("l", "TIPQP_QP_M"), ("u", "TIPQP_QP_M")),
    },
    "monitor": {
        "inputs": (
            ("q", "TIPQP_NQ"),
            ("qd_prev", "TIPQP_NQ"),
            ("qd", "TIPQP_NQ"),
            ("g_C", "3"),
            ("load", "TIPQP_NLOAD"),
            ("csp", "3*TIPQP_NS"),
        ),
        "outputs": (("u", "TIPQP_NS"), ("F_S", "6"), ("zmp", "3"), ("V_C", "6")),
    },
    "fk": {
        "inputs": (("q", "TIPQP_NQ"),),
        "outputs": (("ee_p", "3*TIPQP_NEE"), ("ee_R", "9*TIPQP_NEE")),
    },
}


def port_names(function: str, kind: str = "inputs") -> list[str]:
    return [n for n, _ in FUNCTION_PORTS[function][kind]]


def size_of(expr: str, dims: Mapping[str, int]) -> int:
    """Evaluate a size expression ("3*TIPQP_NEE", "(n+1)*9*TIPQP_NEE") with dims {"nq": .., "n": ..}."""
    names = {f"TIPQP_{k.upper()}": v for k, v in dims.items()}
    names.update(dims)
    py = re.sub(r"[A-Za-z_]\w*", lambda m: str(names[m.group(0)]), expr)
    if not re.fullmatch(r"[0-9+*() ]+", py):
        raise ValueError(f"not a size expression: {expr!r}")
    return int(eval(py, {"__builtins__": {}}))  # only digits, + * and parentheses reach here


def log_columns(ns: int, joint_suffixes: Sequence[str], ee_suffixes: Sequence[str]) -> list[str]:
    """Names of the log columns, in the order run() (runtime/src/run.c) writes them."""
    joints, ees = list(joint_suffixes), list(ee_suffixes)
    return (
        ["t", "zmp_x", "zmp_y", "zmp_z", "u_norm"]
        + [f"u_{j + 1}" for j in range(ns)]
        + [f"ee_pos_err_{e}" for e in ees]
        + [f"ee_rot_err_{e}" for e in ees]
        + ["qp_status", "qp_iter", "step_us"]
        + [f"qd_{s}" for s in joints]
        + [f"q_{s}" for s in joints]
        + ["base_x", "base_y", "base_yaw", "prim_res", "dual_res", "margin", "task_scale", "ref_t"]
    )


def log_cols(nq: int, ns: int, nee: int) -> int:
    """Columns of the log, the number run()'s log_cols() returns."""
    return len(log_columns(ns, [""] * nq, [""] * nee))


def config_log_columns(cfg) -> list[str]:
    """log_columns for a PlannerConfig (its joint and end-effector suffixes)."""
    return log_columns(cfg.ns, cfg.suffixes, [e.suffix for e in cfg.end_effectors])
