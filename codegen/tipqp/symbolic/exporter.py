"""Pinocchio's rigid-body algorithms as CasADi Functions, via the C++ exporter.

The PyPI `pin` wheel has no `pinocchio.casadi` module, so codegen/exporter/ (C++) runs
Pinocchio on casadi::SX and saves the graphs. It is compiled once per install against the
pin and casadi wheels (a few minutes) and reused until its sources or the wheels change.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import signal
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

from ..cmake_build import cmake_build, save_log, wheel_cmake_dirs
from ..errors import TipqpError
from ..paths import build_dir as _project_build_dir

SOURCE_DIR = Path(__file__).resolve().parents[2] / "exporter"
SOURCES = ("CMakeLists.txt", "export_rigid_body.cpp")
BINARY_NAME = "tipqp_exporter"
FUNCTIONS = ("rnea", "crba", "com", "frames", "jacobians", "bodies")


class ExporterError(TipqpError, RuntimeError):
    """The exporter could not be built or rejected its input."""


def _stamp(prefix: Path, casadi_cmake: Path) -> str:
    """Changes when the sources, the wheels or their location change (the binary has an absolute RPATH)."""
    h = hashlib.sha256()
    for name in SOURCES:
        h.update(name.encode() + b"\0" + (SOURCE_DIR / name).read_bytes() + b"\0")
    for dist in ("pin", "casadi"):
        h.update(f"{dist}={importlib.metadata.version(dist)}\0".encode())
    h.update(f"{prefix}\0{casadi_cmake}\0".encode())
    return h.hexdigest()


def exporter_binary(build_dir: Path | None = None) -> Path:
    """Path of the built exporter; compiles it first if missing or out of date."""
    build = Path(build_dir) if build_dir is not None else _project_build_dir() / "exporter"
    prefix, casadi_cmake = wheel_cmake_dirs(ExporterError)
    binary = build / BINARY_NAME
    # One target, no -j: compiling Pinocchio's templates on casadi::SX takes ~4 GiB per compiler.
    cmake_build(
        SOURCE_DIR,
        build,
        ["-DCMAKE_BUILD_TYPE=Release", f"-DCMAKE_PREFIX_PATH={prefix}", f"-Dcasadi_DIR={casadi_cmake}"],
        what="the Pinocchio->CasADi exporter",
        where=SOURCE_DIR,
        target=BINARY_NAME,
        stamp=_stamp(prefix, casadi_cmake),
        product=binary,
        error=ExporterError,
        announce=f"tipqp: compiling the Pinocchio->CasADi exporter into {build} "
        "(once per install; takes a few minutes and ~4 GiB of memory)",
    )
    return binary


def export_rigid_body(
    urdf: Path,
    frames: list[str],
    outdir: Path,
    *,
    build_dir: Path | None = None,
    locked: dict[str, float] | None = None,
) -> dict:
    """Run the exporter; return {name: casadi.Function for FUNCTIONS} plus "model_info" (dict).

    locked: URDF joints held at a value (Pinocchio's reduced model; their bodies merge into
    the parent). Written to outdir: <name>.casadi for each function and model_info.json.
    """
    for kind, names in (("frames", frames), ("joints.locked", list(locked or {}))):
        bad = [n for n in names if not n or any(c in n for c in "\t\n\r\0")]
        if bad:
            raise ExporterError(urdf, kind, "non-empty names without tabs, newlines or NUL", bad[0])
    binary = exporter_binary(build_dir)
    outdir = Path(outdir)
    with tempfile.TemporaryDirectory(prefix="tipqp-exporter-args-") as tmp:
        # Names go to the exporter as data, never as argv syntax: a joint named
        # "a=0.3,b" must lock exactly that joint (issue 12).
        frames_file = Path(tmp) / "frames.txt"
        frames_file.write_text("".join(f"{f}\n" for f in frames), encoding="utf-8")
        cmd = [str(binary), str(urdf), str(outdir), "--frames-file", str(frames_file)]
        if locked:
            lock_file = Path(tmp) / "locked.tsv"
            # repr() round-trips the double exactly; sorted for a deterministic file.
            lock_file.write_text(
                "".join(f"{name}\t{float(v)!r}\n" for name, v in sorted(locked.items())), encoding="utf-8"
            )
            cmd += ["--lock-file", str(lock_file)]
        proc = subprocess.run(cmd, capture_output=True, text=True, errors="replace")
    if proc.returncode < 0:
        sig = (
            signal.Signals(-proc.returncode).name
            if -proc.returncode in signal.valid_signals()
            else str(-proc.returncode)
        )
        why = {"SIGXFSZ": " (file size limit, ulimit -f)", "SIGKILL": " (out of memory?)"}.get(sig, "")
        raise ExporterError(urdf, found=f"exporter killed by {sig}{why}", hint=_save_output(proc))
    if proc.returncode != 0:
        raise ExporterError(
            urdf,
            found=f"exporter failed (exit {proc.returncode}): {_first_error_line(proc.stderr)}",
            hint=_save_output(proc),
        )
    result: dict = {name: ca.Function.load(str(outdir / f"{name}.casadi")) for name in FUNCTIONS}
    result["model_info"] = json.loads((outdir / "model_info.json").read_text())
    return result


def _first_error_line(stderr: str) -> str:
    """The exporter's own error line; urdfdom and Pinocchio print warnings before it."""
    lines = [ln.strip() for ln in stderr.splitlines() if ln.strip()]
    ours = [ln for ln in lines if ln.startswith("tipqp_exporter: error:")]
    line = ours[0] if ours else (lines[-1] if lines else "no output")
    return line.removeprefix("tipqp_exporter: error: ")


def _save_output(proc: subprocess.CompletedProcess) -> str:
    return save_log(list(proc.args), proc.stdout + proc.stderr, "exporter", whose="exporter")
