"""ctypes binding of libtipqp_<robot>.so (runtime/include/tipqp/planner.h, tools.h).

The Structures and the status table are built from tipqp.interface, the one description of the
C interface that tests/test_interface.py holds the headers to; at load the library's own
struct sizes and ABI version (tipqp_<robot>_abi) must equal the binding's, or nothing is called.

The planner's memory block is a numpy array owned by the Planner object; nothing is allocated by
the C side. OSQP's embedded workspace is static in the library, so a library serves one live
Planner at a time: a second one is refused (TIPQP_ERR_ALREADY_INITIALISED) until the first is
released (Planner.release(), leaving a `with` block, or the object being collected).
"""

from __future__ import annotations

import ctypes as C
import gc
import re
from collections.abc import Sequence
from dataclasses import make_dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from tipqp.interface import (  # noqa: F401
    ABI,
    ABI_VERSION,
    BACKEND,
    BACKENDS,
    DIMS,
    SCENARIO,
    STATUS,
    STATUS_COUNT,
    STATUS_NAMES,
    STATUSES,
    STEP_INPUT,
    STEP_OUTPUT,
    Field,
    is_solved,
    log_columns,
    size_of,
)

_dp = C.POINTER(C.c_double)
_CTYPES = {
    "const double *": _dp,
    "double *": _dp,
    "double": C.c_double,
    "int": C.c_int,
    "size_t": C.c_size_t,
    "const char *": C.c_char_p,
    "double[3]": C.c_double * 3,
}


def _structure(c_name: str, fields: Sequence[Field]) -> type[C.Structure]:
    return type(
        c_name,
        (C.Structure,),
        {
            "_fields_": [(f.py_name, _CTYPES[f.ctype]) for f in fields],
            "__doc__": f"ctypes copy of {c_name} (tipqp.interface)",
        },
    )


Dims = _structure("tipqp_dims", DIMS)
Abi = _structure("tipqp_abi", ABI)
_StepInput = _structure("tipqp_step_input", STEP_INPUT)
_StepOutput = _structure("tipqp_step_output", STEP_OUTPUT)
_Scenario = _structure("tipqp_scenario", SCENARIO)
_STRUCT_SIZES = {
    "sizeof_abi": Abi,
    "sizeof_dims": Dims,
    "sizeof_step_input": _StepInput,
    "sizeof_step_output": _StepOutput,
    "sizeof_scenario": _Scenario,
}

# Pointer inputs that may be NULL (planner.h); every other pointer must be given.
_OPTIONAL = {"brake", "posture", "qd0"}

StepResult = make_dataclass(
    "StepResult",
    [("status", int), ("status_str", str)]
    + [(f.name, np.ndarray if f.size else (int if f.ctype == "int" else float)) for f in STEP_OUTPUT],
)
StepResult.__doc__ = (
    "One step's results: the tipqp_status and its text, then every field of tipqp_step_output "
    "(arrays as numpy copies). `solved` is True when qd came from a solved QP."
)
StepResult.solved = property(lambda self: is_solved(self.status))


class PlannerError(RuntimeError):
    """The library refused to serve a planner (init's status in .status; None for a library that
    does not match this binding)."""

    def __init__(self, status: int | None, text: str, message: str | None = None):
        self.status = status
        super().__init__(message or f"tipqp init failed: {text} (status {status})")


class StaleLibraryError(RuntimeError):
    """The library's compiled-in manifest hash is not the one expected (built from other generated code)."""

    def __init__(self, expected: str, found: str):
        self.expected, self.found = expected, found
        super().__init__(f"library built from generated code {found[:16]}, expected {expected[:16]}")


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
    """Names of run()'s log columns (tipqp.interface.log_columns), checked against the library's count."""
    joint_suffixes, ee_suffixes = list(joint_suffixes), list(ee_suffixes)
    if len(joint_suffixes) != dims.nq or len(ee_suffixes) != dims.nee:
        raise ValueError(f"need {dims.nq} joint and {dims.nee} end-effector suffixes")
    names = log_columns(dims.ns, joint_suffixes, ee_suffixes)
    if len(names) != dims.log_cols:
        raise PlannerError(
            None,
            "",
            f"the library's log has {dims.log_cols} columns, tipqp.interface names "
            f"{len(names)}: rebuild it (`tipqp build`)",
        )
    return names


