"""The C headers, the generated functions and the Python side against the one description of the
interface (tipqp.interface): status numbers and names, struct field order and types, the size of
every array, the generated functions' port order, the log's columns, the ABI check at load and the
one-planner-per-library slot (from Python and from C)."""

from __future__ import annotations

import ctypes
import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

import tipqp
from tipqp import interface as itf
from tipqp.paths import repo_root
from tipqp.runtime import binding
from tipqp.runtime.binding import Planner, PlannerError
from tipqp.runtime_build import generated_dir

INCLUDE = repo_root() / "runtime" / "include"
HEADERS = (INCLUDE / "tipqp" / "planner.h").read_text() + (INCLUDE / "tipqp" / "tools.h").read_text()
INTERNAL = (repo_root() / "runtime" / "src" / "internal.h").read_text()


def _strip_comments(text: str) -> str:
    return re.sub(r"/\*.*?\*/", " ", text, flags=re.S)


def _enum_body(text: str, typedef: str) -> str:
    m = re.search(r"typedef enum %s \{(.*?)\} %s;" % (typedef, typedef), text, re.S)
    assert m, f"no enum {typedef} in the headers"
    return m.group(1)


def _struct_fields(text: str, name: str) -> list[tuple[str, str, str | None]]:
    """(member, C type, [size] of the member's comment) in declaration order."""
    m = re.search(r"typedef struct %s \{(.*?)\n\} %s;" % (name, name), text, re.S)
    assert m, f"no struct {name} in the headers"
    out = []
    # each declaration ends with ';' and may be followed by its comment /* [SIZE] ... */
    for decl, comment in re.findall(r"([^;{}]*?);[ \t]*(/\*.*?\*/)?", m.group(1), re.S):
        decl = " ".join(_strip_comments(decl).split())
        if not decl:
            continue
        size = re.match(r"/\*\s*\[([^\]]+)\]", comment or "")
        base, names = re.match(r"((?:const )?(?:unsigned )?\w+)\s*(.*)", decl).groups()
        for part in names.split(","):
            part = part.strip()
            ptr, ident, arr = re.fullmatch(r"(\*?)\s*(\w+)(\[\d+\])?", part).groups()
            ctype = f"{base} *" if ptr else (f"{base}{arr}" if arr else base)
            out.append((ident, ctype, size.group(1).replace(" ", "") if size else None))
    return out


def _robot_dims(gen: Path) -> dict[str, int]:
    macros = dict(re.findall(r"#define TIPQP_(\w+) (\d+)\s*$", (gen / "robot.h").read_text(), re.M))
    return {k.lower(): int(v) for k, v in macros.items()}


# ---------- the headers against the description ----------


def test_status_enum_matches_the_description():
    body = _strip_comments(_enum_body(HEADERS, "tipqp_status"))
    found = [(name, int(num)) for name, num in re.findall(r"(TIPQP_\w+)\s*=\s*(\d+)", body)]
    assert found[-1] == ("TIPQP_STATUS_COUNT", itf.STATUS_COUNT)
    assert found[:-1] == [(s.c_name, s.number) for s in itf.STATUSES]
    assert [s.number for s in itf.STATUSES] == list(range(itf.STATUS_COUNT))  # numbers are dense and stable
    assert int(re.search(r"#define TIPQP_ABI_VERSION (\d+)", HEADERS).group(1)) == itf.ABI_VERSION


@pytest.mark.parametrize("struct", sorted(itf.STRUCTS))
def test_struct_fields_match_the_description(struct):
    header = _struct_fields(HEADERS, struct)
    want = itf.STRUCTS[struct]
    assert [(n, t) for n, t, _ in header] == [(f.name, f.ctype) for f in want]
    # the documented length of every array: the header's "[SIZE]" comment is the description's size
    for (name, _, size), f in zip(header, want):
        if f.size is not None:
            assert size == f.size.replace(" ", ""), (struct, name, size, f.size)


