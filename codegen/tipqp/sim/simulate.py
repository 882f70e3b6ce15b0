"""`tipqp simulate`: a scenario's planner in MuJoCo, replayed or in the loop; DIR/summary.json,
DIR/figure.png, DIR/sim.csv (per planner row), DIR/log.csv (the planner's log), DIR/model.xml."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from ..errors import TipqpError
from .mjcf import ContactModel, ModelError, check_level

MODES = ("replay", "closed-loop")


@dataclass
class Prepared:
    sc: object
    lib: Path
    input_hash: str


def prepare(path, steps=None, lib: Path | None = None) -> Prepared:
    """The scenario, checked for the simulation, and the compiled planner library (built in
    .build/ unless given)."""
    from ..runtime_build import build_for_config, require_fresh
    from ..scenario.run import load_scenario_config
    from ..scenario.scenario import load_scenario
    from ..symbolic.model import load_symbolic_model
    from .engine import import_mujoco

    import_mujoco()
    cfg = load_scenario_config(path)
    man = require_fresh(cfg)
    sym = load_symbolic_model(cfg)
    sc = load_scenario(path, fk=sym.fk, n_steps=steps)
    check_level(cfg, sc.g_C, sc.csp, sc.file)
    return Prepared(sc, Path(lib) if lib is not None else build_for_config(cfg.file), man["input_hash"])


def default_contact(sc) -> ContactModel:
    """Frictionless contacts for every run. Braked wheels (friction 1 at the contacts) were tried
    for the hold tasks: with the traction servo also holding the base, experiment 4 then diverged
    at t = 1.8 s under 1.2 kN (docs/simulation.md); the traction servo alone holds the base."""
    return ContactModel()


def _planner(prep: Prepared):
    from ..runtime.binding import Planner, StaleLibraryError

    p = Planner(prep.lib)
    try:
        p.check_hash(prep.input_hash)
    except StaleLibraryError as exc:
        raise TipqpError(
            prep.lib,
            "TIPQP_MANIFEST_HASH",
            exc.expected[:16],
            exc.found[:16],
            hint=f"run `tipqp build --config {prep.sc.cfg.file}`",
        ) from None
    return p


def run(
    prep: Prepared,
    mode: str = "replay",
    contact: ContactModel | None = None,
    error: ModelError = ModelError(),
    planner_csp=None,
    support: str | None = None,
    log=None,
) -> dict:
    """Simulate; returns outputs.analyse's dict plus 'result' (drivers.SimResult).
    planner_csp (closed loop): the polygon the planner is given instead of the scenario's CSP.
    support: "wheels" or "csp" (support.py; None: the robot's default). log (replay): the
    planner's (status, log, cols) of this scenario when already run, e.g. by `tipqp report`."""
    from ..scenario.run import run_compiled
    from .drivers import closed_loop, replay
    from .outputs import analyse
    from .support import support_for

    sc = prep.sc
    contact = contact or default_contact(sc)
    where = support_for(sc.cfg, sc.csp, support)
    if mode == "replay":
        status, log_rows, cols = log or run_compiled(sc, prep.lib, prep.input_hash, no_timing=True, progress=False)
        res = replay(sc, log_rows, cols, status, contact, error, where)
    elif mode == "closed-loop":
        res = closed_loop(sc, _planner(prep), contact, error, planner_csp, where)
    else:
        raise TipqpError(None, "--mode", " or ".join(MODES), mode)
    a = analyse(res, sc.csp)
    a["summary"].update(
        {
            "scenario": sc.name,
            "robot": sc.cfg.robot,
            "contact_time_constant_s": contact.time_constant,
            "contact_damping_ratio": contact.damping_ratio,
            "contact_impedance": list(contact.impedance),
            "friction": contact.friction,
            "timestep_s": contact.timestep,
            "load_scale": error.load_scale,
            "trunk_com_shift_m": list(error.trunk_com_shift),
        }
    )
    a["result"] = res
    return a


def simulate(
    path,
    out,
    mode: str = "replay",
    steps=None,
    force: bool = False,
    contact: ContactModel | None = None,
    error: ModelError = ModelError(),
    support: str | None = None,
) -> dict:
    from ..scenario.figure import write_csv
    from ..scenario.output_dir import check_output, fresh_output
    from ..scenario.scenario import check_steps
    from .outputs import draw, sim_columns, sim_table
    from .support import SUPPORTS

    # refused --out, --steps or --mode cost nothing and touch nothing
    target = check_output(out, force)
    check_steps(steps)
    if mode not in MODES:
        raise TipqpError(None, "--mode", " or ".join(MODES), mode)
    if support is not None and support not in SUPPORTS:
        raise TipqpError(None, "--support", " or ".join(SUPPORTS), support)
    prep = prepare(path, steps)
    a = run(prep, mode, contact, error, support=support)
    res = a["result"]
    with fresh_output(out, target, force) as tmp:
        write_csv(res.log, res.cols, tmp / "log.csv")
        write_csv(sim_table(a), sim_columns(len(res.sim.support.points)), tmp / "sim.csv")
        (tmp / "model.xml").write_text(res.sim.sm.xml)
        draw(a, tmp / "figure.png", prep.sc.title or prep.sc.name)
        (tmp / "summary.json").write_text(json.dumps(a["summary"], indent=2) + "\n")
    return a["summary"]
