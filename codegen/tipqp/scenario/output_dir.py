"""The output folder of `tipqp run`: checked before anything is computed, written beside itself
and swapped in whole, replaced only if tipqp wrote it.

A run writes into `.<name>.tipqp-tmp-<pid>-<random>` next to `--out` (same parent, so the
final rename is atomic) and exchanges it with the old folder at the end: a failed, killed or
out-of-disk run leaves the previous results as they were, and the next run into the same
parent removes temp folders whose process is gone.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from ..errors import TipqpError
from ..folder_swap import remove_stale, swap_in
from ..paths import repo_root

MARKER = ".tipqp-run"
MARKER_TEXT = "written by `tipqp run`; `tipqp run --force` may replace this folder\n"
# What `tipqp run` wrote before the marker existed: only these files, and a summary.json with these keys.
LEGACY_FILES = {"log.csv", "figure.png", "summary.json"}
LEGACY_KEYS = {"status", "steps", "max_u"}
_NAME_KEEP = 100  # a long --out name still leaves room for the temp folder's suffix (255 bytes)


def _tmp_prefix(name: str) -> str:
    return f".{name[:_NAME_KEEP]}.tipqp-tmp-{os.getpid()}-"


def _stale_pattern(name: str) -> re.Pattern:
    return re.compile(rf"^\.{re.escape(name[:_NAME_KEEP])}\.tipqp-(?P<kind>tmp|old)-(?P<pid>\d+)-")


def _err(out, expected: str, found: str) -> TipqpError:
    return TipqpError(out, "--out", expected, found)


def _protected(target: Path) -> str | None:
    """Why `target` may never be replaced, or None."""
    if target.parent == target:
        return "the filesystem root"
    if ".git" in target.parts:
        return "a folder inside a .git folder"
    places = [("the current folder", Path.cwd().resolve()), ("the tipqp checkout", repo_root().resolve())]
    try:
        places.append(("your home folder", Path.home().resolve()))
    except RuntimeError:  # no home (no $HOME, no passwd entry)
        pass
    for what, p in places:
        if target == p:
            return what
        if target in p.parents:
            return f"a folder that contains {what} ({p})"
    gen = (repo_root() / "generated").resolve()
    if target == gen or gen in target.parents:
        return f"generated code ({gen})"
    return None


def _written_by_tipqp(folder: Path) -> bool:
    marker = folder / MARKER
    if marker.is_file() and not marker.is_symlink():
        return True
    try:
        names = set(os.listdir(folder))
    except OSError:
        return False
    if not names or not names <= LEGACY_FILES or "summary.json" not in names:
        return False
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return False
    return isinstance(summary, dict) and LEGACY_KEYS <= set(summary)


def _check_existing(out, target: Path, force: bool) -> None:
    """target exists (lexists): refuse unless it is a folder tipqp run wrote and force is set."""
    if os.path.islink(target):
        dest = os.readlink(target)
        what = "a dangling symlink" if not os.path.exists(target) else "a symlink"
        raise _err(out, "a folder path that is not a symlink", f"{what} to {dest}")
    if not target.is_dir():
        raise _err(out, "a folder (or a path that does not exist yet)", "an existing file")
    if (target / ".git").exists():
        raise _err(out, "a folder written by tipqp run", "a folder that contains .git (never replaced)")
    if not force:
        raise TipqpError(
            out,
            None,
            "an output folder that does not exist yet",
            "an existing folder",
            hint="pass --force to overwrite it",
        )
    try:
        empty = not any(os.scandir(target))
    except OSError as exc:
        raise _err(out, "a readable folder", exc.strerror or str(exc)) from None
    if not empty and not _written_by_tipqp(target):
        raise _err(
            out,
            f"a folder written by tipqp run (it holds {MARKER}) or an empty one",
            "a folder tipqp did not write (--force replaces only tipqp's own results)",
        )


def check_output(out, force: bool) -> Path:
    """Validate --out before anything is computed; returns the absolute path to write.

    The parent's symlinks are resolved (a user's symlinked work folder is fine); --out itself
    must not be a symlink, so a link cannot send the replacement elsewhere.
    """
    given = os.fspath(out)
    if not given:
        raise _err(out, "a folder path", "an empty string")
    absolute = os.path.abspath(given)
    parent = Path(os.path.realpath(os.path.dirname(absolute)))
    name = os.path.basename(absolute)
    target = parent / name if name else parent
    why = _protected(target)
    if why:
        raise _err(out, "a results folder of its own", f"{why} (never replaced)")
    # The nearest existing ancestor must be a writable folder: the results are created beside --out.
    p = parent
    while not os.path.lexists(p):
        p = p.parent
    if not p.is_dir():
        raise _err(out, "a path whose parents are folders", f"{p} is a file")
    if not os.access(p, os.W_OK | os.X_OK):
        raise _err(out, "a writable parent folder", f"{p} is read-only for this user")
    if os.path.lexists(target):
        _check_existing(out, target, force)
    return target


@contextmanager
def fresh_output(out, target: Path, force: bool):
    """Yield an empty temporary folder beside `target`; on success it replaces `target` whole.

    Any failure (an exception, a kill) leaves `target` as it was. OSError while writing (disk
    full, a file-size limit, permissions) becomes a one-line TipqpError naming --out.
    """
    parent = target.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _err(out, "a parent folder that can be created", exc.strerror or str(exc)) from None
    remove_stale(parent, _stale_pattern(target.name), target)
    try:
        tmp = Path(tempfile.mkdtemp(prefix=_tmp_prefix(target.name), dir=parent))
    except OSError as exc:
        raise _err(out, "room to create a folder beside it", exc.strerror or str(exc)) from None
    try:
        yield tmp
        (tmp / MARKER).write_text(MARKER_TEXT)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)  # mkdtemp's 0700 would make the results private
        old = parent / f"{_tmp_prefix(target.name).replace('.tipqp-tmp-', '.tipqp-old-')}{tmp.name[-8:]}"
        swap_in(tmp, target, old, before_replace=lambda: _check_existing(out, target, force))
    except OSError as exc:
        where = f" ({exc.filename})" if exc.filename else ""
        raise _err(
            out,
            "room and permission to write the results",
            f"{exc.strerror or exc}{where}; the previous contents of --out are unchanged",
        ) from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
