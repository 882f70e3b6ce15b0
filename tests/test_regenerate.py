"""Regeneration after a model change (issue 7 part 6), on a copy of the mecanum6 robot in tmp_path:
a changed mass gives a new input hash, generate rewrites the code, the runtime builds against
it and the verify checks pass; an unchanged model makes generate a no-op in under 2 s."""

from __future__ import annotations

import shutil
import time

import numpy as np

from tipqp.build import build_runtime
from tipqp.generate import pipeline
from tipqp.generate.manifest import input_record, read_manifest
from tipqp.model.planner_config import load_planner_config
from tipqp.paths import repo_root
from tipqp.verify.report import all_checks


def _copy_robot(dst):
    src = repo_root() / "scenarios" / "mecanum6"
    for name in ("planner.toml", "mecanum6.urdf"):
        shutil.copy(src / name, dst / name)
    return dst / "planner.toml"


def test_mass_change_regenerates_builds_and_verifies(tmp_path):
    model = tmp_path / "model"
    model.mkdir()
    config = _copy_robot(model)
    out = tmp_path / "generated"
    first = pipeline.generate(config, out)
    assert first.regenerated

    # unchanged model: a no-op, fast, nothing rewritten
    stamp = (out / "mecanum6" / "manifest.json").stat().st_mtime_ns
    t0 = time.perf_counter()
    again = pipeline.generate(config, out)
    elapsed = time.perf_counter() - t0
    assert not again.regenerated and again.input_hash == first.input_hash
    assert (out / "mecanum6" / "manifest.json").stat().st_mtime_ns == stamp
    assert elapsed < 2.0

    # a heavier upper arm (link_2: 8.4 kg -> 9.9 kg)
    urdf = model / "mecanum6.urdf"
    text = urdf.read_text()
    assert text.count('<mass value="8.4"/>') == 1
    urdf.write_text(text.replace('<mass value="8.4"/>', '<mass value="9.9"/>'))
    cfg = load_planner_config(config)
    assert input_record(cfg)["input_hash"] != first.input_hash
    second = pipeline.generate(config, out)
    assert second.regenerated and second.input_hash != first.input_hash
    man = read_manifest(out / "mecanum6" / "manifest.json")
    assert man["input_hash"] == second.input_hash

    lib = build_runtime(out / "mecanum6", tmp_path / "runtime", "mecanum6")
    assert lib.is_file()
    # verify: freshness, the generated C vs CasADi of the changed model, CasADi vs Pinocchio, ...
    results = all_checks(cfg, 30, gdir=out / "mecanum6", work=tmp_path / "verify", c_samples=15)
    failed = [(r.name, r.max_error, r.detail) for r in results if not r.holds]
    assert failed == []
    # the changed model really carries the new mass: at rest the support force is the total weight
    from tipqp.symbolic.model import load_symbolic_model

    sym = load_symbolic_model(cfg, tmp_path / "export")
    q = np.zeros(cfg.nq)
    _, F_S, _, _ = sym.functions["monitor"](q, q, q, [0, 0, -9.81], np.zeros(1), cfg.csp.ravel())
    assert abs(float(F_S[2]) - 9.81 * (61.05 + 1.5)) < 1e-9
