"""Text → syntax tree. The grammar is `grammar.lark` (LALR); a Transformer builds `syntax` nodes."""
from __future__ import annotations

import functools
import re
import sys
from pathlib import Path
from typing import Iterator

from lark import Lark, Token, v_args
from lark.exceptions import (
    UnexpectedCharacters,
    UnexpectedEOF,
    UnexpectedInput,
    UnexpectedToken,
    VisitError,
)
from lark.visitors import Transformer_NonRecursive

from ..base.errors import Diagnostic, Pos, SpecError, did_you_mean, normalise_newlines, source_lines
from . import syntax as S
from .limits import MAX_CONST, MAX_CONST_BITS, MAX_NESTING, MAX_TOKENS

_MAX_DIGITS = len(str(MAX_CONST))
KEYWORDS = frozenset(
    "esm activity data channels events actions system property always eventually next until "
    "never not and or true false type tipo init fair const for forall exists bool TRUE FALSE "
    "shared sync channel fifo lossy uncontrollable end"
    .split()
) | frozenset("if then else reachable".split())  # part two, section 13 and 14
KEYWORDS |= {"within", "timeunit", "inf"}  # section 16 (time)


class _ActionLines:
    """Post-lexer: a newline separates actions inside `actions { … }` (and `for … { … }` in it),
    and is layout everywhere else."""

    always_accept = ("NEWLINE", "COMMA")  # a comma between actions is made a separator here

    def __init__(self) -> None:
        # The reserved words that the last parse read as names, in order: each is an error, and
        # each is reported even when a later syntax error stops the parse.
        self.reserved_names: list[Token] = []

    def process(self, stream: Iterator[Token]) -> Iterator[Token]:
        self.reserved_names = []
        stack: list[str] = []
        previous = ""
        pending_for = False  # a `for` was met in an actions block: its `{` opens more actions
        for tok in stream:
            if tok.value == "," and stack and stack[-1] == "actions":
                # The paper separates its actions by commas: `[(…)] , [(…)]`.
                tok = Token.new_borrow_pos("_SEP", ";", tok)
            if tok.type in ("NEWLINE", "_SEP"):
                in_actions = bool(stack) and stack[-1] == "actions"
                if in_actions and previous not in ("{", ";"):
                    previous = ";"
                    yield Token.new_borrow_pos("_SEP", tok.value, tok)
                elif tok.type == "_SEP" and not in_actions:
                    yield tok  # a stray `;` is a syntax error, reported where it stands
                continue
            value = tok.value
            if tok.type == "NAME" and value in KEYWORDS:
                self.reserved_names.append(tok)
            if value == "for" and stack and stack[-1] == "actions":
                pending_for = True
            if value == "{":
                # `actions {` and a `for`'s body hold actions; an update block `{ y := e }` is
                # layout, so it may span lines.
                opens_actions = previous == "actions" or pending_for
                pending_for = False
                stack.append("actions" if opens_actions else "brace")
            elif value in ("(", "["):
                stack.append("paren")
            elif value in ("}", ")", "]") and stack:
                stack.pop()
            previous = value
            yield tok


_LALR_OPTIONS = {"parser": "lalr", "lexer": "contextual", "maybe_placeholders": False}


def _cache_name(grammar: str) -> str:
    """The cache file's name, keyed by the grammar, lark's version and Python's (pickle protocol)."""
    import hashlib

    import lark

    key = hashlib.sha256(f"{lark.__version__}\n{sys.version_info[:2]}\n{grammar}".encode()).hexdigest()
    return f"grammar-{key[:16]}.lark-cache"


@functools.lru_cache(maxsize=1)
def _parser() -> Lark:
    """The LALR parser. Its tables are kept between runs in the user's cache directory so that
    each `esm` command does not rebuild them (0.3 s). The cache is a pickle, and loading a pickle
    runs whatever code it names, so it is read only when the directory and the file are owned by
    this user and writable by no one else (`read_private`); otherwise the tables are rebuilt."""
    import io
    import pickle

    from lark.lark import _LOAD_ALLOWED_OPTIONS

    from ..base.files import read_private, user_cache_dir, write_private

    grammar = (Path(__file__).with_name("grammar.lark")).read_text(encoding="utf-8")
    name, directory = _cache_name(grammar), user_cache_dir()
    cached = read_private(directory, name) if directory is not None else None
    if cached is not None:
        try:
            saved = pickle.loads(cached)
            return Lark._load_from_dict(saved["data"], saved["memo"], postlex=_ActionLines(),
                                        propagate_positions=True)
        except Exception:  # a damaged or outdated cache is rebuilt and replaced
            pass
    parser = Lark(grammar, postlex=_ActionLines(), propagate_positions=True, **_LALR_OPTIONS)
    if directory is not None:
        buffer = io.BytesIO()
        parser.save(buffer, _LOAD_ALLOWED_OPTIONS)
        write_private(directory, name, buffer.getvalue())
    return parser


