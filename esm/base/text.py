"""Small helpers for the text that users read: counts with their nouns."""
from __future__ import annotations


def count(n: int, noun: str, plural: str | None = None) -> str:
    """`1 machine`, `2 machines`, `0 properties`: the number with its noun, singular or plural."""
    if n == 1:
        return f"{n:,} {noun}"
    if plural is None:
        plural = noun[:-1] + "ies" if noun.endswith("y") and noun[-2:-1] not in "aeiou" else noun + "s"
    return f"{n:,} {plural}"
