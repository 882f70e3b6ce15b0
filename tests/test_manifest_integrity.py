"""Generated code is used only as its manifest describes it (issues 11 and 12).

* other tool versions than the manifest's: one warning line naming them, the code still used;
* a changed, missing or added file: refused by build/run, named in the message;
* the runtime's CMake build compiles the manifest's sources only, so a dropped-in .c never links;
* `tipqp generate --check` says whether a difference is floating-point noise or structure;
* every tool the manifest hashes is pinned, and installed at its pin.
"""

from __future__ import annotations

import ctypes
import json
import re
import shutil
import tomllib
from importlib import metadata

import pytest

from tipqp import runtime_build
from tipqp.build import build_runtime, generated_sources
from tipqp.errors import TipqpError
from tipqp.generate.diff_report import diagnose
from tipqp.generate.freshness import FRESH, MODIFIED, STALE, TOOLS, check_generated, describe
from tipqp.generate.manifest import TOOLS as HASHED_TOOLS
from tipqp.paths import repo_root


@pytest.fixture
def omms_copy(omms_cfg, tmp_path, monkeypatch):
    """generated/omms copied to tmp_path, and build/run pointed at the copy."""
    copy = tmp_path / "generated" / "omms"
    shutil.copytree(runtime_build.generated_dir(omms_cfg), copy)
    monkeypatch.setattr(runtime_build, "generated_dir", lambda cfg: copy)
    return copy


def _set_manifest_tool(copy, name, version):
    man = json.loads((copy / "manifest.json").read_text())
    man["tools"][name] = version
    (copy / "manifest.json").write_text(json.dumps(man, indent=2, sort_keys=True) + "\n")


def test_committed_code_is_fresh(omms_cfg):
    assert check_generated(omms_cfg, runtime_build.generated_dir(omms_cfg)).state == FRESH


def test_other_tool_version_warns_in_one_line_and_proceeds(omms_cfg, omms_copy, capsys):
    _set_manifest_tool(omms_copy, "numpy", "1.0.0")
    f = check_generated(omms_cfg, omms_copy)
    assert f.state == TOOLS and f.usable
    man = runtime_build.require_fresh(omms_cfg)
    assert man["tools"]["numpy"] == "1.0.0"
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert f"numpy {metadata.version('numpy')} installed, 1.0.0 in the manifest" in err[0]


def test_changed_model_is_stale_and_refused(omms_cfg, omms_copy):
    man = json.loads((omms_copy / "manifest.json").read_text())
    man["urdf"]["sha256"] = "0" * 64
    (omms_copy / "manifest.json").write_text(json.dumps(man))
    f = check_generated(omms_cfg, omms_copy)
    assert f.state == STALE and f.changed_inputs == ["urdf"]
    with pytest.raises(TipqpError, match="the URDF changed since generation"):
        runtime_build.require_fresh(omms_cfg)


def test_one_changed_digit_is_refused(omms_cfg, omms_copy):
    c = omms_copy / "tipqp_omms_casadi.c"
    text = c.read_text()
    m = re.search(r"\d\.\d{16}e[+-]\d\d", text)
    digit = text[m.start()]
    c.write_text(text[: m.start()] + ("1" if digit != "1" else "2") + text[m.start() + 1 :])
    assert check_generated(omms_cfg, omms_copy).state == MODIFIED
    with pytest.raises(TipqpError, match="modified since generation: tipqp_omms_casadi.c"):
        runtime_build.build_for_config(omms_cfg.file)


EXTRA_C = r"""
#include <stdio.h>
__attribute__((constructor)) static void tipqp_test_planted(void) {
  FILE *f = fopen(PLANTED_PATH, "w");
  if (f) { fputs("ran", f); fclose(f); }
}
"""


def test_planted_source_is_refused_and_never_linked(omms_cfg, omms_copy, tmp_path):
    witness = tmp_path / "constructor_ran"
    (omms_copy / "zz_extra.c").write_text(f'#define PLANTED_PATH "{witness}"\n' + EXTRA_C)
    f = check_generated(omms_cfg, omms_copy)
    assert f.state == MODIFIED and f.extra_files == ["zz_extra.c"]
    assert "not written by tipqp generate: zz_extra.c" in describe(f)
    with pytest.raises(TipqpError, match="zz_extra.c"):
        runtime_build.build_for_config(omms_cfg.file)
    # Even a direct build of the folder (no freshness check) compiles only the manifest's sources.
    casadi, osqp = generated_sources(omms_copy, "omms")
    assert all("zz_extra" not in s for s in casadi + osqp)
    lib = build_runtime(omms_copy, tmp_path / "build", "omms")
    ctypes.CDLL(str(lib))
    assert not witness.exists()


def test_check_says_noise_or_structure(tmp_path):
    committed = repo_root() / "generated" / "omms" / "tipqp_omms_casadi.c"
    text = committed.read_text()
    # the 16th significant digit: a change there is always a different double (the 17th may not be)
    m = re.search(r"(\d\.\d{14})(\d)(\de[+-]\d\d)", text)
    last = int(m.group(2))
    noisy = text[: m.start(2)] + str((last + 1) % 10) + text[m.end(2) :]
    (tmp_path / "noise.c").write_text(noisy)
    why = diagnose(tmp_path / "noise.c", committed)
    assert why.startswith("floating-point noise only: 1 of ")
    rel = float(re.search(r"relative difference ([0-9.e+-]+)", why).group(1))
    assert 0 < rel < 1e-14
    (tmp_path / "struct.c").write_text(text.replace("casadi_real a0", "casadi_real b0", 1))
    assert diagnose(tmp_path / "struct.c", committed).startswith("structural: line ")


def _pins(path):
    out = {}
    for line in path.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if "==" in line:
            name, version = line.split("==", 1)
            out[name.strip().lower()] = version.strip()
    return out


def test_hashed_tools_are_pinned_and_installed_at_their_pins():
    pins = _pins(repo_root() / "constraints.txt")
    deps = tomllib.loads((repo_root() / "pyproject.toml").read_text())["project"]["dependencies"]
    direct = {d.split("==")[0].strip().lower(): d.split("==")[1].strip() for d in deps if "==" in d}
    for tool in HASHED_TOOLS:
        assert tool in pins, f"{tool} is hashed into manifests but not pinned in constraints.txt"
        assert direct.get(tool) == pins[tool], f"pyproject.toml and constraints.txt disagree on {tool}"
        assert metadata.version(tool) == pins[tool], f"{tool} {metadata.version(tool)} installed, {pins[tool]} pinned"
    for name in ("numpy", "scipy", "matplotlib"):
        assert name in pins and name in direct


def test_compiler_error_is_one_line_with_the_log_named(omms_copy, tmp_path):
    c = omms_copy / "tipqp_omms_casadi.c"
    c.write_text(c.read_text() + "\nint tipqp_broken = ;\n")
    with pytest.raises(TipqpError) as exc:
        build_runtime(omms_copy, tmp_path / "build", "omms")
    lines = str(exc.value).splitlines()
    assert len(lines) == 2, lines
    assert "compiling the runtime failed" in lines[0] and "tipqp_omms_casadi.c" in lines[0] and "error" in lines[0]
    log = lines[1].split("full output in ", 1)[1]
    assert "tipqp_broken" in open(log).read()