def _pos(meta_or_tok) -> Pos:
    if isinstance(meta_or_tok, Token):
        return Pos(meta_or_tok.line or 0, meta_or_tok.column or 0,
                   meta_or_tok.end_line or 0, meta_or_tok.end_column or 0)
    if getattr(meta_or_tok, "empty", True):
        return Pos()
    return Pos(meta_or_tok.line, meta_or_tok.column, meta_or_tok.end_line, meta_or_tok.end_column)


def _slice(lines: tuple[str, ...], pos: Pos) -> str:
    """The source text between two positions, with layout squeezed to single spaces."""
    if not pos:
        return ""
    if pos.line == pos.end_line:
        text = lines[pos.line - 1][pos.column - 1: pos.end_column - 1]
    else:
        parts = [lines[pos.line - 1][pos.column - 1:]]
        parts += lines[pos.line: pos.end_line - 1]
        parts.append(lines[pos.end_line - 1][: pos.end_column - 1])
        text = " ".join(p.split("#")[0] for p in parts)
    return " ".join(text.split())


# Where each kind of top-level declaration goes in a SpecFile (properties are the rest).
_ITEM_LISTS = ((S.ChannelDecl, "channels"), (S.EsmDecl, "machines"), (S.ConstDecl, "consts"),
               (S.TypeDecl, "types"), (S.SystemDecl, "systems"), (S.FairDecl, "fairness"))
_FAIR_ACTIONS = object()  # marks `fair KIND actions …` in the transformer's children
_LOSSY = object()  # marks `lossy` in a channel declaration


