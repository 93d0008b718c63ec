"""Where brackets nest too deep in a JSON or TOML text, for a positioned error: their parsers
recurse once per level and fail with a RecursionError that says neither where nor why."""
from __future__ import annotations

import re

from .errors import Pos

__all__ = ["too_deep", "offset_pos"]


def too_deep(text: str, tokens: re.Pattern[str], limit: int) -> Pos | None:
    """The bracket that opens level `limit + 1`; with `limit` 0, the deepest bracket; else None.

    `tokens` matches the text's strings and comments (so that brackets in them do not count) and
    single brackets `[`, `]`, `{`, `}`."""
    depth, deepest, where = 0, 0, None
    for token in tokens.finditer(text):
        bracket = token.group()
        if bracket in ("[", "{"):
            depth += 1
            if depth > deepest:
                deepest, where = depth, token.start()
                if limit and depth > limit:
                    return offset_pos(text, where, where + 1)
        elif bracket in ("]", "}"):
            depth = max(0, depth - 1)
    return offset_pos(text, where, where + 1) if where is not None and not limit else None


def offset_pos(text: str, start: int, end: int | None = None) -> Pos:
    """The 1-based line and column of character `start` of `text` (the span to `end`, at most 40)."""
    line = text.count("\n", 0, start) + 1
    column = start - (text.rfind("\n", 0, start) + 1) + 1
    end = start + 1 if end is None else end
    return Pos(line, column, line, column + max(1, min(end - start, 40)))