def check_abi(lib: C.CDLL, robot: str, path: Path) -> None:
    """Refuse a library whose ABI version or public struct sizes differ from this binding's."""
    fn = getattr(lib, f"tipqp_{robot}_abi", None)
    hint = "rebuild it with `tipqp build`"
    if fn is None:
        raise PlannerError(None, "", f"{path}: no tipqp_{robot}_abi (built by an older runtime); {hint}")
    fn.restype, fn.argtypes = C.c_int, [C.POINTER(Abi), C.c_size_t]
    got = Abi()
    if fn(C.byref(got), C.sizeof(Abi)) != 0:
        raise PlannerError(None, "", f"{path}: tipqp_{robot}_abi failed; {hint}")
    if got.abi_version != ABI_VERSION:
        raise PlannerError(None, "", f"{path}: ABI version {got.abi_version}, this binding needs {ABI_VERSION}; {hint}")
    diff = [
        f"{k[len('sizeof_') :]} {getattr(got, k)} vs {C.sizeof(s)}"
        for k, s in _STRUCT_SIZES.items()
        if getattr(got, k) != C.sizeof(s)
    ]
    if got.status_count != STATUS_COUNT:
        diff.append(f"status_count {got.status_count} vs {STATUS_COUNT}")
    if diff:
        raise PlannerError(
            None, "", f"{path}: struct sizes differ from the binding's (library vs binding: {', '.join(diff)}); {hint}"
        )