def test_generated_function_ports_match_internal_h_and_every_manifest():
    for fn, ports in itf.FUNCTION_PORTS.items():
        for kind, tag in (("inputs", "IN"), ("outputs", "OUT")):
            body = re.search(r"enum \{\s*(TIPQP_%s_%s_\w+.*?)\};" % (fn.upper(), tag), INTERNAL, re.S).group(1)
            names = [n.strip() for n in _strip_comments(body).split(",") if n.strip()]
            prefix = f"TIPQP_{fn.upper()}_{tag}_"
            assert names[:-1] == [prefix + n.upper() for n, _ in ports[kind]], (fn, kind)
            assert names[-1] == f"TIPQP_{fn.upper()}_N_{tag}"
    gens = [p.parent for p in sorted((repo_root() / "generated").glob("*/manifest.json"))]
    assert len(gens) >= 2
    for gen in gens:
        man = json.loads((gen / "manifest.json").read_text())
        dims = _robot_dims(gen)
        for fn, ports in itf.FUNCTION_PORTS.items():
            for kind in ("inputs", "outputs"):
                got = man["functions"][fn][kind]
                assert [p["name"] for p in got] == [n for n, _ in ports[kind]], (gen.name, fn, kind)
                for p, (name, size) in zip(got, ports[kind]):
                    if size != "sparse":
                        assert (p["rows"], p["cols"]) == (itf.size_of(size, dims), 1), (gen.name, fn, name)


def test_binding_structures_are_the_description():
    for struct, cls in (
        ("tipqp_dims", binding.Dims),
        ("tipqp_abi", binding.Abi),
        ("tipqp_step_input", binding._StepInput),
        ("tipqp_step_output", binding._StepOutput),
        ("tipqp_scenario", binding._Scenario),
    ):
        assert [n for n, _ in cls._fields_] == [f.py_name for f in itf.STRUCTS[struct]]
    assert binding.STATUS["ALREADY_INITIALISED"] == 14 and binding.STATUS_NAMES[0] == "OK"


def test_is_solved():
    assert itf.SOLVED == tuple(s.number for s in itf.STATUSES if s.solved)
    assert itf.is_solved(0) and itf.is_solved(12.0) and itf.is_solved(np.int64(13))
    assert not any(itf.is_solved(s) for s in (1, 4, 6, 11, 14, 12.5, -1))
    np.testing.assert_array_equal(
        itf.is_solved(np.array([0.0, 6.0, 12.0, 13.0, 14.0])), [True, False, True, True, False]
    )


def test_size_expressions():
    d = {"nq": 17, "ns": 3, "nee": 2, "n": 10}
    assert itf.size_of("(n+1)*9*TIPQP_NEE", d) == 198 and itf.size_of("3*TIPQP_NS", d) == 9
    with pytest.raises(ValueError):
        itf.size_of("TIPQP_NQ-1", d)


# ---------- the library against the description ----------


def test_library_reports_the_binding_abi_and_the_log_width(omms_runtime_lib, omms_cfg):
    p = Planner(omms_runtime_lib)
    d = p.dims
    assert d.log_cols == itf.log_cols(d.nq, d.ns, d.nee) == len(itf.config_log_columns(omms_cfg))
    lib = ctypes.CDLL(str(omms_runtime_lib))
    assert lib.tipqp_omms_log_cols() == d.log_cols
    abi = binding.Abi()
    assert lib.tipqp_omms_abi(ctypes.byref(abi), ctypes.c_size_t(ctypes.sizeof(abi))) == 0
    assert (abi.abi_version, abi.status_count) == (itf.ABI_VERSION, itf.STATUS_COUNT)
    assert abi.sizeof_step_input == ctypes.sizeof(binding._StepInput)
    # an older, shorter tipqp_abi gets its prefix only; a NULL pointer is refused
    short = (ctypes.c_int * 2)(-1, -1)
    assert lib.tipqp_omms_abi(short, ctypes.c_size_t(4)) == 0 and list(short) == [itf.ABI_VERSION, -1]
    assert lib.tipqp_omms_abi(None, ctypes.c_size_t(64)) == itf.STATUS["NULL_ARG"]
    for s in itf.STATUSES:
        assert p.status_str(s.number) != "unknown status"
    assert p.status_str(itf.STATUS_COUNT) == "unknown status"
    assert p.version == (
        f"tipqp {tipqp.__version__} abi {itf.ABI_VERSION} robot omms generated {d.manifest_hash.decode()}"
    )
    p.release()


def test_library_of_another_abi_is_refused_in_one_line(omms_runtime_lib, monkeypatch):
    monkeypatch.setattr(binding, "ABI_VERSION", itf.ABI_VERSION + 1)
    want = rf"ABI version {itf.ABI_VERSION}, this binding needs {itf.ABI_VERSION + 1}; rebuild"
    with pytest.raises(PlannerError, match=want) as e:
        Planner(omms_runtime_lib)
    assert "\n" not in str(e.value)
    monkeypatch.undo()

    class Longer(ctypes.Structure):  # a binding whose step input has one more field than the C one
        _fields_ = binding._StepInput._fields_ + [("extra", ctypes.c_double)]

    monkeypatch.setitem(binding._STRUCT_SIZES, "sizeof_step_input", Longer)
    with pytest.raises(PlannerError, match=r"struct sizes differ .*step_input \d+ vs \d+") as e:
        Planner(omms_runtime_lib)
    assert "\n" not in str(e.value)