@v_args(meta=True)
class _ToSyntax(Transformer_NonRecursive):
    """Parse tree → `syntax` dataclasses. Non-recursive, so that a chain of ten thousand `->` is
    built (and then refused by `_depth_error`, with its position) rather than overflowing the stack."""

    def __init__(self, source: str):
        super().__init__()
        self.lines = source_lines(source)
        self.mistakes: list[_Positioned] = []

    def _call_userfunc(self, tree, new_children=None):
        """A mistake found while building a node (a number too long, an unknown function) is kept,
        and a number stands in for the expression, so that the build goes on and every such
        mistake is reported in one run. (Reserved words used as names are kept by the post-lexer.)"""
        try:
            return super()._call_userfunc(tree, new_children)
        except VisitError as exc:
            if not isinstance(exc.orig_exc, _Positioned):
                raise
            self.mistakes.append(exc.orig_exc)
            return S.IntLit(0, exc.orig_exc.pos)

    def text(self, meta) -> str:
        return _slice(self.lines, _pos(meta))

    # -- names

    def name(self, meta, children):
        ident, *indexes = children
        return S.Name(str(ident), list(indexes), _pos(meta))

    def qualified(self, meta, children):
        if len(children) == 1:
            return S.Qualified(None, children[0], _pos(meta))
        machine, var = children  # both `name`s: `Leg[2].x`, `C.y[3]`
        return S.Qualified(machine, var, _pos(meta))

    def decl_name(self, meta, children):
        ident, *indexes = children
        return S.Name(str(ident), list(indexes), _pos(meta))

    def name_list(self, meta, children):
        return list(children)

    # -- expressions

    def int_lit(self, meta, children):
        digits = str(children[0]).lstrip("0") or "0"
        # Check the length first: Python refuses to convert more than 4,300 digits.
        if len(digits) > _MAX_DIGITS or int(digits) > MAX_CONST:
            raise _Positioned(f"the number has {len(digits)} digits; numbers lie within "
                              f"±2^{MAX_CONST_BITS} ({_MAX_DIGITS} digits)", _pos(meta),
                              "integer types are bounded ranges; use a smaller number")
        return S.IntLit(int(digits), _pos(meta))

    def true_lit(self, meta, children):
        return S.BoolLit(True, _pos(meta))

    def false_lit(self, meta, children):
        return S.BoolLit(False, _pos(meta))

    def neg(self, meta, children):
        return S.UnaryOp("neg", children[0], _pos(meta))

    def bitnot(self, meta, children):
        return S.UnaryOp("~", children[0], _pos(meta))

    def not_(self, meta, children):
        return S.UnaryOp("not", children[0], _pos(meta))

    def arith(self, meta, children):
        left, op, right = children
        return S.BinaryOp(str(op), left, right, _pos(meta))

    compare = arith

    def and_(self, meta, children):
        return S.BinaryOp("and", children[0], children[1], _pos(meta))

    def or_(self, meta, children):
        return S.BinaryOp("or", children[0], children[1], _pos(meta))

    def implies(self, meta, children):
        return S.BinaryOp("implies", children[0], children[1], _pos(meta))

    def in_activity(self, meta, children):
        qual, activity = children
        if qual.machine is not None:
            raise _Positioned("expected a machine before `@`, not a variable", qual.pos,
                              "write `M@A` with M a machine name, e.g. `P_E@S_E`")
        return S.InActivity(qual.name, activity, _pos(meta))

    def range(self, meta, children):
        return S.Range(children[0], children[1], _pos(meta))

    def forall(self, meta, children):
        return S.Quantifier("forall", str(children[0]), children[1], children[2], _pos(meta))

    def exists(self, meta, children):
        return S.Quantifier("exists", str(children[0]), children[1], children[2], _pos(meta))

    def count_where(self, meta, children):
        function, var, rng, body = children
        if function != "count":
            raise _Positioned(f"`{function}` takes no `{var} in …`", _pos(function),
                              "only `count(i in LO..HI : condition)` counts over a range")
        return S.Quantifier("count", str(var), rng, body, _pos(meta))

    def call(self, meta, children):
        """A call of one of the functions (section 13: `min`, `max`, `abs`; 8: `count(Family, A)`;
        12: `len`, `empty`, `full` of a fifo channel). Their names are names elsewhere."""
        function, *args = children
        name, pos = str(function), _pos(meta)
        arity, usage = _FUNCTIONS.get(name, (None, None))
        if arity is None:
            raise _Positioned(f"unknown function `{name}`", _pos(function),
                              did_you_mean(name, list(_FUNCTIONS)) or
                              f"the functions are {', '.join(f'`{f}`' for f in _FUNCTIONS)}")
        if len(args) != arity:
            raise _Positioned(f"`{name}` takes {_ARGUMENTS[arity]}", pos, f"write `{usage}`")
        if name in ("min", "max", "abs"):
            return S.Call(name, args, pos)
        names = [_plain_name(a, usage) for a in args]
        if name == "count":
            if names[0].indexes:
                raise _Positioned("`count` takes a family's name, without an index", names[0].pos,
                                  f"write `{usage}`")
            return S.CountFamily(names[0].ident, names[1], pos)
        return S.QueueQuery(name, names[0], pos)

    def cond(self, meta, children):
        return S.IfThenElse(children[0], children[1], children[2], _pos(meta))

    # -- temporal formulas

    def always(self, meta, children):
        return S.Temporal("always", [children[-1]], _pos(meta))

    def never(self, meta, children):
        return S.Temporal("never", [children[-1]], _pos(meta))

    def eventually(self, meta, children):
        return S.Temporal("eventually", [children[-1]], _pos(meta))

    def eventually_within(self, meta, children):
        return S.Temporal("eventually", [children[-1]], _pos(meta), bound=children[-2])

    def tick_count(self, meta, children):
        tok = children[0]
        if tok.type == "INT":
            return S.IntLit(int(tok), _pos(tok))
        return S.Qualified(None, S.Name(str(tok), [], _pos(tok)), _pos(tok))

    def within(self, meta, children):
        upper = children[1] if len(children) > 1 and not isinstance(children[1], Token) else None
        return S.Within(children[0], upper, _pos(meta))

    def timeunit_decl(self, meta, children):
        amount, unit = children
        return ("timeunits", [S.TimeUnit(int(amount), str(unit), _pos(meta), _pos(unit))])

    def next(self, meta, children):
        return S.Temporal("next", [children[-1]], _pos(meta))

    def reachable(self, meta, children):
        return S.Temporal("reachable", [children[-1]], _pos(meta))

    def until(self, meta, children):
        return S.Temporal("until", [children[0], children[1]], _pos(meta))

    # -- types

    def enum_value(self, meta, children):
        return children[0]

    def enum_type(self, meta, children):
        return S.EnumTypeExpr(list(children), _pos(meta))

    def range_type(self, meta, children):
        return S.RangeTypeExpr(children[0], _pos(meta))

    def bool_type(self, meta, children):
        return S.BoolTypeExpr(_pos(meta))

    def type_of(self, meta, children):
        return S.TypeOf(children[0], _pos(meta))

    def named_type(self, meta, children):
        return S.NamedType(str(children[0]), _pos(meta))

    # -- operations and actions

    def event_op(self, meta, children):
        return S.Operation("event", label=children[0], pos=_pos(meta))

    def assignment(self, meta, children):
        target, value = children
        return (target, value, target.pos)

    def assign_op(self, meta, children):
        ident, *rest = children
        indexes = [c for c in rest if not isinstance(c, tuple)]
        assignments = [c for c in rest if isinstance(c, tuple)]
        label = S.Name(str(ident), indexes, _pos(ident))
        return S.Operation("assign", label=label, assignments=assignments, pos=_pos(meta))

    def send_op(self, meta, children):
        return S.Operation("send", channel=children[0], message=children[1], fields=children[1:],
                           pos=_pos(meta))

    def send_fields(self, meta, children):
        return S.Operation("send", channel=children[0], fields=children[1:], pos=_pos(meta))

    def receive_op(self, meta, children):
        field = children[1]
        target = field.name if isinstance(field, S.Qualified) and field.machine is None else None
        return S.Operation("receive", channel=children[0], target=target, fields=[field], pos=_pos(meta))

    def receive_fields(self, meta, children):
        return S.Operation("receive", channel=children[0], fields=children[1:], pos=_pos(meta))

    def update(self, meta, children):
        target, value = children
        return (target, value, target.pos)

    def for_updates(self, meta, children):
        var, rng, *body = children
        return S.ForUpdates(str(var), rng, list(body), _pos(meta))

    def update_block(self, meta, children):
        return ("updates", list(children))

    def guard(self, meta, children):
        return children[0]

    def arrow_action(self, meta, children):
        source, dest, *rest = children
        within = next((c for c in rest if isinstance(c, S.Within)), None)
        rest = [c for c in rest if not isinstance(c, S.Within)]
        updates = next((c[1] for c in rest if isinstance(c, tuple) and c[0] == "updates"), [])
        rest = [c for c in rest if not (isinstance(c, tuple) and c[0] == "updates")]
        guard = next((c for c in rest if not isinstance(c, S.Operation)), None)
        operation = next((c for c in rest if isinstance(c, S.Operation)), None)
        return S.ActionDecl(source, dest, guard, operation, "arrow", self.text(meta),
                            _slice(self.lines, _node_pos(guard)),
                            _slice(self.lines, _node_pos(operation)), pos=_pos(meta), updates=updates,
                            within=within)

    def quad_action(self, meta, children):
        source, guard, op, dest = children
        operation = op if isinstance(op, S.Operation) else None
        slot_op = guard if isinstance(guard, S.Operation) else None
        return S.ActionDecl(source, dest, None if slot_op else guard, operation, "quad",
                            self.text(meta), "" if slot_op else _slice(self.lines, _node_pos(guard)),
                            _slice(self.lines, _node_pos(operation)), slot_op, _pos(meta))

    def wrapped_quad_action(self, meta, children):
        return self.quad_action(meta, children[1:])

    def for_actions(self, meta, children):
        var, rng, *body = children
        return S.ForActions(str(var), rng, list(body), _pos(meta))

    def actions_block(self, meta, children):
        return ("actions", list(children))

    # -- declarations

    def activity_decl(self, meta, children):
        name, *rest = children
        return S.VarDecl("activity", str(name), *_type_and_init(rest), _pos(meta))

    def data_decl(self, meta, children):
        names = [c for c in children if isinstance(c, S.Name)]
        vtype, init = _type_and_init(children[len(names):])
        # `data y_E, y_D` (the paper's Y) declares each; the first keeps the declaration's start.
        return [S.VarDecl("data", n, vtype, init, _pos(meta) if i == 0 else n.pos)
                for i, n in enumerate(names)]

    def init_list(self, meta, children):
        return S.InitList(list(children), _pos(meta))

    def paren_enum_type(self, meta, children):
        return S.EnumTypeExpr([S.Name(str(c), [], _pos(c)) for c in children], _pos(meta))

    def var_type_decl(self, meta, children):
        return ("tipo", S.VarTypeDecl(str(children[0]), children[1], _pos(children[0]), _pos(meta)))

    def channels_decl(self, meta, children):
        return ("channels", children[0])

    def events_decl(self, meta, children):
        return ("events", children[0])

    def family_param(self, meta, children):
        return S.FamilyParam(str(children[0]), children[1], _pos(meta))

    def family_params(self, meta, children):
        return ("params", list(children))

    def esm_decl(self, meta, children):
        name, *members = children
        decl = S.EsmDecl(str(name), [], [], [], [], [], [], 0, _pos(meta), _pos(name))
        for member in members:
            if isinstance(member, S.VarDecl):
                decl.activities.append(member)
            elif isinstance(member, list):
                decl.data += member
            elif member[0] == "tipo":
                decl.var_types.append(member[1])
            elif member[0] == "params":
                decl.params = member[1]
            elif member[0] == "channels":
                decl.channels += member[1]
            elif member[0] == "events":
                decl.events += member[1]
            else:
                decl.actions += member[1]
                decl.actions_blocks += 1
        return decl

    def const_decl(self, meta, children):
        return S.ConstDecl(str(children[0]), children[1], _pos(meta))

    def type_decl(self, meta, children):
        return S.TypeDecl(str(children[0]), children[1], _pos(meta))

    def system_part(self, meta, children):
        return S.SystemPart(str(children[0]), list(children[1:]), _pos(meta))

    def system_decl(self, meta, children):
        parts = [c for c in children[1:] if isinstance(c, S.SystemPart)]
        ends = [e for c in children[1:] if isinstance(c, list) for e in c]
        return S.SystemDecl(str(children[0]), parts, _pos(meta), ends)

    def system_ends(self, meta, children):
        return [decl for _, decls in children for decl in decls]

    def property_decl(self, meta, children):
        return S.PropertyDecl(str(children[0]), children[1], _slice(self.lines, _node_pos(children[1])),
                              _pos(meta))

    def fair_actions(self, meta, children):
        return _FAIR_ACTIONS

    def fair_decl(self, meta, children):
        kind, *rest = children
        parts = [c for c in rest if c is not _FAIR_ACTIONS]
        return S.FairDecl(str(kind), parts, _pos(kind), _pos(meta), actions=_FAIR_ACTIONS in rest)

    # -- part two's top-level declarations

    def shared_decl(self, meta, children):
        names = [c for c in children if isinstance(c, S.Name)]
        vtype, init = _type_and_init(children[len(names):])
        return ("shared", [S.VarDecl("shared", n, vtype, init, _pos(meta) if i == 0 else n.pos)
                           for i, n in enumerate(names)])

    def sync_decl(self, meta, children):
        return ("syncs", children[0])

    def broadcast_decl(self, meta, children):
        return ("broadcasts", children[0])

    def uncontrollable_decl(self, meta, children):
        return ("uncontrollable", children[0])

    def end_decl(self, meta, children):
        return ("ends", [S.EndDecl(children[0], _pos(meta))])

    def lossy(self, meta, children):
        return _LOSSY

    def channel_of(self, meta, children):
        return ("of", list(children))

    def channel_decl(self, meta, children):
        names, capacity, *rest = children
        types = next((c[1] for c in rest if isinstance(c, tuple)), [])
        return S.ChannelDecl(names, capacity, _LOSSY in rest, types, _pos(meta))

    def start(self, meta, children):
        spec = S.SpecFile("", "")
        for item in children:
            if isinstance(item, tuple):  # ("shared" | "syncs" | "broadcasts", [names…])
                getattr(spec, item[0]).extend(item[1])
                continue
            where = next((attr for kind, attr in _ITEM_LISTS if isinstance(item, kind)), "properties")
            getattr(spec, where).append(item)
        return spec


