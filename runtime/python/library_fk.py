"""The generated forward kinematics, called through the compiled planner library.

`tipqp run` with the compiled planner anchors the scenario's task at the start pose with this,
so it needs only generated/<robot>/ and the built library, not the symbolic model (whose
exporter run is slow and writes scratch files). The library exports the CasADi function
`tipqp_<robot>_fk` and its `_fk_work` (runtime/include/tipqp/tools.h); both are stateless.
"""

from __future__ import annotations

import ctypes as C
from pathlib import Path

import numpy as np

from ..errors import TipqpError

_c_double_p = C.POINTER(C.c_double)
_casadi_int = C.c_longlong  # the generator's casadi_int (docs/architecture.md)


class LibraryFk:
    """fk(q) -> (ee_p (nee, 3), ee_R (nee, 3, 3)) in C, the layout of SymbolicModel.fk."""

    def __init__(self, lib_path: str | Path, robot: str, nq: int, nee: int):
        self.path = Path(lib_path)
        lib = C.CDLL(str(self.path))
        name = f"tipqp_{robot}_fk"
        try:
            self._fn = getattr(lib, name)
            work = getattr(lib, name + "_work")
        except AttributeError:
            raise TipqpError(
                self.path,
                name,
                "the generated fk exported by the library",
                "no such symbol (a library built before it was exported)",
                hint="run `tipqp build`",
            ) from None
        self._fn.restype = C.c_int
        work.restype = C.c_int
        sz = [_casadi_int() for _ in range(4)]
        if work(*(C.byref(s) for s in sz)) != 0:
            raise RuntimeError(f"{self.path}: {name}_work failed")
        sz_arg, sz_res, sz_iw, sz_w = (int(s.value) for s in sz)
        if sz_arg < 1 or sz_res < 2:
            raise RuntimeError(f"{self.path}: {name} takes {sz_arg} inputs and {sz_res} outputs, expected 1 and 2")
        self.nq, self.nee = nq, nee
        self._arg = (_c_double_p * sz_arg)()
        self._res = (_c_double_p * sz_res)()
        self._iw = (_casadi_int * max(1, sz_iw))()
        self._w = (C.c_double * max(1, sz_w))()
        self._lib = lib  # keeps the library loaded while the function pointers are used

    def __call__(self, q) -> tuple[np.ndarray, np.ndarray]:
        q = np.ascontiguousarray(q, dtype=np.float64)
        if q.shape != (self.nq,):
            raise ValueError(f"fk: q must have shape ({self.nq},), found {q.shape}")
        p = np.zeros(3 * self.nee)
        R = np.zeros(9 * self.nee)
        self._arg[0] = q.ctypes.data_as(_c_double_p)
        self._res[0] = p.ctypes.data_as(_c_double_p)
        self._res[1] = R.ctypes.data_as(_c_double_p)
        if self._fn(self._arg, self._res, self._iw, self._w, 0) != 0:
            raise RuntimeError(f"{self.path}: tipqp fk failed")
        # ee_R is column-major per end-effector
        return p.reshape(self.nee, 3), R.reshape(self.nee, 3, 3).transpose(0, 2, 1)
