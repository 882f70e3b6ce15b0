"""docs/benchmarks.md's section on whole runs per backend (run_bench.py), and its goals."""

from __future__ import annotations

from . import noise_probe
from .run_bench import CLASS_TEXT

# the goal scenarios: experiments 2 and 4 (the latter with the posture term, the form that completes)
GOAL_SCENARIOS = ("fig7", "fig9_posture")


def _f(x, d=2) -> str:
    if x is None:
        return "n/a"
    if isinstance(x, int):
        return str(x)
    if abs(x) >= 1000 or (abs(x) < 0.01 and x != 0):
        return f"{x:.3g}"
    return f"{x:.{d}f}"


def _k(x) -> str:
    """An instruction count in thousands (k) or millions (M)."""
    if x is None:
        return "n/a"
    return f"{x / 1e6:.2f}M" if x >= 1e6 else f"{x / 1e3:.1f}k"


def goals(runs: dict, reference: dict, tails: dict | None = None) -> dict:
    """Per backend: the Python-reference ratio and p99/median on the goal scenarios, heap calls,
    worst-case iterations (the bound is by construction, reported, not judged). tails: the machine's
    own p99 / median at each goal step's length (noise_probe.py), keyed <scenario>_<backend>."""
    out = {}
    for b, per in runs["runs"].items():
        for name in GOAL_SCENARIOS:
            if name not in per or name not in reference:
                continue
            a = per[name]["classes"]["all"]
            w, ins = a["wall_us"], a["instructions"]
            ratio = reference[name]["median_us"] / w["median"]
            note = f"compiled step() {w['median']:.1f} us (run(), {w['n']} steps), the Python step {reference[name]['median_us']:.0f} us"
            if ins:
                note += f"; {_k(ins['median'])} instructions per step (callgrind)"
            out[f"speedup_vs_python_{name}_{b}"] = {
                "goal": f">= 100x, backend {b} (median Python reference step / median compiled step)",
                "measured": ratio,
                "unit": "x",
                "met": ratio >= 100.0,
                "note": note,
            }
            jit = w["p99"] / w["median"]
            ij = None if not ins else ins["p99"] / ins["median"]
            out[f"p99_over_median_{name}_{b}"] = {
                "goal": f"<= 2, backend {b} (p99 / median of the compiled step's wall time)",
                "measured": jit,
                "unit": "ratio",
                "met": jit <= 2.0,
                "note": "wall time on the shared machine"
                + ("" if ij is None else f"; the instruction count's p99 / median (load-free): {ij:.2f}")
                + noise_probe.note((tails or {}).get(f"{name}_{b}")),
            }
        heap = sum(r["heap_calls_in_run"] for r in per.values())
        ok = runs["alloc_self_test"] >= 2
        out[f"heap_calls_in_step_{b}"] = {
            "goal": f"0 heap calls inside run() and its step() calls, backend {b}",
            "measured": heap,
            "unit": "calls",
            "met": heap == 0 and ok,
            "note": f"{sum(r['steps'] for r in per.values())} steps of {len(per)} scenarios; the counter's self-test saw "
            f"{runs['alloc_self_test']} call(s) for 1 deliberate malloc + free"
            + ("" if ok else " -- INTERPOSITION NOT WORKING, the zero proves nothing"),
        }
        worst = max(per.items(), key=lambda kv: kv[1]["worst_step"]["iterations"])
        ws = worst[1]["worst_step"]
        out[f"worst_case_iterations_{b}"] = {
            "goal": f"bounded worst-case QP iterations in one step, backend {b}",
            "measured": max(max(c["iterations"]["max"] for c in r["classes"].values()) for r in per.values()),
            "unit": "iterations",
            "met": None,
            "note": f"every re-solve of the step counted; the most expensive step: {worst[0]} step {ws['k']} "
            f"(status {ws['status']}, {_k(ws['instructions'])} instructions)",
        }
    return out


def markdown(runs: dict, reference: dict) -> list[str]:
    L = [
        "## Whole runs per QP backend, by status class (the fallback's cost)",
        "",
        "`runtime/bench/run_bench.c` runs each scenario through the library's own `run()` (the inputs and "
        "the reference time `tipqp run` gives `step()`, so failing steps run the whole fallback sequence: "
        "task-scaling probes, relaxation, safe command, least tip), every backend the library has in the same "
        f"process ({', '.join(runs['backends'])}), {runs['reps']} passes interleaved with the rest of the bench. "
        "**The primary number is callgrind's instruction count per `step()` call** (one pass under "
        "`valgrind --tool=callgrind --toggle-collect=<step> --dump-after=<step>`; it does not move with the "
        "machine's load); wall times (CLOCK_MONOTONIC around `step()`, all passes) are beside it and are "
        "noisy on this shared 2-core machine. Iterations are all QP iterations of the step (every re-solve). "
        "`heavy_hold` is `binding_static_tpc` with the load growing at 1000 t N for 1.5 s (the least-tip "
        "test of tests/test_binding_scenarios.py): from some step no rate keeps the robot upright. fig9 stops "
        "at its first failed step (continue_on_fault off), as `tipqp run` does.",
        "",
        "| scenario | backend | class | steps | instr. median | instr. p99 | instr. max | wall median us | "
        "wall p99 us | wall max us | iter median / max |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    names = list(next(iter(runs["runs"].values())))
    for name in names:
        for b, per in runs["runs"].items():
            r = per[name]
            for k, c in r["classes"].items():
                ins, w = c["instructions"] or {}, c["wall_us"]
                label = "all steps" if k == "all" else CLASS_TEXT.get(k, k)
                L.append(
                    f"| {name} | {b} | {label} | {c['steps']} | {_k(ins.get('median'))} | {_k(ins.get('p99'))} | "
                    f"{_k(ins.get('max'))} | {_f(w['median'])} | {_f(w['p99'])} | {_f(w['max'])} | "
                    f"{_f(c['iterations']['median'], 0)} / {c['iterations']['max']} |"
                )
    L += [
        "",
        "The most expensive step of each run (by instructions):",
        "",
        "| scenario | backend | step (t s) | status | iterations | instructions | wall median / max us |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in names:
        for b, per in runs["runs"].items():
            w = per[name]["worst_step"]
            L.append(
                f"| {name} | {b} | {w['k']} ({w['t']:.3f}) | {w['status']} | {w['iterations']} | "
                f"{_k(w['instructions'])} | {_f(w['wall_us_median'])} / {_f(w['wall_us_max'])} |"
            )
    rows = [
        (name, b, per[name]["classes"]["all"]) for name in names if name in reference for b, per in runs["runs"].items()
    ]
    if rows:
        L += [
            "",
            "Against the Python reference step on the same machine in the same run (medians):",
            "",
            "| scenario | backend | compiled us | Python us | ratio | instructions per step |",
            "|---|---|---|---|---|---|",
        ]
        for name, b, a in rows:
            ins = a["instructions"] or {}
            L.append(
                f"| {name} | {b} | {_f(a['wall_us']['median'])} | {_f(reference[name]['median_us'])} | "
                f"{reference[name]['median_us'] / a['wall_us']['median']:.1f}x | {_k(ins.get('median'))} |"
            )
    heap = {b: sum(r["heap_calls_in_run"] for r in per.values()) for b, per in runs["runs"].items()}
    L += [
        "",
        "Heap calls inside `run()` (all its steps; malloc, calloc, realloc, memalign, free interposed): "
        + ", ".join(f"{b} {n}" for b, n in heap.items())
        + f" (the counter's self-test: {runs['alloc_self_test']} for one malloc + free).",
        "",
    ]
    return L