# Each function: how many arguments it takes, and how it is written.
_FUNCTIONS = {"min": (2, "min(a, b)"), "max": (2, "max(a, b)"), "abs": (1, "abs(a)"),
              "count": (2, "count(Family, Activity)"), "len": (1, "len(k)"), "empty": (1, "empty(k)"),
              "full": (1, "full(k)")}
_ARGUMENTS = {1: "one argument", 2: "two arguments"}


def _plain_name(arg, usage: str) -> S.Name:
    """The name an argument of `count`, `len`, `empty` or `full` must be (`k`, `c[1]`, `T`)."""
    if isinstance(arg, S.Qualified) and arg.machine is None:
        return arg.name
    raise _Positioned("expected a name here", _node_pos(arg), f"write `{usage}`")


_TYPE_NODES = (S.EnumTypeExpr, S.RangeTypeExpr, S.BoolTypeExpr, S.TypeOf, S.NamedType)


def _type_and_init(rest: list) -> tuple:
    """The optional type and optional initial value after a variable's name."""
    vtype = rest[0] if rest and isinstance(rest[0], _TYPE_NODES) else None
    init = rest[-1] if rest and rest[-1] is not vtype else None
    return vtype, init


def _node_pos(node) -> Pos:
    return getattr(node, "pos", Pos()) if node is not None else Pos()


