"""Whole scenarios through the library's run(), per QP backend (runtime/bench/run_bench.c): the wall
time and callgrind's instruction count of every step, its QP iterations, by status class, so the
fallback sequence's worst case (issue 14: scaling probes, safe command, least tip) is measured on
the failing steps of the scenarios that reach it, beside the solved steps of the same runs."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

from ..interface import STATUSES, log_columns
from ..paths import repo_root
from ..scenario.scenario import load_scenario
from . import c_bench

# (name, scenario file, text replacements): experiments 2 and 4 (also with the posture term), the two binding scenarios of
# issue 14, and its hold whose load grows so fast that from some step no rate keeps the robot
# upright (tests/test_binding_scenarios.py: the least-tip test), where every step is a failing one
SCENARIOS = (
    ("fig7", "fig7.toml", ()),
    ("fig9", "fig9.toml", ()),
    ("fig9_posture", "fig9_posture.toml", ()),
    ("binding_static_tpc", "binding_static_tpc.toml", ()),
    ("binding_reach_tpc", "binding_reach_tpc.toml", ()),
    (
        "heavy_hold",
        "binding_static_tpc.toml",
        (("rate = 200.0", "rate = 1000.0"), ("duration = 10.0", "duration = 1.5")),
    ),
)

_BY_NAME = {s.name: s.number for s in STATUSES}
# status classes of a step, by what produced its command (planner.h, step())
CLASSES = {
    "solved": (_BY_NAME["OK"], _BY_NAME["MARGIN_LOW"]),
    "scaled": (_BY_NAME["TASK_SCALED"],),
    "relaxed": (_BY_NAME["TASK_RELAXED"],),
    "safe": tuple(range(_BY_NAME["QP_PRIMAL_INFEASIBLE"], _BY_NAME["QP_OTHER"] + 1)),
    "least_tip": (_BY_NAME["TIP_UNAVOIDABLE"],),
}
CLASS_TEXT = {
    "solved": "solved (OK, MARGIN_LOW)",
    "scaled": "task scaled (15)",
    "relaxed": "task relaxed (13)",
    "safe": "QP failed: safe command (6-10)",
    "least_tip": "least tip (16)",
}


def load_scenarios(work: Path, n_steps: int | None = None, fk=None, names=None) -> list:
    """The bench's scenarios, parsed and anchored as `tipqp run` does; a variant is written to work/."""
    work.mkdir(parents=True, exist_ok=True)
    model = repo_root() / "scenarios" / "omms" / "planner.toml"
    out = []
    for name, file, edits in SCENARIOS:
        if names is not None and name not in names:
            continue
        path = repo_root() / "scenarios" / file
        if edits:
            text = path.read_text().replace('model = "omms/planner.toml"', f'model = "{model}"')
            for old, new in edits:
                if old not in text:
                    raise RuntimeError(f"{path}: the bench's variant {name} expects {old!r} in it")
                text = text.replace(old, new)
            path = work / f"{name}.toml"
            path.write_text(text)
        sc = load_scenario(path, fk=fk, n_steps=n_steps)
        sc.name = name
        out.append(sc)
    return out


def scenario_doubles(sc) -> np.ndarray:
    """One scenario in the layout run_bench.c parses: the fields of tipqp_scenario, as
    runtime/python/binding.py's run_scenario fills them for `tipqp run`."""
    cfg, n = sc.cfg, sc.n_steps
    brake = cfg.gamma * np.asarray(cfg.qdd_max, dtype=float) * cfg.dt
    posture = getattr(sc, "posture", None)
    head = [
        cfg.nq,
        cfg.ns,
        len(cfg.end_effectors),
        len(cfg.loads),
        n,
        1.0 if sc.tpc_on else 0.0,
        sc.task_gain,
        getattr(sc, "margin_threshold", 0.0),
        1.0 if getattr(sc, "continue_on_fault", False) else 0.0,
        getattr(sc, "task_relax_weight", 0.0),
        getattr(sc, "posture_weight", 0.0),
        getattr(sc, "limit_weight", 0.0),
        0.0,  # qd0: scenarios start at rest
        1.0,
        0.0 if posture is None else 1.0,
    ]
    parts = [head, *c_bench.scenario_arrays(sc), brake] + ([] if posture is None else [posture])
    return np.concatenate([np.asarray(p, dtype=float).ravel() for p in parts])


def write_input(scenarios: list, path: Path) -> None:
    blob = np.concatenate([[float(len(scenarios))]] + [scenario_doubles(s) for s in scenarios])
    blob.astype("<f8").tofile(path)


def run_logs(exe: Path, scenarios: list, workdir: Path, reps: int) -> dict:
    """Runs tipqp_bench_run; returns meta and, per backend and scenario, the log rows of every pass
    (reps, rows, cols) and the column names."""
    workdir.mkdir(parents=True, exist_ok=True)
    write_input(scenarios, workdir / "input.bin")
    subprocess.run([str(exe), str(workdir / "input.bin"), str(workdir), str(reps)], check=True)
    meta = json.loads((workdir / "run_meta.json").read_text())
    cfg = scenarios[0].cfg
    cols = log_columns(cfg.ns, cfg.suffixes, [e.suffix for e in cfg.end_effectors])
    if len(cols) != meta["log_cols"]:
        raise RuntimeError(f"tipqp_bench_run writes {meta['log_cols']} log columns, interface.py names {len(cols)}")
    logs: dict = {}
    for r in meta["runs"]:
        b, s = meta["backends"][r["backend"]], scenarios[r["scenario"]]
        a = np.fromfile(workdir / f"log_{r['backend']}_{r['scenario']}.bin", dtype="<f8")
        a = a.reshape(reps, s.n_steps, len(cols))[:, : r["rows"]]
        logs.setdefault(b, {})[s.name] = {"log": a, "heap_calls": r["heap_calls"], "status": r["status"]}
    return {"meta": meta, "cols": cols, "logs": logs}


