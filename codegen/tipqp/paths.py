"""Where the project's folders are: the checkout that holds this package (editable install)."""

from __future__ import annotations

import os
from pathlib import Path


def repo_root() -> Path:
    """The tipqp checkout: $TIPQP_ROOT if set, else the folder above codegen/."""
    env = os.environ.get("TIPQP_ROOT")
    if env:
        return Path(env).resolve()
    return Path(__file__).resolve().parents[2]


def build_dir() -> Path:
    """Build products (exporter binary, compiled runtimes): never committed."""
    return repo_root() / ".build"


def work_dir() -> Path:
    """Per-use products (runtime builds, export scratch, verify work): $TIPQP_WORK_DIR if set,
    else build_dir(). The exporter binary stays in build_dir() (minutes to compile); the suite
    points this at pytest's temporary folder so that tests write nothing into the checkout."""
    env = os.environ.get("TIPQP_WORK_DIR")
    return Path(env).resolve() if env else build_dir()


def log_dir() -> Path:
    """Where a tool's full output is kept when only its first error line reaches the user:
    $TIPQP_LOG_DIR if set, else .build/logs."""
    env = os.environ.get("TIPQP_LOG_DIR")
    return Path(env) if env else build_dir() / "logs"