class _Positioned(Exception):
    def __init__(self, message: str, pos: Pos, hint: str | None = None):
        self.message, self.pos, self.hint = message, pos, hint


# ---------------------------------------------------------------- errors

_TOKEN_WORDS = {
    "NAME": "a name", "INT": "a number", "LBRACE": "`{`", "RBRACE": "`}`", "LPAR": "`(`",
    "RPAR": "`)`", "LSQB": "`[`", "RSQB": "`]`", "COLON": "`:`", "COMMA": "`,`", "_SEP": "a new line or `;`",
    "EQUAL": "`=`", "COMPARE": "a comparison", "MORETHAN": "`>`", "__ANON_0": "`->`",
    "$END": "the end of the file", "DOT": "`.`", "BANG": "`!`", "QMARK": "`?`",
    "TRUE": "`true`", "FALSE": "`false`",
}


def _describe(tok_type: str, parser: Lark) -> str:
    if tok_type in _TOKEN_WORDS:
        return _TOKEN_WORDS[tok_type]
    for term in parser.terminals:
        if term.name == tok_type and term.pattern.type == "str":
            return f"`{term.pattern.value}`"
    return tok_type.lower()


def _expected_text(expected: set[str], parser: Lark) -> str:
    words = sorted({_describe(t, parser) for t in expected
                    if not t.startswith("__IGNORE") and t != "NEWLINE"})
    if len(words) > 8:
        words = words[:8] + ["…"]
    return ", ".join(words)


