"""The goals of issue 5 checked against the measurements, and docs/benchmarks.md."""

from __future__ import annotations

from . import noise_probe


def _g(goal: str, measured: float | None, met: bool | None, unit: str, note: str = "") -> dict:
    return {"goal": goal, "measured": measured, "unit": unit, "met": met, "note": note}


def _tail_lines(tails: dict | None) -> list[str]:
    """The Machine section's line on the machine's own timing tail (noise_probe.py)."""
    if not tails:
        return []
    parts = ", ".join(f"{key} {t['median_us']:.1f} us: {t['p99_over_median']:.2f}" for key, t in sorted(tails.items()))
    return [
        "* timing tail of the machine itself (`runtime/bench/noise_probe.c`: a fixed arithmetic loop, no memory "
        "traffic, calibrated to each goal step's median and timed as often, right after the rounds), p99 / median "
        f"at the step length of {parts}"
    ]


def _backend_name(compiled: dict) -> str:
    return {"daqp": "DAQP", "osqp": "OSQP"}[compiled["step_backend"]]


def goals(r: dict) -> dict:
    comp, ref = r["compiled"], r["reference_python"]
    bk = _backend_name(comp)
    out = {}
    for name, s in comp["scenarios"].items():
        ratio = ref[name]["median_us"] / s["step"]["median_us"]
        osqp_us = s["osqp_update"]["median_us"] + s["osqp_solve"]["median_us"]
        if bk == "OSQP":
            solver = (
                f"OSQP update {s['osqp_update']['median_us']:.1f} + solve {s['osqp_solve']['median_us']:.1f} "
                f"({s['qp_iter_median']:.0f} iterations at eps 1e-10)"
            )
        else:
            solver = (
                f"the {bk} solve ({s['qp_iter_median']:.0f} iterations median); OSQP alone on the same QPs would "
                f"add update {s['osqp_update']['median_us']:.1f} + solve {s['osqp_solve']['median_us']:.1f} instead"
            )
        note = (
            f"compiled step {s['step']['median_us']:.1f} us (backend {bk}) = generated functions "
            f"{s['generated_functions']['median_us']:.1f} + task twist, checks, integration + {solver}; "
            f"the Python step {ref[name]['median_us']:.0f} us"
        )
        if ratio < 100.0 and bk == "OSQP":
            note += (
                f". 100x would need a {ref[name]['median_us'] / 100:.1f} us step: OSQP's update + solve "
                f"({osqp_us:.1f} us, {100 * osqp_us / s['step']['median_us']:.0f}% of the step) alone exceed it; "
                "the generated functions are "
                f"{ref[name]['median_us'] / s['generated_functions']['median_us']:.0f}x faster than the whole Python step"
            )
        out[f"speedup_vs_python_{name}"] = _g(
            ">= 100x (median Python reference step / median compiled step)", ratio, ratio >= 100.0, "x", note
        )
        asm = s["qp_function"]["median_us"] + s["osqp_update"]["median_us"]
        frac = asm / s["osqp_solve"]["median_us"]
        out[f"assembly_update_vs_solve_{name}"] = _g(
            "<= 1 (median qp function + OSQP update) / median OSQP solve (OSQP alone on the step's QPs)",
            frac,
            frac <= 1.0,
            "ratio",
            f"qp function {s['qp_function']['median_us']:.2f} us, OSQP update (unscale, copy, rescale, "
            f"refactor KKT) {s['osqp_update']['median_us']:.2f} us, solve {s['osqp_solve']['median_us']:.2f} us",
        )
        jit = s["step"]["p99_us"] / s["step"]["median_us"]
        m = s["step_at_modal_iter"]
        out[f"p99_over_median_{name}"] = _g(
            "<= 2 (p99 / median of the compiled step)",
            jit,
            jit <= 2.0,
            "ratio",
            f"at the most common {bk} iteration count ({m['iter']:.0f}, {m['n']} steps) p99/median = "
            f"{m['p99_us'] / m['median_us']:.2f}; iterations per step range over {sorted(map(int, s['iter_histogram']))}; "
            f"the load average during the run is in the Machine section (another process preempting the bench puts "
            f"ms-scale steps in the tail); callgrind's instruction count does not depend on load"
            + noise_probe.note(r.get("machine_tail", {}).get(name)),
        )
    pin = r.get("pinocchio_cpp")
    qpf = min(s["qp_function"]["median_us"] for s in comp["scenarios"].values())
    if pin:
        ratio = qpf / pin["total"]["median_us"]
        out["generated_vs_pinocchio"] = _g(
            "<= 1 (median generated qp function / median Pinocchio RNEA + CRBA + frame Jacobians + CoM)",
            ratio,
            ratio <= 1.0,
            "ratio",
            "the generated qp function also composes the whole QP (Pinocchio's terms only)",
        )
    else:
        out["generated_vs_pinocchio"] = _g(
            "<= 1", None, None, "ratio", "skipped (--quick: compiling Pinocchio takes ~1.5 min)"
        )
    n = comp["all"]["heap_allocations_in_steps"]
    ok = comp["alloc_self_test"] >= 1
    out["heap_allocations_in_step"] = _g(
        "0 heap allocations inside step() (malloc/calloc/realloc/memalign interposed in the bench binary)",
        n,
        n == 0 and ok,
        "allocations",
        f"{comp['all']['steps']} steps counted; the counter's self-test saw {comp['alloc_self_test']} allocation(s) "
        "for 1 deliberate malloc" + ("" if ok else " -- INTERPOSITION NOT WORKING, the zero proves nothing"),
    )
    return out


