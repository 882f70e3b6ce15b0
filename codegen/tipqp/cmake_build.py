"""Configure and build a CMake project, once per build folder, the way every tipqp build does.

The runtime library, the C bench, the Pinocchio->CasADi exporter and the Pinocchio bench are
all built here: under a lock on the build folder (concurrent runs share it: one builds, the
others wait), a build tool's failure reported as its first error line with the full output
saved to a log file, and, for a tool compiled once per install, skipped while a stamp of
what it was built from still matches.
"""

from __future__ import annotations

import fcntl
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from .errors import TipqpError
from .paths import log_dir

# what a compiler or CMake error line looks like ("file.c:12:3: error: ...", "CMake Error at ...")
# (a source file may be called error.c, so the word alone is not enough)
_ERROR_LINES = (re.compile(r": (fatal )?error: "), re.compile(r"CMake Error"), re.compile(r"\*\*\* .*Error \d+"))


def first_error(output: str) -> str:
    """The first line of a build tool's output that looks like an error (else its last line).

    CMake writes a message(FATAL_ERROR) as "CMake Error at FILE:LINE (message):" and the text on the
    indented lines after it (then a blank line or its call stack): the text is what names the
    cause, so it is joined to that line."""
    raw = output.splitlines()
    for pattern in _ERROR_LINES:
        hits = [i for i, ln in enumerate(raw) if pattern.search(ln)]
        if hits:
            i = hits[0]
            text = raw[i].strip()
            if text.endswith("(message):"):
                more = []
                for ln in raw[i + 1 :]:
                    if ln.strip() and ln[:1].isspace():
                        more.append(ln.strip())
                    elif more or ln.strip():  # a blank or unindented line ends the message
                        break
                text = " ".join([text, *more])
            return text[:300]
    lines = [ln.strip() for ln in raw if ln.strip()]
    return (lines[-1] if lines else "no output")[:300]


def save_log(cmd: list[str], output: str, what: str, whose: str = "") -> str:
    """Keep a tool's full output under log_dir(); returns the hint that names the file
    ("full <whose> output in ...")."""
    try:
        d = log_dir()
        d.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=re.sub(r"[^a-z0-9]+", "-", what.lower()) + "-", suffix=".log", dir=d)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write("$ " + " ".join(cmd) + "\n" + output)
    except OSError as exc:
        return f"the full {whose + ' ' if whose else ''}output could not be saved ({exc.strerror or exc})"
    return f"full {whose + ' ' if whose else ''}output in {name}"


def run_tool(cmd: list[str], what: str, where: Path | None, error=TipqpError) -> None:
    """Run a build tool; on failure one line (its first error) and the full output in a log file."""
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        output = proc.stdout + proc.stderr
        raise error(
            where,
            found=f"{what} failed (exit {proc.returncode}): {first_error(output)}",
            hint=save_log(cmd, output, what),
        )


def parallel_jobs() -> int:
    return max(1, min(os.cpu_count() or 1, 8))


def cmake_build(
    source: Path,
    build: Path,
    configure_args: list[str],
    *,
    what: str,
    where: Path | None,
    target: str | None = None,
    jobs: int | None = None,
    stamp: str | None = None,
    product: Path | None = None,
    announce: str | None = None,
    error=TipqpError,
) -> None:
    """Configure `source` into `build` and build it (`target`, or all; `jobs` in parallel).

    what: "the runtime" -> the failure lines "cmake configure (the runtime) failed ..." and
    "compiling the runtime failed ...". where: the path a failure is reported against.
    stamp: a digest of everything the product depends on; with it (and `product`, the file
    the build makes), a build folder whose stamp file matches and holds the product is left
    alone. Without it CMake decides what is out of date. announce: printed to stderr before
    a stamped build actually starts (it takes minutes). error: the TipqpError subclass raised.
    """
    if shutil.which("cmake") is None:
        raise error(where, found="cmake not found on PATH", hint="install cmake >= 3.16 and a C/C++ compiler")
    build = Path(build)
    build.mkdir(parents=True, exist_ok=True)
    stamp_file = build / f"{product.name}.stamp" if stamp is not None and product is not None else None
    with open(build / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if stamp_file is not None and stamp is not None and product is not None:
            if product.is_file() and stamp_file.is_file() and stamp_file.read_text().strip() == stamp:
                return
            stamp_file.unlink(missing_ok=True)
            if announce:
                print(announce, file=sys.stderr, flush=True)
        run_tool(
            ["cmake", "-S", str(source), "-B", str(build), *configure_args], f"cmake configure ({what})", where, error
        )
        cmd = ["cmake", "--build", str(build)]
        if target:
            cmd += ["--target", target]
        if jobs:
            cmd += ["-j", str(jobs)]
        run_tool(cmd, f"compiling {what}", where, error)
        if stamp_file is not None and stamp is not None:
            stamp_file.write_text(stamp + "\n")


def wheel_cmake_dirs(error=TipqpError) -> tuple[Path, Path]:
    """(cmeel prefix holding Pinocchio's CMake config, casadi's CMake config dir) of the installed wheels."""
    pin_spec = importlib.util.find_spec("pinocchio")
    casadi_spec = importlib.util.find_spec("casadi")
    if pin_spec is None or casadi_spec is None or pin_spec.origin is None or not casadi_spec.submodule_search_locations:
        raise error(None, found="the pin and casadi wheels must be installed (pip install pin casadi)")
    # The wheel installs the Python package inside the prefix: <prefix>/lib/pythonX.Y/site-packages/pinocchio.
    prefix = next(
        (
            p
            for p in Path(pin_spec.origin).resolve().parents
            if (p / "lib" / "cmake" / "pinocchio" / "pinocchioConfig.cmake").is_file()
        ),
        None,
    )
    casadi_cmake = Path(next(iter(casadi_spec.submodule_search_locations))) / "cmake"
    if prefix is None or not (casadi_cmake / "casadi-config.cmake").is_file():
        raise error(
            None,
            found="cannot find the CMake configs shipped in the pin/casadi wheels",
            hint=f"looked near {pin_spec.origin} and in {casadi_cmake}",
        )
    return prefix, casadi_cmake
