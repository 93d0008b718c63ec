"""The `esm` command line. Thin: every subcommand calls the Python API; exit codes are decided here.

Exit codes (documented in README.md):
  0  every property holds, no deadlock (or the command succeeded)
  1  a property is violated, a deadlock or a run-time error was found
  2  input error: unreadable file, a spec/gait/trace with errors, bad options
  3  a limit was reached (--max-states) before anything was violated
  130 interrupted (Ctrl-C); the statistics so far are printed first
  70  internal error (a bug in esm): one line on stderr; ESM_DEBUG=1 shows the traceback
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import Callable, Sequence

from ..base.errors import EsmError, SpecError
from .exits import EXIT_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_OK

# Each subcommand module exposes `register(subparsers)`, which adds its parser and sets
# `func=run` where `run(args) -> int`. Adding a command means adding its module here.
SUBCOMMANDS = ("esm.cli.check", "esm.cli.animate", "esm.cli.diagram", "esm.cli.export")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of `esm`, with every subcommand registered."""
    import importlib

    parser = argparse.ArgumentParser(
        prog="esm",
        description="Extended State Machines: check the synchronous product, animate gaits, draw diagrams.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module_name in SUBCOMMANDS:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name != module_name:
                raise
            continue
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run `esm` with the given arguments and return the exit code (never raises for user errors)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse has printed its message (or --help); return, not raise
        return exc.code if isinstance(exc.code, int) else EXIT_INPUT
    func: Callable[[argparse.Namespace], int] | None = getattr(args, "func", None)
    if func is None:
        parser.print_help(sys.stderr)
        return EXIT_INPUT
    try:
        return func(args)
    except SpecError as exc:
        print(exc.render(), file=sys.stderr)
        return exc.exit_code
    except EsmError as exc:
        print(f"esm: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("esm: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # a bug of ours: one clear line, the traceback only on request
        if os.environ.get("ESM_DEBUG"):
            raise
        print(f"esm: internal error: {type(exc).__name__}: {exc}\n"
              "    this is a bug in esm, not in your input; run again with ESM_DEBUG=1 for the "
              "traceback and report it", file=sys.stderr)
        return EXIT_INTERNAL
    except BrokenPipeError:
        return EXIT_OK


def console() -> None:
    """Entry point of the `esm` console script."""
    sys.exit(main())