def merge(parts: list[dict]) -> dict:
    """The passes of several tipqp_bench_run calls (rounds) as one result."""
    out = {"meta": dict(parts[0]["meta"]), "cols": parts[0]["cols"], "logs": {}}
    out["meta"]["reps"] = sum(int(p["meta"]["reps"]) for p in parts)
    for b, per in parts[0]["logs"].items():
        for name in per:
            rs = [p["logs"][b][name] for p in parts]
            out["logs"].setdefault(b, {})[name] = {
                "log": np.concatenate([r["log"] for r in rs]),
                "heap_calls": sum(int(r["heap_calls"]) for r in rs),
                "status": rs[0]["status"],
            }
    return out


def callgrind_steps(exe: Path, scenarios: list, work: Path, robot: str, reps: int = 1) -> dict | None:
    """Instructions of every step() call (callgrind, inclusive: what the machine's load does not
    move), per backend and scenario an array (reps, steps); None without valgrind."""
    if shutil.which("valgrind") is None:
        return None
    work.mkdir(parents=True, exist_ok=True)
    for old in work.glob("cg.out*"):
        old.unlink()
    write_input(scenarios, work / "input.bin")
    fn = f"tipqp_{robot}_step"
    # one dump per return from step(), collecting only inside it: dump i is step i's own count
    subprocess.run(
        [
            "valgrind",
            "--tool=callgrind",
            f"--callgrind-out-file={work / 'cg.out'}",
            f"--toggle-collect={fn}",
            f"--dump-after={fn}",
            str(exe),
            str(work / "input.bin"),
            str(work),
            str(reps),
        ],
        check=True,
        capture_output=True,
    )
    meta = json.loads((work / "run_meta.json").read_text())
    dumps = sorted((p for p in work.glob("cg.out.*") if p.suffix[1:].isdigit()), key=lambda p: int(p.suffix[1:]))
    counts = []
    for p in dumps:
        m = re.search(r"^(?:summary|totals):\s+(\d+)", p.read_text(), re.M)
        counts.append(int(m.group(1)) if m else 0)
    out: dict = {}
    i = 0
    for _rep in range(reps):  # run order: pass, backend, scenario
        for r in meta["runs"]:
            b, s = meta["backends"][r["backend"]], scenarios[r["scenario"]]
            out.setdefault(b, {}).setdefault(s.name, []).append(counts[i : i + r["rows"]])
            i += r["rows"]
    if i != len(counts):
        raise RuntimeError(f"callgrind wrote {len(counts)} step dumps, the runs made {i} steps")
    return {b: {n: np.asarray(v, dtype=float) for n, v in per.items()} for b, per in out.items()}


def _stats(a: np.ndarray) -> dict | None:
    if a.size == 0:
        return None
    return {
        "n": int(a.size),
        "median": float(np.median(a)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
    }


def summarize(res: dict, cg: dict | None) -> dict:
    """Per backend and scenario: every step and each status class: wall time (us, over all passes),
    instructions (one pass), QP iterations (all re-solves of the step), counts; the worst step."""
    c = {n: i for i, n in enumerate(res["cols"])}
    out: dict = {
        "alloc_self_test": int(res["meta"]["alloc_self_test"]),
        "reps": int(res["meta"]["reps"]),
        "backends": list(res["meta"]["backends"]),
        "runs": {},
    }
    for b, per in res["logs"].items():
        for name, r in per.items():
            a = r["log"]
            status = a[0, :, c["qp_status"]].astype(int)
            if not (a[:, :, c["qp_status"]].astype(int) == status).all():
                raise RuntimeError(f"{b}/{name}: the passes of a deterministic run differ in status")
            wall = a[:, :, c["step_us"]]  # (reps, steps)
            it = a[0, :, c["qp_iter"]]
            ins_all = None if cg is None else cg.get(b, {}).get(name)
            ins = None if ins_all is None else ins_all[0]
            row = {
                "steps": int(status.size),
                "heap_calls_in_run": int(r["heap_calls"]),
                "run_status": int(r["status"]),
                # a deterministic step executes the same instructions in every pass
                "instructions_equal_across_passes": None
                if ins_all is None or len(ins_all) < 2
                else bool((ins_all == ins_all[0]).all()),
                "classes": {},
            }
            masks = {"all": np.ones(status.size, bool)}
            masks.update({k: np.isin(status, v) for k, v in CLASSES.items()})
            other = ~np.any([masks[k] for k in CLASSES], axis=0)
            if other.any():
                masks["other"] = other
            for k, m in masks.items():
                if not m.any():
                    continue
                row["classes"][k] = {
                    "steps": int(m.sum()),
                    "wall_us": _stats(wall[:, m].ravel()),
                    "instructions": None if ins is None else _stats(ins[m]),
                    "iterations": {"median": float(np.median(it[m])), "max": int(it[m].max())},
                }
            worst = int(np.argmax(ins)) if ins is not None else int(np.argmax(np.median(wall, axis=0)))
            row["worst_step"] = {
                "k": worst,
                "t": float(a[0, worst, c["t"]]),
                "status": int(status[worst]),
                "iterations": int(it[worst]),
                "instructions": None if ins is None else float(ins[worst]),
                "wall_us_median": float(np.median(wall[:, worst])),
                "wall_us_max": float(wall[:, worst].max()),
            }
            out["runs"].setdefault(b, {})[name] = row
    return out
