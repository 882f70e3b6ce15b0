"""Shared fixtures. The suite runs against the editable install made by `bash .ci/setup`
(`tipqp` and `tipqp.runtime` come from two folders, so there is no import without it); the helper
modules beside the tests (second_robot, toy_generated) are importable through pytest's `pythonpath`
(pyproject.toml)."""

import pytest


@pytest.fixture(scope="session")
def omms_cfg():
    from tipqp.model.planner_config import load_planner_config
    from tipqp.paths import repo_root

    return load_planner_config(repo_root() / "scenarios" / "omms" / "planner.toml")


@pytest.fixture(scope="session")
def omms_sym(omms_cfg, tmp_path_factory):
    """The symbolic reference (the exporter binary is built once per install, not here)."""
    from tipqp.symbolic.model import load_symbolic_model

    return load_symbolic_model(omms_cfg, tmp_path_factory.mktemp("export"))


@pytest.fixture(scope="session")
def omms_casadi_lib(omms_cfg, tmp_path_factory):
    from tipqp.runtime_build import generated_dir
    from tipqp.verify.c_functions import compile_generated

    return compile_generated(generated_dir(omms_cfg), tmp_path_factory.mktemp("casadi_lib"), "omms")


@pytest.fixture(scope="session")
def omms_runtime_lib(omms_cfg, _work_in_tmp):
    """The compiled runtime, built once per test session from the committed generated code, in the
    folder `tipqp build`/`tipqp run` use (runtime_build_dir under the session's TIPQP_WORK_DIR): the
    suite's CLI runs then reuse this build (same sources and flags) instead of compiling it again."""
    from tipqp.build import build_runtime
    from tipqp.runtime_build import generated_dir, require_fresh, runtime_build_dir

    require_fresh(omms_cfg)
    return build_runtime(generated_dir(omms_cfg), runtime_build_dir(omms_cfg), omms_cfg.robot)


@pytest.fixture(scope="session")
def mecanum6_cfg():
    """The second shipped robot (issue 7): one 6-joint arm on a four-wheel mecanum base."""
    from tipqp.model.planner_config import load_planner_config
    from tipqp.paths import repo_root

    return load_planner_config(repo_root() / "scenarios" / "mecanum6" / "planner.toml")


@pytest.fixture(scope="session")
def mecanum6_sym(mecanum6_cfg, tmp_path_factory):
    from tipqp.symbolic.model import load_symbolic_model

    return load_symbolic_model(mecanum6_cfg, tmp_path_factory.mktemp("export_mecanum6"))


@pytest.fixture(scope="session")
def mecanum6_runtime_lib(mecanum6_cfg, _work_in_tmp):
    """The compiled runtime of the second robot, built once per session from its committed code
    (in the CLI's build folder, as omms_runtime_lib)."""
    from tipqp.build import build_runtime
    from tipqp.runtime_build import generated_dir, require_fresh, runtime_build_dir

    require_fresh(mecanum6_cfg)
    return build_runtime(generated_dir(mecanum6_cfg), runtime_build_dir(mecanum6_cfg), mecanum6_cfg.robot)


@pytest.fixture(scope="session")
def omms_sanitize_lib(omms_cfg, tmp_path_factory):
    """The runtime built with AddressSanitizer + UBSan (with its C harnesses), once per session."""
    from tipqp.build import build_runtime
    from tipqp.runtime_build import generated_dir, require_fresh

    require_fresh(omms_cfg)
    return build_runtime(
        generated_dir(omms_cfg), tmp_path_factory.mktemp("runtime_sanitize"), omms_cfg.robot, sanitize=True
    )


@pytest.fixture(scope="session", autouse=True)
def _work_in_tmp(tmp_path_factory):
    """Runtime builds, export scratch and tool logs of the CLI (and of subprocesses, which inherit
    the environment) go under pytest's tmp folder; only the exporter binary is read from .build/."""
    import os

    saved = {k: os.environ.get(k) for k in ("TIPQP_LOG_DIR", "TIPQP_WORK_DIR")}
    os.environ["TIPQP_LOG_DIR"] = str(tmp_path_factory.mktemp("tool_logs"))
    os.environ["TIPQP_WORK_DIR"] = str(tmp_path_factory.mktemp("work"))
    yield
    for k, v in saved.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v
