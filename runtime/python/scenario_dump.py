"""A tipqp.scenario.Scenario written as the binary file the C harnesses read.

runtime/tools/scenario_driver.c runs it under AddressSanitizer, valgrind or for a soak, without
Python in the process (an ASan library cannot be loaded into a normal Python interpreter).
Layout (little-endian): 9 int64 [magic "TIPQPSC1", version 4, n, nq, ns, nee, nload, tpc_on,
continue_on_fault], then float64: task_gain, margin_threshold, task_relax_weight, posture_weight, limit_weight,
q0[nq], qd0[nq], base0[3], g_C[3], csp[3 ns], lambda[n], load[n nload], ee_ref_p[(n+1) 3 nee],
ee_ref_R[(n+1) 9 nee] (each rotation column-major), brake[nq] (gamma qdd_max dt, as
Planner.run_scenario passes it), posture[nq] (the posture term's target; q0 when the scenario has none).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

MAGIC = int.from_bytes(b"TIPQPSC1", "little")


def scenario_arrays(sc) -> list[np.ndarray]:
    """The float64 arrays of the dump, in file order."""
    n = sc.n_steps
    ref_R = np.asarray(sc.ee_ref_R, dtype=np.float64).transpose(0, 1, 3, 2).reshape(n + 1, -1)
    brake = sc.cfg.brake
    scalars = [sc.task_gain, sc.margin_threshold, sc.task_relax_weight, sc.posture_weight, sc.limit_weight]
    return [
        np.array(scalars),
        np.asarray(sc.q0),
        np.zeros(sc.cfg.nq),
        np.asarray(sc.base0),
        np.asarray(sc.g_C),
        np.asarray(sc.csp).reshape(-1),
        np.asarray(sc.lam),
        np.asarray(sc.load).reshape(-1),
        np.asarray(sc.ee_ref_p).reshape(-1),
        ref_R.reshape(-1),
        brake,
        np.asarray(sc.posture_target),
    ]


def write_scenario_dump(sc, path: Path) -> Path:
    path = Path(path)
    head = np.array(
        [
            MAGIC,
            4,
            sc.n_steps,
            sc.cfg.nq,
            sc.cfg.ns,
            len(sc.cfg.end_effectors),
            len(sc.cfg.loads),
            int(bool(sc.tpc_on)),
            int(bool(getattr(sc, "continue_on_fault", False))),
        ],
        dtype="<i8",
    )
    with open(path, "wb") as f:
        f.write(head.tobytes())
        for a in scenario_arrays(sc):
            f.write(np.ascontiguousarray(a, dtype="<f8").tobytes())
    return path


def read_log(path: Path, cols: int) -> np.ndarray:
    """A log written by the driver: raw float64 rows of run()'s log_cols columns."""
    return np.fromfile(path, dtype="<f8").reshape(-1, cols)
