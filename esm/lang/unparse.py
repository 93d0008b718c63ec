"""Syntax nodes back to text, with family and loop indexes substituted (`c[i]` → `c[3]`).

Used for the labels of actions in traces, reports and diagrams, so that each member of a family
shows its own channels and events."""
from __future__ import annotations

import re

from ..base.errors import Pos
from . import syntax as S

_IDENT = re.compile(r"[^\W\d]\w*")

_PREC = {"implies": 1, "or": 2, "and": 3, "not": 4, "=": 5, "!=": 5, "<": 5, "<=": 5, ">": 5,
         ">=": 5, "|": 6, "^": 7, "&": 8, "<<": 9, ">>": 9, "+": 10, "-": 10, "*": 11, "/": 11,
         "%": 11, "neg": 12, "~": 12}
_ATOM = 13  # above every operator: parenthesise any operation
_WORD = {"implies": "->"}


def unparse(node, env: dict[str, int] | None = None) -> str:
    """The text of an expression or operation, indexes evaluated where `env` binds them."""
    return _show(node, env or {}, 0)


def as_written(node, env: dict[str, int], lines: list[str], bound: set[str]) -> str:
    """The text of `node` as the user wrote it (their spelling of `true`, their parentheses),
    taken from the source `lines` (split at newlines, as the parser counts them). A node that
    mentions a name in `bound` (a family index, a loop variable), or spans lines, is re-spelt
    by `unparse` with those names substituted, so that each member shows its own `c[3]`."""
    text = _source_slice(node.pos, lines)
    if text is None or any(m.group() in bound for m in _IDENT.finditer(text)):
        return unparse(node, env)
    return text


def _source_slice(pos: Pos, lines: list[str]) -> str | None:
    if not pos or pos.end_line != pos.line or not 0 < pos.line <= len(lines):
        return None
    text = lines[pos.line - 1][pos.column - 1:pos.end_column - 1].strip()
    return text or None


def _index(node, env: dict[str, int]) -> str:
    value = _const(node, env)
    return str(value) if value is not None else _show(node, env, 0)


def _const(node, env: dict[str, int]) -> int | None:
    if isinstance(node, S.IntLit):
        return node.value
    if isinstance(node, S.Qualified) and node.machine is None and not node.name.indexes:
        return env.get(node.name.ident)
    if isinstance(node, S.UnaryOp) and node.op == "neg":
        v = _const(node.arg, env)
        return -v if v is not None else None
    if isinstance(node, S.BinaryOp) and node.op in ("+", "-", "*", "/", "%"):
        a, b = _const(node.left, env), _const(node.right, env)
        if a is None or b is None or (node.op in "/%" and b == 0):
            return None
        from .evaluate import _div, _mod
        return {"+": a + b, "-": a - b, "*": a * b, "/": _div(a, b) if b else 0,
                "%": _mod(a, b) if b else 0}[node.op]
    return None


def _name(n: S.Name, env: dict[str, int]) -> str:
    if not n.indexes:
        return n.ident
    return f"{n.ident}[{', '.join(_index(i, env) for i in n.indexes)}]"


def _show(node, env: dict[str, int], outer: int) -> str:
    if node is None:
        return ""
    if isinstance(node, S.Name):
        return _name(node, env)
    if isinstance(node, S.IntLit):
        return str(node.value)
    if isinstance(node, S.BoolLit):
        return "true" if node.value else "false"
    if isinstance(node, S.Qualified):
        if node.machine is None and not node.name.indexes and node.name.ident in env:
            return str(env[node.name.ident])
        inner = _name(node.name, env)
        return f"{_name(node.machine, env)}.{inner}" if node.machine is not None else inner
    if isinstance(node, S.InActivity):
        return f"{_name(node.machine, env)}@{_name(node.activity, env)}"
    if isinstance(node, S.UnaryOp):
        prec = _PREC[node.op]
        text = {"not": "not ", "~": "~"}.get(node.op, "-") + _show(node.arg, env, prec)
        return f"({text})" if prec < outer else text
    if isinstance(node, S.BinaryOp):
        prec = _PREC[node.op]
        right_prec = prec + (0 if node.op == "implies" else 1)
        left_prec = prec + (1 if node.op == "implies" else 0)
        text = f"{_show(node.left, env, left_prec)} {_WORD.get(node.op, node.op)} {_show(node.right, env, right_prec)}"
        return f"({text})" if prec < outer else text
    if isinstance(node, S.Range):
        return f"{_show(node.lo, env, _PREC['+'])}..{_show(node.hi, env, _PREC['+'])}"
    if isinstance(node, S.Quantifier):
        body = _show(node.body, {k: v for k, v in env.items() if k != node.var}, 0)
        rng = _show(node.range, env, 0)
        if node.kind == "count":
            return f"count({node.var} in {rng} : {body})"
        text = f"{node.kind} {node.var} in {rng} : {body}"
        return f"({text})" if outer else text
    if isinstance(node, S.CountFamily):
        return f"count({node.family}, {_name(node.activity, env)})"
    if isinstance(node, S.Call):
        return f"{node.function}({', '.join(_show(a, env, 0) for a in node.args)})"
    if isinstance(node, S.IfThenElse):
        text = (f"if {_show(node.cond, env, 0)} then {_show(node.then, env, 0)} "
                f"else {_show(node.other, env, 0)}")
        return f"({text})" if outer else text
    if isinstance(node, S.Temporal):
        if node.op == "until":
            return f"{_show(node.args[0], env, 1)} until {_show(node.args[1], env, 0)}"
        return f"{node.op} {_show(node.args[0], env, _ATOM)}"
    if isinstance(node, S.Operation):
        return _operation(node, env)
    raise TypeError(f"cannot unparse {node!r}")


def _operation(op: S.Operation, env: dict[str, int]) -> str:
    if op.kind == "event":
        return _name(op.label, env)  # type: ignore[arg-type]
    if op.kind == "assign":
        parts = ", ".join(f"{_name(t, env)} : {_show(e, env, 0)}" for t, e, _ in op.assignments)
        return f"{_name(op.label, env)}[{parts}]"  # type: ignore[arg-type]
    mark = "!" if op.kind == "send" else "?"
    return f"{_name(op.channel, env)}{mark}{_fields(op.fields, env)}"  # type: ignore[arg-type]


def _fields(fields: list, env: dict[str, int]) -> str:
    """A message's fields: `m`, `(2 * n + b)` (one value that reads as one), or `(k, v)`."""
    if len(fields) == 1:
        text = _show(fields[0], env, 0)
        if isinstance(fields[0], (S.UnaryOp, S.BinaryOp, S.Quantifier, S.IfThenElse)):
            text = f"({text})"  # `k!(2 * n + b)`: the message reads as one value
        return text
    return f"({', '.join(_show(f, env, 0) for f in fields)})"
