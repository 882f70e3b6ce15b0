"""Each generated C function against its CasADi function, on random states within the limits."""

import pytest

from tipqp.verify import checks


def test_generated_c_matches_casadi(omms_sym, omms_casadi_lib):
    results = checks.generated_vs_casadi(omms_sym, omms_casadi_lib, n=120)
    assert {r.name.split()[2] for r in results} == {"tipqp_omms_fk", "tipqp_omms_monitor", "tipqp_omms_qp"}
    for r in results:
        assert r.detail == "sparsity identical", r
        assert r.max_error < 1e-10, r


def test_corrupted_generated_code_is_caught(omms_sym, tmp_path):
    """Flip one constant in a copy of the generated C: the comparison must see it."""
    import re
    import shutil

    from tipqp.runtime_build import generated_dir
    from tipqp.verify.c_functions import compile_generated

    src = generated_dir(omms_sym.cfg)
    dst = tmp_path / "gen"
    shutil.copytree(src, dst)
    c = dst / "tipqp_omms_casadi.c"
    text = c.read_text()
    body = text.index("static int casadi_f")
    m = next(
        (m for m in re.compile(r"=(-?\d\.\d{16}e[+-]\d\d);").finditer(text, body) if float(m.group(1)) != 0.0),
        None,
    )
    assert m, "no non-zero floating constant found to corrupt"
    corrupted = text[: m.start(1)] + repr(float(m.group(1)) * (1 + 1e-6)) + text[m.end(1):]
    c.write_text(corrupted)
    lib = compile_generated(dst, tmp_path / "build", "omms")
    results = checks.generated_vs_casadi(omms_sym, lib, n=20)
    assert any(not r.holds for r in results)
