"""`tipqp generate`: deterministic, a no-op when nothing changed, and never half-written."""

import filecmp
import time

import pytest

from tipqp.generate import pipeline
from tipqp.generate.manifest import read_manifest
from tipqp.paths import repo_root


def _tree(d):
    return {p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def generated_copy(omms_cfg, tmp_path_factory):
    out = tmp_path_factory.mktemp("gen")
    res = pipeline.generate(omms_cfg.file, out, force=True)
    assert res.regenerated
    return res


def test_generation_is_byte_identical_to_committed(generated_copy):
    committed = repo_root() / "generated" / "omms"
    fresh = _tree(generated_copy.outdir)
    assert set(fresh) == set(_tree(committed))
    different = [n for n in fresh if not filecmp.cmp(generated_copy.outdir / n, committed / n, shallow=False)]
    assert different == []


def test_manifest_records_inputs_and_signatures(generated_copy, omms_cfg):
    man = read_manifest(generated_copy.outdir / "manifest.json")
    assert man["input_hash"] == generated_copy.input_hash
    assert set(man["functions"]) == {"fk", "monitor", "qp"}
    qp = man["functions"]["qp"]
    assert [p["name"] for p in qp["inputs"]] == [
        "q",
        "qd_prev",
        "g_C",
        "load",
        "task_vel",
        "lambda",
        "tpc_on",
        "csp",
        "posture",
        "posture_weight",
        "limit_weight",
    ]
    # the diagonal form: x = [qd; s], P n x n; OSQP's workspace is generated with s eliminated (n = nq)
    assert qp["outputs"][0]["rows"] == omms_cfg.nq + omms_cfg.ns
    assert man["qp"]["osqp_form"] == "eliminated" and man["qp"]["osqp"]["n"] == omms_cfg.nq
    assert man["tools"]["casadi"] and man["urdf"]["sha256"] and man["planner_config"]["sha256"]
    for rel, digest in man["files"].items():
        import hashlib

        assert hashlib.sha256((generated_copy.outdir / rel).read_bytes()).hexdigest() == digest


def test_unchanged_model_is_a_fast_no_op(generated_copy, omms_cfg):
    before = _tree(generated_copy.outdir)
    t0 = time.perf_counter()
    res = pipeline.generate(omms_cfg.file, generated_copy.outdir.parent)
    elapsed = time.perf_counter() - t0
    assert not res.regenerated
    assert _tree(generated_copy.outdir) == before
    assert elapsed < 2.0


@pytest.mark.parametrize("stage", ["write_osqp", "build_functions", "rigid_body"])
def test_failure_at_any_stage_leaves_previous_code_intact(generated_copy, omms_cfg, monkeypatch, stage):
    before = _tree(generated_copy.outdir)

    def boom(*a, **k):
        raise RuntimeError(f"injected failure in {stage}")

    target = {"write_osqp": "write_osqp", "build_functions": "build_functions", "rigid_body": "export_rigid_body"}[
        stage
    ]
    monkeypatch.setattr(pipeline, target, boom)
    with pytest.raises(RuntimeError, match="injected"):
        pipeline.generate(omms_cfg.file, generated_copy.outdir.parent, force=True)
    assert _tree(generated_copy.outdir) == before
    leftovers = [p.name for p in generated_copy.outdir.parent.iterdir() if p.name != "omms"]
    assert leftovers == []
