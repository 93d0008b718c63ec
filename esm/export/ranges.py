"""Which values a Promela model can hold: SPIN's widest type, `int`, has 32 bits, and pan
computes every expression in C's `int`. A variable whose range does not fit cannot be written
(an error); an expression whose values may leave it is computed modulo 2^32 by pan, where esm
computes exactly (a warning at the action or property that holds it). The intervals are esm's
(esm.lang.intervals): sound, so a warning may be given for an expression whose values in fact
stay small, never missed for one whose values do not."""
from __future__ import annotations

from typing import Iterator

from ..base.errors import NOWHERE, Diagnostic, Pos
from ..lang.intervals import interval
from ..lang.model import Binary, BoolType, Cond, Const, Count, Expr, Select, Slot, System, Type, Unary

INT_MIN, INT_MAX = -2**31, 2**31 - 1
_TYPES = (("bit", 0, 1), ("byte", 0, 255), ("short", -2**15, 2**15 - 1), ("int", INT_MIN, INT_MAX))


def promela_type(t: Type) -> str | None:
    """The narrowest Promela type holding every value of `t`, None when even `int` cannot."""
    if isinstance(t, BoolType):
        return "bit"
    return next((name for name, lo, hi in _TYPES if lo <= t.lo and t.hi <= hi), None)


def unrepresentable(system: System) -> list[Diagnostic]:
    """An error for each declaration whose values pass Promela's `int` (once per line of the
    spec: the members of a family share their declaration)."""
    found: dict[Pos, Diagnostic] = {}
    for v in system.variables:
        if promela_type(v.type) is not None or v.pos in found:
            continue
        what = {"queue": "the queue", "timer": "the timer"}.get(v.kind, "the variable")
        found[v.pos] = Diagnostic(
            "error", f"{what} `{v.qualname}` : {v.type} cannot be exported to Promela: its widest "
            f"type, int, holds {INT_MIN:,}..{INT_MAX:,}", v.pos,
            "narrow the range to fit 32 bits, or check this system with `esm check` (SPIN "
            "cannot represent it)", system.filename)
    return list(found.values())


def overflows(system: System) -> list[Diagnostic]:
    """A warning for each action, property or `end` with an expression whose values may pass
    32 bits (once per line of the spec)."""
    bounds = [(v.type.lo, v.type.hi) for v in system.variables]
    found: dict[Pos, Diagnostic] = {}
    for where, pos, e in _expressions(system):
        if pos in found and pos:
            continue
        for sub in _subexpressions(e):
            lo, hi = interval(sub, bounds)
            if INT_MIN <= lo and hi <= INT_MAX:
                continue
            found[pos] = Diagnostic(
                "warning", f"`{show(sub, system)}` in {where} may take values in {lo:,}..{hi:,}, "
                "past Promela's int (32 bits): pan computes it modulo 2^32 and may disagree with esm",
                pos, "narrow the ranges of the variables it reads, or check "
                "this system with `esm check`", system.filename)
            break
    return list(found.values())


def _expressions(system: System) -> Iterator[tuple[str, Pos, Expr]]:
    """Every expression the export writes: (where, its position, the expression)."""
    for m in system.machines:
        for a in m.actions:
            where = f"`{a.text}`"
            yield where, a.pos, a.guard
            for target, value in a.assignments:
                if not isinstance(target, int):
                    yield where, a.pos, target.index
                yield where, a.pos, value
            if a.term is not None:
                yield where, a.pos, a.term
            for f in a.fields:
                if f.expr is not None:
                    yield where, a.pos, f.expr
    for p in system.properties:
        yield f"property `{p.name}`", p.pos, p.formula
    for e in system.ends:
        yield "an `end` declaration", NOWHERE, e


def _subexpressions(e: Expr) -> Iterator[Expr]:
    """`e` and every expression inside it, innermost first (the first to pass is the one shown)."""
    if isinstance(e, Unary):
        yield from _subexpressions(e.arg)
    elif isinstance(e, Binary):
        yield from _subexpressions(e.left)
        yield from _subexpressions(e.right)
    elif isinstance(e, Cond):
        for part in (e.cond, e.then, e.other):
            yield from _subexpressions(part)
    elif isinstance(e, Select):
        yield from _subexpressions(e.index)
    elif isinstance(e, Count):
        for part in e.args:
            yield from _subexpressions(part)
    yield e


def show(e: Expr, system: System, top: bool = True) -> str:
    """A model expression as text, for messages (variables by their qualified names)."""
    if top and isinstance(e, Binary) and e.op not in ("min", "max"):
        return show(e, system, False)[1:-1]
    if isinstance(e, Const):
        return str(e.value)
    if isinstance(e, Slot):
        return system.variables[e.index].qualname
    if isinstance(e, Unary):
        inner = show(e.arg, system, False)
        return {"not": f"not {inner}", "abs": f"abs({inner})"}.get(e.op, f"-{inner}")
    if isinstance(e, Binary):
        left, right = show(e.left, system, False), show(e.right, system, False)
        return f"{e.op}({left}, {right})" if e.op in ("min", "max") else f"({left} {e.op} {right})"
    if isinstance(e, Cond):
        parts = (show(x, system, False) for x in (e.cond, e.then, e.other))
        return "(if {} then {} else {})".format(*parts)
    if isinstance(e, Select):
        return f"{e.name}[{show(e.index, system)}]"
    return "count(" + ", ".join(show(a, system) for a in e.args) + ")"
