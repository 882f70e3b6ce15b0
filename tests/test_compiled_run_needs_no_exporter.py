"""A compiled `tipqp run` needs only generated/<robot>/ and the built library (issue 13): with the
symbolic model and the exporter made unavailable, it anchors the task with the generated fk
through the library and writes, byte for byte, the log of a run anchored by the symbolic model."""

from __future__ import annotations

import numpy as np
import pytest

import tipqp.symbolic.exporter
import tipqp.symbolic.model
from tipqp.generate.manifest import read_manifest
from tipqp.paths import repo_root
from tipqp.runtime.library_fk import LibraryFk
from tipqp.runtime_build import build_for_config, generated_dir
from tipqp.scenario.figure import write_csv
from tipqp.scenario.run import run_compiled, run_scenario
from tipqp.scenario.scenario import load_scenario


def _unavailable(*_args, **_kwargs):
    raise AssertionError("a compiled run reached the symbolic model or the exporter")


@pytest.mark.parametrize(
    "scenario, sym_fixture",
    [("fig7.toml", "omms_sym"), ("mecanum6_reach.toml", "mecanum6_sym")],
)
def test_compiled_run_without_the_exporter_writes_the_same_log(scenario, sym_fixture, request, tmp_path, monkeypatch):
    sym = request.getfixturevalue(sym_fixture)
    path = repo_root() / "scenarios" / scenario
    lib = build_for_config(sym.cfg.file)
    man = read_manifest(generated_dir(sym.cfg) / "manifest.json")
    # the log as before: the task anchored at the start pose with the symbolic model's fk
    sc = load_scenario(path, fk=sym.fk)
    _, log, cols = run_compiled(sc, lib, man["input_hash"], no_timing=True, progress=False)
    write_csv(log, cols, tmp_path / "before.csv")

    for module, name in (
        (tipqp.symbolic.model, "load_symbolic_model"),
        (tipqp.symbolic.model, "export_rigid_body"),
        (tipqp.symbolic.exporter, "export_rigid_body"),
        (tipqp.symbolic.exporter, "exporter_binary"),
    ):
        monkeypatch.setattr(module, name, _unavailable)
    summary = run_scenario(path, tmp_path / "out", no_timing=True, progress=False)
    assert summary["steps"] == len(log) > 100
    assert (tmp_path / "out" / "log.csv").read_bytes() == (tmp_path / "before.csv").read_bytes()
    assert (tmp_path / "out" / "figure.png").stat().st_size > 20000


def test_library_fk_is_the_symbolic_fk_to_the_bit(omms_sym):
    fk = LibraryFk(build_for_config(omms_sym.cfg.file), "omms", omms_sym.cfg.nq, len(omms_sym.cfg.end_effectors))
    rng = np.random.default_rng(13)
    for q in rng.uniform(-np.pi, np.pi, (200, omms_sym.cfg.nq)):
        (p, R), (p_ref, R_ref) = fk(q), omms_sym.fk(q)
        assert p.shape == p_ref.shape and R.shape == R_ref.shape
        assert np.array_equal(p, p_ref) and np.array_equal(R, R_ref)
    with pytest.raises(ValueError, match="shape"):
        fk(np.zeros(omms_sym.cfg.nq + 1))


def test_sweep_without_the_exporter_matches_a_symbolically_anchored_sweep(omms_sym, tmp_path, monkeypatch):
    """`tipqp sweep` anchors with the library's fk too: the same points as a sweep of the scenario
    anchored by the symbolic model, with the exporter unavailable."""
    from tipqp.scenario.sweep import run_sweep, sweep

    path = repo_root() / "scenarios" / "fig7.toml"
    lams = [0.1, 1.0]
    lib = build_for_config(omms_sym.cfg.file)
    before = run_sweep(load_scenario(path, fk=omms_sym.fk, n_steps=40), lib, lams, processes=1)
    for module, name in (
        (tipqp.symbolic.model, "load_symbolic_model"),
        (tipqp.symbolic.exporter, "export_rigid_body"),
        (tipqp.symbolic.exporter, "exporter_binary"),
    ):
        monkeypatch.setattr(module, name, _unavailable)
    after = sweep(path, tmp_path / "sweep", lams, processes=1, steps=40, progress=False)
    assert [p.lam for p in after] == [p.lam for p in before]
    assert [p.__dict__ for p in after] == [p.__dict__ for p in before]
    assert (tmp_path / "sweep" / "sweep.csv").read_text().count("\n") == 3
