"""The physical claims of `tipqp simulate` (tipqp.sim.claims, docs/simulation.md), asserted on the
path `tipqp report` takes: the compiled planner's runs (scenario.log_view.Run, keyed as the
report's), replayed in MuJoCo once per module and shared by the tests:

* experiments 1-4 on the wheels: the CoP of the contact forces within 0.1 mm of the planner's ZMP
  on every row (and a log shifted by one row is not);
* experiment 3's load law on the small CSP without the TPC, the robot standing on the CSP's
  vertices: a rear contact unloads within 5 ms of the time the planner's ZMP leaves the CSP;
* the binding scenarios with the TPC on the wheels: every contact loaded, the CoP inside the CSP;
  without the TPC the CoP leaves it.
"""

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="MuJoCo is the optional extra sim: pip install -e '.[sim]'")

from tipqp.paths import repo_root  # noqa: E402
from tipqp.runtime_build import require_fresh  # noqa: E402
from tipqp.scenario.log_view import Run  # noqa: E402
from tipqp.scenario.report import EXPERIMENTS  # noqa: E402
from tipqp.scenario.run import run_compiled  # noqa: E402
from tipqp.scenario.scenario import load_scenario  # noqa: E402
from tipqp.sim import claims as pc  # noqa: E402
from tipqp.sim.simulate import prepare, run  # noqa: E402
from tipqp.symbolic.model import load_symbolic_model  # noqa: E402

SCEN = repo_root() / "scenarios"
# the static binding starts at t = 1.725 s: its first 3 s suffice and save 7 s of simulation
SHORT = {"static_tpc": 120}
LIMITS = "binding_static_tpc_limits"


@pytest.fixture(scope="module")
def hash_and_sym(omms_cfg):
    return require_fresh(omms_cfg)["input_hash"], load_symbolic_model(omms_cfg)


def _run(key, fname, lib, input_hash, sym, steps=None):
    sc = load_scenario(SCEN / fname, fk=sym.fk, n_steps=steps)
    st, log, cols = run_compiled(sc, lib, input_hash, no_timing=True, progress=False)
    return Run(key, sc, int(st), log, cols)


@pytest.fixture(scope="module")
def replays(omms_runtime_lib, hash_and_sym):
    input_hash, sym = hash_and_sym
    files = {key: fname for key, fname, _ in EXPERIMENTS}
    need = [*pc.EXPERIMENT_KEYS, *pc.BINDING_TWINS, *pc.BINDING_TWINS.values()]
    runs = {k: _run(k, files[k], omms_runtime_lib, input_hash, sym, SHORT.get(k)) for k in need}
    return pc.report_replays(runs, omms_runtime_lib, input_hash)


@pytest.fixture(scope="module")
def limits(omms_runtime_lib):
    return run(prepare(SCEN / f"{LIMITS}.toml", 120, lib=omms_runtime_lib), "replay")


@pytest.mark.parametrize("name", pc.EXPERIMENT_KEYS)
def test_replayed_cop_is_the_planners_zmp(replays, name):
    a = replays[name]
    s, rows = a["summary"], a["rows"]
    assert s["support"] == "wheels" and len(s["contacts"]) == 3
    # every planner row is compared: the robot stands on all contacts throughout
    assert s["rows_compared"] == s["rows"] == len(a["result"].log) and s["first_unload_t"] is None
    assert s["max_cop_zmp_mm"] < pc.COP_ZMP_MM, s
    # sharp: the CoP against the next row's ZMP is off by more than the bound somewhere
    shifted = np.linalg.norm(rows["cop"][:-1] - rows["zmp"][1:], axis=1).max() * 1e3
    assert shifted > 3 * s["max_cop_zmp_mm"] and pc.shifted_mm(a) == pytest.approx(shifted)


def test_small_csp_overload_unloads_a_rear_contact_when_the_zmp_leaves(replays):
    a = replays[pc.SMALL_CSP_KEY + pc.ON_CSP]
    s = a["summary"]
    assert s["support"] == "csp" and s["contacts"] == a["result"].sim.csp.tolist()
    assert s["zmp_crossing_t"] == pytest.approx(1.7022, abs=1e-3)  # the planner's own prediction
    assert s["first_unloaded_contact"] in (2, 3)  # p2, p3: the rear vertices, opposite p1
    assert abs(s["unload_minus_crossing_ms"]) < pc.UNLOAD_MS, s
    # before the crossing the CoP still is the ZMP; after it the robot tips over the front edge
    assert s["max_cop_zmp_mm"] < pc.COP_ZMP_MM and s["tipped"] and s["max_tilt_deg"] > 10.0


def test_on_its_wheels_the_same_overload_stands(replays):
    # the real support reaches 150 mm beyond p1: the ZMP 15 mm outside the CSP still loads all
    s = replays[pc.SMALL_CSP_KEY]["summary"]
    assert s["zmp_crossing_t"] == pytest.approx(1.7022, abs=1e-3) and s["first_unload_t"] is None
    assert s["rows_compared"] == s["rows"] == len(replays[pc.SMALL_CSP_KEY]["result"].log)
    assert s["max_cop_zmp_mm"] < pc.COP_ZMP_MM
    assert s["min_cop_margin_mm"] < -10.0 and s["min_cop_support_margin_mm"] > 50.0


def test_binding_scenarios_keep_every_contact_loaded_with_the_tpc(replays, limits):
    with_tpc = {**{k: replays[k] for k in pc.BINDING_TWINS}, LIMITS: limits}
    for name, a in with_tpc.items():
        s = a["summary"]
        assert s["first_unload_t"] is None and s["rows_compared"] == s["rows"] and not s["tipped"], (name, s)
        assert s["min_contact_force_n"] > 100.0, (name, s)
        # the ZMP rides the CSP's edge (the TPC binds) and the CoP with it, to the tolerance
        assert s["min_zmp_margin_mm"] < 1e-3, (name, s)
        assert pc.cop_csp_margin_solved(a) > -pc.CSP_TOL_MM, name
    # sharp: without the TPC, on the same wheels, the CoP leaves the CSP by more than the tolerance
    for twin in pc.BINDING_TWINS.values():
        assert replays[twin]["summary"]["min_cop_margin_mm"] < -3 * pc.CSP_TOL_MM, twin
    cl = pc.binding_loaded(with_tpc, {v: replays[v] for v in pc.BINDING_TWINS.values()})
    assert cl.holds, cl.measured


def test_the_report_claims_hold(replays):
    claims = pc.claims_from(replays)
    assert len(claims) == 3 and all(c.holds for c in claims), [c.measured for c in claims if not c.holds]
    assert all(c.experiment == pc.WHO for c in claims)


def test_a_claim_fails_on_a_bad_replay(replays):
    a = replays["fig7"]
    bad = {**a, "summary": {**a["summary"], "max_cop_zmp_mm": 2 * pc.COP_ZMP_MM}}
    assert not pc.cop_zmp({"fig7": bad}).holds
    late = replays[pc.SMALL_CSP_KEY + pc.ON_CSP]
    s = late["summary"]
    moved = {**late, "summary": {**s, "first_unload_t": s["zmp_crossing_t"] + 2 * pc.UNLOAD_MS * 1e-3}}
    assert not pc.unload_at_crossing(moved).holds
    # the CSP's vertices as the support: a TPC holding the ZMP on the edge leaves no load there
    assert not pc.binding_loaded({pc.SMALL_CSP_KEY: late}).holds
