"""The DAQP backend (runtime/src/qp_daqp.c) as a shared library of its own, loaded with ctypes:
built by the tests and the DAQP bench against the DAQP that .ci/build-daqp put in .build/daqp/."""

from __future__ import annotations

import ctypes
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import TipqpError
from ..paths import repo_root

# qp_daqp.h's tipqp_daqp_status, in its order
STATUS_NAMES = (
    "OPTIMAL",
    "INFEASIBLE",
    "CYCLING",
    "UNBOUNDED",
    "ITER_LIMIT",
    "NONCONVEX",
    "OVERDETERMINED",
    "INEXACT",
    "OTHER",
    "BAD_ARGUMENT",
)
STATUS = {name: i for i, name in enumerate(STATUS_NAMES)}
C_FLAGS = ["-std=c99", "-O2", "-fPIC", "-Wall", "-Wextra", "-Werror"]


def daqp_dir() -> Path:
    """The DAQP build of .ci/build-daqp (include/, lib/libdaqp.a); one error line when absent."""
    d = repo_root() / ".build" / "daqp"
    if not (d / "lib" / "libdaqp.a").is_file() or not (d / "include" / "api.h").is_file():
        raise TipqpError(d, None, "lib/libdaqp.a and include/api.h", "no DAQP build", hint="run `bash .ci/build-daqp`")
    return d


def build_backend_lib(out_dir: Path, cc: str = "cc", extra_flags: tuple[str, ...] = ()) -> Path:
    """qp_daqp.c (the runtime's flags) + libdaqp.a -> out_dir/libtipqp_daqp.so."""
    d = daqp_dir()
    src = repo_root() / "runtime" / "src"
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    lib = out_dir / "libtipqp_daqp.so"
    cmd = [cc, *C_FLAGS, *extra_flags, "-DTIPQP_HAVE_DAQP", f"-I{src}", "-isystem", str(d / "include"), "-shared"]
    cmd += [str(src / "qp_daqp.c"), str(d / "lib" / "libdaqp.a"), "-lm", "-o", str(lib)]
    subprocess.run(cmd, check=True)
    return lib


def build_driver(out_dir: Path, cc: str = "cc", sanitize: bool = False) -> Path:
    """runtime/bench/daqp_driver.c + qp_daqp.c + libdaqp.a, heap calls wrapped for counting.
    sanitize: AddressSanitizer + UBSan, with DAQP compiled from its sources too (an access of
    DAQP's past the carved arrays is then caught, not only the backend's)."""
    d = daqp_dir()
    rt = repo_root() / "runtime"
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    exe = out_dir / "tipqp_daqp_driver"
    wrap = "-Wl," + ",".join(f"--wrap={f}" for f in ("malloc", "calloc", "realloc", "free"))
    flags = [*C_FLAGS, "-g"]
    daqp = [str(d / "lib" / "libdaqp.a")]
    if sanitize:
        flags += ["-O1", "-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-fno-sanitize-recover=undefined"]
        daqp = sorted(str(p) for p in (d / "src").glob("*.c"))
        if not daqp:
            raise TipqpError(d / "src", None, "DAQP's C files", "none", hint="run `bash .ci/build-daqp`")
        # DAQP's own files keep their own warnings (not ours to fix): build them apart, without -Werror
        objs = []
        for c in daqp:
            o = out_dir / (Path(c).stem + ".o")
            san = [f for f in flags if f not in ("-Wall", "-Wextra", "-Werror")]
            subprocess.run([cc, *san, "-isystem", str(d / "include"), "-c", c, "-o", str(o)], check=True)
            objs.append(str(o))
        daqp = objs
    cmd = [cc, *flags, "-DTIPQP_HAVE_DAQP", f"-I{rt / 'src'}", "-isystem", str(d / "include")]
    cmd += [str(rt / "bench" / "daqp_driver.c"), str(rt / "src" / "qp_daqp.c"), *daqp]
    cmd += [wrap, "-lm", "-o", str(exe)]
    subprocess.run(cmd, check=True)
    return exe


def write_qps(path: Path, qps) -> None:
    """The driver's QPS.bin from DaqpQP-like objects of equal dimensions (H, f, A, lo, hi, eq, ms)."""
    n, m, ms = qps[0].H.shape[0], len(qps[0].lo), qps[0].ms
    parts = [np.array([n, m, ms, len(qps)], dtype="<i4").tobytes()]
    for q in qps:
        if (q.H.shape[0], len(q.lo), q.ms) != (n, m, ms):
            raise ValueError("write_qps: the QPs differ in their dimensions")
        vals = [q.H.ravel(), q.f, q.A.ravel(), q.lo, q.hi, np.asarray(q.eq, dtype=float)]
        parts.append(np.concatenate(vals).astype("<f8").tobytes())
    Path(path).write_bytes(b"".join(parts))


@dataclass
class DriverRun:
    status: np.ndarray
    iter: np.ndarray
    n_active: np.ndarray
    median_ns: np.ndarray
    x: np.ndarray
    allocs: int


