"""`tipqp run` reads and checks the whole scenario before it builds the runtime library (a CMake
run) or loads the symbolic model (the exporter): a typo in the scenario costs neither."""

import pytest
from scenario_files import fig7_plus

import tipqp.build
import tipqp.runtime_build
import tipqp.scenario.run
import tipqp.symbolic.model
from tipqp.cli import main


class Started(Exception):
    """Raised by the patched build and model entry points: reaching one is what is counted."""


def _block_builds(monkeypatch) -> list[str]:
    started: list[str] = []

    def entry(name):
        def start(*_args, **_kwargs):
            started.append(name)
            raise Started(name)

        return start

    for module, name in (
        (tipqp.runtime_build, "build_for_config"),
        (tipqp.build, "build_runtime"),
        (tipqp.symbolic.model, "load_symbolic_model"),
    ):
        monkeypatch.setattr(module, name, entry(name))
    return started


@pytest.mark.parametrize("planner", ["compiled", "reference"])
def test_a_bad_key_fails_in_one_line_before_any_build(tmp_path, monkeypatch, capsys, planner):
    started = _block_builds(monkeypatch)
    text = fig7_plus(tmp_path, "").read_text().replace("feedback_gain = 1.0", "feedback_gian = 1.0")
    path = tmp_path / "typo.toml"
    path.write_text(text)
    code = main(["run", str(path), "--out", str(tmp_path / "out"), "--planner", planner])
    err = capsys.readouterr().err
    assert code == 2 and started == [], (code, started, err)
    assert len(err.strip().splitlines()) == 1 and str(path) in err and "task.feedback_gian" in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("planner", "entry"), [("compiled", "build_for_config"), ("reference", "load_symbolic_model")])
def test_a_valid_scenario_does_reach_the_build(tmp_path, monkeypatch, planner, entry):
    """The patched entry points are the ones run uses: without the typo the same run starts one."""
    started = _block_builds(monkeypatch)
    # the generated code's freshness is not what is tested here (a stale tree must not fail this)
    monkeypatch.setattr(tipqp.scenario.run, "require_fresh", lambda _cfg: {"input_hash": "0" * 64})
    with pytest.raises(Started):
        main(["run", str(fig7_plus(tmp_path, "")), "--out", str(tmp_path / "out"), "--planner", planner])
    assert started == [entry]
    assert not (tmp_path / "out").exists()
