"""`tipqp build`: compile runtime/ + a generated folder into libtipqp_<robot>.so with CMake."""

from __future__ import annotations

from pathlib import Path

from .cmake_build import cmake_build, parallel_jobs
from .errors import TipqpError
from .generate.manifest import read_manifest
from .osqp_sources import osqp_sources
from .paths import repo_root


def generated_sources(generated_dir: Path, robot: str) -> tuple[list[str], list[str]]:
    """(CasADi-side, OSQP-side) C files to compile, as absolute paths.

    Taken from the manifest's file list, never from a directory listing: a .c file dropped into
    generated/<robot>/ must not be linked into the library (and run its constructors). A folder
    without a manifest (the toy model of the tests) names its files by the generator's rule.
    OSQP's own sources come from the installed package, checked against the manifest's sums
    (osqp_sources.py); only the robot's workspace comes from the folder.
    """
    generated_dir = Path(generated_dir).resolve()
    man = read_manifest(generated_dir / "manifest.json")
    if man and isinstance(man.get("files"), dict):
        files = sorted(man["files"])
    else:
        files = [f"tipqp_{robot}_casadi.c", "functions.c", f"osqp/tipqp_{robot}_workspace.c"]
    casadi = [f for f in files if "/" not in f and f.endswith(".c")]
    workspace = [f for f in files if f.startswith("osqp/") and f.count("/") == 1 and f.endswith("workspace.c")]
    if not casadi or not workspace:
        raise TipqpError(
            generated_dir,
            "files",
            "generated CasADi C sources and an OSQP workspace",
            f"{len(casadi)} CasADi, {len(workspace)} workspace files",
        )
    solver, _ = osqp_sources(generated_dir)
    out = ([str(generated_dir / f) for f in casadi], solver + [str(generated_dir / f) for f in workspace])
    _check_cmake_list(generated_dir, out[0] + out[1])
    return out


def osqp_include_dirs(generated_dir: Path) -> list[str]:
    """The folders OSQP's headers are found in: the generated osqp/ and the staged sources' inc/."""
    dirs = osqp_sources(Path(generated_dir).resolve())[1]
    _check_cmake_list(generated_dir, dirs)
    return dirs


def _check_cmake_list(generated_dir: Path, paths: list[str]) -> None:
    # CMake splits list arguments at ';'
    bad = [f for f in paths if ";" in f]
    if bad:
        raise TipqpError(generated_dir, None, "a path without ';' (CMake's list separator)", bad[0])


def build_runtime(generated_dir, build_dir, robot: str, sanitize: bool = False) -> Path:
    """Configure and build; returns the path of libtipqp_<robot>.so. Raises TipqpError on failure."""
    generated_dir = Path(generated_dir).resolve()
    build_dir = Path(build_dir).resolve()
    if not (generated_dir / "robot.h").is_file():
        raise TipqpError(
            generated_dir,
            expected="a generated folder with robot.h",
            found="no robot.h",
            hint="run `tipqp generate` first",
        )
    source = repo_root() / "runtime"
    casadi_sources, osqp_files = generated_sources(generated_dir, robot)
    # Concurrent `tipqp run`s share this build folder: one configures and builds, the others wait.
    cmake_build(
        source,
        build_dir,
        [
            f"-DTIPQP_GENERATED_DIR={generated_dir}",
            f"-DTIPQP_ROBOT={robot}",
            f"-DTIPQP_SANITIZE={'ON' if sanitize else 'OFF'}",
            "-DTIPQP_CASADI_SOURCES=" + ";".join(casadi_sources),
            "-DTIPQP_OSQP_SOURCES=" + ";".join(osqp_files),
            "-DTIPQP_OSQP_INCLUDE_DIRS=" + ";".join(osqp_include_dirs(generated_dir)),
        ],
        what="the runtime",
        where=generated_dir,
        jobs=parallel_jobs(),
    )
    lib = build_dir / f"libtipqp_{robot}.so"
    if not lib.is_file():
        raise TipqpError(build_dir, expected=f"libtipqp_{robot}.so after the build", found="no library")
    return lib
