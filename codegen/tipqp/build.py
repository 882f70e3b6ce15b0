"""`tipqp build`: compile runtime/ + a generated folder into libtipqp_<robot>.so with CMake."""

from __future__ import annotations

import fcntl
import os
import shutil
import subprocess
from pathlib import Path

from tipqp.errors import TipqpError
from tipqp.paths import repo_root

_TAIL_LINES = 40  # enough compiler/cmake output to see the first error


def _run(cmd: list[str], what: str, where: Path) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-_TAIL_LINES:])
        raise TipqpError(where, found=f"{what} failed (exit {proc.returncode}):\n{tail}",
                         hint="command: " + " ".join(cmd))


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
    configure = ["cmake", "-S", str(source), "-B", str(build_dir),
                 f"-DTIPQP_GENERATED_DIR={generated_dir}", f"-DTIPQP_ROBOT={robot}",
                 f"-DTIPQP_SANITIZE={'ON' if sanitize else 'OFF'}"]
    jobs = str(max(1, min(os.cpu_count() or 1, 8)))
    build_dir.mkdir(parents=True, exist_ok=True)
    # Concurrent `tipqp run`s share this build folder: one configures and builds, the others wait.
    with open(build_dir / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        _run(configure, "cmake configure", generated_dir)
        _run(["cmake", "--build", str(build_dir), "-j", jobs], "compiling the runtime", generated_dir)
    lib = build_dir / f"libtipqp_{robot}.so"
    if not lib.is_file():
        raise TipqpError(build_dir, expected=f"libtipqp_{robot}.so after the build", found="no library")
    return lib
