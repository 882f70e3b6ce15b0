"""Issue 14 item 7: the figure marks where a TPC row binds, where the ZMP is outside, where the
task was scaled or relaxed, and faults; the marked spans are read back from the figure's artists
and compared with spans written down from the log by hand."""

import matplotlib.pyplot as plt
import numpy as np
import pytest

from tipqp.interface import STATUS, config_log_columns
from tipqp.scenario.figure import build_figure, draw_figure, marked_spans

DT = 0.025


def _log(cfg, n, task_scale=False):
    # a log of a runtime without task scaling has neither of the last two columns
    cols = [c for c in config_log_columns(cfg) if c not in ("task_scale", "ref_t")] + (
        ["task_scale"] if task_scale else []
    )
    log = np.zeros((n, len(cols)))
    log[:, cols.index("t")] = DT * np.arange(n)
    for j in range(cfg.ns):
        log[:, cols.index(f"u_{j + 1}")] = -1.0
    if task_scale:
        log[:, cols.index("task_scale")] = 1.0
    return log, cols


def _spans_drawn(fig):
    """gid -> sorted x intervals of the axvspan patches, per axis that has any."""
    out = {}
    for ax in fig.axes:
        for p in ax.patches:
            gid = p.get_gid() or ""
            if not gid.startswith("mark:"):
                continue
            if hasattr(p, "get_width"):
                x0, x1 = p.get_x(), p.get_x() + p.get_width()
            else:
                xy = np.asarray(p.get_xy())
                x0, x1 = xy[:, 0].min(), xy[:, 0].max()
            out.setdefault((id(ax), gid[5:]), []).append((x0, x1))
    return out


def test_marks_sit_on_the_steps_of_the_log(omms_cfg):
    log, cols = _log(omms_cfg, 40, task_scale=True)
    u1, st, s = cols.index("u_1"), cols.index("qp_status"), cols.index("task_scale")
    log[5:9, u1] = -3e-7  # binding: steps 5-8
    log[20, u1] = 0.0  # binding: step 20
    log[30:32, u1] = 0.2  # outside, and a fault there: steps 30-31
    log[30:32, st] = STATUS["QP_PRIMAL_INFEASIBLE"]
    log[12:15, st] = STATUS["TASK_RELAXED"]
    log[16:19, s] = 0.4  # scaled: steps 16-18
    log[25, u1] = -2e-6  # just off the edge: not marked
    want = {
        "binding": [(5 * DT, 9 * DT), (20 * DT, 21 * DT)],
        "outside": [(30 * DT, 32 * DT)],
        "fault": [(30 * DT, 32 * DT)],
        "relaxed": [(12 * DT, 15 * DT)],
        "scaled": [(16 * DT, 19 * DT)],
    }
    got = marked_spans(log, cols)
    for kind, spans in want.items():
        assert np.allclose(got[kind], spans, rtol=0, atol=1e-12) and len(got[kind]) == len(spans), kind
    fig = build_figure(log, cols, omms_cfg.csp)
    try:
        drawn = _spans_drawn(fig)
        for kind, spans in want.items():
            axes = [k for k in drawn if k[1] == kind]
            assert len(axes) == 2, kind  # panels (d) and (e)
            for k in axes:
                assert np.allclose(sorted(drawn[k]), spans, rtol=0, atol=1e-12) and len(drawn[k]) == len(spans), kind
        labels = [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
        assert any("status 6" in x for x in labels) and "task scale s" in labels
        assert any(line.get_gid() == "task_scale" for ax in fig.axes for line in ax.lines)
    finally:
        plt.close(fig)


def test_no_task_scale_column_draws_no_scale(omms_cfg):
    log, cols = _log(omms_cfg, 10)
    assert marked_spans(log, cols)["scaled"] == []
    fig = build_figure(log, cols, omms_cfg.csp)
    try:
        assert not _spans_drawn(fig)
        assert not any(line.get_gid() == "task_scale" for ax in fig.axes for line in ax.lines)
    finally:
        plt.close(fig)


def test_the_static_binding_run_is_marked_where_the_tpc_binds(omms_sym, omms_runtime_lib, tmp_path):
    from tipqp.paths import repo_root
    from tipqp.scenario.run import run_compiled
    from tipqp.scenario.scenario import load_scenario

    sc = load_scenario(repo_root() / "scenarios" / "binding_static_tpc.toml", fk=omms_sym.fk, n_steps=100)
    _, log, cols = run_compiled(sc, omms_runtime_lib)
    spans = marked_spans(log, cols)
    assert spans["binding"] and spans["binding"][0][0] == pytest.approx(1.725)  # step 69, as the claims say
    assert not spans["outside"] and not spans["fault"]
    draw_figure(log, cols, sc.csp, tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 20000
