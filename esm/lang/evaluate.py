"""The interpreter of the expression IR over a single state: the reference semantics, used by the
resolver to fold constants and by the reference explorer. Spec text is never passed to `eval`."""
from __future__ import annotations

from typing import Callable, Sequence

from .model import Binary, Cond, Const, Count, Expr, Select, Slot, Unary

State = Sequence[int]


class EvalError(Exception):
    """A run-time error while evaluating an expression (division by zero, an index out of range)."""


def _div(a: int, b: int) -> int:
    if b == 0:
        raise EvalError("division by zero")
    q = abs(a) // abs(b)
    return q if (a >= 0) == (b >= 0) else -q  # truncates toward zero, as C and Promela do


def _mod(a: int, b: int) -> int:
    if b == 0:
        raise EvalError("division by zero (in %)")
    return a - b * _div(a, b)


MAX_SHIFT = 63  # a shift count lies within 0..MAX_SHIFT (as for a 64-bit integer); else a run-time error


def shift_count(b: int) -> int:
    """`b` as the count of `<<` or `>>`; raises EvalError outside 0..MAX_SHIFT."""
    if not 0 <= b <= MAX_SHIFT:
        raise EvalError(f"shift count {b} is outside 0..{MAX_SHIFT}")
    return b


_BINARY: dict[str, Callable[[int, int], int]] = {
    "=": lambda a, b: int(a == b),
    "!=": lambda a, b: int(a != b),
    "<": lambda a, b: int(a < b),
    "<=": lambda a, b: int(a <= b),
    ">": lambda a, b: int(a > b),
    ">=": lambda a, b: int(a >= b),
    "+": lambda a, b: a + b,
    "-": lambda a, b: a - b,
    "*": lambda a, b: a * b,
    "/": _div,
    "%": _mod,
    "min": min,
    "max": max,
    # Two's complement on unbounded integers, as Python and (within their width) C and Promela.
    "&": lambda a, b: a & b,
    "|": lambda a, b: a | b,
    "^": lambda a, b: a ^ b,
    "<<": lambda a, b: a << shift_count(b),
    ">>": lambda a, b: a >> shift_count(b),  # arithmetic: toward minus infinity, -1 >> 1 = -1
}


def index_error(select: Select, value: int) -> str:
    """The message of a run-time index outside its array's range."""
    return f"index {value} is outside the range {select.lo}..{select.hi} of `{select.name}`"


def compile_select_slot(select: Select) -> Callable[[State], int]:
    """The slot that `select` names in a state; raises EvalError when its index is out of range."""
    index, slots, lo = compile_expr(select.index), select.slots, select.lo

    def slot(s: State) -> int:
        k = index(s) - lo
        if not 0 <= k < len(slots):
            raise EvalError(index_error(select, k + lo))
        return slots[k]

    return slot


def compile_target(target: "int | Select") -> Callable[[State], int]:
    """The slot an assignment writes, in a state: fixed, or chosen by a run-time index."""
    if isinstance(target, int):
        return lambda s: target
    return compile_select_slot(target)


def compile_expr(expr: Expr) -> Callable[[State], int]:
    """Turn an IR tree into a closure over a state; the closure is the interpreter, pre-walked."""
    if isinstance(expr, Const):
        value = expr.value
        return lambda s: value
    if isinstance(expr, Slot):
        index = expr.index
        return lambda s: s[index]
    if isinstance(expr, Unary):
        arg = compile_expr(expr.arg)
        if expr.op == "not":
            return lambda s: 0 if arg(s) else 1
        if expr.op == "abs":
            return lambda s: abs(arg(s))
        if expr.op == "~":
            return lambda s: ~arg(s)
        return lambda s: -arg(s)
    if isinstance(expr, Cond):
        cond, then, other = compile_expr(expr.cond), compile_expr(expr.then), compile_expr(expr.other)
        return lambda s: then(s) if cond(s) else other(s)
    if isinstance(expr, Select):
        slot = compile_select_slot(expr)
        return lambda s: s[slot(s)]
    if isinstance(expr, Count):
        parts = [compile_expr(a) for a in expr.args]
        return lambda s: sum(p(s) for p in parts)
    if isinstance(expr, Binary):
        left, right = compile_expr(expr.left), compile_expr(expr.right)
        if expr.op == "and":
            return lambda s: 1 if left(s) and right(s) else 0
        if expr.op == "or":
            return lambda s: 1 if left(s) or right(s) else 0
        if expr.op == "implies":
            return lambda s: 1 if (not left(s)) or right(s) else 0
        fn = _BINARY[expr.op]
        return lambda s: fn(left(s), right(s))
    raise TypeError(f"not an expression: {expr!r}")


def evaluate(expr: Expr, state: State) -> int:
    """Evaluate `expr` in `state` (the reference interpreter)."""
    return compile_expr(expr)(state)