def _syntax_error(exc: UnexpectedInput, source: str, filename: str) -> Diagnostic:
    parser = _parser()
    stray = (isinstance(exc, UnexpectedToken) and exc.token.type in ("BITOR", "BITAND")
             and source[exc.pos_in_stream - 1: exc.pos_in_stream] != exc.token.value)  # not `&&`
    if isinstance(exc, UnexpectedCharacters) or stray:  # `A | B`: `|` is bitwise, in expressions only
        char = source[exc.pos_in_stream] if exc.pos_in_stream < len(source) else ""
        hint = None
        if char == "=" and source[exc.pos_in_stream: exc.pos_in_stream + 2] == "==":
            hint = "equality is a single `=`"
        elif char in "&|" and _IN_SYSTEM.match(source_lines(source)[exc.line - 1]):
            hint = _JOIN_MACHINES
        elif char in "&|":
            hint = "write `and` / `or`"
        elif char == "!":
            hint = "`!` sends on a channel (`c!m`); for inequality write `!=`, for negation `not`"
        return Diagnostic("error", f"unexpected character {char!r}", Pos(exc.line, exc.column,
                          exc.line, exc.column + 1), hint, filename)
    if isinstance(exc, UnexpectedEOF) or (isinstance(exc, UnexpectedToken) and exc.token.type == "$END"):
        lines = list(source_lines(source))
        if len(lines) > 1 and not lines[-1]:
            lines.pop()  # a final newline does not start a line
        line = len(lines)
        col = len(lines[-1]) + 1
        expected = _expected_text(set(exc.expected), parser)
        return Diagnostic("error", "the file ends in the middle of a declaration",
                          Pos(line, col), f"expected {expected}; is a `}}` or `)` missing?", filename)
    assert isinstance(exc, UnexpectedToken)
    tok = exc.token
    before = (getattr(exc, "token_history", None) or [None])[-1]
    acceptable = _acceptable(exc, parser)
    known = (_time_syntax_error(tok, before, source, filename)
             or _foreign_syntax_error(tok, source, filename)
             or _misspelt_word(tok, before, acceptable, filename))
    if known is not None:
        return known
    if isinstance(before, Token) and before.type == "NAME" and before.value in KEYWORDS:
        # The contextual lexer read a keyword as a name because the keyword cannot stand here.
        word = before.value
        if word in ("forall", "exists"):
            hint = (f"a quantifier inside `and`, `or`, `->` or `not` needs parentheses: "
                    f"`… and ({word} i in 0..N : …)`")
        elif word == "for":
            hint = ("`for` repeats actions inside `actions { … }` and updates inside an update block "
                    "`{ for k in 0..N { y[k] := 0 } }`; in an expression, write `forall k in 0..N : …`")
        elif word in ("always", "never", "eventually", "next", "until", "reachable"):
            hint = "temporal operators apply to whole formulas (`always P`), not inside an expression"
        else:
            hint = "it is a reserved word; choose another name"
        return Diagnostic("error", f"`{word}` cannot stand here", _pos(before), hint, filename)
    found = "a new line" if tok.type == "_SEP" and tok.value != ";" else f"`{tok.value}`"
    expected = _expected_text(acceptable, parser)
    hint = f"expected {expected}"
    if tok.value == "," and _IN_SYSTEM.match(source_lines(source)[(tok.line or 1) - 1]):
        hint = _JOIN_MACHINES
    elif tok.type == "NAME" and "COMMA" in acceptable:
        hint += "; is a `,` missing?"
    pos = _pos(tok)
    start = tok.start_pos or 0
    if tok.value == "==" or (tok.value == "=" and start > 0 and source[start - 1] == "="):
        hint = "equality is a single `=`"
        if tok.value == "=":  # the lexer split `==`: point at its first `=`
            found, pos = "`==`", Pos(pos.line, pos.column - 1, pos.end_line, pos.end_column)
    elif tok.value in ("||", "&&") or (tok.value in ("|", "&") and start > 0 and source[start - 1] == tok.value):
        hint = "write `and` / `or`; `||` only joins the machines of a system"
        if len(tok.value) == 1:  # `&` and `|` are bitwise operators: the second one is unexpected
            found, pos = f"`{tok.value * 2}`", Pos(pos.line, pos.column - 1, pos.end_line, pos.end_column)
    elif tok.value == "!":
        hint = "`!` sends on a channel (`c!m`); for inequality write `!=`, for negation `not`"
    return Diagnostic("error", f"unexpected {found}", pos, hint, filename)


_IN_SYSTEM = re.compile(r"\s*system\b")
_JOIN_MACHINES = "the machines of a system are joined by `||`: `system S = A || B`"
# Words that an operand follows (`eventually P`): misspelt, they read as a name and a name follows.
_PREFIX_WORDS = ("always", "never", "eventually", "next", "reachable", "not", "forall", "exists")


def _acceptable(exc: UnexpectedToken, parser: Lark) -> set[str]:
    """The terminals the parser could take where it stopped: its table's, not the lexer's (which
    always accepts a new line and a comma, so a comma looked expected everywhere)."""
    terminals = {t.name for t in parser.terminals} | {"$END"}
    try:
        return {t for t in exc.interactive_parser.choices() if t in terminals}
    except Exception:  # an exception without its parser: the set lark gives
        return set(exc.expected)


