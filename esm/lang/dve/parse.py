"""DVE text → `esm.lang.dve.syntax.Model`; a syntax error is a positioned SpecError."""
from __future__ import annotations

import functools
from pathlib import Path

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from ...base.errors import Diagnostic, Pos, SpecError, normalise_newlines
from . import syntax as D

_OPS = {"||": "or", "&&": "and", "!": "not"}  # DVE's second spellings, as one


@functools.lru_cache(maxsize=1)
def _parser() -> Lark:
    grammar = Path(__file__).with_name("dve.lark").read_text(encoding="utf-8")
    return Lark(grammar, parser="lalr", lexer="contextual", propagate_positions=True)


def _pos(item) -> Pos:
    if isinstance(item, Token):
        return Pos(item.line or 0, item.column or 0, item.end_line or 0, item.end_column or 0)
    meta = item.meta
    if getattr(meta, "empty", True):
        return Pos()
    return Pos(meta.line, meta.column, meta.end_line, meta.end_column)


def parse_dve(source: str, filename: str = "<input>") -> D.Model:
    """Parse a DVE model; raises SpecError at the first syntax error."""
    source = normalise_newlines(source)
    try:
        tree = _parser().parse(source)
    except UnexpectedInput as exc:
        raise SpecError([_syntax_error(exc, filename)], source) from None
    return _model(tree)


def _syntax_error(exc: UnexpectedInput, filename: str) -> Diagnostic:
    pos = Pos(getattr(exc, "line", 0) or 0, getattr(exc, "column", 0) or 0)
    if isinstance(exc, UnexpectedToken):
        got = "the end of the file" if exc.token.type == "$END" else f"`{exc.token.value}`"
        expected = sorted(e for e in exc.expected if not e.startswith("__"))
        hint = f"expected one of: {', '.join(expected[:8])}" if expected else None
        return Diagnostic("error", f"DVE syntax: unexpected {got}", pos, hint, filename)
    if isinstance(exc, UnexpectedCharacters):
        return Diagnostic("error", f"DVE syntax: unexpected character `{exc.char}`", pos, None, filename)
    if isinstance(exc, UnexpectedEOF):
        return Diagnostic("error", "DVE syntax: the file ends too soon", pos, None, filename)
    return Diagnostic("error", "DVE syntax error", pos, None, filename)


def _model(tree: Tree) -> D.Model:
    variables, channels, processes = [], [], []
    for item in tree.children[:-1]:
        if item.data == "var_decl":
            variables.extend(_variables(item))
        elif item.data == "channel_decl":
            channels.extend(_channels(item))
        else:
            processes.append(_process(item))
    system = tree.children[-1]
    words = [t for t in system.children if isinstance(t, Token)]
    prop = words[1].value if len(words) > 1 else None
    return D.Model(tuple(variables), tuple(channels), tuple(processes), words[0].value, prop, _pos(system))


def _variables(decl: Tree) -> list[D.Variable]:
    const = isinstance(decl.children[0], Token) and decl.children[0].type == "CONST"
    rest = decl.children[1:] if const else decl.children
    kind = rest[0].value
    out = []
    for item in rest[1:]:
        name, *parts = item.children
        size = init = None
        for part in parts:
            if isinstance(part, Tree) and part.data == "size":
                size = _expr(part.children[0])
            elif isinstance(part, Tree) and part.data == "init_list":
                init = tuple(_expr(c) for c in part.children)
            else:
                init = _expr(part)
        out.append(D.Variable(_pos(name), name.value, kind, const, size, init))
    return out


def _channels(decl: Tree) -> list[D.Channel]:
    types: tuple[str, ...] = ()
    out = []
    for part in decl.children:
        if part.data == "channel_type":
            types = tuple(t.value for t in part.children)
            continue
        name, *size = part.children
        out.append(D.Channel(_pos(name), name.value, types, _expr(size[0].children[0]) if size else None))
    return out


def _process(tree: Tree) -> D.Process:
    name, *parts = tree.children
    variables, states, init, marks, transitions, state_pos = [], (), "", {"accept": (), "commit": ()}, (), {}
    for part in parts:
        if part.data == "var_decl":
            variables.extend(_variables(part))
        elif part.data == "states":
            states = tuple(t.value for t in part.children)
            state_pos = {t.value: _pos(t) for t in part.children}
        elif part.data == "init_state":
            init = part.children[0].value
        elif part.data == "marks":
            word, *names = part.children
            marks[word.value] = marks[word.value] + tuple(t.value for t in names)
        elif part.data == "transitions":
            transitions = tuple(_transition(t) for t in part.children)
    return D.Process(_pos(name), name.value, tuple(variables), states, init, marks["accept"],
                     marks["commit"], transitions, state_pos)


def _transition(tree: Tree) -> D.Transition:
    source, target, *parts = tree.children
    guard = sync = None
    effect: tuple[D.Assignment, ...] = ()
    for part in parts:
        if part.data == "guard":
            guard = _expr(part.children[0])
        elif part.data == "sync":
            sync = _sync(part)
        else:
            effect = tuple(_assignment(a) for a in part.children)
    return D.Transition(_pos(source), source.value, target.value, guard, sync, effect)


def _sync(tree: Tree) -> D.Sync:
    _, channel, *rest = tree.children
    index = None
    if isinstance(rest[0], Tree) and rest[0].data == "size":
        index, rest = _expr(rest[0].children[0]), rest[1:]
    op, *values = rest
    exprs = tuple(_expr(v) for v in values[0].children) if values else ()
    return D.Sync(_pos(channel), channel.value, op.value, exprs, index)


def _assignment(tree: Tree) -> D.Assignment:
    target, value = tree.children
    name, *index = target.children
    element = _expr(index[0].children[0]) if index else None
    return D.Assignment(_pos(target), D.Name(_pos(target), name.value, element),
                        _expr(value))


def _expr(node) -> D.Expr:
    pos = _pos(node)
    if isinstance(node, Token):
        raise AssertionError(f"a bare token in an expression: {node!r}")
    kind, kids = node.data, node.children
    if kind == "number":
        return D.Number(pos, int(kids[0].value))
    if kind == "boolean":
        return D.Boolean(pos, kids[0].value == "true")
    if kind == "name":
        return D.Name(pos, kids[0].value)
    if kind == "element":
        return D.Name(pos, kids[0].value, _expr(kids[1]))
    if kind == "in_state":
        return D.InState(pos, kids[0].value, kids[1].value)
    if kind == "remote":
        return D.Remote(pos, kids[0].value, kids[1].value)
    if kind == "remote_element":
        return D.Remote(pos, kids[0].value, kids[1].value, _expr(kids[2]))
    if kind == "unary":
        op = kids[0].value
        return D.Unary(pos, _OPS.get(op, op), _expr(kids[1]))
    if kind in ("bitor", "bitxor", "bitand"):
        op = {"bitor": "|", "bitxor": "^", "bitand": "&"}[kind]
        return _chain(pos, [op] * (len(kids) - 1), [_expr(k) for k in kids])
    if kind == "imply":
        return _chain(pos, ["imply"] * (len(kids) - 1), [_expr(k) for k in kids])
    # A left-associative chain: operand (op operand)*.
    operands = [_expr(k) for k in kids[0::2]]
    ops = [_OPS.get(t.value, t.value) for t in kids[1::2]]
    return _chain(pos, ops, operands)


def _chain(pos: Pos, ops: list[str], operands: list[D.Expr]) -> D.Expr:
    out = operands[0]
    for op, right in zip(ops, operands[1:]):
        out = D.Binary(pos, op, out, right)
    return out
