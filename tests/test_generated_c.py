"""Each generated C function against its CasADi function: corners + random states, and
hypothesis-drawn inputs; a corrupted copy of the generated code must be caught."""

import ctypes
import re
import shutil

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tipqp.verify import checks
from tipqp.verify.c_functions import CFunction, casadi_nonzeros, compile_generated
from tipqp.verify.samples import n_corners


def test_generated_c_matches_casadi(omms_sym, omms_casadi_lib):
    results = checks.generated_vs_casadi(omms_sym, omms_casadi_lib, n=120)
    assert {r.name.split()[2] for r in results} == {"tipqp_omms_fk", "tipqp_omms_monitor", "tipqp_omms_qp"}
    for r in results:
        assert r.detail == "sparsity identical", r
        assert r.samples >= 120 + n_corners(omms_sym.cfg), r
        assert r.max_error <= 1e-12, r


def _unit(n):
    return st.lists(st.floats(0.0, 1.0), min_size=n, max_size=n).map(np.array)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(data=st.data())
def test_generated_c_matches_casadi_on_drawn_inputs(omms_sym, omms_casadi_lib, data):
    """Any point of the box: joint ranges (wheels at any angle), rates up to 3x the limit, any
    gravity direction in the lower half-sphere, loads up to 3 kN, any lambda, TPC on or off, any
    posture in the ranges with weights up to 1e4, limit weights up to 100."""
    cfg = omms_sym.cfg
    lo = np.where(np.isfinite(cfg.q_lo), cfg.q_lo, -np.pi)
    hi = np.where(np.isfinite(cfg.q_hi), cfg.q_hi, np.pi)
    q = lo + data.draw(_unit(cfg.nq)) * (hi - lo)
    qd_prev = (2 * data.draw(_unit(cfg.nq)) - 1) * 3 * cfg.qd_max
    qd = (2 * data.draw(_unit(cfg.nq)) - 1) * 3 * cfg.qd_max
    gx, gy = data.draw(st.floats(-1, 1)), data.draw(st.floats(-1, 1))
    g = 9.81 * np.array([gx, gy, -1.0]) / np.linalg.norm([gx, gy, -1.0])
    load = 3000 * data.draw(_unit(len(cfg.loads)))
    task = 2 * data.draw(_unit(cfg.ntask)) - 1
    lam = data.draw(st.floats(0.0, 5.0))
    tpc = float(data.draw(st.booleans()))
    posture = lo + data.draw(_unit(cfg.nq)) * (hi - lo)
    mu = data.draw(st.floats(0.0, 1e4))
    kl = data.draw(st.floats(0.0, 100.0))
    csp = cfg.csp.reshape(-1)
    lib = ctypes.CDLL(str(omms_casadi_lib))
    inputs = {
        "qp": [q, qd_prev, g, load, task, lam, tpc, csp, posture, mu, kl],
        "monitor": [q, qd_prev, qd, g, load, csp],
        "fk": [q],
    }
    for key, f in omms_sym.functions.items():
        cf = CFunction(lib, f)
        assert cf.patterns_equal
        for a, b in zip(cf(*inputs[key]), casadi_nonzeros(f, *inputs[key])):
            assert checks.rel_err(a, b) <= 1e-12, key


def test_corrupted_generated_code_is_caught(omms_sym, tmp_path):
    """Flip one constant in a copy of the generated C: the comparison must see it and say so."""
    from tipqp.runtime_build import generated_dir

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
    corrupted = text[: m.start(1)] + repr(float(m.group(1)) * (1 + 1e-6)) + text[m.end(1) :]
    c.write_text(corrupted)
    lib = compile_generated(dst, tmp_path / "build", "omms")
    results = checks.generated_vs_casadi(omms_sym, lib, n=20)
    bad = [r for r in results if not r.holds]
    assert bad, results
    assert all("VALUES DIFFER" in r.detail and r.max_error > 1e-12 for r in bad), bad
