"""The one place the version is defined (read by pyproject.toml and ``snakeik --version``)."""

__version__ = "0.3.0.dev0"
