# pre-commit install  (after bash .ci/setup): the checks .ci/run makes, on each commit.
# Local hooks run the pinned tools of the venv, so no hook repository is fetched; generated/ is
# written by tipqp generate (CasADi, OSQP) and never formatted.
exclude: ^generated/
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --fix
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format
        entry: .venv/bin/ruff format
        language: system
        types: [python]
      - id: mypy
        name: mypy (the typed modules of pyproject.toml)
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false
        types: [python]
      - id: clang-format
        name: clang-format (hand-written C)
        entry: .venv/bin/clang-format -i
        language: system
        files: ^(runtime|examples)/.*\.[ch]$
