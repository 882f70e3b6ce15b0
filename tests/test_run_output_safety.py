"""`tipqp run --out`: replaces only a folder tipqp wrote, never a protected one, and swaps the
results in whole, so a failed or killed run leaves the previous results byte-identical."""

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tipqp.errors import TipqpError
from tipqp.paths import repo_root
from tipqp.scenario import output_dir, run
from tipqp.scenario.output_dir import MARKER, check_output, fresh_output

FIG7 = repo_root() / "scenarios" / "fig7.toml"


def tipqp(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "tipqp", *map(str, args)], capture_output=True, text=True, cwd=cwd)


def _tree(folder: Path) -> dict:
    """Every entry below folder with its bytes (None for folders): equal trees are byte-identical."""

    def content(p):
        if p.is_symlink():
            return ("symlink", os.readlink(p))
        return None if p.is_dir() else p.read_bytes()

    return {p.relative_to(folder).as_posix(): content(p) for p in sorted(folder.rglob("*"))}


def _one_line_error(r, *words):
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith("  hint: ")]
    assert len(lines) == 1 and lines[0].startswith("tipqp: error:"), r.stderr
    for w in words:
        assert w in lines[0], r.stderr


def _results(folder: Path, marker=True) -> Path:
    folder.mkdir(parents=True)
    (folder / "log.csv").write_text("t,zmp_x\n0,0\n")
    (folder / "summary.json").write_text(json.dumps({"status": "ok", "steps": 1, "max_u": -1.0}) + "\n")
    if marker:
        (folder / MARKER).write_text(output_dir.MARKER_TEXT)
    return folder


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


# --- refused before anything is computed or touched ---------------------------------------


def test_dot_in_a_folder_with_other_files_is_refused_and_nothing_is_touched(tmp_path):
    (tmp_path / "notes.txt").write_text("precious")
    (tmp_path / "sub").mkdir()
    before = _tree(tmp_path)
    r = tipqp("run", FIG7, "--steps", 20, "--out", ".", "--force", cwd=tmp_path)
    _one_line_error(r, "--out", "the current folder")
    assert _tree(tmp_path) == before


@pytest.mark.parametrize(
    "which",
    [
        "repo root",
        "above the repo",
        "filesystem root",
        "generated",
        "generated/omms",
        "inside generated",
        "home",
        "inside .git",
    ],
)
def test_protected_folders_are_refused_before_the_scenario_is_read(which, monkeypatch):
    """run_scenario checks --out first: the scenario loader is never reached (so nothing can be
    written or deleted, even if a later stage had a bug)."""
    out = {
        "repo root": repo_root(),
        "above the repo": repo_root().parent,
        "filesystem root": Path("/"),
        "generated": repo_root() / "generated",
        "generated/omms": repo_root() / "generated" / "omms",
        "inside generated": repo_root() / "generated" / "omms" / "run1",
        "home": Path.home(),
        "inside .git": repo_root() / ".git" / "results",
    }[which]

    def must_not_run(*a, **k):
        raise AssertionError("the scenario was read before --out was checked")

    monkeypatch.setattr(run, "load_scenario_config", must_not_run)
    with pytest.raises(TipqpError) as info:
        run.run_scenario(FIG7, out, force=True, steps=20)
    assert "'--out'" in str(info.value) and "never replaced" in str(info.value)


def test_repo_root_and_generated_through_the_cli(tmp_path):
    for out in (repo_root(), repo_root() / "generated" / "omms"):
        before = sorted(os.listdir(out))
        _one_line_error(
            tipqp("run", FIG7, "--steps", 20, "--out", out, "--force", cwd=tmp_path), "--out", "never replaced"
        )
        assert sorted(os.listdir(out)) == before


def _make(kind: str, tmp_path: Path) -> Path:
    p = tmp_path / "out"
    if kind == "file":
        p.write_text("a file")
    elif kind == "symlink":
        _results(tmp_path / "real")
        p.symlink_to(tmp_path / "real")
    elif kind == "dangling symlink":
        p.symlink_to(tmp_path / "nowhere")
    elif kind == "folder with .git":
        _results(p)
        (p / ".git").mkdir()
    elif kind == "foreign folder":
        p.mkdir()
        (p / "thesis.tex").write_text("precious")
    elif kind == "results plus a foreign file":
        _results(p, marker=False)
        (p / "thesis.tex").write_text("precious")
    return p


@pytest.mark.parametrize(
    "kind,words",
    [
        ("file", ["an existing file"]),
        ("symlink", ["a symlink to"]),
        ("dangling symlink", ["a dangling symlink"]),
        ("folder with .git", ["contains .git"]),
        ("foreign folder", ["tipqp did not write"]),
        ("results plus a foreign file", ["tipqp did not write"]),
    ],
)
def test_what_force_does_not_replace(kind, words, tmp_path):
    p = _make(kind, tmp_path)
    before = _tree(tmp_path)
    r = tipqp("run", FIG7, "--steps", 20, "--out", p, "--force", cwd=tmp_path)
    _one_line_error(r, "--out", *words)
    assert _tree(tmp_path) == before and os.path.islink(p) == ("symlink" in kind)


