"""The interpreter of the expression IR over numpy arrays of states, for the vectorised engine.

It must agree with `esm.lang.evaluate` on every row, run-time errors included. The reference
computes with Python's unbounded integers; numpy's int64 would wrap silently. So every node of
an expression gets an interval from the bounds of the variables it reads (interval analysis), and
a node is computed in int64 only when its operands are int64 arrays and its interval fits in
±(2^63 - 1). Elsewhere it is computed exactly, over object arrays of Python ints, and brought back
to int64 as soon as its interval fits again (a comparison of two huge products is 0 or 1)."""
from __future__ import annotations

from ..lang.evaluate import MAX_SHIFT
from ..lang.intervals import Bounds, Interval, abs_interval, hull, interval_of
from ..lang.model import Cond, Const, Count, Expr, Select, Slot, Unary

INT64_MAX = 2**63 - 1  # int64 arrays hold values within ±INT64_MAX: abs() and negation stay exact


def evaluate_many(expr: Expr, states, bounds: Bounds | None = None):
    """Evaluate `expr` over a 2-D numpy array of states (one row each); returns a 1-D array,
    int64 when the values fit (else of Python ints). Rows where the reference would raise
    (division by zero) hold 0; see `evaluate_many_checked`."""
    return evaluate_many_checked(expr, states, bounds)[0]


_NUMPY_BINARY = {"=": "equal", "!=": "not_equal", "<": "less", "<=": "less_equal", ">": "greater",
                 ">=": "greater_equal", "+": "add", "-": "subtract", "*": "multiply",
                 "min": "minimum", "max": "maximum", "&": "bitwise_and", "|": "bitwise_or",
                 "^": "bitwise_xor"}


def fits(interval: Interval) -> bool:
    """Whether every value of `interval` can be held in an int64 array exactly."""
    return -INT64_MAX <= interval[0] and interval[1] <= INT64_MAX


def evaluate_many_checked(expr: Expr, states, bounds: Bounds | None = None):
    """Evaluate `expr` over the rows of `states`, and say in which rows the reference interpreter
    would raise EvalError. `bounds` gives each slot's range (the types' bounds); without it the
    rows' own least and greatest values are used. Logical operators short-circuit exactly as the
    reference does, so a guard `n != 0 and 6 / n > 1` raises in no row. The values come back as
    an int64 array when the expression's interval fits, else as an object array of Python ints."""
    import numpy as np

    rows = states.shape[0]

    def slot_interval(index: int) -> Interval:
        if bounds is not None:
            return bounds[index]
        column = states[:, index]
        return (int(column.min()), int(column.max())) if rows else (0, 0)

    def exact(a):
        return a if a.dtype == object else a.astype(object)

    def settle(value, interval: Interval):
        """The value as int64 when its interval allows it, else exactly."""
        if fits(interval):
            return value.astype(np.int64, copy=False), interval
        return exact(value), interval

    def walk(e: Expr):
        """(values, rows that raise or None, interval of the values)."""
        if isinstance(e, Const):
            iv = (e.value, e.value)
            return np.full(rows, e.value, dtype=np.int64 if fits(iv) else object), None, iv
        if isinstance(e, Slot):
            iv = slot_interval(e.index)
            value, _ = settle(states[:, e.index], iv)
            return value, None, iv
        if isinstance(e, Unary):
            a, err, iv = walk(e.arg)
            if e.op == "not":
                return (a == 0).astype(np.int64), err, (0, 1)
            if e.op == "abs":
                return np.abs(a), err, abs_interval(iv)  # exact for int64: the bound is symmetric
            if e.op == "~":
                return ~a, err, (-iv[1] - 1, -iv[0] - 1)  # -a - 1: within ±INT64_MAX for an int64 `a`
            neg = (-iv[1], -iv[0])
            return -a, err, neg  # ±INT64_MAX is closed under negation: an int64 `a` stays exact
        if isinstance(e, Count):
            parts = [walk(arg) for arg in e.args]
            lo = hi = 0
            wide = False
            for _, _, (plo, phi) in parts:  # every partial sum must fit, not just the total
                lo, hi = lo + plo, hi + phi
                wide = wide or not fits((lo, hi))
            total = np.zeros(rows, dtype=object if wide else np.int64)
            err = None
            for v, ea, _ in parts:
                total = total + (exact(v) if wide else v)
                err = _either(err, ea)
            value, iv = settle(total, (lo, hi))
            return value, err, iv
        if isinstance(e, Cond):
            return cond(e)
        if isinstance(e, Select):
            return select(e)
        a, ea, ia = walk(e.left)
        b, eb, ib = walk(e.right)
        op = e.op
        iv = interval_of(op, ia, ib)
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
            return value.astype(np.int64), err, iv
        err = _either(ea, eb)
        if not (fits(iv) and a.dtype != object and b.dtype != object):
            a, b = exact(a), exact(b)  # the operation itself could leave int64: do it exactly
        if op in ("/", "%"):
            zero = b == 0
            safe = np.where(zero, 1, b)
            q = (np.abs(a) // np.abs(safe)) * np.sign(a) * np.sign(safe)
            r = q if op == "/" else a - safe * q
            value, iv = settle(np.where(zero, 0, r), iv)
            return value, _either(err, zero if zero.any() else None), iv
        if op in ("<<", ">>"):
            bad = (b < 0) | (b > MAX_SHIFT)
            count = np.where(bad, 0, b)
            shifted = a << count if op == "<<" else a >> count
            value, iv = settle(np.where(bad, 0, shifted), iv)
            return value, _either(err, bad if bad.any() else None), iv
        value, iv = settle(getattr(np, _NUMPY_BINARY[op])(a, b), iv)
        return value, err, iv

    def cond(e: Cond):
        c, ec, _ = walk(e.cond)
        a, ea, ia = walk(e.then)
        b, eb, ib = walk(e.other)
        chosen = c != 0
        # A branch's run-time error counts only in the rows that choose it, as in the reference.
        err = _either(ec, _either(None if ea is None else ea & chosen & _ok(ec),
                                  None if eb is None else eb & ~chosen & _ok(ec)))
        iv = hull(ia, ib)
        if a.dtype == object or b.dtype == object:
            a, b = exact(a), exact(b)
        value, iv = settle(np.where(chosen, a, b), iv)
        return value, err, iv

    def select(e: Select):
        k, ek, _ = walk(e.index)
        bad = np.asarray((k < e.lo) | (k > e.hi), dtype=bool)
        offset = np.where(bad, 0, k - e.lo).astype(np.int64)
        columns = np.asarray(e.slots, dtype=np.int64)[offset]
        iv = slot_interval(e.slots[0])
        for s in e.slots[1:]:
            iv = hull(iv, slot_interval(s))
        value, iv = settle(states[np.arange(rows), columns] if rows else np.zeros(0, np.int64), iv)
        return value, _either(ek, bad if bad.any() else None), iv

    value, err, _ = walk(expr)  # every node above settled its value: int64 where it fits
    if err is None:
        err = np.zeros(rows, dtype=bool)
    return value, err


def _either(a, b):
    if a is None:
        return b
    if b is None:
        return a
    return a | b


def _ok(err):
    return True if err is None else ~err
