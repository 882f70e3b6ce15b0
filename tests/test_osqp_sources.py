"""OSQP's own sources are shared by every robot (issue 13): a generated folder holds only its
workspace, the manifest records the solver sources' sha256, and a build stages them from the
pinned osqp package, refusing files that differ from the manifest."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import threading

import pytest

import tipqp.osqp_sources as osqp_sources
from tipqp.errors import TipqpError
from tipqp.generate.osqp_code import codegen_src_dir, package_sources
from tipqp.paths import repo_root

ROBOTS = ("omms", "mecanum6")


def _manifest(robot: str) -> dict:
    return json.loads((repo_root() / "generated" / robot / "manifest.json").read_text())


def test_generated_folders_hold_only_their_workspace():
    for robot in ROBOTS:
        gdir = repo_root() / "generated" / robot
        osqp = sorted(p.relative_to(gdir / "osqp").as_posix() for p in (gdir / "osqp").rglob("*") if p.is_file())
        assert osqp == [
            "osqp_configure.h",
            f"tipqp_{robot}_workspace.c",
            f"tipqp_{robot}_workspace.h",
            "tipqp_osqp_config.h",
        ]
        man = _manifest(robot)
        assert not [f for f in man["files"] if f.startswith(("osqp/src/", "osqp/inc/"))]
    sums = [_manifest(r)["qp"]["osqp"]["sources"]["sha256"] for r in ROBOTS]
    # one set of sources for all robots: the installed package's, file for file
    assert sums[0] == sums[1] == package_sources()
    assert len([k for k in sums[0] if k.startswith("src/")]) >= 10 and "inc/public/osqp.h" in sums[0]


def test_staged_sources_are_the_manifests(tmp_path):
    sources = _manifest("omms")["qp"]["osqp"]["sources"]["sha256"]
    staged = osqp_sources.stage_sources(sources, tmp_path)
    for rel, want in sources.items():
        assert hashlib.sha256((staged / rel).read_bytes()).hexdigest() == want
    assert "Apache" in (staged / "LICENSE").read_text()
    assert sorted(p.relative_to(staged).as_posix() for p in staged.rglob("*") if p.is_file()) == sorted(
        [*sources, "LICENSE"]
    )
    # staged once: a second call reuses the folder; an edited copy is set aside and staged again
    assert osqp_sources.stage_sources(sources, tmp_path) == staged
    (staged / "src" / "auxil.c").write_text("/* edited */\n")
    again = osqp_sources.stage_sources(sources, tmp_path)
    assert (
        again == staged and hashlib.sha256((again / "src/auxil.c").read_bytes()).hexdigest() == sources["src/auxil.c"]
    )
    assert [p.name for p in tmp_path.iterdir()] == [staged.name]


def test_concurrent_builds_stage_one_folder(tmp_path):
    sources = package_sources()
    out, errors = [], []

    def stage():
        try:
            out.append(osqp_sources.stage_sources(sources, tmp_path))
        except Exception as exc:  # reported below: a thread's exception is otherwise lost
            errors.append(exc)

    threads = [threading.Thread(target=stage) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and len(set(out)) == 1
    assert [p.name for p in tmp_path.iterdir()] == [out[0].name]


def _package_copy(tmp_path, monkeypatch):
    fake = tmp_path / "codegen_src"
    shutil.copytree(codegen_src_dir(), fake)
    monkeypatch.setattr(osqp_sources, "codegen_src_dir", lambda: fake)
    return fake


def test_a_package_with_other_sources_is_refused(tmp_path, monkeypatch):
    sources = package_sources()
    fake = _package_copy(tmp_path, monkeypatch)
    (fake / "src" / "kkt.c").write_text((fake / "src" / "kkt.c").read_text() + "\n/* another osqp */\n")
    with pytest.raises(TipqpError) as exc:
        osqp_sources.stage_sources(sources, tmp_path / "work")
    first = str(exc.value).splitlines()[0]
    assert str(fake / "src" / "kkt.c") in first and "sha256" in first and sources["src/kkt.c"][:16] in first
    assert "pinned osqp" in str(exc.value)
    (fake / "inc" / "private" / "qdldl.h").unlink()
    with pytest.raises(TipqpError, match="qdldl.h.*no such file"):
        osqp_sources.stage_sources({"inc/private/qdldl.h": sources["inc/private/qdldl.h"]}, tmp_path / "work")
    # nothing half-staged is left behind
    assert not any((tmp_path / "work").iterdir())


def test_a_manifest_without_sources_is_refused(tmp_path):
    gdir = tmp_path / "omms"
    shutil.copytree(repo_root() / "generated" / "omms", gdir)
    man = json.loads((gdir / "manifest.json").read_text())
    del man["qp"]["osqp"]["sources"]
    (gdir / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(TipqpError, match=r"qp\.osqp\.sources\.sha256.*older tipqp"):
        osqp_sources.osqp_sources(gdir)


def test_build_cli_refuses_other_osqp_sources_in_one_line(tmp_path):
    """`tipqp build` with an osqp package whose sources differ: exit 2, one line, no traceback."""
    code = (
        "import shutil, sys\n"
        "import tipqp.osqp_sources as s\n"
        "from tipqp.cli import main\n"
        f"fake = {str(tmp_path / 'src')!r}\n"
        "shutil.copytree(s.codegen_src_dir(), fake)\n"
        "open(fake + '/src/util.c', 'a').write('/* edited */')\n"
        "s.codegen_src_dir = lambda: __import__('pathlib').Path(fake)\n"
        "sys.exit(main(['build', '--config', 'scenarios/mecanum6/planner.toml']))\n"
    )
    # a work folder of its own: a folder staged earlier (checked against the manifest) would be reused
    env = {**os.environ, "TIPQP_WORK_DIR": str(tmp_path / "work")}
    proc = subprocess.run([sys.executable, "-c", code], cwd=repo_root(), env=env, capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    err = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert "src/util.c" in err[0] and "sha256" in err[0], err


def test_a_folder_of_the_old_layout_builds_from_its_own_copy(tmp_path):
    """Generated before the sources were shared: its manifest lists and hashes osqp/src, osqp/inc."""
    gdir = tmp_path / "omms"
    shutil.copytree(repo_root() / "generated" / "omms", gdir)
    man = json.loads((gdir / "manifest.json").read_text())
    staged = osqp_sources.stage_sources(man["qp"]["osqp"].pop("sources")["sha256"], tmp_path / "work")
    for d in ("src", "inc"):
        shutil.copytree(staged / d, gdir / "osqp" / d)
    for p in sorted((gdir / "osqp").rglob("*")):
        if p.is_file():
            man["files"][p.relative_to(gdir).as_posix()] = hashlib.sha256(p.read_bytes()).hexdigest()
    (gdir / "manifest.json").write_text(json.dumps(man))
    c_files, inc = osqp_sources.osqp_sources(gdir)
    assert c_files and all(f.startswith(str(gdir / "osqp" / "src")) for f in c_files)
    assert inc == [str(gdir / "osqp"), str(gdir / "osqp" / "inc" / "public"), str(gdir / "osqp" / "inc" / "private")]
