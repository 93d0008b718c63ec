"""SIGTERM and SIGHUP stop `esm` as Ctrl-C does. Installed first thing by the entry point, before
any heavy import (numpy, lark, numba take ~0.4 s to load), so that a signal in the first instants
of a command is an interruption (exit 130), not a kill by the default action (143). This module
imports nothing but `signal`, so that loading it is instantaneous."""
from __future__ import annotations

import signal

STOPPING = ("SIGTERM", "SIGHUP")  # handled like SIGINT


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where the program is so that it stops as on Ctrl-C: partial
    outputs removed, statistics so far printed, exit 130."""


def raise_terminated(signum: int, frame) -> None:
    raise Terminated(signal.Signals(signum).name)


def install() -> dict:
    """Handle SIGTERM and SIGHUP by raising Terminated (main thread only); the previous handlers."""
    wanted = [getattr(signal, name) for name in STOPPING if hasattr(signal, name)]
    return {s: signal.signal(s, raise_terminated) for s in wanted}


def hold() -> None:
    """Block SIGTERM and SIGHUP from here on: once a command has its exit code, one arriving while
    the interpreter shuts down (which puts back the default action) would kill the process with
    143 and lose that code. A blocked signal stays pending and dies with the process."""
    wanted = {getattr(signal, name) for name in STOPPING if hasattr(signal, name)}
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_BLOCK, wanted)