def _misspelt_word(tok: Token, before, acceptable: set[str], filename: str) -> Diagnostic | None:
    """A name where a keyword stands (`activty x`), or a name read where a misspelt prefix word
    stood (`eventualy A@Q`): say it is an unknown word and which one was meant."""
    if tok.type == "NAME":
        words = [_describe(t, _parser()).strip("`") for t in acceptable]
        meant = did_you_mean(tok.value, [w for w in words if w.isidentifier()])
        if meant is not None:
            return Diagnostic("error", f"unknown keyword `{tok.value}`", _pos(tok), meant, filename)
    # `@` may follow only a name in an expression: there a misspelt prefix word is read as a name.
    if isinstance(before, Token) and before.type == "NAME" and before.value not in KEYWORDS \
            and "AT" in acceptable and len(before.value) > 2:
        meant = did_you_mean(before.value, _PREFIX_WORDS)
        if meant is not None:
            return Diagnostic("error", f"unknown word `{before.value}`", _pos(before), meant, filename)
    return None


# UPPAAL's path quantifiers, and what esm writes for each
_UPPAAL = {"E<>": "write `reachable P`: some reachable state satisfies P",
           "A[]": "write `always P`", "A<>": "write `eventually P`: every path reaches P",
           "E[]": "esm has no `E[]`: `always` and `eventually` speak of every path, `reachable` "
                  "of one state"}
_UPPAAL_AT_END = re.compile(r"(?<![\w.@\]])([EA])\s*(<\s*>|\[\s*\])$")


def _foreign_syntax_error(tok: Token, source: str, filename: str) -> Diagnostic | None:
    """UPPAAL's `E<> P` and `A[] P`, said in esm's words."""
    end = tok.end_pos if tok.end_pos is not None else None
    found = _UPPAAL_AT_END.search(source[:end]) if end is not None else None
    if found is None:
        return None
    quantifier = found.group(1) + re.sub(r"\s", "", found.group(2))
    where = _offset_pos(source, found.start())
    return Diagnostic("error", f"`{quantifier}` is UPPAAL's notation", Pos(where.line, where.column,
                      where.line, where.column + len(found.group(0))), _UPPAAL[quantifier], filename)


def _time_syntax_error(tok: Token, before, source: str, filename: str) -> Diagnostic | None:
    """Section 16's two forms, said whole when they are mistyped: `timeunit N ms|s` (a whole
    number of a unit) and `within [l, u]` (bounds in brackets)."""
    at = before.start_pos if isinstance(before, Token) and before.start_pos is not None else None
    if at is not None:
        found = _AFTER_TIMEUNIT.search(source[: at + len(before.value)])
        if found is not None:  # point at the declaration, not at what follows it
            where = _offset_pos(source, found.start())
            return Diagnostic("error", "`timeunit` takes a whole number and a unit",
                              Pos(where.line, where.column, where.line, where.column + 8),
                              "write `timeunit 10 ms` or `timeunit 1 s`", filename)
    if isinstance(before, Token) and before.value == "within" and at is not None and \
            _AFTER_EVENTUALLY.search(source[:at]):
        return Diagnostic("error", "`eventually within` takes a number of ticks", _pos(tok),
                          "write `eventually within N Q`: N is a whole number of ticks (0 or more) "
                          "or a constant", filename)
    if isinstance(before, Token) and before.value == "within" and tok.value != "[":
        return Diagnostic("error", "`within` takes its bounds in brackets", _pos(tok),
                          "write `within [l, u]`: at least l ticks, at most u (`inf`: no deadline)",
                          filename)
    return None


_AFTER_EVENTUALLY = re.compile(r"(\beventually|<>)\s*$")  # `within` follows it: a bounded response
# `before` ends the declaration so far: the keyword, its amount, or a unit read as a name
_AFTER_TIMEUNIT = re.compile(r"\btimeunit(\s+\d+)?(\s+\w+)?$")


# What the pre-scan counts: a comment (skipped), or one token as the lexer will see it — a name or
# number, a two-character operator, or any other single character. Layout matches nothing.
_SCAN = re.compile(r"(?:#|//)[^\n]*|\w+|->|\.\.|<=|>=|!=|\|\||<>|\S")
_OPEN, _CLOSE = frozenset("([{"), frozenset(")]}")