def test_read_only_parent(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        if os.access(ro, os.W_OK):  # root writes anyway: then the OSError path below is what applies
            pytest.skip("running as root: a read-only mode does not stop this user")
        _one_line_error(tipqp("run", FIG7, "--out", ro / "x", cwd=tmp_path), "--out", "writable parent")
    finally:
        ro.chmod(0o755)


def test_cannot_create_the_temp_folder_is_one_line(tmp_path, monkeypatch):
    def no(*a, **k):
        raise PermissionError(errno.EACCES, "Permission denied", str(tmp_path))

    monkeypatch.setattr(output_dir.tempfile, "mkdtemp", no)
    target = check_output(tmp_path / "out", False)
    with pytest.raises(TipqpError) as info:
        with fresh_output(tmp_path / "out", target, False):
            pass
    assert "'--out'" in str(info.value) and "Permission denied" in str(info.value)


# --- what is replaced, and how ----------------------------------------------------------------


def test_force_replaces_tipqps_own_folder_and_marks_it(tmp_path):
    old = _results(tmp_path / "out")
    (old / "stale.txt").write_text("from an older run")
    r = tipqp("run", FIG7, "--steps", 20, "--out", old, "--force", "--no-timing", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(old)) == sorted([MARKER, "log.csv", "figure.png", "summary.json"])
    assert json.loads((old / "summary.json").read_text())["steps"] == 20
    assert sorted(os.listdir(tmp_path)) == ["out"]  # no temp folder left beside it


def test_results_of_an_older_tipqp_without_the_marker_are_recognised(tmp_path):
    legacy = _results(tmp_path / "out", marker=False)
    (legacy / "figure.png").write_bytes(b"png")
    assert check_output(legacy, True) == legacy.resolve()


def test_a_failed_write_keeps_the_previous_results(tmp_path, monkeypatch):
    """Disk full while the figure is written: one line naming --out, the old folder unchanged."""
    old = _results(tmp_path / "out")
    before = _tree(old)

    def disk_full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", str(a[-1]) if a else None)

    monkeypatch.setattr(run, "draw_figure", disk_full)
    with pytest.raises(TipqpError) as info:
        run.run_scenario(FIG7, old, force=True, steps=20)
    assert "'--out'" in str(info.value) and "No space left on device" in str(info.value)
    assert "unchanged" in str(info.value)
    assert _tree(old) == before and sorted(os.listdir(tmp_path)) == ["out"]


def test_file_size_limit_keeps_the_previous_results(tmp_path):
    """ulimit -f (as in the issue): the whole scenario's log.csv (~450 kB) exceeds the limit,
    the exporter's scratch files (< 260 kB each) do not."""
    import resource

    old = _results(tmp_path / "out")
    before = _tree(old)
    limit = 300 * 1024
    assert tipqp("build", cwd=tmp_path).returncode == 0  # the limited run must not have to link the library

    def cap():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    r = subprocess.run(
        [sys.executable, "-m", "tipqp", "run", str(FIG7), "--out", str(old), "--force"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        preexec_fn=cap,
    )
    _one_line_error(r, "--out", "unchanged")
    assert _tree(old) == before and sorted(os.listdir(tmp_path)) == ["out"]


def test_sigkill_while_writing_leaves_the_old_folder_byte_identical(tmp_path):
    old = _results(tmp_path / "out")
    before = _tree(old)
    proc = subprocess.Popen(
        [sys.executable, "-m", "tipqp", "run", str(FIG7), "--out", str(old), "--force"],
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    seen = False
    try:
        # Kill as soon as the temp folder beside --out exists: the run is writing its results.
        while time.monotonic() < deadline and proc.poll() is None:
            if any(n.startswith(".out.tipqp-tmp-") for n in os.listdir(tmp_path)):
                seen = True
                break
            time.sleep(0.002)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    assert seen, "the run ended before it was seen writing"
    assert _tree(old) == before
    leftovers = [n for n in os.listdir(tmp_path) if n != "out"]
    assert all(n.startswith(f".out.tipqp-tmp-{proc.pid}-") for n in leftovers), leftovers
    # the next run into the same parent removes the dead run's temp folder
    r = tipqp("run", FIG7, "--steps", 20, "--out", old, "--force", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(tmp_path)) == ["out"]


def test_stale_temp_folders_of_dead_runs_are_removed_live_ones_kept(tmp_path):
    dead, live = _dead_pid(), os.getpid()
    for name in (f".out.tipqp-tmp-{dead}-abcdefgh", f".out.tipqp-tmp-{live}-abcdefgh", f".other.tipqp-tmp-{dead}-x"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "log.csv").write_text("partial")
    target = check_output(tmp_path / "out", False)
    with fresh_output(tmp_path / "out", target, False) as tmp:
        (tmp / "log.csv").write_text("new")
    assert sorted(os.listdir(tmp_path)) == sorted(
        ["out", f".out.tipqp-tmp-{live}-abcdefgh", f".other.tipqp-tmp-{dead}-x"]
    )
    assert (tmp_path / "out" / MARKER).is_file()


def test_an_exception_while_writing_leaves_nothing_new(tmp_path):
    target = check_output(tmp_path / "out", False)
    with pytest.raises(RuntimeError):
        with fresh_output(tmp_path / "out", target, False) as tmp:
            (tmp / "log.csv").write_text("half")
            raise RuntimeError("matplotlib failed")
    assert os.listdir(tmp_path) == []
