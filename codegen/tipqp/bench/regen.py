"""Cost of regeneration, measured in a fresh process per robot so memory high-water marks are
this robot's: `python -m tipqp.bench.regen generate CONFIG OUTROOT JSON` times the real
pipeline (generate_into) split into its stages by wrapping the two stage entry points it
calls; `... compile GENDIR OBJDIR JSON` times gcc on the generated C with the runtime's flags."""

from __future__ import annotations

import json
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

# the flags runtime/CMakeLists.txt gives the generated CasADi code (OSQP gets -O2 only)
CFLAGS = ["-std=c99", "-O2", "-fPIC", "-Wall", "-Wextra", "-Werror"]


def _rss_kib(who=resource.RUSAGE_SELF) -> int:
    return int(resource.getrusage(who).ru_maxrss)  # KiB on Linux


def measure_generate(config: Path, out_root: Path) -> dict:
    from ..generate import pipeline
    from ..generate.manifest import input_record
    from ..model.planner_config import load_planner_config

    base_rss = _rss_kib()
    marks: dict = {}
    real_export, real_build = pipeline.export_rigid_body, pipeline.build_functions

    def export(*a, **k):
        t = time.perf_counter()
        r = real_export(*a, **k)
        marks["export_s"] = time.perf_counter() - t
        marks["export_end"] = time.perf_counter()
        return r

    def build(*a, **k):
        t = time.perf_counter()
        r = real_build(*a, **k)
        marks["compose_s"] = time.perf_counter() - t
        marks["compose_rss"] = _rss_kib()
        marks["functions"] = {
            name: {"n_instructions": int(f.n_instructions()), "n_nodes": int(f.n_nodes()), "sz_w": int(f.sz_w())}
            for name, f in sorted(r.items())
        }
        return r

    pipeline.export_rigid_body, pipeline.build_functions = export, build
    try:
        cfg = load_planner_config(config)
        outdir = Path(out_root) / cfg.robot
        if outdir.exists():
            shutil.rmtree(outdir)
        outdir.mkdir(parents=True)
        t0 = time.perf_counter()
        pipeline.generate_into(cfg, input_record(cfg), outdir)
        total = time.perf_counter() - t0
    finally:
        pipeline.export_rigid_body, pipeline.build_functions = real_export, real_build
        shutil.rmtree(Path(out_root) / (cfg.robot + ".export"), ignore_errors=True)
    files = {}
    for p in sorted(outdir.glob("*.[ch]")):
        text = p.read_text()
        files[p.name] = {"bytes": len(text.encode()), "lines": text.count("\n")}
    osqp_bytes = sum(p.stat().st_size for p in (outdir / "osqp").rglob("*") if p.is_file())
    return {
        "robot": cfg.robot,
        "nq": cfg.nq,
        "ns": cfg.ns,
        "outdir": str(outdir),
        "total_s": total,
        "export_s": marks["export_s"],
        "compose_s": marks["compose_s"],
        "write_c_s": total - marks["export_s"] - marks["compose_s"],
        "peak_rss_mib": {
            "python_at_start": base_rss / 1024,
            "exporter_process": _rss_kib(resource.RUSAGE_CHILDREN) / 1024,
            "python_after_compose": marks["compose_rss"] / 1024,
            "python_after_write_c": _rss_kib() / 1024,
        },
        "functions": marks["functions"],
        "files": files,
        "osqp_dir_bytes": osqp_bytes,
    }


def measure_compile(gendir: Path, objdir: Path) -> dict:
    """gcc -c of the CasADi file alone (the part that grows with the robot), then of OSQP's."""
    gendir, objdir = Path(gendir), Path(objdir)
    objdir.mkdir(parents=True, exist_ok=True)
    from ..osqp_sources import osqp_sources

    solver, osqp_inc = osqp_sources(gendir)
    inc = [f"-I{gendir}"] + [f"-I{d}" for d in osqp_inc]
    res = {}
    casadi_c = sorted(gendir.glob("*_casadi.c"))
    t = time.perf_counter()
    for c in casadi_c:
        subprocess.run(["gcc", *CFLAGS, *inc, "-c", str(c), "-o", str(objdir / (c.stem + ".o"))], check=True)
    res["casadi_c_s"] = time.perf_counter() - t
    res["casadi_obj_bytes"] = sum((objdir / (c.stem + ".o")).stat().st_size for c in casadi_c)
    res["gcc_peak_rss_mib_casadi"] = _rss_kib(resource.RUSAGE_CHILDREN) / 1024
    t = time.perf_counter()
    for c in [Path(f) for f in solver] + sorted((gendir / "osqp").glob("*workspace.c")):
        subprocess.run(
            ["gcc", "-std=c99", "-O2", "-fPIC", *inc, "-c", str(c), "-o", str(objdir / ("osqp_" + c.stem + ".o"))],
            check=True,
        )
    res["osqp_c_s"] = time.perf_counter() - t
    res["cflags"] = " ".join(CFLAGS)
    return res


def main(argv: list[str]) -> int:
    if len(argv) != 4 or argv[0] not in ("generate", "compile"):
        print(
            "usage: python -m tipqp.bench.regen generate CONFIG OUTROOT JSON | compile GENDIR OBJDIR JSON",
            file=sys.stderr,
        )
        return 2
    fn = measure_generate if argv[0] == "generate" else measure_compile
    Path(argv[3]).write_text(json.dumps(fn(Path(argv[1]), Path(argv[2])), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
