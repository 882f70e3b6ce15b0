"""Concurrent runs and generates: per-process export scratch, a lock on the shared runtime build,
output folders swapped in whole, generated/<robot> replaced in one renameat2(RENAME_EXCHANGE),
and stale temp folders of killed generates cleaned at the next start."""

import csv
import fcntl
import json
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from tipqp import folder_swap
from tipqp.generate import pipeline
from tipqp.paths import repo_root, work_dir

FIG7 = repo_root() / "scenarios" / "fig7.toml"


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def _consistent(folder: Path) -> int:
    """log.csv and summary.json of one run: same number of steps, same largest u."""
    summary = json.loads((folder / "summary.json").read_text())
    with open(folder / "log.csv") as f:
        rows = list(csv.DictReader(f))
    assert summary["steps"] == len(rows), (folder, summary["steps"], len(rows))
    u = [float(r[k]) for r in rows for k in r if re.fullmatch(r"u_\d+", k)]
    assert max(u) == pytest.approx(summary["max_u"], rel=1e-12, abs=1e-15)
    return len(rows)


def test_parallel_runs_all_succeed_and_each_folder_is_whole(tmp_path):
    """4 runs into their own folders and 2 --force runs into one (20 and 23 steps, so a mix of
    the two would show), all at once: every run exits 0, every folder is one run's."""
    shared = tmp_path / "shared"
    jobs = [(tmp_path / f"own{i}", 20, False) for i in range(4)] + [(shared, 20, True), (shared, 23, True)]
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "tipqp", "run", str(FIG7), "--steps", str(n), "--out", str(out), "--no-timing"]
            + (["--force"] if force else []),
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for out, n, force in jobs
    ]
    results = [(p.pid, *p.communicate(timeout=600), p.returncode) for p in procs]
    for _pid, _out, err, rc in results:
        assert rc == 0, err
        assert "Traceback" not in err
    for i in range(4):
        assert _consistent(tmp_path / f"own{i}") == 20
    assert _consistent(shared) in (20, 23)
    assert sorted(os.listdir(tmp_path)) == sorted([f"own{i}" for i in range(4)] + ["shared"])
    # each run's export scratch is gone
    pids = {str(r[0]) for r in results}
    left = [n for n in os.listdir(work_dir()) if n.startswith("export-") and n.split("-")[2] in pids]
    assert not left, left


def test_symbolic_model_exports_into_its_own_scratch_and_removes_it(omms_cfg, monkeypatch):
    from tipqp.symbolic import model

    seen = []
    real = model.export_rigid_body

    def spy(urdf, frames, outdir, **kw):
        seen.append(Path(outdir))
        return real(urdf, frames, outdir, **kw)

    monkeypatch.setattr(model, "export_rigid_body", spy)
    sym = model.load_symbolic_model(omms_cfg)
    assert sym.functions["qp"] is not None
    (d,) = seen
    assert d.parent == work_dir() and d.name.startswith(f"export-{omms_cfg.robot}-{os.getpid()}-")
    assert d != work_dir() / "export" / omms_cfg.robot and not d.exists()


def test_stale_export_scratch_of_a_dead_run_is_removed(omms_cfg, monkeypatch):
    from tipqp.symbolic import model

    stale = work_dir() / f"export-{omms_cfg.robot}-{_dead_pid()}-zzzzzzzz"
    stale.mkdir(parents=True)

    def stop(*a, **k):
        raise RuntimeError("stop after the cleanup")

    monkeypatch.setattr(model, "export_rigid_body", stop)
    try:
        with pytest.raises(RuntimeError):
            model.load_symbolic_model(omms_cfg)
        assert not stale.exists()
    finally:
        if stale.exists():
            stale.rmdir()