def _f(x, d=2) -> str:
    if x is None:
        return "n/a"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if abs(x) >= 1000 or (abs(x) < 0.01 and x != 0):
        return f"{x:.3g}"
    return f"{x:.{d}f}"


def _stat_row(name, s) -> str:
    return f"| {name} | {_f(s['median_us'])} | {_f(s['p99_us'])} | {_f(s['max_us'])} |"


def markdown(r: dict) -> str:
    m = r["machine"]
    L = [
        "# Benchmarks",
        "",
        "Generated by `tipqp bench --json out/bench.json --docs docs/benchmarks.md` (about "
        f"{r['wall_s'] / 60:.0f} min on the machine below); do not edit by hand. Timings are measurements on one "
        "machine, not guarantees, and no timing is a pass/fail test (the test suite runs `tipqp bench --quick` "
        "only to check that it works and that its numbers are sane).",
        "",
        "## Machine",
        "",
        f"* CPU: {m['cpu']}, {m['logical_cores']} logical cores; {m['os']}",
        f"* compiler: {m['gcc']}; {m['cmake']}",
        f"* flags: generated C and runtime `{m['flags']['generated_and_runtime_c']}`; Pinocchio bench "
        f"`{m['flags']['pinocchio_bench_cpp']}`",
        "* Python " + m["python"] + "; " + ", ".join(f"{k} {v}" for k, v in m["packages"].items()),
        "* load average (1, 5, 15 min) at start / end of the run: "
        + " / ".join(", ".join(f"{x:.1f}" for x in v) for v in m.get("load_average_1_5_15", {}).values())
        + f" (on {m['logical_cores']} cores: other jobs were running when it exceeds the core count)",
        *_tail_lines(r.get("machine_tail")),
        "",
        "## Commands",
        "",
        "```sh",
        "tipqp bench --json out/bench.json --docs docs/benchmarks.md   # everything below (this file)",
        "tipqp bench --quick --json out/bench-quick.json               # 30 steps, no Pinocchio/growth/callgrind",
        "```",
        "",
        f"Measured generated code: `generated/omms`, input hash `{str(r.get('manifest_hash'))[:16]}` "
        "(manifest.json); numbers of other generated code differ.",
        "",
        "The compiled step is timed by `runtime/bench/` (a static build of `runtime/src` + `generated/omms` + "
        "OSQP with `malloc`, `calloc`, `realloc`, `memalign`, `aligned_alloc`, `posix_memalign` interposed), on "
        "experiments 2 (`scenarios/fig7.toml`) and 4 (`scenarios/fig9.toml`), each restarted from its initial "
        f"state {r['compiled']['reps']} times; passes of the two experiments and rounds of the Python reference "
        "are interleaved. A step is `step()` plus the joint and SE(2) integration, timed with CLOCK_MONOTONIC. "
        "The parts are timed in a second loop over the same states (OSQP warm-started in the same order).",
        "",
    ]
    L += ["## Goals", "", "| goal | measured | met | note |", "|---|---|---|---|"]
    for key, g in r["goals"].items():
        L.append(f"| `{key}`: {g['goal']} | {_f(g['measured'])} {g['unit']} | {_f(g['met'])} | {g['note']} |")
    bk = _backend_name(r["compiled"])
    L += ["", "## The compiled control step (microseconds)", ""]
    L += [
        f"`step()` runs the {bk} backend (planner.toml's `solver.backend`); the OSQP rows time OSQP's update "
        "and solve alone on the QPs the step built, warm-started in the same order, for comparison. "
        "A failed step is one whose status is not `TIPQP_OK` (the fallbacks' statuses included).",
        "",
    ]
    for name, s in r["compiled"]["scenarios"].items():
        L += [
            f"### {name}: {s['steps']} steps, {s['failed_steps']} failed, {bk} iterations median "
            f"{_f(s['qp_iter_median'], 0)} / max {s['qp_iter_max']}, max row violation {_f(s['max_row_violation'])}",
            "",
            "| part | median | p99 | max |",
            "|---|---|---|---|",
            _stat_row("whole step (step() + integration)", s["step"]),
            _stat_row("generated functions (fk + qp + monitor)", s["generated_functions"]),
            _stat_row("  fk", s["fk"]),
            _stat_row("  qp (QP assembly)", s["qp_function"]),
            _stat_row("  monitor", s["monitor"]),
            _stat_row("OSQP alone: update (matrices + vectors)", s["osqp_update"]),
            _stat_row("OSQP alone: solve (warm-started)", s["osqp_solve"]),
            _stat_row(
                f"whole step at the modal iteration count ({_f(s['step_at_modal_iter']['iter'], 0)})",
                s["step_at_modal_iter"],
            ),
            "",
            f"{bk} iterations per step (count of steps): "
            + ", ".join(f"{k}: {v}" for k, v in s["iter_histogram"].items()),
            "",
        ]
    L += [f"Planner memory block: {r['compiled']['memory_size_bytes']} bytes (caller-owned, carved at init).", ""]
    cg = r.get("callgrind")
    if cg and cg.get("instructions_per_step"):
        L += [
            f"Callgrind (instructions, independent of machine load): {cg['instructions_per_step']:.0f} "
            f"instructions per `step()` on average over {cg['steps']} steps.",
            "",
        ]
    if r.get("runs"):
        from .run_report import markdown as runs_markdown

        L += runs_markdown(r["runs"], r["reference_python"])
    L += [
        "## Python reference planner (CasADi numeric evaluation + OSQP's Python interface)",
        "",
        "| scenario | steps timed | median | p99 | max |",
        "|---|---|---|---|---|",
    ]
    for name, s in r["reference_python"].items():
        L.append(f"| {name} | {s['n']} | {_f(s['median_us'])} | {_f(s['p99_us'])} | {_f(s['max_us'])} |")
    L += [
        "",
        "The reference stops at its first failed step (it runs the same loop, so it visits the same "
        "states as the compiled planner up to 1e-9; `tipqp verify --scenario` checks that).",
        "",
    ]
    pin = r.get("pinocchio_cpp")
    L += ["## Pinocchio C++ (double) on the same URDF", ""]
    if pin:
        L += [
            f"Free-flyer model, nq = {pin['nq']}, nv = {pin['nv']}, {pin['samples']} random states, "
            f"{pin['frames']} frames (the end-effector and load frames).",
            "",
            "| algorithm | median | p99 | max |",
            "|---|---|---|---|",
        ]
        for k in ("rnea", "crba", "frame_jacobians", "center_of_mass", "total"):
            L.append(_stat_row(k, pin[k]))
        L.append("")
    else:
        L += ["Skipped in this run.", ""]
    L += [
        "## QP solvers on the QPs dumped from the runtime",
        "",
        "Each QP solved cold (fresh solver object, no warm start), timed by the solver's own clock (setup + "
        "solve (+ polish)), Python conversion excluded; times, iterations and violations over the solved QPs "
        "(a failure is a QP the solver did not solve: in fig9 the one the runtime rejects as primal infeasible). OSQP at tipqp's settings (`eps_abs = eps_rel = "
        f"{r['osqp_settings'].get('eps_abs')}`, no polishing as in the embedded code) and with polishing. "
        "Violations are maxima over all QPs: task equality rows, the TPC (u = A_T qd - B_T of the solution's qd against its bound), joint bound rows. "
        "`dx` = max |x - x_DAQP|. The embedded C OSQP (warm-started, the runtime's) is listed for accuracy; "
        "its time is in the compiled-step table.",
        "",
    ]
    for name, q in r["qp_solvers"].items():
        L += [
            f"### {name} ({q['qps']} QPs)",
            "",
            "| solver | median us | p99 us | max us | failures | iter (median) | task eq | TPC | bounds | dx |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for sv, v in q.items():
            if sv in ("qps", "embedded_osqp_c"):
                continue
            mv = v["max_violation"]
            L.append(
                f"| {sv} | {_f(v['time']['median_us'])} | {_f(v['time']['p99_us'])} | {_f(v['time']['max_us'])} | "
                f"{v['failures']} | {_f(v['iter_median'], 0)} | {_f(mv['task_eq'])} | {_f(mv['tpc'])} | "
                f"{_f(mv['bounds'])} | {_f(v['max_abs_dx_vs_active_set'])} |"
            )
        e = q["embedded_osqp_c"]
        L += [
            f"| embedded OSQP (C, runtime) | - | - | - | - | - | {_f(e['task_eq'])} | {_f(e['tpc'])} | "
            f"{_f(e['bounds'])} | {_f(e.get('dx'))} |",
            "",
        ]
    g = r["regeneration"]
    L += [
        "## Regeneration cost (OMMS)",
        "",
        "`tipqp generate`'s pipeline run in a fresh process, split at its stages; peak memory is the "
        "exporter process's maximum RSS and the Python process's high-water mark after each stage.",
        "",
        "| stage | seconds | peak RSS MiB |",
        "|---|---|---|",
        f"| exporter (C++ Pinocchio on SX, + loading its output) | {_f(g['export_s'], 3)} | {_f(g['peak_rss_mib']['exporter_process'], 0)} |",
        f"| symbolic composition (CasADi) | {_f(g['compose_s'], 3)} | {_f(g['peak_rss_mib']['python_after_compose'], 0)} (Python, {_f(g['peak_rss_mib']['python_at_start'], 0)} after imports) |",
        f"| C writing (CasADi codegen, OSQP codegen, manifest) | {_f(g['write_c_s'], 3)} | {_f(g['peak_rss_mib']['python_after_write_c'], 0)} |",
        f"| total | {_f(g['total_s'], 3)} | |",
        f"| gcc {g['compile']['cflags']} of the CasADi C | {_f(g['compile']['casadi_c_s'], 2)} | {_f(g['compile']['gcc_peak_rss_mib_casadi'], 0)} (gcc) |",
        f"| gcc -O2 of OSQP's embedded sources (one by one) | {_f(g['compile']['osqp_c_s'], 2)} | |",
        "",
        "| function | CasADi instructions | nodes | work doubles |",
        "|---|---|---|---|",
    ]
    for fn, v in g["functions"].items():
        L.append(f"| {fn} | {v['n_instructions']} | {v['n_nodes']} | {v['sz_w']} |")
    L += ["", "| file | bytes | lines |", "|---|---|---|"]
    for fn, v in g["files"].items():
        L.append(f"| {fn} | {v['bytes']} | {v['lines']} |")
    L += [
        f"| osqp/ (all files) | {g['osqp_dir_bytes']} | |",
        f"| object code of the CasADi C | {g['compile']['casadi_obj_bytes']} | |",
        "",
    ]
    gr = r.get("growth")
    L += ["## Growth", ""]
    if not gr:
        L += ["Skipped in this run.", ""]
    else:
        L += _growth_md(gr)
    return "\n".join(L) + "\n"


def _growth_md(gr: dict) -> list[str]:
    L = [
        "Synthetic robots (`codegen/tipqp/bench/synthetic.py`): the OMMS omni base with two n-joint arms of "
        "fixed reach and mass, and regular CSPs with k edges; each is generated, compiled and stepped (2000 "
        "steps: both end-effectors 0.15 m forward, TPC on). Exponents are least-squares slopes on log-log "
        "axes against nq (= 3 + 2n) or ns (= k): 1 is linear.",
        "",
        "![growth](benchmarks-growth.png)",
        "",
    ]
    for key, xl in (("by_joints", "nq"), ("by_edges", "ns")):
        g = gr[key]
        L += [
            f"### Against {xl}",
            "",
            f"| {xl} | step median us | qp fn us | OSQP alone: update us | OSQP alone: solve us | "
            f"{_backend_name(g['rows'][0]) if g['rows'] else ''} iter | qp instructions | "
            "CasADi C bytes | generate s | export s | compose s | write C s | gcc s | failed steps |",
            "|" + "---|" * 14,
        ]
        for row in g["rows"]:
            L.append(
                f"| {row[xl]} | {_f(row['step']['median_us'])} | {_f(row['qp_function']['median_us'])} | "
                f"{_f(row['osqp_update']['median_us'])} | {_f(row['osqp_solve']['median_us'])} | "
                f"{_f(row['qp_iter_median'], 0)} | {row['regen']['functions']['qp']['n_instructions']} | "
                f"{row['casadi_c_bytes']} | {_f(row['regen']['total_s'])} | {_f(row['regen']['export_s'])} | "
                f"{_f(row['regen']['compose_s'])} | {_f(row['regen']['write_c_s'])} | "
                f"{_f(row['compile']['casadi_c_s'])} | {row['failed_steps']} |"
            )
        if g["rows"] and g["rows"][0].get("backends"):
            L += [
                "",
                "The whole step per QP backend (`run()`; instructions per step from callgrind are the primary number):",
                "",
                f"| {xl} | backend | step instructions median | step median us | iterations max | failed steps | "
                "heap calls |",
                "|---|---|---|---|---|---|---|",
            ]
            for row in g["rows"]:
                for b, v in row["backends"].items():
                    ins = v["instructions"]["median"] if v["instructions"] else None
                    L.append(
                        f"| {row[xl]} | {b} | {'n/a' if ins is None else f'{ins / 1e3:.1f}k'} | "
                        f"{_f(v['step']['median'])} | {v['iter_max']} | {v['failed_steps']} | {v['heap_calls']} |"
                    )
        L += ["", "| quantity | exponent | linear? |", "|---|---|---|"]
        for mname, e in g["exponents"].items():
            L.append(f"| {mname} | {e:.2f} | {'at most linear (<= 1.2)' if e <= 1.2 else 'no: faster than linear'} |")
        L += [""] + _growth_reading(key, g) + [""]
    return L


def _growth_reading(key: str, g: dict) -> list[str]:
    e, mt, x = g["exponents"], g["metrics"], g["x"]
    if key == "by_joints":
        fast = sorted(((v, k) for k, v in e.items() if v > 1.2), reverse=True)
        return [
            "Reading: "
            + (
                "nothing grows faster than linear."
                if not fast
                else "faster than linear: " + ", ".join(f"{k} (nq^{v:.2f})" for v, k in fast) + "."
            ),
            f"Why (an analysis of the structure; the exponents are the measurements): the QP is in the diagonal form "
            f"x = [qd; s] (issue 16), so P's values are diagonal; its pattern still holds J'J's structure as structural "
            f"zeros (the relaxed task's room), so nnz(P) grows as nq^{e['p_nnz']:.2f} ({mt['p_nnz'][0]} -> {mt['p_nnz'][-1]}) "
            f"while the qp function computes only the diagonal (instructions nq^{e['qp_instructions']:.2f}, time "
            f"nq^{e['qp_function_median_us']:.2f}: the CRBA rows and Jacobians). DAQP detects the diagonal H and forms its "
            f"least-distance problem without a Cholesky factorisation, so its whole step grows as "
            f"nq^{e.get('step_instructions_daqp', float('nan')):.2f} in instructions. OSQP solves the same QP with s "
            f"substituted (P = P_qd + 2 lambda A_T'A_T, dense over the joints A_T couples), and its update refactors a KKT "
            f"matrix holding that dense block (nq^{e['osqp_update_median_us']:.2f}); its solve runs the same iteration count "
            f"for every size, so it grows with nnz of the factor (nq^{e['osqp_solve_median_us']:.2f}). The exporter's SX "
            f"graphs of CRBA rows and Jacobians have one column "
            f"per joint, each depending on the chain of transforms above it, which likely makes them grow about quadratically (nq^{e['export_s']:.2f}); gcc -O2 time grows with the "
            f"size of the single CasADi function bodies (nq^{e['compile_casadi_s']:.2f}). The compiled step takes "
            f"{mt['step_median_us'][0]:.0f} us at nq = {x[0]} and {mt['step_median_us'][-1]:.0f} us at nq = {x[-1]}.",
        ]
    d = lambda m: (mt[m][-1] - mt[m][0]) / (x[-1] - x[0])  # noqa: E731
    return [
        f"Reading: every quantity is affine in the edge count with a large constant (the arms and the base), "
        f"so the fitted exponents are below 1: each extra CSP edge adds about {d('step_median_us'):.2f} us to the "
        f"step, {d('qp_instructions'):.0f} CasADi instructions to qp, {d('casadi_c_bytes') / 1000:.1f} kB of C and "
        f"{d('generate_s'):.3f} s to generation (one TPC row and one tip-over twist per edge)."
    ]
