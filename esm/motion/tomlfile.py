"""Reading a TOML input file (gait files, scene files) with a line and column for every error:
tomllib's data, the ranges of numbers, a reader that records one diagnostic per bad value, and
where a key or table sits in the text (tomllib keeps no positions)."""
from __future__ import annotations

import math
import re
import reprlib
import sys
from dataclasses import dataclass
from typing import Any

from ..base.errors import Diagnostics, Pos, did_you_mean
from ..base.nesting import offset_pos, too_deep

try:  # Python 3.11+
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

__all__ = ["Bounds", "TomlReader", "parse_toml", "locate", "locate_key", "table_spans", "show", "num"]

MAX_NESTING = 32  # arrays and inline tables; a gait file needs 2 (`chain = [ { … } ]`)


@dataclass(frozen=True)
class Bounds:
    """The documented range of a number in a TOML input (gait or scene file), shown as `[0.01, 3600]`."""

    low: float
    high: float
    unit: str
    open_low: bool = False
    open_high: bool = False

    def __contains__(self, value: object) -> bool:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return False
        if isinstance(value, float) and not math.isfinite(value):
            return False
        # Python compares an int of any size with a float exactly, so a 400-digit integer is
        # simply out of range (converting it to float first would overflow).
        above = value > self.low if self.open_low else value >= self.low
        below = value < self.high if self.open_high else value <= self.high
        return above and below

    def __str__(self) -> str:
        return (f"{'(' if self.open_low else '['}{self.low:g}, {self.high:g}"
                f"{')' if self.open_high else ']'}")


def parse_toml(text: str, diags: Diagnostics, nesting_hint: str = "a gait file needs two levels: chain = [ { a = 0.4 }, … ]",
               doc: str = "docs/animation.md", what: str = "gait") -> dict:
    """tomllib's data, or a positioned error for what tomllib rejects or cannot survive: nesting
    deeper than MAX_NESTING (tomllib recurses once per level) and integers longer than Python
    converts (a ValueError without a position)."""
    brackets = text.count("[") + text.count("{")
    deep = too_deep(text, _TOML_TOKEN, MAX_NESTING) if brackets > MAX_NESTING else None
    if deep is not None:
        diags.error(f"arrays or inline tables nested more than {MAX_NESTING} deep", deep,
                    nesting_hint)
    else:
        try:
            return tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            message, pos = _toml_error(exc)
            diags.error(f"not valid TOML: {message}", pos, f"see {doc} for the {what} format")
        except RecursionError:  # not expected below MAX_NESTING, but never a traceback
            diags.error("arrays or inline tables nested too deep", too_deep(text, _TOML_TOKEN, 0) or Pos())
        except ValueError as exc:  # "Exceeds the limit (4300 digits) for integer string conversion"
            digits = re.search(r"\d[\d_]{%d,}" % _INT_DIGITS, text)
            pos = offset_pos(text, digits.start(), digits.end()) if digits else Pos()
            diags.error(f"a number too long to read: {exc}".split(";")[0], pos,
                        f"{what} numbers are a few digits long (see {doc} for their ranges)")
    diags.raise_if_errors()
    raise AssertionError("unreachable")


# How many digits Python converts to an int (3.10.7+ and 3.11 limit it; 0 means no limit).
_INT_DIGITS = getattr(sys, "get_int_max_str_digits", lambda: 4300)() or 4300
# Strings and comments first, so that brackets inside them do not count.
_TOML_TOKEN = re.compile(r'"""[\s\S]*?"""' r"|'''[\s\S]*?'''" r'|"(?:[^"\\\n]|\\.)*"'
                         r"|'[^'\n]*'|#[^\n]*|[\[\]{}]")


def _toml_error(exc: Exception) -> tuple[str, Pos]:
    message = str(exc)
    found = re.search(r"\(at line (\d+), column (\d+)\)", message)
    if found:
        message = message[: found.start()].strip()
        return message, Pos(int(found.group(1)), int(found.group(2)))
    line = getattr(exc, "lineno", 0) or 0
    return message, Pos(line, getattr(exc, "colno", 1) or 1) if line else Pos()


