"""The DAQP C library is the pinned one (.ci/daqp.lock, the version constraints.txt pins for the
Python bench), and the DAQP bench's docs section survives `tipqp bench --docs` rewriting the rest."""

import re

from tipqp.bench.daqp_bench import SECTION, kept_section, replace_section
from tipqp.bench.daqp_lib import daqp_dir
from tipqp.paths import repo_root

ROOT = repo_root()


def _lock():
    line = next(ln for ln in (ROOT / ".ci" / "daqp.lock").read_text().splitlines() if ln.startswith("daqp=="))
    m = re.fullmatch(r"daqp==(\S+) --hash=sha256:([0-9a-f]{64})", line)
    assert m, line
    return m.group(1), m.group(2)


def test_the_built_library_is_the_pinned_sdist():
    version, sha = _lock()
    assert f"daqp=={version}" in (ROOT / "constraints.txt").read_text().splitlines()
    stamp = (daqp_dir() / "stamp").read_text()
    assert stamp.startswith(f"daqp {version} sha256:{sha} "), stamp


def test_the_daqp_section_is_replaced_alone_and_kept(tmp_path):
    doc = tmp_path / "benchmarks.md"
    doc.write_text("# Benchmarks\n\n## Goals\n\nold goals\n")
    first = f"{SECTION}\n\n| a | 1 |\n"
    replace_section(doc, first)
    assert doc.read_text() == "# Benchmarks\n\n## Goals\n\nold goals\n\n" + first
    doc.write_text(doc.read_text() + "\n## After\n\ntail\n")
    second = f"{SECTION}\n\n| a | 2 |\n"
    replace_section(doc, second)
    text = doc.read_text()
    assert "| a | 1 |" not in text and text.count(SECTION) == 1
    assert text.endswith(second + "\n## After\n\ntail\n") and text.startswith("# Benchmarks\n\n## Goals\n\nold goals\n")
    assert kept_section(doc) == second + "\n"
    assert kept_section(tmp_path / "absent.md") == ""