def run_driver(exe: Path, qps_file: Path, mode: str, reps: int, prefix: tuple[str, ...] = ()) -> DriverRun:
    """Runs the driver (prefix: e.g. valgrind's command line) and parses its output."""
    out = subprocess.run(
        [*prefix, str(exe), str(qps_file), mode, str(reps)], check=True, capture_output=True, text=True
    )
    lines = out.stdout.split("\n")
    rows = np.array(
        [[int(v) for v in ln.split()] for ln in lines if ln and not ln.startswith("allocs")], dtype=np.int64
    )
    allocs = int(next(ln for ln in lines if ln.startswith("allocs")).split()[1])
    n = int(np.frombuffer(Path(qps_file).read_bytes()[:4], dtype="<i4")[0])
    x = np.fromfile(f"{qps_file}.x", dtype="<f8").reshape(len(rows), n)
    return DriverRun(rows[:, 1], rows[:, 2], rows[:, 3], rows[:, 4], x, allocs)


class Settings(ctypes.Structure):
    _fields_ = [("primal_tol", ctypes.c_double), ("dual_tol", ctypes.c_double), ("iter_limit", ctypes.c_int)]


class Data(ctypes.Structure):
    _fields_ = [
        ("H", ctypes.POINTER(ctypes.c_double)),
        ("f", ctypes.POINTER(ctypes.c_double)),
        ("A", ctypes.POINTER(ctypes.c_double)),
        ("lo", ctypes.POINTER(ctypes.c_double)),
        ("hi", ctypes.POINTER(ctypes.c_double)),
        ("eq", ctypes.POINTER(ctypes.c_ubyte)),
    ]


class Info(ctypes.Structure):
    _fields_ = [("exitflag", ctypes.c_int), ("iter", ctypes.c_int), ("n_active", ctypes.c_int), ("warm", ctypes.c_int)]


def load(lib_path: Path) -> ctypes.CDLL:
    lib = ctypes.CDLL(str(lib_path))
    lib.tipqp_daqp_size.restype = ctypes.c_size_t
    lib.tipqp_daqp_size.argtypes = [ctypes.c_int] * 3
    lib.tipqp_daqp_assign.restype = ctypes.c_void_p
    lib.tipqp_daqp_assign.argtypes = [ctypes.c_void_p, ctypes.c_size_t, *[ctypes.c_int] * 3, ctypes.POINTER(Settings)]
    lib.tipqp_daqp_arrays.restype = Data
    lib.tipqp_daqp_arrays.argtypes = [ctypes.c_void_p]
    lib.tipqp_daqp_reset.argtypes = [ctypes.c_void_p]
    lib.tipqp_daqp_solve.restype = ctypes.c_int
    lib.tipqp_daqp_solve.argtypes = [
        ctypes.c_void_p,
        ctypes.c_int,
        ctypes.c_void_p,
        ctypes.c_void_p,
        ctypes.POINTER(Info),
    ]
    lib.tipqp_daqp_default_settings.argtypes = [ctypes.POINTER(Settings)]
    lib.tipqp_daqp_status_str.restype = ctypes.c_char_p
    lib.tipqp_daqp_status_str.argtypes = [ctypes.c_int]
    return lib


@dataclass
class Solution:
    status: int
    x: np.ndarray
    lam: np.ndarray
    iter: int
    n_active: int
    warm: bool
    exitflag: int


class Backend:
    """One workspace of the backend in a caller-owned buffer (as the runtime's block will hold it)."""

    def __init__(self, lib: ctypes.CDLL, n: int, m: int, ms: int, settings: dict | None = None, offset: int = 0):
        """offset: bytes between the buffer's start and the block given to assign (its alignment)."""
        self.lib, self.n, self.m, self.ms = lib, n, m, ms
        self.size = int(lib.tipqp_daqp_size(n, m, ms))
        if self.size == 0:
            raise ValueError(f"tipqp_daqp_size refused n={n}, m={m}, ms={ms}")
        s = Settings()
        lib.tipqp_daqp_default_settings(ctypes.byref(s))
        for k, v in (settings or {}).items():
            setattr(s, k, v)
        self.buf = ctypes.create_string_buffer(self.size + offset)
        self.ws = lib.tipqp_daqp_assign(ctypes.byref(self.buf, offset), self.size, n, m, ms, ctypes.byref(s))
        if not self.ws:
            raise ValueError("tipqp_daqp_assign refused the block or the settings")
        d = lib.tipqp_daqp_arrays(self.ws)
        g = m - ms
        self.H = np.ctypeslib.as_array(d.H, (n, n))
        self.f = np.ctypeslib.as_array(d.f, (n,))
        self.A = np.ctypeslib.as_array(d.A, (g, n)) if g else np.zeros((0, n))
        self.lo = np.ctypeslib.as_array(d.lo, (m,))
        self.hi = np.ctypeslib.as_array(d.hi, (m,))
        self.eq = np.ctypeslib.as_array(d.eq, (m,))

    def load(self, H, f, A, lo, hi, eq) -> None:
        self.H[:], self.f[:], self.lo[:], self.hi[:] = H, f, lo, hi
        if self.m > self.ms:
            self.A[:] = A
        self.eq[:] = np.asarray(eq, dtype=np.uint8)

    def solve(self, warm: bool) -> Solution:
        x, lam, info = np.zeros(self.n), np.zeros(self.m), Info()
        st = self.lib.tipqp_daqp_solve(
            self.ws, int(warm), x.ctypes.data_as(ctypes.c_void_p), lam.ctypes.data_as(ctypes.c_void_p), info
        )
        return Solution(st, x, lam, info.iter, info.n_active, bool(info.warm), info.exitflag)

    def reset(self) -> None:
        self.lib.tipqp_daqp_reset(self.ws)
