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
