"""The `esm` command line: one module per subcommand, each thin over the Python API."""
from .main import build_parser, console, main

__all__ = ["build_parser", "console", "main"]
