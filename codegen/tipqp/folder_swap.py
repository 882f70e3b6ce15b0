"""Replacing a whole folder without a moment in which no complete copy exists, and the
leftovers of a process that was killed while doing it.

`os.rename` cannot replace a non-empty folder, and two renames (target away, new in) leave a
window in which the target does not exist. Linux >= 3.15 has renameat2(RENAME_EXCHANGE),
which swaps two paths in one step, and RENAME_NOREPLACE, which refuses to overwrite.
"""

from __future__ import annotations

import ctypes
import errno
import os
import re
import shutil
import time
from pathlib import Path
from typing import Any

_AT_FDCWD = -100
RENAME_NOREPLACE = 1
RENAME_EXCHANGE = 2

_renameat2: Any
try:
    _renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    _renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    _renameat2.restype = ctypes.c_int
except AttributeError:  # libc without the wrapper (glibc < 2.28, musl < 1.2.?)
    _renameat2 = None


class Unsupported(OSError):
    """renameat2 with this flag is not available here (old kernel or libc, or the filesystem)."""


def renameat2(src, dst, flags: int) -> None:
    """renameat2(2) on two paths; Unsupported when the system or filesystem lacks it."""
    if _renameat2 is None:
        raise Unsupported(errno.ENOSYS, "renameat2 is not in this libc", str(src))
    if _renameat2(_AT_FDCWD, os.fsencode(src), _AT_FDCWD, os.fsencode(dst), flags) != 0:
        err = ctypes.get_errno()
        # EINVAL: the filesystem does not implement the flag (e.g. some FUSE, NFS, overlay setups).
        if err in (errno.ENOSYS, errno.EINVAL):
            raise Unsupported(err, os.strerror(err), str(src), None, str(dst))
        raise OSError(err, os.strerror(err), str(src), None, str(dst))


def exchange(a, b) -> None:
    """Swap the folders at paths a and b atomically (both must exist)."""
    renameat2(a, b, RENAME_EXCHANGE)


def rename_noreplace(src, dst) -> None:
    """Rename src to dst, failing with FileExistsError if dst exists (even an empty folder)."""
    try:
        renameat2(src, dst, RENAME_NOREPLACE)
    except OSError as exc:
        if exc.errno == errno.EEXIST:
            raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), str(dst)) from None
        raise


def swap_in(new: Path, target: Path, old: Path, before_replace=None) -> None:
    """Put the folder `new` at `target` and remove what was there.

    With renameat2 no moment exists without a complete copy at `target`. Without it (old
    kernel, a filesystem that lacks the flags) the previous copy is renamed to `old` first,
    so a kill between the two renames leaves it there, and `remove_stale` puts it back.
    before_replace(): called when `target` exists, right before it is replaced (a last check).
    """
    try:
        rename_noreplace(new, target)
        return
    except FileExistsError:
        pass
    except Unsupported:
        if not os.path.lexists(target):
            os.rename(new, target)
            return
    if before_replace is not None:
        before_replace()
    try:
        exchange(new, target)
    except Unsupported:
        os.rename(target, old)
        os.rename(new, target)
        shutil.rmtree(old, ignore_errors=True)
        return
    # After the exchange `new` names the previous copy.
    shutil.rmtree(new, ignore_errors=True)


def pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


def remove_stale(
    parent: Path, pattern: re.Pattern, target: Path | None = None, max_age_s: float | None = None
) -> list[Path]:
    """Remove the folders in `parent` whose names match `pattern` and whose owner is gone.

    pattern has optional groups `kind` ("tmp" or "old") and `pid`; an entry is
    stale when its pid is not a live process, or (max_age_s given) when it is older than that.
    An "old" copy is put back at `target` instead when `target` is missing (a process killed
    between the two renames of the fallback in swap_in). Symlinks and files are left alone.
    Returns what was removed or restored.
    """
    done: list[Path] = []
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return done
    now = time.time()
    for e in entries:
        m = pattern.match(e.name)
        if not m or not e.is_dir(follow_symlinks=False):
            continue
        pid = m.groupdict().get("pid")
        dead = pid is not None and not pid_alive(int(pid))
        if not dead:
            # a live pid may be a reused one: then only the age tells
            try:
                age = now - e.stat(follow_symlinks=False).st_mtime
            except OSError:
                continue
            if max_age_s is None or age < max_age_s:
                continue
        path = Path(e.path)
        if m.groupdict().get("kind") == "old" and target is not None and not os.path.lexists(target):
            try:
                os.rename(path, target)
                done.append(path)
                continue
            except OSError:
                pass
        shutil.rmtree(path, ignore_errors=True)
        done.append(path)
    return done
