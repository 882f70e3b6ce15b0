"""ctypes binding of libtipqp_<robot>.so (runtime/include/tipqp/planner.h).

The planner's memory block is a numpy array owned by the Planner object; nothing is allocated by
the C side. OSQP's embedded workspace is static in the library, so one live Planner per loaded
library (a second Planner re-initialises the same solver state).
"""

from __future__ import annotations

import ctypes as C
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

_dp = C.POINTER(C.c_double)


class Dims(C.Structure):
    _fields_ = [(n, C.c_int) for n in ("nq", "nwheel", "ns", "nee", "ntask", "nload",
                                          "qp_n", "qp_m", "p_nnz", "a_nnz", "log_cols")] + [
        ("dt", C.c_double), ("robot", C.c_char_p), ("manifest_hash", C.c_char_p)]


class _StepInput(C.Structure):
    _fields_ = [("q", _dp), ("qd_prev", _dp), ("base_pose", _dp), ("g_C", _dp), ("load", _dp),
                ("csp", _dp), ("ee_ref_p", _dp), ("ee_ref_R", _dp), ("lambda_", C.c_double), ("tpc_on", C.c_int),
                ("task_gain", C.c_double), ("margin_threshold", C.c_double), ("brake", _dp),
                ("task_relax_weight", C.c_double), ("posture", _dp), ("posture_weight", C.c_double),
                ("limit_weight", C.c_double)]


class _StepOutput(C.Structure):
    _fields_ = [("qd", _dp), ("u", _dp), ("zmp", _dp), ("F_S", _dp), ("V_C", _dp), ("ee_p", _dp),
                ("ee_R", _dp), ("qp_iter", C.c_int), ("osqp_status", C.c_int), ("prim_res", C.c_double),
                ("dual_res", C.c_double), ("max_viol", C.c_double), ("margin", C.c_double)]


class _Scenario(C.Structure):
    _fields_ = [("n_steps", C.c_size_t), ("q0", _dp), ("qd0", _dp), ("base0", C.c_double * 3),
                ("g_C", C.c_double * 3), ("csp", _dp), ("lambda_", _dp), ("load", _dp), ("ee_ref_p", _dp),
                ("ee_ref_R", _dp), ("tpc_on", C.c_int), ("task_gain", C.c_double),
                ("margin_threshold", C.c_double), ("brake", _dp), ("continue_on_fault", C.c_int),
                ("no_timing", C.c_int), ("task_relax_weight", C.c_double), ("posture", _dp),
                ("posture_weight", C.c_double), ("limit_weight", C.c_double)]


# Status codes of planner.h (stable numbers).
STATUS_NAMES = ("OK", "NULL_ARG", "MEM_TOO_SMALL", "PATTERN_MISMATCH", "NONFINITE_INPUT", "EVAL",
                "QP_PRIMAL_INFEASIBLE", "QP_DUAL_INFEASIBLE", "QP_MAX_ITER", "QP_NONFINITE",
                "QP_OTHER", "INPUT_RANGE", "MARGIN_LOW", "TASK_RELAXED")
STATUS = {name: i for i, name in enumerate(STATUS_NAMES)}


class PlannerError(RuntimeError):
    """init failed (the status is in .status)."""

    def __init__(self, status: int, text: str):
        self.status = status
        super().__init__(f"tipqp init failed: {text} (status {status})")


class StaleLibraryError(RuntimeError):
    """The library's compiled-in manifest hash is not the one expected (built from other generated code)."""

    def __init__(self, expected: str, found: str):
        self.expected, self.found = expected, found
        super().__init__(f"library built from generated code {found[:16]}, expected {expected[:16]}")


@dataclass
class StepResult:
    status: int
    status_str: str
    qd: np.ndarray
    u: np.ndarray
    zmp: np.ndarray
    F_S: np.ndarray
    V_C: np.ndarray
    ee_p: np.ndarray
    ee_R: np.ndarray
    qp_iter: int
    osqp_status: int
    prim_res: float
    dual_res: float
    max_viol: float
    margin: float


def _vec(x, n, name) -> np.ndarray:
    a = np.ascontiguousarray(np.asarray(x, dtype=np.float64).reshape(-1))
    if a.size != n:
        raise ValueError(f"{name}: expected {n} values, found {a.size}")
    return a


def _flag(x, name) -> int:
    """A C int flag: ctypes keeps only the low 32 bits, so 2**40 would reach C as 0 (TPC silently
    off). Integers that fit go through unchanged (step() refuses any but 0/1 as INPUT_RANGE);
    anything else is refused here."""
    if isinstance(x, (bool, np.bool_)):
        return int(x)
    if isinstance(x, (int, np.integer)) and _INT_MIN <= x <= _INT_MAX:
        return int(x)
    raise ValueError(f"{name}: expected a bool or 0/1, found {x!r}")


_INT_MIN, _INT_MAX = -(2 ** (8 * C.sizeof(C.c_int) - 1)), 2 ** (8 * C.sizeof(C.c_int) - 1) - 1


def _ptr(a: np.ndarray | None):
    return a.ctypes.data_as(_dp) if a is not None and a.size else None


