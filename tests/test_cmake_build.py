"""tipqp.cmake_build: the one cached CMake build the runtime, the benches and the exporter use."""

from __future__ import annotations

import pytest

from tipqp.cmake_build import cmake_build
from tipqp.errors import TipqpError

CMAKELISTS = """cmake_minimum_required(VERSION 3.16)
project(tiny C)
add_executable(tiny tiny.c)
"""


def _project(tmp_path, body="int main(void) { return 0; }\n"):
    src = tmp_path / "src"
    src.mkdir(exist_ok=True)
    (src / "CMakeLists.txt").write_text(CMAKELISTS)
    (src / "tiny.c").write_text(body)
    return src


def test_a_stamped_build_runs_once_per_stamp(tmp_path, capsys):
    src, build = _project(tmp_path), tmp_path / "build"
    exe = build / "tiny"
    kw = dict(what="the tiny tool", where=src, target="tiny", product=exe, announce="compiling tiny")
    cmake_build(src, build, [], stamp="one", **kw)
    assert exe.is_file() and (build / "tiny.stamp").read_text() == "one\n"
    assert capsys.readouterr().err.count("compiling tiny") == 1
    mtime = exe.stat().st_mtime_ns
    # a broken source proves the second call does not even run CMake while the stamp matches
    (src / "tiny.c").write_text("this is not C\n")
    cmake_build(src, build, [], stamp="one", **kw)
    assert exe.stat().st_mtime_ns == mtime and capsys.readouterr().err == ""
    (src / "tiny.c").write_text("int main(void) { return 1; }\n")
    cmake_build(src, build, [], stamp="two", **kw)
    assert (build / "tiny.stamp").read_text() == "two\n" and exe.stat().st_mtime_ns != mtime


def test_a_failure_is_one_line_and_the_stamp_is_gone(tmp_path, monkeypatch):
    monkeypatch.setenv("TIPQP_LOG_DIR", str(tmp_path / "logs"))
    src, build = _project(tmp_path), tmp_path / "build"
    exe = build / "tiny"
    cmake_build(src, build, [], what="the tiny tool", where=src, stamp="one", product=exe)
    (src / "tiny.c").write_text("int main(void) { return undeclared; }\n")
    with pytest.raises(TipqpError) as info:
        cmake_build(src, build, [], what="the tiny tool", where=src, stamp="two", product=exe)
    msg = str(info.value)
    assert "compiling the tiny tool failed" in msg and "tiny.c" in msg and "error" in msg
    logs = list((tmp_path / "logs").glob("compiling-the-tiny-tool-*.log"))
    assert len(logs) == 1 and "undeclared" in logs[0].read_text()
    # a half-done build must not pass for the old one at the next call
    assert not (build / "tiny.stamp").exists()


def test_an_unstamped_build_leaves_the_decision_to_cmake(tmp_path):
    src, build = _project(tmp_path), tmp_path / "build"
    cmake_build(src, build, [], what="the tiny tool", where=src)
    (src / "tiny.c").write_text("this is not C\n")
    with pytest.raises(TipqpError, match="compiling the tiny tool failed"):
        cmake_build(src, build, [], what="the tiny tool", where=src)