class Planner:
    """The compiled planner of one robot: libtipqp_<robot>.so with its memory in a numpy block.

    >>> p = Planner(".build/runtime-omms/libtipqp_omms.so")          # doctest: +SKIP
    >>> r = p.step(q=q, qd_prev=qd, base_pose=pose, g_C=g, load=load, csp=csp,
    ...            ee_ref_p=ref_p, ee_ref_R=ref_R, lam=0.5, tpc_on=True)  # doctest: +SKIP
    >>> r.status_str, r.qd, r.margin                                  # doctest: +SKIP

    One live Planner per loaded library (OSQP's workspace is static): release() it, or use it
    in a `with` block, before creating another on the same file.
    """

    def __init__(self, lib_path: str | Path, robot: str | None = None):
        """Load the library, check its ABI against tipqp.interface and initialise a planner.

        robot defaults to the name in libtipqp_<robot>.so. Raises PlannerError (one line) for a
        library of another ABI, init's failure status, or another live Planner of the library."""
        self._p = C.c_void_p()  # set first: __del__ must work whatever fails below
        lib_path = Path(lib_path)
        if robot is None:
            m = re.fullmatch(r"libtipqp_(\w+)\.so", lib_path.name)
            if not m:
                raise ValueError(f"cannot read the robot name from {lib_path.name}; pass robot=")
            robot = m.group(1)
        self.lib = C.CDLL(str(lib_path.resolve()))
        self.robot = robot
        check_abi(self.lib, robot, lib_path)
        f = lambda name: getattr(self.lib, f"tipqp_{robot}_{name}")  # noqa: E731
        self._status_str = f("status_str")
        self._status_str.restype, self._status_str.argtypes = C.c_char_p, [C.c_int]
        self._version = f("version")
        self._version.restype, self._version.argtypes = C.c_char_p, []
        dims_fn = f("dims")
        dims_fn.restype, dims_fn.argtypes = C.c_int, [C.POINTER(Dims)]
        self._memory_size = f("memory_size")
        self._memory_size.restype, self._memory_size.argtypes = C.c_size_t, []
        self._init = f("init")
        self._init.restype = C.c_int
        self._init.argtypes = [C.c_void_p, C.c_size_t, C.POINTER(C.c_void_p)]
        self._release = f("release")
        self._release.restype, self._release.argtypes = C.c_int, [C.c_void_p]
        self._step = f("step")
        self._step.restype = C.c_int
        self._step.argtypes = [C.c_void_p, C.POINTER(_StepInput), C.POINTER(_StepOutput)]
        self._set_backend = f("set_backend")
        self._set_backend.restype, self._set_backend.argtypes = C.c_int, [C.c_void_p, C.c_int]
        self._backend = f("backend")
        self._backend.restype, self._backend.argtypes = C.c_int, [C.c_void_p]
        self._run = f("run")
        self._run.restype = C.c_int
        self._run.argtypes = [C.c_void_p, C.POINTER(_Scenario), _dp, C.c_size_t, C.POINTER(C.c_size_t)]
        self.dims = Dims()
        dims_fn(C.byref(self.dims))
        self._sizes = {f.name: getattr(self.dims, f.name) for f in DIMS if f.ctype == "int"}
        self.memory_size = int(self._memory_size())
        self.init()

    @property
    def version(self) -> str:
        """The library's version string: tipqp <version> abi <n> robot <name> generated <hash>."""
        return self._version().decode()

    def status_str(self, status: int) -> str:
        """The library's text of a status code."""
        return self._status_str(int(status)).decode()

    def init(self, size: int | None = None) -> None:
        """(Re-)initialise in a fresh numpy block of `size` bytes (default: memory_size()).

        Cold-starts OSQP. Raises PlannerError with init's status (MEM_TOO_SMALL, PATTERN_MISMATCH,
        ALREADY_INITIALISED when another Planner of this library is live)."""
        self.release()
        mem = np.zeros(self.memory_size if size is None else size, dtype=np.uint8)
        p = C.c_void_p()
        st = self._init(mem.ctypes.data_as(C.c_void_p), mem.size, C.byref(p))
        if st == STATUS["ALREADY_INITIALISED"]:
            gc.collect()  # a Planner nobody can reach any more may still hold the slot
            st = self._init(mem.ctypes.data_as(C.c_void_p), mem.size, C.byref(p))
        if st == STATUS["ALREADY_INITIALISED"]:
            raise PlannerError(
                st,
                self.status_str(st),
                (
                    f"tipqp init failed: another Planner of {Path(self.lib._name).name} is live in this process "
                    f"(OSQP's workspace is static: one planner per library); release() it first (status {st})"
                ),
            )
        if st != 0:
            raise PlannerError(st, self.status_str(st))
        self._mem, self._p = mem, p

    @property
    def backend(self) -> str:
        """The live planner's QP solver, "osqp" or "daqp" (init: planner.toml's [solver] backend)."""
        return BACKENDS[self._backend(self._p)]

    def set_backend(self, name: str) -> None:
        """Run every QP of the following steps on `name` ("osqp" | "daqp"); the next step starts cold.

        Raises ValueError for another name, PlannerError when the library refuses (no live planner)."""
        if name not in BACKEND:
            raise ValueError(f"backend: expected one of {', '.join(repr(b) for b in BACKENDS)}, found {name!r}")
        st = self._set_backend(self._p, BACKEND[name])
        if st != 0:
            raise PlannerError(
                st, self.status_str(st), f"set_backend({name!r}) failed: {self.status_str(st)} (status {st})"
            )

    def release(self) -> None:
        """Free the library's planner slot (a no-op when this Planner holds none); step/run then
        return NULL_ARG until init()."""
        if getattr(self, "_p", None) and self._p.value is not None:
            self._release(self._p)
        self._p = C.c_void_p()

    def __enter__(self) -> Planner:
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def __del__(self) -> None:
        try:
            self.release()
        except Exception:  # interpreter shutdown: ctypes may be gone already
            pass

    def check_hash(self, expected: str) -> None:
        """Raise StaleLibraryError unless the library was built from generated code with this input hash."""
        found = self.dims.manifest_hash.decode()
        if found != expected:
            raise StaleLibraryError(expected, found)

    def _struct(self, cls, fields: Sequence[Field], values: dict[str, Any], n: int = 0):
        """A ctypes struct from values by C field name; arrays are size-checked against the
        description's size expressions and kept alive in the returned list."""
        sizes = {**self._sizes, "n": n}
        kw, keep = {}, []
        for f in fields:
            v = values[f.name]
            if f.ctype.endswith("*") and f.ctype != "const char *":
                a = None if v is None and f.name in _OPTIONAL else _vec(v, size_of(f.size, sizes), f.name)
                keep.append(a)
                kw[f.py_name] = _ptr(a)
            elif f.ctype == "double[3]":
                kw[f.py_name] = (C.c_double * 3)(*_vec(v, 3, f.name))
            elif f.ctype == "int":
                kw[f.py_name] = _flag(v, f.name) if f.name == "tpc_on" else int(bool(v))
            elif f.ctype == "size_t":
                kw[f.py_name] = int(v)
            else:
                kw[f.py_name] = float(v)
        return cls(**kw), keep

    def step(
        self,
        q: ArrayLike,
        qd_prev: ArrayLike,
        base_pose: ArrayLike,
        g_C: ArrayLike,
        load: ArrayLike,
        csp: ArrayLike,
        ee_ref_p: ArrayLike,
        ee_ref_R: ArrayLike,
        lam: float = 1.0,
        tpc_on: bool = True,
        task_gain: float = 1.0,
        margin_threshold: float = 0.0,
        brake: ArrayLike | None = None,
        task_relax_weight: float = 0.0,
        posture: ArrayLike | None = None,
        posture_weight: float = 0.0,
        limit_weight: float = 0.0,
    ) -> StepResult:
        """One control step at t_k (tipqp_step_input in planner.h; every argument may be a keyword).

        q, qd_prev (nq): angles at t_k and the rates applied over [t_{k-1}, t_k]; base_pose: x, y, yaw
        of frame C; g_C (3): gravity in C; load (nload); csp (ns, 3) or flat, counter-clockwise;
        ee_ref_p (nee, 3), ee_ref_R (nee, 3, 3) column-major per end-effector (9 each), wanted at
        t_{k+1}; lam: the cost weight lambda; tpc_on: the tip-over rows; brake (nq): the fallback's
        largest rate change per step (None: stop at once); posture (nq) with posture_weight > 0
        adds the posture term (docs/model.md M13), limit_weight > 0 the limit weighting (M14).

        Returns a StepResult (status, its text, every output, task_scale: the s of J qd = s xdot the
        command met). A wrong array length raises ValueError; C's refusals (NONFINITE_INPUT,
        INPUT_RANGE, ...) come back as the status, with the fallback command in qd (planner.h: the
        safe command after a QP failure, the braking one where no QP could be formed)."""
        values = dict(
            q=q,
            qd_prev=qd_prev,
            base_pose=base_pose,
            g_C=g_C,
            load=load,
            csp=csp,
            ee_ref_p=ee_ref_p,
            ee_ref_R=ee_ref_R,
            tpc_on=tpc_on,
            task_gain=task_gain,
            margin_threshold=margin_threshold,
            brake=brake,
            task_relax_weight=task_relax_weight,
            posture=posture,
            posture_weight=posture_weight,
            limit_weight=limit_weight,
            **{"lambda": lam},
        )
        sin, keep = self._struct(_StepInput, STEP_INPUT, values)
        sizes = self._sizes
        outs = {f.name: np.zeros(size_of(f.size, sizes)) for f in STEP_OUTPUT if f.size}
        sout = _StepOutput(**{k: _ptr(a) for k, a in outs.items()})
        st = self._step(self._p, C.byref(sin), C.byref(sout))
        del keep
        scalars = {f.name: getattr(sout, f.py_name) for f in STEP_OUTPUT if not f.size}
        return StepResult(status=st, status_str=self.status_str(st), **outs, **scalars)

    def run(
        self,
        q0: ArrayLike,
        base0: ArrayLike,
        g_C: ArrayLike,
        csp: ArrayLike,
        lam: ArrayLike,
        load: ArrayLike,
        ee_ref_p: ArrayLike,
        ee_ref_R: ArrayLike,
        tpc_on: bool = True,
        task_gain: float = 1.0,
        qd0: ArrayLike | None = None,
        joint_suffixes: Sequence[str] | None = None,
        ee_suffixes: Sequence[str] | None = None,
        margin_threshold: float = 0.0,
        brake: ArrayLike | None = None,
        continue_on_fault: bool = False,
        no_timing: bool = False,
        task_relax_weight: float = 0.0,
        posture: ArrayLike | None = None,
        posture_weight: float = 0.0,
        limit_weight: float = 0.0,
    ) -> tuple[int, np.ndarray, list[str]]:
        """Run n = len(lam) steps of the C simulator run() (tools.h); returns (status, log[rows, cols],
        column names).

        Per-step arrays are row-major: load (n, nload), ee_ref_p (n+1, 3*nee), ee_ref_R (n+1, 9*nee)
        with each rotation column-major; flat arrays of the same size are accepted too."""
        d = self.dims
        lam = np.ascontiguousarray(np.asarray(lam, dtype=np.float64).reshape(-1))
        n = lam.size
        values = dict(
            n_steps=n,
            q0=q0,
            qd0=qd0,
            base0=base0,
            g_C=g_C,
            csp=csp,
            load=load,
            ee_ref_p=ee_ref_p,
            ee_ref_R=ee_ref_R,
            tpc_on=tpc_on,
            task_gain=task_gain,
            margin_threshold=margin_threshold,
            brake=brake,
            continue_on_fault=continue_on_fault,
            no_timing=no_timing,
            task_relax_weight=task_relax_weight,
            posture=posture,
            posture_weight=posture_weight,
            limit_weight=limit_weight,
            **{"lambda": lam},
        )
        sc, keep = self._struct(_Scenario, SCENARIO, values, n)
        log = np.zeros((max(n, 1), d.log_cols))
        rows = C.c_size_t(0)
        st = self._run(self._p, C.byref(sc), log.ctypes.data_as(_dp), n, C.byref(rows))
        del keep
        js = joint_suffixes if joint_suffixes is not None else [str(i + 1) for i in range(d.nq)]
        es = ee_suffixes if ee_suffixes is not None else [str(i + 1) for i in range(d.nee)]
        return st, log[: rows.value].copy(), column_names(d, js, es)

    def run_scenario(self, sc, no_timing: bool = False) -> tuple[int, np.ndarray, list[str]]:
        """Run a tipqp.scenario.Scenario (ee_ref_p (n+1, nee, 3), ee_ref_R (n+1, nee, 3, 3)).

        brake = gamma * qdd_max * dt (the acceleration rows of eq. 33): the braking command the safe
        command stays nearest to after a QP failure, and the fallback where no QP can be formed."""
        n = sc.n_steps
        brake = sc.cfg.gamma * np.asarray(sc.cfg.qdd_max, dtype=np.float64) * sc.cfg.dt
        ref_R = np.asarray(sc.ee_ref_R, dtype=np.float64).transpose(0, 1, 3, 2).reshape(n + 1, -1)
        return self.run(
            sc.q0,
            sc.base0,
            sc.g_C,
            np.asarray(sc.csp).reshape(-1),
            sc.lam,
            sc.load,
            np.asarray(sc.ee_ref_p).reshape(n + 1, -1),
            ref_R,
            tpc_on=bool(sc.tpc_on),
            task_gain=sc.task_gain,
            joint_suffixes=sc.cfg.suffixes,
            ee_suffixes=[e.suffix for e in sc.cfg.end_effectors],
            margin_threshold=getattr(sc, "margin_threshold", 0.0),
            brake=brake,
            continue_on_fault=getattr(sc, "continue_on_fault", False),
            no_timing=no_timing,
            task_relax_weight=getattr(sc, "task_relax_weight", 0.0),
            posture=getattr(sc, "posture", None),
            posture_weight=getattr(sc, "posture_weight", 0.0),
            limit_weight=getattr(sc, "limit_weight", 0.0),
        )
