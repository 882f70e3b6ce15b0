"""`tipqp verify --scenario`'s physical row, run as its own process (verify and sim are separate
layers): replay the scenario in MuJoCo and print the comparison as one JSON line.

    python -m tipqp.sim.physical_check SCENARIO --lib libtipqp_<robot>.so [--steps N]
"""

from __future__ import annotations

import argparse
import json
import sys

from ..errors import TipqpError


def main(argv=None) -> int:
    from .simulate import prepare, run

    ap = argparse.ArgumentParser(prog="python -m tipqp.sim.physical_check", description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--lib", required=True, help="the compiled runtime library to replay")
    ap.add_argument("--steps", type=int)
    args = ap.parse_args(argv)
    try:
        s = run(prepare(args.scenario, args.steps, lib=args.lib), "replay")["summary"]
    except TipqpError as exc:
        print(f"tipqp: error: {exc}", file=sys.stderr)
        return 2
    keys = (
        "rows",
        "rows_compared",
        "rows_standing",
        "rows_after_load_step",
        "load_steps_t",
        "lag_window_s",
        "max_cop_zmp_mm",
        "median_cop_zmp_mm",
        "first_unload_t",
        "max_tilt_deg",
        "contact_time_constant_s",
        "timestep_s",
    )
    print(json.dumps({k: s[k] for k in keys}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
