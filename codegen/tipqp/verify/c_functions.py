"""Call the generated CasADi C functions directly (ctypes), to compare them with CasADi itself."""

from __future__ import annotations

import ctypes
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import TipqpError
from ..generate.manifest import sha256_file

c_double_p = ctypes.POINTER(ctypes.c_double)


def compile_generated(generated: Path, build: Path, robot: str) -> Path:
    """Compile tipqp_<robot>_casadi.c alone (C99, -Wall -Wextra -Werror) into a shared library."""
    src = generated / f"tipqp_{robot}_casadi.c"
    if not src.is_file():
        raise TipqpError(src, None, "generated CasADi code", "no such file", hint="run `tipqp generate`")
    build.mkdir(parents=True, exist_ok=True)
    lib = build / f"libtipqp_{robot}_casadi_{sha256_file(src)[:12]}.so"
    if not lib.exists():
        tmp = lib.with_suffix(".tmp.so")
        subprocess.run(
            [
                "cc",
                "-std=c99",
                "-Wall",
                "-Wextra",
                "-Werror",
                "-O1",
                "-fPIC",
                "-shared",
                str(src),
                "-o",
                str(tmp),
                "-lm",
            ],
            check=True,
        )
        tmp.rename(lib)
    return lib


class CFunction:
    """One generated function called with CasADi's calling convention."""

    def __init__(self, lib: ctypes.CDLL, f: ca.Function):
        self.f = f
        self.fn = getattr(lib, f.name())
        self.fn.restype = ctypes.c_int
        self.arg = (c_double_p * f.sz_arg())()
        self.res = (c_double_p * f.sz_res())()
        self.iw = (ctypes.c_longlong * max(1, f.sz_iw()))()
        self.w = (ctypes.c_double * max(1, f.sz_w()))()
        # The generated sparsity must be CasADi's: compare the compressed patterns.
        sp_out = getattr(lib, f.name() + "_sparsity_out")
        sp_out.restype = ctypes.POINTER(ctypes.c_longlong)
        self.patterns_equal = all(
            self._pattern(sp_out, i) == self._casadi_pattern(f.sparsity_out(i)) for i in range(f.n_out())
        )

    @staticmethod
    def _casadi_pattern(s: ca.Sparsity) -> list[int]:
        return [s.size1(), s.size2()] + list(s.colind()) + list(s.row())

    @staticmethod
    def _pattern(fn, i) -> list[int]:
        p = fn(i)
        nrow, ncol = p[0], p[1]
        if p[2] == 1:  # CasADi's short form {nrow, ncol, 1} for a dense pattern
            return [nrow, ncol] + [k * nrow for k in range(ncol + 1)] + list(range(nrow)) * ncol
        colind = [p[2 + k] for k in range(ncol + 1)]
        nnz = colind[-1]
        return [nrow, ncol] + colind + [p[3 + ncol + k] for k in range(nnz)]

    def __call__(self, *inputs) -> list[np.ndarray]:
        f = self.f
        bufs = [np.ascontiguousarray(np.asarray(x, dtype=float).ravel(order="F")) for x in inputs]
        for i, b in enumerate(bufs):
            self.arg[i] = b.ctypes.data_as(c_double_p)
        outs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        for i, o in enumerate(outs):
            self.res[i] = o.ctypes.data_as(c_double_p)
        rc = self.fn(self.arg, self.res, self.iw, self.w, 0)
        if rc != 0:
            raise RuntimeError(f"{f.name()} returned {rc}")
        return outs


def casadi_nonzeros(f: ca.Function, *inputs) -> list[np.ndarray]:
    return [np.array(o.nonzeros(), dtype=float) for o in f.call([ca.DM(np.asarray(x, float)) for x in inputs])]
