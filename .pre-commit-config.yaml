# Optional: `pre-commit install` runs these before each commit (CONTRIBUTING.md). The hooks are
# local and use the tools of the active dev environment (pip install -e ".[dev]"), so pre-commit
# downloads nothing and checks with the same versions as .ci/run. pre-commit 4.4 renamed
# `language: system` to `unsupported` and keeps `system` as an alias, which every version reads.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
        files: ^(softgrip_lab|tests|bench|examples)/
      - id: ruff-format
        name: ruff format
        entry: ruff format --force-exclude
        language: system
        types_or: [python, pyi]
        files: ^(softgrip_lab|tests|bench|examples)/
      # mypy and lint-imports check the whole package ([tool.mypy] files, [tool.importlinter]):
      # one file alone would miss what a change breaks elsewhere
      - id: mypy
        name: mypy
        entry: mypy
        language: system
        types_or: [python, pyi]
        files: ^softgrip_lab/
        pass_filenames: false
      - id: lint-imports
        name: lint-imports
        entry: lint-imports --no-cache
        language: system
        types_or: [python, pyi]
        files: ^softgrip_lab/
        pass_filenames: false
