# pre-commit install   # once; then ruff runs on the staged files of every commit
# pre-commit run --all-files
# The hooks run the ruff installed in the environment (the `lint` extra of pyproject.toml), with
# the configuration of pyproject.toml — the same as scripts/lint.sh and CI.
repos:
  - repo: local
    hooks:
      - id: ruff-format
        name: ruff format
        entry: ruff format
        language: system
        types_or: [python, pyi]
      - id: ruff
        name: ruff check
        entry: ruff check --fix --exit-non-zero-on-fix
        language: system
        types_or: [python, pyi]
