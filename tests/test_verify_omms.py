"""`tipqp verify` on the paper's robot (committed generated/omms), and a stale manifest caught."""

import json
import shutil

from tipqp.cli import main
from tipqp.paths import repo_root
from tipqp.verify.report import all_checks, print_table


def test_verify_all_checks_hold_on_omms(omms_cfg, omms_runtime_lib, tmp_path, capsys):
    fig7 = repo_root() / "scenarios" / "fig7.toml"
    results = all_checks(omms_cfg, 120, [fig7], work=tmp_path, c_samples=120, runtime_lib=omms_runtime_lib, steps=100)
    print_table(results)
    table = capsys.readouterr().out
    assert all(r.holds for r in results), table
    # the 32 cross-checks with check 6's 8 rows once more for the second QP backend, and MuJoCo's
    # physical row (docs/simulation.md)
    assert len(results) == 41, table
    assert results[-1].name.startswith("physical:"), table
    assert "check" in table.splitlines()[0] and "holds" in table.splitlines()[0]


def test_stale_manifest_is_caught_with_the_regenerate_command(tmp_path, capsys):
    copy = tmp_path / "omms"
    shutil.copytree(repo_root() / "generated" / "omms", copy)
    man = json.loads((copy / "manifest.json").read_text())
    man["input_hash"] = "0" * 64
    (copy / "manifest.json").write_text(json.dumps(man))
    rc = main(["verify", "--model", str(copy), "--json", str(tmp_path / "v.json"), "--work", str(tmp_path / "w")])
    out = capsys.readouterr().out
    assert rc == 1
    assert "STALE: manifest 0000000000000000" in out and "run `tipqp generate --config" in out, out
    assert json.loads((tmp_path / "v.json").read_text())[0]["holds"] is False


def test_model_folder_without_manifest_is_a_user_error(tmp_path, capsys):
    rc = main(["verify", "--model", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("tipqp: error: ") and "Traceback" not in err, err
    assert "manifest.json" in err.splitlines()[0] and "found no readable manifest.json" in err.splitlines()[0], err


def test_corrupted_copy_is_caught_by_verify(omms_cfg, tmp_path, capsys):
    """One coefficient of one generated function flipped in a copy: `tipqp verify --model` names
    the modified file and the function whose values no longer match CasADi."""
    import re

    copy = tmp_path / "omms"
    shutil.copytree(repo_root() / "generated" / "omms", copy)
    c = copy / "tipqp_omms_casadi.c"
    text = c.read_text()
    m = next(
        m
        for m in re.compile(r"=(-?\d\.\d{16}e[+-]\d\d);").finditer(text, text.index("static int casadi_f"))
        if float(m.group(1)) != 0.0
    )
    c.write_text(text[: m.start(1)] + repr(-float(m.group(1))) + text[m.end(1) :])
    rc = main(
        [
            "verify",
            "--model",
            str(copy),
            "--samples",
            "5",
            "--c-samples",
            "20",
            "--work",
            str(tmp_path / "w"),
            "--json",
            str(tmp_path / "v.json"),
        ]
    )
    out = capsys.readouterr().out
    assert rc == 1
    assert "MODIFIED since generation: tipqp_omms_casadi.c" in out, out
    assert "VALUES DIFFER" in out, out
    failed = [r["name"] for r in json.loads((tmp_path / "v.json").read_text()) if not r["holds"]]
    assert failed[0].startswith("freshness: generated files") and any(
        n.startswith("generated C tipqp_omms_") for n in failed
    )
