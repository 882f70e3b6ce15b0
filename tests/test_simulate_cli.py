"""`tipqp simulate` from the command line: the output folder, the summary, the figure, and the
one-line errors (MuJoCo missing, an existing --out, a ramp the floor model cannot hold)."""

import json
import subprocess
import sys

import pytest

from tipqp.paths import repo_root

FIG7 = repo_root() / "scenarios" / "fig7.toml"


def tipqp(*args, cwd=None, pre=""):
    code = f"import sys\n{pre}\nfrom tipqp.cli import main\nsys.exit(main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True, cwd=cwd)


def one_line_error(r, *words):
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith("  hint: ")]
    assert len(lines) == 1 and lines[0].startswith("tipqp: error:"), r.stderr
    for w in words:
        assert w in lines[0], r.stderr


def test_without_mujoco_one_line_names_the_extra(tmp_path):
    # sys.modules[name] = None makes `import mujoco` fail as if it were not installed
    r = tipqp(
        "simulate", FIG7, "--out", tmp_path / "out", "--steps", 4, cwd=tmp_path, pre="sys.modules['mujoco'] = None"
    )
    one_line_error(r, "pip install -e '.[sim]'")
    assert not (tmp_path / "out").exists()


def test_replay_writes_the_results(tmp_path):
    pytest.importorskip("mujoco", reason="MuJoCo is the optional extra sim: pip install -e '.[sim]'")
    out = tmp_path / "out"
    r = tipqp("simulate", FIG7, "--out", out, "--steps", 6, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert {"summary.json", "figure.png", "sim.csv", "log.csv", "model.xml"} <= {p.name for p in out.iterdir()}
    s = json.loads((out / "summary.json").read_text())
    assert s["mode"] == "replay" and s["rows"] == 6 and s["rows_compared"] == 6
    assert s["max_cop_zmp_mm"] < 0.1 and s["first_unload_t"] is None and not s["tipped"]
    assert s["support"] == "wheels" and len(s["contacts"]) == 3 and s["csp_inside_support_mm"] > 0.0
    head = (out / "sim.csv").read_text().splitlines()
    assert head[0].split(",")[:4] == ["t", "f_1", "f_2", "f_3"] and len(head) == 7
    # an existing result folder is replaced only with --force
    one_line_error(tipqp("simulate", FIG7, "--out", out, "--steps", 2, cwd=tmp_path), "an existing folder")
    r = tipqp(
        "simulate",
        FIG7,
        "--out",
        out,
        "--steps",
        2,
        "--force",
        "--mode",
        "closed-loop",
        "--support",
        "csp",
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["mode"] == "closed-loop" and s["rows"] == 2
    # on the CSP's vertices: the contacts are the scenario's polygon
    assert s["support"] == "csp" and abs(s["csp_inside_support_mm"]) < 1e-9 and s["contacts"][0] == [0.15, 0.0, -0.06]


def test_input_errors_are_one_line(tmp_path):
    pytest.importorskip("mujoco", reason="MuJoCo is the optional extra sim: pip install -e '.[sim]'")
    one_line_error(tipqp("simulate", FIG7, "--out", tmp_path / "o", "--steps", 0, cwd=tmp_path), "--steps")
    ramp = tmp_path / "ramp.toml"
    text = FIG7.read_text().replace("gravity = [0.0, 0.0, -9.81]", "gravity = [1.0, 0.0, -9.75]")
    assert text != FIG7.read_text()
    ramp.write_text(
        text.replace('model = "omms/planner.toml"', f'model = "{repo_root() / "scenarios" / "omms" / "planner.toml"}"')
    )
    one_line_error(
        tipqp("simulate", ramp, "--out", tmp_path / "o", "--steps", 2, cwd=tmp_path), "initial.gravity", "level floor"
    )
    assert not (tmp_path / "o").exists()
