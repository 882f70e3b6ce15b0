"""Step the compiled planner from Python: tipqp.Planner with keyword arguments, one call per 25 ms
step of a scenario, the state integrated here (on a robot: measured).

    .venv/bin/python examples/python_planner.py [SCENARIO] [--steps N] [--lib LIB] [--export-dir DIR]

SCENARIO defaults to scenarios/fig7.toml (the paper's experiment 2); LIB to the library `tipqp build`
makes for the scenario's robot; --export-dir is where the symbolic model (only needed for the
scenario's start pose) is exported (default: a scratch folder under .build/). Prints one line:
steps, solved steps, the smallest tip-over margin and the largest end-effector position error.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import tipqp
from tipqp.paths import repo_root
from tipqp.scenario.reference_planner import se2_step
from tipqp.scenario.run import load_scenario_config
from tipqp.scenario.scenario import load_scenario
from tipqp.symbolic.model import load_symbolic_model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", type=Path, default=repo_root() / "scenarios" / "fig7.toml")
    ap.add_argument("--steps", type=int, default=None)
    ap.add_argument("--lib", type=Path, default=None)
    ap.add_argument("--export-dir", type=Path, default=None)
    a = ap.parse_args()

    cfg = load_scenario_config(a.scenario)
    sym = load_symbolic_model(cfg, a.export_dir)
    sc = load_scenario(a.scenario, fk=sym.fk, n_steps=a.steps)
    if a.lib is None:
        from tipqp.runtime_build import build_for_config

        a.lib = build_for_config(cfg.file)

    dt = cfg.dt
    brake = cfg.gamma * np.asarray(cfg.qdd_max) * dt  # the fallback's rate change per step
    q, qd_prev, pose = sc.q0.copy(), np.zeros(cfg.nq), sc.base0.copy()
    solved, margins, ee_err = 0, [], []
    with tipqp.Planner(a.lib) as planner:  # leaving the block frees the library's planner slot
        for k in range(sc.n_steps):
            r = planner.step(
                q=q,
                qd_prev=qd_prev,
                base_pose=pose,
                g_C=sc.g_C,
                load=sc.load[k],
                csp=sc.csp,
                ee_ref_p=sc.ee_ref_p[k + 1],
                ee_ref_R=sc.ee_ref_R[k + 1].transpose(0, 2, 1),
                lam=sc.lam[k],
                tpc_on=bool(sc.tpc_on),
                task_gain=sc.task_gain,
                brake=brake,
            )
            ee_err.append(float(np.max(np.linalg.norm(r.ee_p.reshape(-1, 3) - sc.ee_ref_p[k], axis=1))))
            margins.append(r.margin)
            if not r.solved:
                print(f"step {k}: {r.status_str} (status {r.status}); the fallback command brakes")
                break
            solved += 1
            q, pose, qd_prev = q + dt * r.qd, se2_step(pose, r.V_C, dt), r.qd
    print(f"steps {len(margins)} solved {solved} min_margin {min(margins):.17g} max_ee_pos_err {max(ee_err):.17g}")


if __name__ == "__main__":
    main()
