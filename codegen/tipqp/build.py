"""`tipqp build`: compile runtime/ + a generated folder into libtipqp_<robot>.so with CMake."""

from __future__ import annotations

import fcntl
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from tipqp.errors import TipqpError
from tipqp.generate.manifest import read_manifest
from tipqp.paths import log_dir, repo_root

# what a compiler or CMake error line looks like ("file.c:12:3: error: ...", "CMake Error at ...")
# (a source file may be called error.c, so the word alone is not enough)
_ERROR_LINES = (re.compile(r": (fatal )?error: "), re.compile(r"CMake Error"), re.compile(r"\*\*\* .*Error \d+"))


def _first_error(output: str) -> str:
    lines = [ln.strip() for ln in output.splitlines() if ln.strip()]
    for pattern in _ERROR_LINES:
        hits = [ln for ln in lines if pattern.search(ln)]
        if hits:
            return hits[0][:300]
    return (lines[-1] if lines else "no output")[:300]


def _save_log(cmd: list[str], output: str, what: str) -> str:
    try:
        d = log_dir()
        d.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=re.sub(r"[^a-z0-9]+", "-", what.lower()) + "-", suffix=".log", dir=d)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write("$ " + " ".join(cmd) + "\n" + output)
    except OSError as exc:
        return f"the full output could not be saved ({exc.strerror or exc})"
    return f"full output in {name}"


def run_tool(cmd: list[str], what: str, where: Path) -> None:
    """Run a build tool; on failure one line (its first error) and the full output in a log file."""
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        output = proc.stdout + proc.stderr
        raise TipqpError(where, found=f"{what} failed (exit {proc.returncode}): {_first_error(output)}",
                         hint=_save_log(cmd, output, what))


def generated_sources(generated_dir: Path, robot: str) -> tuple[list[str], list[str]]:
    """(CasADi-side, OSQP-side) C files to compile, as absolute paths.

    Taken from the manifest's file list, never from a directory listing: a .c file dropped into
    generated/<robot>/ must not be linked into the library (and run its constructors). A folder
    without a manifest (the toy model of the tests) names its files by the generator's rule.
    """
    man = read_manifest(generated_dir / "manifest.json")
    if man and isinstance(man.get("files"), dict):
        files = sorted(man["files"])
    else:
        files = [f"tipqp_{robot}_casadi.c", "functions.c", f"osqp/tipqp_{robot}_workspace.c"]
        files += sorted(f"osqp/src/{p.name}" for p in (generated_dir / "osqp" / "src").glob("*.c"))
    casadi = [f for f in files if "/" not in f and f.endswith(".c")]
    osqp = [f for f in files if f.startswith("osqp/src/") and f.endswith(".c")]
    osqp += [f for f in files if f.startswith("osqp/") and f.count("/") == 1 and f.endswith("workspace.c")]
    out = ([str(generated_dir / f) for f in casadi], [str(generated_dir / f) for f in osqp])
    # CMake splits list arguments at ';'
    bad = [f for f in out[0] + out[1] if ";" in f]
    if bad:
        raise TipqpError(generated_dir, None, "a path without ';' (CMake's list separator)", bad[0])
    if not out[0] or not out[1]:
        raise TipqpError(generated_dir, "files", "generated CasADi and OSQP C sources", f"{len(out[0])} CasADi, {len(out[1])} OSQP files")
    return out


def build_runtime(generated_dir, build_dir, robot: str, sanitize: bool = False) -> Path:
    """Configure and build; returns the path of libtipqp_<robot>.so. Raises TipqpError on failure."""
    generated_dir = Path(generated_dir).resolve()
    build_dir = Path(build_dir).resolve()
    if shutil.which("cmake") is None:
        raise TipqpError(None, found="cmake not found on PATH", hint="install cmake >= 3.16 and a C compiler")
    if not (generated_dir / "robot.h").is_file():
        raise TipqpError(generated_dir, expected="a generated folder with robot.h",
                         found="no robot.h", hint="run `tipqp generate` first")
    source = repo_root() / "runtime"
    casadi_sources, osqp_sources = generated_sources(generated_dir, robot)
    configure = ["cmake", "-S", str(source), "-B", str(build_dir),
                 f"-DTIPQP_GENERATED_DIR={generated_dir}", f"-DTIPQP_ROBOT={robot}",
                 f"-DTIPQP_SANITIZE={'ON' if sanitize else 'OFF'}",
                 "-DTIPQP_CASADI_SOURCES=" + ";".join(casadi_sources),
                 "-DTIPQP_OSQP_SOURCES=" + ";".join(osqp_sources)]
    jobs = str(max(1, min(os.cpu_count() or 1, 8)))
    build_dir.mkdir(parents=True, exist_ok=True)
    # Concurrent `tipqp run`s share this build folder: one configures and builds, the others wait.
    with open(build_dir / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        run_tool(configure, "cmake configure", generated_dir)
        run_tool(["cmake", "--build", str(build_dir), "-j", jobs], "compiling the runtime", generated_dir)
    lib = build_dir / f"libtipqp_{robot}.so"
    if not lib.is_file():
        raise TipqpError(build_dir, expected=f"libtipqp_{robot}.so after the build", found="no library")
    return lib
