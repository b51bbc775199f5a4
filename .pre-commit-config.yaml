# pre-commit hooks: `pre-commit install` once, then they run on every commit
# (`pre-commit run --all-files` to run them by hand). Local hooks use the project's
# environment (`pip install -e ".[dev]"`), so the versions are the ones pyproject.toml pins
# and nothing is fetched from outside PyPI.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
        require_serial: true
      - id: ruff-format
        name: ruff format
        entry: ruff format --force-exclude
        language: system
        types_or: [python, pyi]
        require_serial: true
      - id: mypy
        name: mypy (src/snakeik, configured in pyproject.toml)
        entry: mypy
        language: system
        types_or: [python, pyi]
        files: ^src/snakeik/
        pass_filenames: false
        require_serial: true
