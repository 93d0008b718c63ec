"""Diagnostics: every input problem is reported as file:line:col with the line and a caret."""
from __future__ import annotations

import difflib
import functools
from dataclasses import dataclass, field
from typing import Iterable, Sequence


@dataclass(frozen=True)
class Pos:
    """A position in a source file (1-based line and column)."""

    line: int = 0
    column: int = 0
    end_line: int = 0
    end_column: int = 0

    def __bool__(self) -> bool:
        return self.line > 0


NOWHERE = Pos()


@functools.lru_cache(maxsize=4)
def source_lines(source: str) -> tuple[str, ...]:
    """The lines of a source as the parsers count them: split at `\\n` only, so that a form feed,
    a vertical tab or U+2028 in a comment does not shift later lines (str.splitlines would split
    there too). `\\r\\n` and a lone `\\r` end a line as `\\n` does (the spec parser reads them so).
    Cached: a SpecError renders many diagnostics against one source."""
    return tuple(normalise_newlines(source).split("\n"))


def normalise_newlines(source: str) -> str:
    """`\\r\\n` and a lone `\\r` (old Mac files) become `\\n`, the only line break lark counts;
    columns stay as they were (a `\\r` only ever ends a line)."""
    return source.replace("\r\n", "\n").replace("\r", "\n") if "\r" in source else source


# Characters that break a line on a terminal but not for the parsers: shown as spaces, so that
# the caret under the line stays in its column.
_LAYOUT_SHOWN_AS_SPACE = {ord(c): " " for c in "\f\v\r\x1c\x1d\x1e\x85\u2028\u2029"}


@dataclass(frozen=True)
class Diagnostic:
    """One error or warning about an input file."""

    severity: str  # "error" or "warning"
    message: str
    pos: Pos = NOWHERE
    hint: str | None = None
    filename: str = "<input>"

    def render(self, source: str | None = None) -> str:
        """Format as `file:line:col: severity: message`, then the line and a caret, then the hint."""
        where = f"{self.filename}:{self.pos.line}:{self.pos.column}" if self.pos else self.filename
        lines = [f"{where}: {self.severity}: {self.message}"]
        if source is not None and self.pos:
            text_lines = source_lines(source)
            if 0 < self.pos.line <= len(text_lines):
                text = text_lines[self.pos.line - 1].expandtabs(1).translate(_LAYOUT_SHOWN_AS_SPACE)
                shown = text if len(text) <= 200 else text[max(0, self.pos.column - 100):][:200]
                offset = self.pos.column - 1 if len(text) <= 200 else min(self.pos.column - 1, 99)
                width = 1
                if self.pos.end_line == self.pos.line and self.pos.end_column > self.pos.column:
                    width = min(self.pos.end_column - self.pos.column, max(1, len(shown) - offset))
                lines.append(f"    {shown}")
                lines.append("    " + " " * offset + "^" + "~" * (width - 1))
        if self.hint:
            lines.append(f"    hint: {self.hint}")
        return "\n".join(lines)

    def as_dict(self) -> dict:
        return {
            "severity": self.severity,
            "message": self.message,
            "file": self.filename,
            "line": self.pos.line,
            "column": self.pos.column,
            "hint": self.hint,
        }


class EsmError(Exception):
    """Base class of the errors the tool reports to users (never as a traceback)."""

    exit_code = 2


MAX_SHOWN = 50  # diagnostics printed by `render`; `str()` and the JSON keep them all


class SpecError(EsmError):
    """A spec (or gait, or trace) file has one or more errors; carries every diagnostic found."""

    def __init__(self, diagnostics: Sequence[Diagnostic], source: str | None = None):
        self.diagnostics = list(diagnostics)
        self.source = source
        errors = [d for d in self.diagnostics if d.severity == "error"]
        first = errors[0] if errors else (self.diagnostics[0] if self.diagnostics else None)
        super().__init__(first.message if first else "invalid input")

    def render(self, limit: int = MAX_SHOWN) -> str:
        """The diagnostics with their positions, lines, carets and hints: the first `limit`, then
        how many more (a file of thousands of identical errors is one mistake, seen at once)."""
        shown = [d.render(self.source) for d in self.diagnostics[:limit]]
        more = len(self.diagnostics) - limit
        if more > 0:
            shown.append(f"… and {more} more (the first {limit} are shown; fix these first)")
        return "\n".join(shown)

    def __str__(self) -> str:
        """Every diagnostic as `file:line:col: severity: message` (with its hint), not just the first."""
        return "\n".join(d.render(None) for d in self.diagnostics) or "invalid input"

    def __repr__(self) -> str:
        errors = sum(d.severity == "error" for d in self.diagnostics)
        first = self.args[0] if self.args else ""
        return f"<SpecError: {errors} error{'' if errors == 1 else 's'}; first: {first}>"


class InputError(EsmError):
    """An input that cannot be read at all (missing file, not UTF-8, a bad option value)."""


class OutputError(EsmError):
    """An output that cannot be written once the work is done: a full disk (ENOSPC, /dev/full),
    a quota, a device that refuses. An environment fault, not a bug: exit 2 (1 when `esm check`
    found a violation, which it then prints wherever it can)."""


def output_error(what: str, exc: OSError) -> OutputError:
    """The OutputError of writing `what` (a file name, "stdout") failing with `exc`."""
    import errno

    reason = (exc.strerror or str(exc)).rstrip(".")
    hint = ("; free some space or write it elsewhere" if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
            else "")
    return OutputError(f"{what}: cannot write: {reason[:1].lower() + reason[1:]}{hint}")


def did_you_mean(name: str, candidates: Iterable[str]) -> str | None:
    """Suggest the closest known name, phrased as a hint, or None."""
    close = difflib.get_close_matches(name, sorted(set(candidates)), n=1, cutoff=0.6)
    return f"did you mean `{close[0]}`?" if close else None


@dataclass
class Diagnostics:
    """Collects diagnostics for one file, so that all errors are reported in one run."""

    filename: str
    source: str
    items: list[Diagnostic] = field(default_factory=list)

    def error(self, message: str, pos: Pos = NOWHERE, hint: str | None = None) -> None:
        self.items.append(Diagnostic("error", message, pos, hint, self.filename))

    def warning(self, message: str, pos: Pos = NOWHERE, hint: str | None = None) -> None:
        self.items.append(Diagnostic("warning", message, pos, hint, self.filename))

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self.items if d.severity == "error"]

    @property
    def warnings(self) -> list[Diagnostic]:
        return [d for d in self.items if d.severity == "warning"]

    def raise_if_errors(self) -> None:
        if self.errors:
            raise SpecError(sorted(self.items, key=_order), self.source)


def _order(d: Diagnostic) -> tuple:
    return (d.pos.line, d.pos.column, d.severity != "error")


def is_interrupt(exc: BaseException | None) -> bool:
    """Whether `exc` is Ctrl-C: a KeyboardInterrupt, or an error raised because of one. Compiled
    code (numba) that calls back into Python for a moment can take the signal there, and its
    caller then sees a SystemError whose cause is the KeyboardInterrupt."""
    for _ in range(8):  # a short chain: the interrupt is at most a few causes down
        if exc is None:
            return False
        if isinstance(exc, KeyboardInterrupt):
            return True
        exc = exc.__cause__ or exc.__context__
    return False
