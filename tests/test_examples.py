"""examples/ run as a user would: the C loop built with its CMakeLists against the runtime library
and checked step by step against the Python binding on the same inputs; the Python example
checked against the compiled run() of the same scenario."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from tipqp.interface import is_solved
from tipqp.paths import repo_root
from tipqp.runtime.binding import Planner
from tipqp.runtime_build import generated_dir
from tipqp.scenario.scenario import load_scenario

EXAMPLES = repo_root() / "examples"
STEPS = 300


@pytest.fixture(scope="module")
def fig7(omms_sym):
    return load_scenario(repo_root() / "scenarios" / "fig7.toml", fk=omms_sym.fk)


def _c_inputs(sc):
    """A fixed reference 2 cm ahead of each end-effector's start pose, approached at gain 0.02."""
    ref_p = sc.ee_ref_p[0] + np.array([0.02, 0.0, 0.0])
    ref_R = sc.ee_ref_R[0].transpose(0, 2, 1)  # column-major per end-effector
    return dict(
        q=sc.q0,
        base_pose=sc.base0,
        g_C=sc.g_C,
        load=sc.load[0],
        csp=sc.csp,
        ee_ref_p=ref_p,
        ee_ref_R=ref_R,
        lam=float(sc.lam[0]),
        task_gain=0.02,
    )


def _python_loop(lib, inp, dt, steps):
    """The C example's loop through the binding: same inputs, same stand-in robot."""
    q, base, qd_prev = np.array(inp["q"], dtype=float), [float(x) for x in inp["base_pose"]], np.zeros(len(inp["q"]))
    brake = np.full(len(q), 0.5 * dt)
    rows = []
    with Planner(lib) as p:
        for k in range(steps):
            r = p.step(
                q=q,
                qd_prev=qd_prev,
                base_pose=base,
                g_C=inp["g_C"],
                load=inp["load"],
                csp=inp["csp"],
                ee_ref_p=inp["ee_ref_p"],
                ee_ref_R=inp["ee_ref_R"],
                lam=inp["lam"],
                tpc_on=True,
                task_gain=inp["task_gain"],
                brake=brake,
            )
            rows.append((k, r.status, r.margin))
            c, s = math.cos(base[2]), math.sin(base[2])
            q, qd_prev = q + dt * r.qd, r.qd
            base = [
                base[0] + dt * (c * r.V_C[0] - s * r.V_C[1]),
                base[1] + dt * (s * r.V_C[0] + c * r.V_C[1]),
                base[2] + dt * r.V_C[5],
            ]
    return rows, q


def test_c_loop_example_matches_the_python_binding(fig7, omms_cfg, omms_runtime_lib, tmp_path):
    build = tmp_path / "build"
    lib = omms_runtime_lib
    for cmd in (
        [
            "cmake",
            "-S",
            str(EXAMPLES / "c_loop"),
            "-B",
            str(build),
            "-DTIPQP_ROBOT=omms",
            f"-DTIPQP_GENERATED_DIR={generated_dir(omms_cfg)}",
            f"-DTIPQP_LIBRARY_DIR={lib.parent}",
        ],
        ["cmake", "--build", str(build)],
    ):
        r = subprocess.run(cmd, capture_output=True, text=True)
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    inp = _c_inputs(fig7)
    numbers = [
        inp["q"],
        inp["base_pose"],
        inp["g_C"],
        inp["load"],
        inp["csp"],
        inp["ee_ref_p"],
        inp["ee_ref_R"],
        [inp["lam"]],
        [inp["task_gain"]],
    ]
    (tmp_path / "inputs.txt").write_text(
        "\n".join(" ".join(repr(float(x)) for x in np.ravel(a)) for a in numbers) + "\n"
    )
    run = subprocess.run(
        [str(build / "c_loop"), str(tmp_path / "inputs.txt"), str(STEPS), "0"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    lines = run.stdout.splitlines()
    assert lines[0].startswith("# tipqp ") and "robot omms" in lines[0]
    c_rows = [(int(k), int(st), float(m)) for k, st, m in (ln.split() for ln in lines[1:-1])]
    c_q = np.array([float(x) for x in lines[-1].split()[1:]])

    py_rows, py_q = _python_loop(lib, inp, omms_cfg.dt, STEPS)
    assert [r[:2] for r in c_rows] == [r[:2] for r in py_rows] and len(c_rows) == STEPS
    assert all(is_solved(st) for _, st, _ in c_rows)
    np.testing.assert_allclose([r[2] for r in c_rows], [r[2] for r in py_rows], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(c_q, py_q, rtol=0, atol=1e-9)
    assert np.max(np.abs(c_q - fig7.q0)) > 1e-2  # the arms did move towards the shifted reference
    # a bad input file is one usage line and exit status 2
    (tmp_path / "short.txt").write_text("1 2 3\n")
    bad = subprocess.run([str(build / "c_loop"), str(tmp_path / "short.txt"), "5"], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and bad.stdout == ""


def test_python_example_matches_the_compiled_run(omms_sym, omms_runtime_lib, tmp_path):
    steps = 80
    r = subprocess.run(
        [
            sys.executable,
            str(EXAMPLES / "python_planner.py"),
            "--steps",
            str(steps),
            "--lib",
            str(omms_runtime_lib),
            "--export-dir",
            str(tmp_path / "export"),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    words = r.stdout.split()
    got = dict(zip(words[0::2], words[1::2]))
    sc = load_scenario(repo_root() / "scenarios" / "fig7.toml", fk=omms_sym.fk, n_steps=steps)
    with Planner(omms_runtime_lib) as p:
        st, log, cols = p.run_scenario(sc, no_timing=True)
    assert is_solved(st) and int(got["steps"]) == int(got["solved"]) == steps == len(log)
    margin = log[:, cols.index("margin")]
    ee_err = log[:, [cols.index(c) for c in cols if c.startswith("ee_pos_err_")]]
    assert float(got["min_margin"]) == pytest.approx(margin.min(), rel=1e-9, abs=1e-12)
    assert float(got["max_ee_pos_err"]) == pytest.approx(ee_err.max(), rel=1e-6, abs=1e-12)
    assert margin.min() > 0.0
