"""Issue 11: generated code is byte-identical whatever kernel, SIMD path or libm variant the CPU gets.

Each run below regenerates the shipped robots in a fresh process whose numerical libraries are
forced onto another code path, and compares every byte with the committed generated/ folders:
* OpenBLAS kernels: OPENBLAS_CORETYPE set to each core type this CPU can run (at least three);
* numpy's SIMD dispatch: every dispatchable feature disabled (NPY_DISABLE_CPU_FEATURES);
* glibc's libm: its FMA/AVX2 variants of sin/cos masked (GLIBC_TUNABLES), which give other last
  bits on about 0.1 % of arguments;
* one thread for OpenBLAS (thread count changes the order of its sums).
"""

from __future__ import annotations

import filecmp
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tipqp.paths import repo_root

ROBOTS = ("omms", "mecanum6", "tiago_dual")

# OpenBLAS core type -> the /proc/cpuinfo flags its kernels need
_CORETYPES = {
    "Prescott": ("sse3",),
    "Nehalem": ("sse4_2",),
    "Sandybridge": ("avx",),
    "Haswell": ("avx2", "fma"),
    "SkylakeX": ("avx512f", "avx512bw", "avx512vl", "avx512dq"),
}


def _cpu_flags() -> set[str]:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return set()
    for line in text.splitlines():
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    return set()


def supported_coretypes() -> list[str]:
    flags = _cpu_flags()
    # "sse3" is reported as "pni" by Linux
    flags |= {"sse3"} if "pni" in flags else set()
    return [name for name, need in _CORETYPES.items() if all(f in flags for f in need)]


def _numpy_dispatch_features() -> str:
    """Every SIMD feature numpy dispatches to at run time and this CPU has (not the baseline)."""
    from numpy._core import _multiarray_umath as mu

    have = mu.__cpu_features__
    baseline = set(mu.__cpu_baseline__)
    return " ".join(sorted(f for f in mu.__cpu_dispatch__ if have.get(f) and f not in baseline))


def _variants() -> dict[str, dict[str, str]]:
    out = {f"OPENBLAS_CORETYPE={c}": {"OPENBLAS_CORETYPE": c} for c in supported_coretypes()}
    out["NPY_DISABLE_CPU_FEATURES"] = {"NPY_DISABLE_CPU_FEATURES": _numpy_dispatch_features()}
    out["libm without FMA/AVX2"] = {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX"}
    out["OPENBLAS_NUM_THREADS=1"] = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    return out


def _tree(d: Path) -> list[str]:
    return sorted(p.relative_to(d).as_posix() for p in d.rglob("*") if p.is_file())


def test_enough_core_types_to_compare():
    assert len(supported_coretypes()) >= 3, f"this CPU runs only {supported_coretypes()}"


@pytest.mark.parametrize("name", list(_variants()))
def test_generation_is_byte_identical_under(name, tmp_path):
    env = dict(os.environ)
    env.update(_variants()[name])
    out = tmp_path / "gen"
    subprocess.run(
        [sys.executable, "-m", "tipqp", "generate", "--all", "--force", "--out", str(out)],
        env=env,
        check=True,
        capture_output=True,
        text=True,
    )
    for robot in ROBOTS:
        committed = repo_root() / "generated" / robot
        assert _tree(out / robot) == _tree(committed)
        differ = [f for f in _tree(committed) if not filecmp.cmp(out / robot / f, committed / f, shallow=False)]
        assert differ == [], f"{robot} under {name}: {differ}"


def test_the_variants_do_change_numpy(tmp_path):
    """The environment variables reach the libraries: the pseudo-inverse the generator used to take
    of the OMMS wheel rows (np.linalg.pinv) comes out with other last bits under another OpenBLAS
    kernel, so the identity above is not vacuous."""
    code = (
        "import numpy as np; a = np.radians([90.0, 210.0, 330.0]); "
        "t = np.stack([-np.sin(a), np.cos(a)], 1); M = -np.hstack([t, np.full((3, 1), 0.2)]) / 0.05; "
        "print(np.linalg.pinv(M).tobytes().hex())"
    )
    results = set()
    for c in supported_coretypes():
        env = dict(os.environ, OPENBLAS_CORETYPE=c)
        results.add(
            subprocess.run(
                [sys.executable, "-c", code], env=env, check=True, capture_output=True, text=True
            ).stdout.strip()
        )
    assert len(results) >= 2, f"all of {supported_coretypes()} gave the same bits"


def test_model_arithmetic_is_exact():
    """tipqp.model.exact: the correctly rounded results, independent of numpy."""
    from fractions import Fraction

    from tipqp.model import exact

    assert exact.sin_cos_deg(90.0) == (1.0, 0.0)
    assert exact.sin_cos_deg(210.0) == (-0.5, -np.sqrt(0.75))
    assert exact.sin_cos_deg(45.0) == (np.sqrt(0.5), np.sqrt(0.5))
    A = exact.fractions([[1.0, 2.0, 0.5], [0.0, 1.0, 3.0], [1.0, 0.0, 1.0], [2.0, 1.0, 0.0]])
    X = exact.least_squares(A)
    # pinv(A) A = I exactly, in rational arithmetic
    assert exact.matmul(X, A) == [[Fraction(int(i == j)) for j in range(3)] for i in range(3)]
    np.testing.assert_allclose(np.array(exact.to_floats(X)), np.linalg.pinv(np.array(exact.to_floats(A))), rtol=1e-14)
    with pytest.raises(exact.SingularError):
        exact.least_squares(exact.fractions([[1.0, 2.0], [2.0, 4.0]]))