def test_runtime_build_waits_for_the_lock(omms_runtime_lib):
    """build_runtime takes an flock on <build dir>/.lock: while another process holds it, it waits."""
    from tipqp.build import build_runtime
    from tipqp.model.planner_config import load_planner_config
    from tipqp.runtime_build import generated_dir

    cfg = load_planner_config(repo_root() / "scenarios" / "omms" / "planner.toml")
    bdir = Path(omms_runtime_lib).parent
    done = threading.Event()
    with open(bdir / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        t = threading.Thread(target=lambda: (build_runtime(generated_dir(cfg), bdir, cfg.robot), done.set()))
        t.start()
        time.sleep(1.5)
        assert not done.is_set(), "build_runtime did not wait for the lock"
    t.join(timeout=300)
    assert done.is_set()


# --- generate: _swap_in and the cleanup of stale folders ---------------------------------------


def _copy(folder: Path, tag: str) -> Path:
    folder.mkdir()
    for i in range(20):
        (folder / f"f{i}.c").write_text(tag)
    (folder / "manifest.json").write_text(tag)
    return folder


@pytest.mark.parametrize("exchange", [True, False])
def test_swap_in_replaces_whole_and_leaves_nothing(tmp_path, monkeypatch, exchange):
    if not exchange:

        def unsupported(*a, **k):
            raise folder_swap.Unsupported(22, "not here")

        monkeypatch.setattr(folder_swap, "renameat2", unsupported)
    target = _copy(tmp_path / "omms", "old")
    new = _copy(tmp_path / f".omms.tmp-{os.getpid()}-abcdefgh", "new")
    pipeline._swap_in(new, target)
    assert sorted(os.listdir(tmp_path)) == ["omms"]
    assert {p.read_text() for p in target.iterdir()} == {"new"}
    pipeline._swap_in(_copy(tmp_path / ".omms.tmp-1-x", "first"), tmp_path / "fresh")
    assert (tmp_path / "fresh" / "manifest.json").read_text() == "first"


def test_swap_in_never_leaves_a_moment_without_a_copy(tmp_path):
    """A second process stats generated/<robot>/manifest.json as fast as it can while 300
    generates swap in; with two renames it finds the window, with RENAME_EXCHANGE never."""
    target = _copy(tmp_path / "omms", "0")
    watcher = subprocess.Popen(
        [
            sys.executable,
            "-c",
            (
                "import os, sys\n"
                "p = sys.argv[1]; stop = sys.argv[2]; missing = 0\n"
                "open(sys.argv[3], 'w').close()\n"
                "while not os.path.exists(stop):\n"
                "    for _ in range(1000):\n"
                "        if not os.path.exists(p): missing += 1\n"
                "print(missing)\n"
            ),
            str(target / "manifest.json"),
            str(tmp_path / "stop"),
            str(tmp_path / "ready"),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    while not (tmp_path / "ready").exists():
        time.sleep(0.01)
    for i in range(300):
        pipeline._swap_in(_copy(tmp_path / f".omms.tmp-{os.getpid()}-{i:08d}", str(i)), target)
    (tmp_path / "stop").write_text("")
    out, _ = watcher.communicate(timeout=60)
    assert int(out) == 0
    assert (target / "manifest.json").read_text() == "299"


def test_generate_removes_stale_temp_old_and_export_folders(tmp_path, monkeypatch):
    dead, live = _dead_pid(), os.getpid()
    names = {
        f".omms.tmp-{dead}-abcdefgh": False,
        f".omms.tmp-{dead}-abcdefgh.export": False,
        f".omms.old-{dead}-abcdefgh": False,
        f".omms.old-{dead}": False,
        f".omms.tmp-{live}-abcdefgh": True,
        f".omms.tmp-{live}-abcdefgh.export": True,
        ".omms.tmp-k2j_x9az": True,  # no pid (older tipqp), recent: kept
        ".omms.tmp-q1w_e2rt": False,  # no pid, two hours old: removed
        f".mecanum6.tmp-{dead}-abcdefgh": True,  # another robot's: its own generate cleans it
    }
    (tmp_path / "omms").mkdir()
    for n in names:
        (tmp_path / n).mkdir()
    old = time.time() - 7200
    os.utime(tmp_path / ".omms.tmp-q1w_e2rt", (old, old))
    # generate() cleans before deciding whether anything needs regenerating; stop right after
    monkeypatch.setattr(pipeline, "input_record", lambda cfg: {"input_hash": "0" * 64})
    monkeypatch.setattr(pipeline, "is_fresh", lambda outdir, record: True)
    res = pipeline.generate(repo_root() / "scenarios" / "omms" / "planner.toml", tmp_path)
    assert not res.regenerated
    assert sorted(os.listdir(tmp_path)) == sorted(["omms"] + [n for n, keep in names.items() if keep])


def test_a_kill_between_the_fallback_renames_is_repaired(tmp_path):
    """Without renameat2 the previous copy sits at .omms.old-<pid>-* between the two renames;
    if the process dies there, the next generate puts it back instead of deleting it."""
    _copy(tmp_path / f".omms.old-{_dead_pid()}-abcdefgh", "previous")
    pipeline._remove_stale(tmp_path, "omms")
    assert sorted(os.listdir(tmp_path)) == ["omms"]
    assert (tmp_path / "omms" / "manifest.json").read_text() == "previous"
