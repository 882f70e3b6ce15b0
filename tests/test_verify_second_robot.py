"""`tipqp verify --model` on a second robot the test writes itself (tests/second_robot.py):
four omni wheels, one 5-joint arm, a position task, one load — generated and built in tmp."""

import json

import pytest
from second_robot import write_second_robot

from tipqp.cli import main


@pytest.fixture(scope="module")
def quad(tmp_path_factory):
    from tipqp.generate.pipeline import generate

    root = tmp_path_factory.mktemp("quad")
    config, scenario = write_second_robot(root / "model")
    res = generate(config, out_root=root / "generated")
    return config, scenario, res.outdir, root


def test_verify_passes_on_second_robot(quad, capsys):
    config, scenario, gdir, root = quad
    out = root / "verify.json"
    rc = main(
        [
            "verify",
            "--model",
            str(gdir),
            "--samples",
            "120",
            "--c-samples",
            "200",
            "--scenario",
            str(scenario),
            "--json",
            str(out),
            "--work",
            str(root / "work"),
        ]
    )
    text = capsys.readouterr().out
    assert rc == 0, text
    results = json.loads(out.read_text())
    assert all(r["holds"] for r in results), text
    names = " | ".join(r["name"] for r in results)
    for want in (
        "freshness",
        "generated C tipqp_quad_qp",
        "generated C tipqp_quad_monitor",
        "generated C tipqp_quad_fk",
        "frame placements (12 frames)",
        "bias term",
        "gravity term",
        "adam-robotics",
        "per-body sum",
        "fitted slope",
        "left invariance",
        "QP solutions scenario [osqp]: TPC rows",
        "QP solutions scenario [daqp]: TPC rows",
        "KKT",
        "compiled vs reference",
    ):
        assert want in names, want
    by = {r["name"]: r for r in results}
    c_qp = by["generated C tipqp_quad_qp vs CasADi (relative)"]
    assert c_qp["samples"] >= 200 and c_qp["max_error"] <= 1e-12 and c_qp["detail"] == "sparsity identical"
    slope = next(r for r in results if "fitted slope" in r["name"])
    assert slope["max_error"] < 0.05, slope  # |slope - 1|
    loop = [r for r in results if r["name"].startswith("closed loop scenario")]
    assert len(loop) == 8 and all(r["samples"] == 80 for r in loop)  # four per QP backend


def test_stale_second_robot_is_reported_with_the_regenerate_command(quad, capsys, tmp_path):
    config, _, gdir, root = quad
    import shutil

    copy = tmp_path / "generated" / "quad"
    shutil.copytree(gdir, copy)
    # The model changes after generation: the manifest no longer names the code.
    (config.parent / "planner.toml").write_text(config.read_text().replace("sample_time = 0.02", "sample_time = 0.025"))
    try:
        rc = main(
            [
                "verify",
                "--model",
                str(copy),
                "--samples",
                "5",
                "--json",
                str(tmp_path / "v.json"),
                "--work",
                str(tmp_path / "w"),
            ]
        )
    finally:
        (config.parent / "planner.toml").write_text(
            config.read_text().replace("sample_time = 0.025", "sample_time = 0.02")
        )
    text = capsys.readouterr().out
    assert rc == 1
    assert "STALE" in text and f"tipqp generate --config {config}" in text, text
    (res,) = json.loads((tmp_path / "v.json").read_text())
    assert res["holds"] is False and res["name"].startswith("freshness")