def column_names(dims: Dims, joint_suffixes, ee_suffixes) -> list[str]:
    """Names of run()'s log columns, in the order of run.c's write_row."""
    joint_suffixes, ee_suffixes = list(joint_suffixes), list(ee_suffixes)
    if len(joint_suffixes) != dims.nq or len(ee_suffixes) != dims.nee:
        raise ValueError(f"need {dims.nq} joint and {dims.nee} end-effector suffixes")
    names = ["t", "zmp_x", "zmp_y", "zmp_z", "u_norm"] + [f"u_{j + 1}" for j in range(dims.ns)]
    names += [f"ee_pos_err_{e}" for e in ee_suffixes] + [f"ee_rot_err_{e}" for e in ee_suffixes]
    names += ["qp_status", "qp_iter", "step_us"]
    names += [f"qd_{j}" for j in joint_suffixes] + [f"q_{j}" for j in joint_suffixes]
    names += ["base_x", "base_y", "base_yaw", "prim_res", "dual_res", "margin"]
    assert len(names) == dims.log_cols, "binding and runtime disagree on the log layout"
    return names


class Planner:
    """A planner inside a numpy-owned memory block of libtipqp_<robot>.so."""

    def __init__(self, lib_path, robot: str | None = None):
        lib_path = Path(lib_path)
        if robot is None:
            m = re.fullmatch(r"libtipqp_(\w+)\.so", lib_path.name)
            if not m:
                raise ValueError(f"cannot read the robot name from {lib_path.name}; pass robot=")
            robot = m.group(1)
        self.lib = C.CDLL(str(lib_path.resolve()))
        self.robot = robot
        f = lambda name: getattr(self.lib, f"tipqp_{robot}_{name}")  # noqa: E731
        self._status_str = f("status_str")
        self._status_str.restype, self._status_str.argtypes = C.c_char_p, [C.c_int]
        dims_fn = f("dims")
        dims_fn.restype, dims_fn.argtypes = C.c_int, [C.POINTER(Dims)]
        self._memory_size = f("memory_size")
        self._memory_size.restype, self._memory_size.argtypes = C.c_size_t, []
        self._init = f("init")
        self._init.restype = C.c_int
        self._init.argtypes = [C.c_void_p, C.c_size_t, C.POINTER(C.c_void_p)]
        self._step = f("step")
        self._step.restype = C.c_int
        self._step.argtypes = [C.c_void_p, C.POINTER(_StepInput), C.POINTER(_StepOutput)]
        self._run = f("run")
        self._run.restype = C.c_int
        self._run.argtypes = [C.c_void_p, C.POINTER(_Scenario), _dp, C.c_size_t, C.POINTER(C.c_size_t)]
        self.dims = Dims()
        dims_fn(C.byref(self.dims))
        self.memory_size = int(self._memory_size())
        self.init()

    def status_str(self, status: int) -> str:
        return self._status_str(int(status)).decode()

    def init(self, size: int | None = None) -> None:
        """(Re-)initialise in a fresh numpy block of `size` bytes (default: memory_size())."""
        self._mem = np.zeros(self.memory_size if size is None else size, dtype=np.uint8)
        self._p = C.c_void_p()
        st = self._init(self._mem.ctypes.data_as(C.c_void_p), self._mem.size, C.byref(self._p))
        if st != 0:
            self._p = C.c_void_p()
            raise PlannerError(st, self.status_str(st))

    def check_hash(self, expected: str) -> None:
        """Raise StaleLibraryError unless the library was built from generated code with this input hash."""
        found = self.dims.manifest_hash.decode()
        if found != expected:
            raise StaleLibraryError(expected, found)

    def step(self, q, qd_prev, base_pose, g_C, load, csp, ee_ref_p, ee_ref_R, lam=1.0, tpc_on=True,
             task_gain=1.0, margin_threshold=0.0, brake=None, task_relax_weight=0.0, posture=None,
             posture_weight=0.0, limit_weight=0.0) -> StepResult:
        """One step; csp is (ns, 3) or flat, ee_ref_R column-major per end-effector (9 each);
        brake (nq) is the fallback's largest rate change per step (None: stop at once);
        posture (nq) with posture_weight > 0 adds the posture term (docs/model.md M13),
        limit_weight > 0 the limit weighting (M14)."""
        d = self.dims
        ins = [_vec(q, d.nq, "q"), _vec(qd_prev, d.nq, "qd_prev"), _vec(base_pose, 3, "base_pose"),
               _vec(g_C, 3, "g_C"), _vec(load, d.nload, "load"), _vec(csp, 3 * d.ns, "csp"),
               _vec(ee_ref_p, 3 * d.nee, "ee_ref_p"), _vec(ee_ref_R, 9 * d.nee, "ee_ref_R")]
        brake = None if brake is None else _vec(brake, d.nq, "brake")
        posture = None if posture is None else _vec(posture, d.nq, "posture")
        sin = _StepInput(*[_ptr(a) for a in ins], float(lam), _flag(tpc_on, "tpc_on"), float(task_gain),
                         float(margin_threshold), _ptr(brake), float(task_relax_weight), _ptr(posture),
                         float(posture_weight), float(limit_weight))
        outs = {k: np.zeros(n) for k, n in (("qd", d.nq), ("u", d.ns), ("zmp", 3), ("F_S", 6),
                                             ("V_C", 6), ("ee_p", 3 * d.nee), ("ee_R", 9 * d.nee))}
        sout = _StepOutput(*[_ptr(outs[k]) for k in ("qd", "u", "zmp", "F_S", "V_C", "ee_p", "ee_R")])
        st = self._step(self._p, C.byref(sin), C.byref(sout))
        return StepResult(status=st, status_str=self.status_str(st), qp_iter=sout.qp_iter,
                          osqp_status=sout.osqp_status, prim_res=sout.prim_res, dual_res=sout.dual_res,
                          max_viol=sout.max_viol, margin=sout.margin, **outs)

    def run(self, q0, base0, g_C, csp, lam, load, ee_ref_p, ee_ref_R, tpc_on=True, task_gain=1.0,
            qd0=None, joint_suffixes=None, ee_suffixes=None, margin_threshold=0.0, brake=None,
            continue_on_fault=False, no_timing=False, task_relax_weight=0.0, posture=None, posture_weight=0.0,
            limit_weight=0.0):
        """Run n = len(lam) steps; returns (status, log[rows, cols], column names).

        Per-step arrays are row-major: load (n, nload), ee_ref_p (n+1, 3*nee), ee_ref_R (n+1, 9*nee)
        with each rotation column-major; flat arrays of the same size are accepted too."""
        d = self.dims
        lam = np.ascontiguousarray(np.asarray(lam, dtype=np.float64).reshape(-1))
        n = lam.size
        arrs = {"q0": _vec(q0, d.nq, "q0"), "qd0": None if qd0 is None else _vec(qd0, d.nq, "qd0"),
                "csp": _vec(csp, 3 * d.ns, "csp"),
                "lambda": lam, "load": _vec(load, n * d.nload, "load"),
                "ee_ref_p": _vec(ee_ref_p, (n + 1) * 3 * d.nee, "ee_ref_p"),
                "ee_ref_R": _vec(ee_ref_R, (n + 1) * 9 * d.nee, "ee_ref_R"),
                "brake": None if brake is None else _vec(brake, d.nq, "brake"),
                "posture": None if posture is None else _vec(posture, d.nq, "posture")}
        sc = _Scenario(n, _ptr(arrs["q0"]), _ptr(arrs["qd0"]), (C.c_double * 3)(*_vec(base0, 3, "base0")),
                       (C.c_double * 3)(*_vec(g_C, 3, "g_C")), _ptr(arrs["csp"]), _ptr(lam), _ptr(arrs["load"]),
                       _ptr(arrs["ee_ref_p"]), _ptr(arrs["ee_ref_R"]), _flag(tpc_on, "tpc_on"), float(task_gain),
                       float(margin_threshold), _ptr(arrs["brake"]), int(bool(continue_on_fault)),
                       int(bool(no_timing)), float(task_relax_weight), _ptr(arrs["posture"]),
                       float(posture_weight), float(limit_weight))
        log = np.zeros((max(n, 1), d.log_cols))
        rows = C.c_size_t(0)
        st = self._run(self._p, C.byref(sc), log.ctypes.data_as(_dp), n, C.byref(rows))
        js = joint_suffixes if joint_suffixes is not None else [str(i + 1) for i in range(d.nq)]
        es = ee_suffixes if ee_suffixes is not None else [str(i + 1) for i in range(d.nee)]
        return st, log[: rows.value].copy(), column_names(d, js, es)

    def run_scenario(self, sc, no_timing: bool = False):
        """Run a tipqp.scenario.Scenario (ee_ref_p (n+1, nee, 3), ee_ref_R (n+1, nee, 3, 3)).

        The fallback brakes within the acceleration rows of eq. 33: gamma * qdd_max * dt per step."""
        n = sc.n_steps
        brake = sc.cfg.gamma * np.asarray(sc.cfg.qdd_max, dtype=np.float64) * sc.cfg.dt
        ref_R = np.asarray(sc.ee_ref_R, dtype=np.float64).transpose(0, 1, 3, 2).reshape(n + 1, -1)
        return self.run(sc.q0, sc.base0, sc.g_C, np.asarray(sc.csp).reshape(-1), sc.lam, sc.load,
                        np.asarray(sc.ee_ref_p).reshape(n + 1, -1), ref_R, tpc_on=bool(sc.tpc_on),
                        task_gain=sc.task_gain, joint_suffixes=sc.cfg.suffixes,
                        ee_suffixes=[e.suffix for e in sc.cfg.end_effectors],
                        margin_threshold=getattr(sc, "margin_threshold", 0.0), brake=brake,
                        continue_on_fault=getattr(sc, "continue_on_fault", False), no_timing=no_timing,
                        task_relax_weight=getattr(sc, "task_relax_weight", 0.0),
                        posture=getattr(sc, "posture", None), posture_weight=getattr(sc, "posture_weight", 0.0),
                        limit_weight=getattr(sc, "limit_weight", 0.0))