def test_reference_planner_log_has_the_compiled_columns(omms_cfg, omms_runtime_lib):
    from tipqp.scenario.reference_planner import log_columns

    p = Planner(omms_runtime_lib)
    compiled = binding.column_names(p.dims, omms_cfg.suffixes, [e.suffix for e in omms_cfg.end_effectors])
    assert log_columns(omms_cfg) == compiled and compiled[-3:] == ["margin", "task_scale", "ref_t"]
    p.release()


# ---------- one planner per library ----------


def _fig7_args(cfg, sym):
    from tipqp.scenario.scenario import load_scenario

    sc = load_scenario(repo_root() / "scenarios" / "fig7.toml", fk=sym.fk, n_steps=2)
    return dict(
        q=sc.q0,
        qd_prev=np.zeros(cfg.nq),
        base_pose=sc.base0,
        g_C=sc.g_C,
        load=sc.load[0],
        csp=sc.csp,
        ee_ref_p=sc.ee_ref_p[1],
        ee_ref_R=sc.ee_ref_R[1].transpose(0, 2, 1),
        lam=sc.lam[0],
    )


def test_second_planner_is_refused_until_the_first_is_released(omms_runtime_lib, omms_cfg, omms_sym):
    args = _fig7_args(omms_cfg, omms_sym)
    a = Planner(omms_runtime_lib)
    with pytest.raises(PlannerError, match="another Planner of libtipqp_omms.so is live") as e:
        Planner(omms_runtime_lib)
    assert e.value.status == itf.STATUS["ALREADY_INITIALISED"]
    assert a.step(**args).status == itf.STATUS["OK"]  # the refused init did not disturb the live planner
    a.init()  # re-initialising the live one is a reset, not a second planner
    assert a.step(**args).status == itf.STATUS["OK"]
    a.release()
    assert a.step(**args).status == itf.STATUS["NULL_ARG"]
    with Planner(omms_runtime_lib) as b:
        assert b.step(**args).status == itf.STATUS["OK"]
    assert b.step(**args).status == itf.STATUS["NULL_ARG"]
    # a planner nobody can reach any more does not hold the slot
    c = Planner(omms_runtime_lib)
    del c
    Planner(omms_runtime_lib).release()


SECOND_INIT_C = r"""
#include <stdio.h>
#include <stdlib.h>
#include "tipqp/planner.h"
int main(void) {
  size_t n = TIPQP_API(memory_size)();
  void *m1 = malloc(n), *m2 = malloc(n);
  tipqp_planner *a = NULL, *b = NULL;
  if (!m1 || !m2) return 2;
  printf("%d", TIPQP_API(init)(m1, n, &a));
  printf(" %d %d", TIPQP_API(init)(m2, n, &b), b == NULL);
  printf(" %d", TIPQP_API(init)(m1, n, &a));   /* the live block again: a reset */
  printf(" %d", TIPQP_API(release)(NULL));
  printf(" %d", TIPQP_API(release)(a));
  printf(" %d", TIPQP_API(release)(a));        /* twice: not live any more */
  printf(" %d", TIPQP_API(init)(m2, n, &b));
  printf(" %d", TIPQP_API(step)(a, NULL, NULL)); /* the released planner */
  printf(" %d\n", TIPQP_API(release)(b));
  free(m1);
  free(m2);
  return 0;
}
"""


def test_second_init_from_c(omms_runtime_lib, omms_cfg, tmp_path):
    src = tmp_path / "second_init.c"
    src.write_text(SECOND_INIT_C)
    exe = tmp_path / "second_init"
    lib = Path(omms_runtime_lib)
    subprocess.run(
        [
            "gcc",
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            f"-I{INCLUDE}",
            f"-I{generated_dir(omms_cfg)}",
            str(src),
            "-o",
            str(exe),
            f"-L{lib.parent}",
            "-ltipqp_omms",
            f"-Wl,-rpath,{lib.parent}",
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()
    S = itf.STATUS
    assert [int(x) for x in out] == [
        S["OK"],
        S["ALREADY_INITIALISED"],
        1,
        S["OK"],
        S["NULL_ARG"],
        S["OK"],
        S["NULL_ARG"],
        S["OK"],
        S["NULL_ARG"],
        S["OK"],
    ]
