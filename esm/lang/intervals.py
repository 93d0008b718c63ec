"""Interval analysis of the expression IR: the least and greatest value an expression can take,
from the bounds of the slots it reads. Sound (every value lies within), not always tight. The
vectorised engine uses it to keep int64 arithmetic exact; the Promela export, to leave out range
checks that cannot fail."""
from __future__ import annotations

from typing import Sequence

from .model import Binary, Cond, Const, Count, Expr, Select, Slot, Unary

Interval = tuple[int, int]
Bounds = Sequence[Interval]  # per state slot: the least and greatest value it can hold

_COMPARISONS = ("=", "!=", "<", "<=", ">", ">=")
_BOOLEAN = (0, 1)


def interval(e: Expr, bounds: Bounds) -> Interval:
    """The values `e` can take where each slot i lies within `bounds[i]`."""
    if isinstance(e, Const):
        return e.value, e.value
    if isinstance(e, Slot):
        return bounds[e.index]
    if isinstance(e, Count):
        return 0, len(e.args)
    if isinstance(e, Unary):
        a = interval(e.arg, bounds)
        if e.op == "not":
            return _BOOLEAN
        if e.op == "~":
            return -a[1] - 1, -a[0] - 1
        return abs_interval(a) if e.op == "abs" else (-a[1], -a[0])
    if isinstance(e, Cond):
        return hull(interval(e.then, bounds), interval(e.other, bounds))
    if isinstance(e, Select):
        out = bounds[e.slots[0]]
        for s in e.slots[1:]:
            out = hull(out, bounds[s])
        return out
    assert isinstance(e, Binary)
    return interval_of(e.op, interval(e.left, bounds), interval(e.right, bounds))


def interval_of(op: str, a: Interval, b: Interval) -> Interval:
    """The values a binary operator can give on operands within `a` and `b` (a superset)."""
    if op in _COMPARISONS or op in ("and", "or", "implies"):
        return _BOOLEAN
    if op == "min":
        return min(a[0], b[0]), min(a[1], b[1])
    if op == "max":
        return max(a[0], b[0]), max(a[1], b[1])
    if op == "+":
        return a[0] + b[0], a[1] + b[1]
    if op == "-":
        return a[0] - b[1], a[1] - b[0]
    if op == "*":
        corners = [x * y for x in a for y in b]
        return min(corners), max(corners)
    if op in ("<<", ">>"):
        return shift_interval(op, a, b)
    if op in ("&", "|", "^"):
        return bitwise_interval(op, a, b)
    # `/` truncates toward zero, so |a / b| <= |a|; `%` has the sign of a, |a % b| <= |a| and
    # |a % b| < |b| (a zero b is a run-time error, not a value).
    m = max(abs(a[0]), abs(a[1]))
    if op == "%":
        m = min(m, max(max(abs(b[0]), abs(b[1])) - 1, 0))
        return (-m if a[0] < 0 else 0), (m if a[1] > 0 else 0)
    return -m, m


def shift_interval(op: str, a: Interval, b: Interval) -> Interval:
    """`a << b` or `a >> b` for counts within `b` and 0..MAX_SHIFT (a count outside is a
    run-time error, not a value): monotone in a and in the count, so the corners bound it."""
    from .evaluate import MAX_SHIFT

    low, high = max(b[0], 0), min(b[1], MAX_SHIFT)
    if low > high:
        return 0, 0
    corners = [x << k if op == "<<" else x >> k for x in a for k in (low, high)]
    return min(corners), max(corners)


def bitwise_interval(op: str, a: Interval, b: Interval) -> Interval:
    """`&`, `|` or `^` of values within `a` and `b`: on naturals, at most the bits of the larger
    (and `&` at most the smaller); a natural `&` anything lies within the natural's range; else
    two's complement of n bits stays within -2^n..2^n-1."""
    if a[0] >= 0 and b[0] >= 0:
        top = (1 << max(a[1], b[1]).bit_length()) - 1
        return {"&": (0, min(a[1], b[1])), "|": (max(a[0], b[0]), top), "^": (0, top)}[op]
    if op == "&" and (a[0] >= 0 or b[0] >= 0):
        return 0, a[1] if a[0] >= 0 else b[1]
    n = max(abs(x) for x in (*a, *b)).bit_length()
    return -(1 << n), (1 << n) - 1


def abs_interval(a: Interval) -> Interval:
    """The values of `abs(x)` for x within `a`."""
    if a[0] >= 0:
        return a
    if a[1] <= 0:
        return -a[1], -a[0]
    return 0, max(-a[0], a[1])


def hull(a: Interval, b: Interval) -> Interval:
    """The least interval holding both."""
    return min(a[0], b[0]), max(a[1], b[1])
