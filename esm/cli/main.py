"""The `esm` command line. Thin: every subcommand calls the Python API; exit codes are decided here.

Exit codes (documented in README.md):
  0  every property holds, no deadlock (or the command succeeded)
  1  a property is violated, a deadlock or a run-time error was found
  2  input error: unreadable file, a spec/gait/trace with errors, bad options; or output error:
     an output that cannot be written (a full disk, /dev/full), unless a violation was found (1)
  3  a limit was reached (--max-states, --max-memory, out of memory) before anything was violated
  130 interrupted (Ctrl-C, SIGTERM or SIGHUP); the statistics so far are printed first
  70  internal error (a bug in esm): one line on stderr; ESM_DEBUG=1 shows the traceback
"""
from __future__ import annotations

import contextlib
import os
import signal
import sys
from typing import TYPE_CHECKING, Callable, Iterator, Sequence

from . import signals
from .exits import EXIT_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_OK

# Nothing heavy is imported at the top of this module: `console` takes SIGTERM first (signals.py).
if TYPE_CHECKING:
    import argparse

# Each subcommand module exposes `register(subparsers)`, which adds its parser and sets
# `func=run` where `run(args) -> int`. Adding a command means adding its module here.
SUBCOMMANDS = ("esm.cli.check", "esm.cli.animate", "esm.cli.diagram", "esm.cli.export",
               "esm.cli.simulate", "esm.cli.synthesize", "esm.cli.importing")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of `esm`, with every subcommand registered."""
    import argparse
    import importlib

    parser = argparse.ArgumentParser(
        prog="esm",
        description="Extended State Machines: check the synchronous product, animate gaits, draw diagrams.",
    )
    parser.add_argument("--version", action="version", version=f"esm {_version()}")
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


def _version() -> str:
    """The installed distribution's version, or the package's own when run from a source tree."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("esm")
    except PackageNotFoundError:
        from .. import __version__

        return __version__


def main(argv: Sequence[str] | None = None) -> int:
    """Run `esm` with the given arguments and return the exit code (never raises for user errors)."""
    from ..base.errors import EsmError, SpecError, is_interrupt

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
        with _signals_interrupt(), _guarded_streams():
            code = func(args)
            flush_stdout()
        return code
    except BrokenPipeError:  # `esm … | head`: the reader is gone, so there is no one to tell
        _silence(sys.stdout, sys.stderr)
        return EXIT_OK
    except SpecError as exc:
        _complain(exc.render())
        return exc.exit_code
    except EsmError as exc:
        _complain(f"esm: error: {exc}")
        return exc.exit_code
    except KeyboardInterrupt:
        _complain("esm: interrupted")
        return EXIT_INTERRUPTED
    except OSError as exc:  # the environment refused something (a device, a limit): not a bug
        _complain(f"esm: error: {exc.filename + ': ' if exc.filename else ''}{exc.strerror or exc}")
        return EXIT_INPUT
    except Exception as exc:  # a bug of ours: one clear line, the traceback only on request
        if is_interrupt(exc):  # Ctrl-C taken inside compiled code: not a bug
            _complain("esm: interrupted")
            return EXIT_INTERRUPTED
        if os.environ.get("ESM_DEBUG"):
            raise
        _complain(f"esm: internal error: {type(exc).__name__}: {exc}\n"
                  "    this is a bug in esm, not in your input; run again with ESM_DEBUG=1 for the "
                  "traceback and report it")
        return EXIT_INTERNAL


def _complain(text: str) -> None:
    """Print an error on stderr; if stderr's reader has gone (`esm … 2>&1 | head -1`), drop it:
    the exit code must still be the error's, not Python's 1 for an exception in a handler."""
    try:
        print(text, file=sys.stderr)
        sys.stderr.flush()
    except BrokenPipeError:
        _silence(sys.stdout, sys.stderr)
    except OSError:  # stderr cannot be written (2> /dev/full): the exit code says it all
        _silence(sys.stderr)


@contextlib.contextmanager
def _signals_interrupt() -> Iterator[None]:
    """Handle SIGTERM and SIGHUP like SIGINT while a command runs (only the main thread can)."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signals.install()
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def flush_stdout() -> None:
    """Flush stdout now; if its reader has gone (`esm check … | head`), drop the rest quietly
    and keep the exit code (a verdict must not turn into 0 or 120 because the output was cut).
    If it cannot be written (a full disk, `> /dev/full`), raise an OutputError."""
    from ..base.errors import OutputError, output_error

    try:
        sys.stdout.flush()
    except BrokenPipeError:
        _silence(sys.stdout)
    except OutputError:
        raise
    except OSError as exc:
        _silence(sys.stdout)
        raise output_error("stdout", exc) from None


class _Guarded:
    """A standard stream whose write failures other than a reader gone (EPIPE, handled by main)
    are dealt with here: stdout's raise an OutputError (the command's output is lost, which is an
    error); stderr's are dropped (notes and progress cannot be shown, but the output and the exit
    code stand). Either way the descriptor then points at /dev/null, so that Python's final
    flush of what is still buffered does not fail again."""

    def __init__(self, stream, name: str, lenient: bool):
        self._stream, self._name, self._lenient = stream, name, lenient

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except OSError as exc:
            self._failed(exc)
            return len(text)

    def flush(self) -> None:
        try:
            self._stream.flush()
        except OSError as exc:
            self._failed(exc)

    def _failed(self, exc: OSError) -> None:
        from ..base.errors import output_error

        if isinstance(exc, BrokenPipeError) and not self._lenient:
            raise exc
        _silence(self._stream)
        if not self._lenient:
            raise output_error(self._name, exc) from None

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


@contextlib.contextmanager
def _guarded_streams() -> Iterator[None]:
    """stdout and stderr guarded (`_Guarded`) while a command runs."""
    streams = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = _Guarded(sys.stdout, "stdout", False), _Guarded(sys.stderr, "stderr", True)
    try:
        yield
    finally:
        sys.stdout, sys.stderr = streams


def _silence(*streams) -> None:
    """Point the streams' descriptors at /dev/null, so that Python's final flush of what is still
    buffered does not fail again and print "Exception ignored … BrokenPipeError"."""
    for stream in streams:
        with contextlib.suppress(OSError, ValueError, AttributeError):
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, stream.fileno())
            os.close(devnull)


def console() -> None:
    """Entry point of the `esm` console script and of `python -m esm`: SIGTERM and SIGHUP are
    taken first, so that one arriving while the program loads stops it as Ctrl-C does (exit
    130), not by the default action (143)."""
    signals.install()
    try:
        try:
            code = main()
        finally:
            signals.hold()  # the code is decided: a signal from here on must not change it
    except KeyboardInterrupt:  # a signal before main's own handling (while loading the commands)
        _complain("esm: interrupted")
        code = EXIT_INTERRUPTED
    sys.exit(code)
