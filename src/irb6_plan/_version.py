"""The package's version, written here only (pyproject.toml reads it: ``dynamic = ["version"]``),
so that ``irb6_plan.__version__`` costs no ``importlib.metadata`` lookup at start-up."""

__version__ = "0.4.0"
