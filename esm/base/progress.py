"""Progress reports on stderr for long runs: silent for the first second, then about once a second."""
from __future__ import annotations

import sys
import time
from typing import Callable, TextIO


class Progress:
    """Calls `describe()` and prints its result on stderr at most once per `interval` seconds,
    starting only after `delay` seconds, so short runs stay quiet."""

    def __init__(self, describe: Callable[[], str], stream: TextIO | None = None,
                 delay: float = 1.0, interval: float = 1.0, enabled: bool = True):
        self.describe = describe
        self.stream = stream if stream is not None else sys.stderr
        self.start = time.monotonic()
        self.next_report = self.start + delay
        self.interval = interval
        self.enabled = enabled
        self.shown = False

    def tick(self) -> None:
        """Cheap to call often; prints only when a report is due."""
        if not self.enabled:
            return
        now = time.monotonic()
        if now >= self.next_report:
            self.next_report = now + self.interval
            self._emit(self.describe())

    def _emit(self, text: str) -> None:
        self.shown = True
        if self.stream.isatty():
            self.stream.write("\r\x1b[K" + text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def note(self, text: str) -> None:
        """Print `text` on a line of its own (over the progress line on a terminal), even
        before the first report is due: notes that the user should see early."""
        if not self.enabled:
            return
        clear = "\r\x1b[K" if self.shown and self.stream.isatty() else ""
        self.stream.write(clear + text + "\n")
        self.stream.flush()

    def done(self) -> None:
        """End the progress line (on a terminal) if one was shown."""
        if self.shown and self.stream.isatty():
            self.stream.write("\n")
            self.stream.flush()

    @property
    def elapsed(self) -> float:
        return time.monotonic() - self.start