class TomlReader:
    """Reads values out of TOML data, recording a positioned error for each bad or missing one.
    `what` names the file in messages ("the gait file"), `range_hint` is the hint for a number
    out of its range."""

    def __init__(self, diags: Diagnostics, text: str, what: str, range_hint: str):
        self.diags = diags
        self.text = text
        self.what = what
        self.range_hint = range_hint

    def err(self, message: str, table: tuple[str, ...], key: str | None, hint: str | None = None) -> None:
        self.diags.error(message, locate(self.text, table, key), hint)

    def unknown_keys(self, data: dict, allowed: tuple[str, ...], table: tuple[str, ...]) -> None:
        where = f"[{'.'.join(table)}]" if table else self.what
        for key in data:
            if key not in allowed:
                misplaced = isinstance(data[key], dict) and set(data[key]) & set(allowed)
                hint = (f"`{', '.join(sorted(set(data[key]) & set(allowed)))}` belong{'s' if len(misplaced) == 1 else ''} "
                        f"directly in {where}: remove the `[{'.'.join((*table, key))}]` header"
                        if misplaced else
                        did_you_mean(key, allowed) or f"known keys: {', '.join(allowed)}")
                self.err(f"unknown key `{key}` in {where}", table, key, hint)

    def number(self, data: dict, key: str, table: tuple[str, ...], bounds: Bounds, *,
               default: float | None = None, where: str | None = None,
               at: str | None = None) -> float | None:
        """The number at `key`, checked against `bounds`; errors are placed at key `at` if given
        (a segment's keys are inside the `chain` line) and then name `where`."""
        where = where or (f"[{'.'.join(table)}]" if table else self.what)
        prefix = f"{where}: " if at else ""
        if key not in data:
            if default is None:
                self.err(f"missing `{key}` in {where}", table, None, f"add `{key} = …`")
            return default
        value = data[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.err(f"{prefix}`{key}` must be a number, not {show(value)}", table, at or key)
            return None
        if value not in bounds:
            self.err(f"{prefix}`{key}` = {show(value)} is outside {bounds} ({bounds.unit})",
                     table, at or key, self.range_hint)
            return None
        return float(value)

    def numbers(self, data: dict, key: str, table: tuple[str, ...], size: int | None, bounds: Bounds,
                default: tuple[float, ...] | None = None) -> tuple[float, ...] | None:
        if key not in data:
            if default is None:
                self.err(f"missing `{key}` in [{'.'.join(table)}]", table, None, f"add `{key} = [...]`")
            return default
        value = data[key]
        ok = isinstance(value, list) and all(v in bounds for v in value)
        if not ok or (size is not None and len(value) != size):
            shape = f"a list of {size} numbers" if size is not None else "a list of numbers"
            self.err(f"`{key}` must be {shape} in {bounds} ({bounds.unit}), not {show(value)}",
                     table, key)
            return None
        return tuple(float(v) for v in value)

    def name(self, data: dict, key: str, table: tuple[str, ...], what: str = "the spec's name") -> str | None:
        if key not in data:
            self.err(f"missing `{key}` in [{'.'.join(table)}]", table, None,
                     f"add `{key} = \"…\"` naming {what}")
            return None
        value = data[key]
        if not isinstance(value, str) or not value:
            self.err(f"`{key}` must be a name in quotes, not {show(value)}", table, key)
            return None
        return value

    def table(self, data: dict, key: str, table: tuple[str, ...], required: bool = True) -> dict | None:
        if key not in data:
            if required:
                self.err(f"missing table [{'.'.join(table + (key,))}]", table, None,
                         f"add a [{'.'.join(table + (key,))}] table")
            return None
        if not isinstance(data[key], dict):
            self.err(f"`{key}` must be a table", table, key)
            return None
        return data[key]

_HEADER = re.compile(r"^\s*\[\s*([^\[\]]+?)\s*\]\s*(#.*)?$")


def _split_dotted(text: str) -> tuple[str, ...]:
    """A header's dotted key as its parts, read by TOML's own rules (`actors."x.y"` is two parts,
    the second with a dot in it), so that a quoted name holding a dot is found again."""
    try:
        parts: list[str] = []
        level: Any = tomllib.loads(f"{text} = 0")
        while isinstance(level, dict) and len(level) == 1:
            (key, level), = level.items()
            parts.append(key)
        return tuple(parts)
    except tomllib.TOMLDecodeError:  # not a key TOML reads: the header is an error reported elsewhere
        return tuple(part.strip().strip('"').strip("'") for part in text.split("."))


def table_spans(source: str) -> list[tuple[tuple[str, ...], int]]:
    """Each table header's path and 0-based line number, with the top level first."""
    spans: list[tuple[tuple[str, ...], int]] = [((), -1)]
    for i, line in enumerate(source.splitlines()):
        found = _HEADER.match(line)
        if found:
            spans.append((_split_dotted(found.group(1)), i))
    return spans


def locate_key(source: str, table: tuple[str, ...], key: str) -> Pos | None:
    lines = source.splitlines()
    spans = table_spans(source)
    pattern = re.compile(r"^\s*(\"?%s\"?)\s*=" % re.escape(key))
    for index, (path, start) in enumerate(spans):
        end = spans[index + 1][1] if index + 1 < len(spans) else len(lines)
        if path == table:
            for i in range(start + 1, end):
                found = pattern.match(lines[i])
                if found:
                    return Pos(i + 1, found.start(1) + 1, i + 1, found.end(1) + 1)
        # `[legs]` followed by `left = { ... }`, or dotted keys `legs.left.machine = ...`
        if path == table[:-1] and table:
            for i in range(start + 1, end):
                if re.match(r"^\s*\"?%s\"?\s*=" % re.escape(table[-1]), lines[i]):
                    col = lines[i].find(key)
                    return Pos(i + 1, col + 1 if col >= 0 else 1)
    return None


def locate(source: str, table: tuple[str, ...], key: str | None) -> Pos:
    if key is not None:
        found = locate_key(source, table, key)
        if found is not None:
            return found
    lines = source.splitlines()
    for path, start in table_spans(source):
        if path == table and start >= 0:
            return Pos(start + 1, 1, start + 1, len(lines[start]) + 1)
    return Pos(1, 1) if lines else Pos()


_SHORT = reprlib.Repr()
_SHORT.maxlevel, _SHORT.maxlist, _SHORT.maxdict, _SHORT.maxlong = 2, 4, 3, 24


def show(value: Any) -> str:
    """A value as the user might have written it, short even when it is deep or huge."""
    if isinstance(value, float):
        return num(value)
    text = _SHORT.repr(value) if not isinstance(value, str) else f'"{value}"'
    return text if len(text) <= 40 else text[:37] + "..."


def num(value: float | None) -> str:
    return "" if value is None else f"{value:.4g}"
