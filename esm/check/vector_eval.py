"""The interpreter of the expression IR over numpy arrays of states, for the vectorised engine.

It must agree with `esm.lang.evaluate` on every row, run-time errors included."""
from __future__ import annotations

from ..lang.model import Const, Count, Expr, Slot, Unary


def evaluate_many(expr: Expr, states):
    """Evaluate `expr` over a 2-D numpy array of states (one row each); returns a 1-D int64 array.
    Rows where the reference would raise (division by zero) hold 0; see `evaluate_many_checked`."""
    return evaluate_many_checked(expr, states)[0]


_NUMPY_BINARY = {"=": "equal", "!=": "not_equal", "<": "less", "<=": "less_equal", ">": "greater",
                 ">=": "greater_equal", "+": "add", "-": "subtract", "*": "multiply"}


def evaluate_many_checked(expr: Expr, states):
    """Evaluate `expr` over the rows of `states`, and say in which rows the reference interpreter
    would raise EvalError. Logical operators short-circuit exactly as the reference does, so a
    guard `n != 0 and 6 / n > 1` raises in no row."""
    import numpy as np

    rows = states.shape[0]

    def walk(e: Expr):
        if isinstance(e, Const):
            return np.full(rows, e.value, dtype=np.int64), None
        if isinstance(e, Slot):
            return states[:, e.index].astype(np.int64, copy=False), None
        if isinstance(e, Unary):
            a, err = walk(e.arg)
            return ((a == 0).astype(np.int64) if e.op == "not" else -a), err
        if isinstance(e, Count):
            total = np.zeros(rows, dtype=np.int64)
            err = None
            for arg in e.args:
                v, ea = walk(arg)
                total += v
                err = _either(err, ea)
            return total, err
        a, ea = walk(e.left)
        b, eb = walk(e.right)
        op = e.op
        if op in ("and", "or", "implies"):
            left_true = a != 0
            # The right side is evaluated (and can fail) only where the reference evaluates it.
            needs_right = left_true if op in ("and", "implies") else ~left_true
            err = _either(ea, None if eb is None else (eb & needs_right & _ok(ea)))
            if op == "and":
                value = left_true & (b != 0)
            elif op == "or":
                value = left_true | (b != 0)
            else:
                value = ~left_true | (b != 0)
            return value.astype(np.int64), err
        err = _either(ea, eb)
        if op in ("/", "%"):
            zero = b == 0
            safe = np.where(zero, 1, b)
            q = (np.abs(a) // np.abs(safe)) * np.sign(a) * np.sign(safe)
            r = q if op == "/" else a - safe * q
            return np.where(zero, 0, r), _either(err, zero if zero.any() else None)
        return getattr(np, _NUMPY_BINARY[op])(a, b).astype(np.int64), err

    value, err = walk(expr)
    if err is None:
        err = np.zeros(rows, dtype=bool)
    return np.asarray(value, dtype=np.int64), err


def _either(a, b):
    if a is None:
        return b
    if b is None:
        return a
    return a | b


def _ok(err):
    return True if err is None else ~err
