"""The version of rne, defined here only: pyproject.toml and `rne.__version__` read it."""

__version__ = "0.2.0"
