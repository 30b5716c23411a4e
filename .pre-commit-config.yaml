# pre-commit hooks: `python -m pip install -e '.[dev]' && pre-commit install` runs them on every commit
# (`pre-commit run --all-files` on the whole tree). The rev is the ruff that pyproject.toml's dev extra
# installs; its settings (line length, rules) are [tool.ruff] in pyproject.toml.
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.8
    hooks:
      # the linter: reports, changes nothing (fix by hand, or `ruff check --fix`)
      - id: ruff-check
      # the formatter: rewrites what it would format otherwise
      - id: ruff-format