def _size_error(source: str, filename: str) -> Diagnostic | None:
    """Refuse, before parsing, a file of more than MAX_TOKENS tokens or with brackets nested more
    than MAX_NESTING deep. One cheap pass that stops at the first excess: lark needs about 20 µs and
    a kilobyte per token, so a million actions would take minutes and gigabytes before the
    resolver's own limits could refuse them."""
    depth = tokens = 0
    for match in _SCAN.finditer(source):
        text = match.group()
        if text[0] == "#" or text.startswith("//"):
            continue
        tokens += 1
        if tokens > MAX_TOKENS:
            return Diagnostic("error", f"the file has more than {MAX_TOKENS:,} words, numbers and "
                              "symbols", _offset_pos(source, match.start()),
                              "that is far beyond a model written by hand; use families (`esm Leg[i : "
                              "0..5]`) and `for` loops instead of writing each copy out", filename)
        if text in _OPEN:
            depth += 1
            if depth > MAX_NESTING:
                return Diagnostic("error", f"brackets nested more than {MAX_NESTING} deep",
                                  _offset_pos(source, match.start()), "simplify the expression", filename)
        elif text in _CLOSE:
            depth = max(0, depth - 1)
    return None


def _offset_pos(source: str, offset: int) -> Pos:
    line = source.count("\n", 0, offset) + 1
    return Pos(line, offset - (source.rfind("\n", 0, offset) + 1) + 1)


def parse(source: str, filename: str = "<input>") -> S.SpecFile:
    """Parse ESM text into a `SpecFile`; raises SpecError (with position and hint) on bad syntax."""
    source = normalise_newlines(source)
    if not source.strip() or all(l.strip().startswith(("#", "//")) or not l.strip()
                                 for l in source_lines(source)):
        raise SpecError([Diagnostic("error", "the file declares nothing", Pos(1, 1),
                                    "a spec declares at least one `esm NAME { … }`", filename)], source)
    too_big = _size_error(source, filename)
    if too_big:
        raise SpecError([too_big], source)
    try:
        tree = _parser().parse(source)
    except UnexpectedInput as exc:
        error = _syntax_error(exc, source, filename)
        raise SpecError([*_reserved_name_errors(source, filename, before=error.pos), error], source) from None
    except _Positioned as exc:  # from the post-lexer
        raise SpecError([Diagnostic("error", exc.message, exc.pos, exc.hint, filename)], source) from None
    builder = _ToSyntax(source)
    spec = builder.transform(tree)
    mistakes = [*_reserved_name_errors(source, filename),
                *(Diagnostic("error", m.message, m.pos, m.hint, filename) for m in builder.mistakes)]
    if mistakes:
        raise SpecError(sorted(mistakes, key=lambda d: (d.pos.line, d.pos.column)), source)
    deep = _depth_error(spec, filename)
    if deep:
        raise SpecError([deep], source)
    spec.filename, spec.source = filename, source
    return spec


def _reserved_name_errors(source: str, filename: str, before: Pos | None = None) -> list[Diagnostic]:
    """An error for each reserved word the parse read as a name (before a syntax error at
    `before`, which is reported itself): every one of them in one run."""
    names = _parser().options.postlex.reserved_names
    if before is not None:
        names = [t for t in names if (t.line, t.column) < (before.line, before.column)]
    return [_keyword_error(tok, source, filename) for tok in names]


def _keyword_error(tok: Token, source: str, filename: str) -> Diagnostic:
    """A keyword where a name stands: a time unit or a misplaced `inf` is not a naming mistake."""
    if _BEFORE_UNIT.search(source[: tok.start_pos or 0]):
        return Diagnostic("error", f"unknown time unit `{tok.value}`", _pos(tok),
                          "write `ms` or `s`: `timeunit 10 ms`", filename)
    if tok.value == "inf" and _IN_BOUNDS.search(source[: tok.start_pos or 0]):
        return Diagnostic("error", "`inf` may only stand as the upper bound of `within [l, inf]`",
                          _pos(tok), "a lower bound is a number of ticks or a constant: "
                          "`within [0, inf]`", filename)
    meaning = " (the unbounded end of `within [l, inf]`)" if tok.value == "inf" else ""
    return Diagnostic("error", f"`{tok.value}` is a reserved word{meaning}", _pos(tok),
                      "choose another name", filename)


_BEFORE_UNIT = re.compile(r"\btimeunit\s+\d+\s+$")  # the unit of `timeunit N unit` comes next
_IN_BOUNDS = re.compile(r"\bwithin\s*\[[^\]]*$")  # inside the brackets of `within [l, u]`


def _depth_error(spec: S.SpecFile, filename: str) -> Diagnostic | None:
    """Refuse expressions nested deeper than MAX_NESTING (`not not …`, long `and` chains): the
    resolver and the interpreters walk them recursively. Iterative, so any depth is safe here."""
    stack: list[tuple[object, int]] = [(spec, 0)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, (list, tuple)):
            stack.extend((child, depth) for child in node)
            continue
        if not hasattr(node, "__dataclass_fields__") or isinstance(node, Pos):
            continue
        if depth > MAX_NESTING:
            return Diagnostic("error", f"expression nested more than {MAX_NESTING} deep",
                              getattr(node, "pos", Pos()), "simplify the expression: split it, or use "
                              "a quantifier (`forall i in 0..N : …`)", filename)
        stack.extend((getattr(node, f), depth + 1) for f in node.__dataclass_fields__
                     if f not in ("pos", "source", "filename", "text"))
    return None
