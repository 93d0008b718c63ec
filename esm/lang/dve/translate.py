"""A DVE model → the text of an ESM spec with the same state space.

- Global variables become `shared` ones, a process's variables its `data` (or `shared`, named
  `P_x`, when another process reads them as `P->x`); `byte` is 0..255 and `int` DiVinE's 16 bits,
  narrowed to the constants assigned when a variable is only ever assigned constants (so that the
  state packs small; it can hold no other value).
- A process is a machine whose activity `state` takes the process's states.
- A transition is an action `S -> T : [guard] OPERATION { updates }`. DVE's effect runs left to
  right, an ESM update block at once: each assignment's expression has the earlier assignments
  substituted into it (an element assigned at an index known only at run time reads as
  `if k = j then … else a[k]`).
- C's mix of integers and booleans is made explicit: an integer where a condition stands is
  `e != 0`, a condition where an integer stands `if c then 1 else 0`.
- A rendezvous channel becomes a handshake channel for each pair of processes that can meet on
  it (`c_A_B`), since an ESM channel joins two machines; the product is the same, step for step.
  A buffered channel between one sender and one receiver becomes a `fifo` channel.
- An array's initial values `{1, 0, 0}` are the spec's per-member `[1, 0, 0]`; bitwise operators,
  `P.s` (as `P@s`) and a receive into an element chosen at run time (`c?buf[n]`) are esm's own.

What the language cannot say yet (committed states, property processes, `system sync`, channel
arrays) is refused at its position with the construct named.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable

from ...base.errors import Diagnostics, Pos
from . import syntax as D

BYTE = (0, 255)
INT = (-32768, 32767)  # DiVinE's int
TYPES = {"byte": BYTE, "int": INT}
_ARITH = {"+", "-", "*", "/", "%", "&", "|", "^", "<<", ">>"}  # esm's own operators, bitwise ones too
_COMPARE = {"==": "=", "!=": "!=", "<": "<", "<=": "<=", ">": ">", ">=": ">="}


class Refused(Exception):
    """A construct the translation cannot express (collected as a positioned error)."""

    def __init__(self, pos: Pos, message: str, hint: str | None = None):
        super().__init__(message)
        self.pos, self.message, self.hint = pos, message, hint


@dataclass
class _Var:
    """A variable of the model, as the spec names it."""

    decl: D.Variable
    esm_name: str
    owner: str | None  # the process of a local variable; None for a global
    shared: bool
    size: int | None = None  # an array's length
    init: tuple[int, ...] = (0,)
    range: tuple[int, int] = BYTE


@dataclass
class _Scope:
    """What a name means inside one process (its variables first, then the globals)."""

    process: D.Process | None
    variables: dict[str, _Var]
    consts: dict[str, int]
    remote: dict[tuple[str, str], _Var] = field(default_factory=dict)


@dataclass
class _Typed:
    """A translated expression: its ESM text, and whether it is a condition or an integer."""

    text: str
    boolean: bool


class Translation:
    """One model's translation; `text()` is the spec."""

    def __init__(self, model: D.Model, filename: str, source: str, reserved: Iterable[str]):
        self.model, self.filename = model, filename
        self.diag = Diagnostics(filename, source)
        self.taken: set[str] = set(reserved)
        self.reserved = set(reserved)
        self.consts: dict[str, int] = {}
        self.globals: dict[str, _Var] = {}
        self.locals: dict[str, dict[str, _Var]] = {}
        self.remote: dict[tuple[str, str], _Var] = {}

    # -- names

    def fresh(self, name: str) -> str:
        """`name` as the spec calls it: itself, unless a keyword of ESM's or already taken."""
        candidate = name if name not in self.reserved else f"{name}_"
        n = 1
        while candidate in self.taken:
            n += 1
            candidate = f"{name}_{n}"
        self.taken.add(candidate)
        return candidate

    # -- constants

    def constant(self, e: D.Expr, consts: dict[str, int]) -> int:
        """The value of a constant expression (array sizes, initial values, const declarations)."""
        if isinstance(e, D.Number):
            return e.value
        if isinstance(e, D.Boolean):
            return int(e.value)
        if isinstance(e, D.Name) and e.index is None and e.name in consts:
            return consts[e.name]
        if isinstance(e, D.Unary):
            v = self.constant(e.operand, consts)
            return {"-": -v, "not": int(not v), "~": ~v}[e.op]
        if isinstance(e, D.Binary):
            a, b = self.constant(e.left, consts), self.constant(e.right, consts)
            return _fold(e.op, a, b, e.pos)
        raise Refused(e.pos, "not a constant expression", "an array's size and an initial value are constants")

    # -- the whole model

    def text(self) -> str:
        model = self.model
        if model.mode != "async":
            raise Refused(model.system_pos, "`system sync;` (every process steps at once) is not in esm's "
                          "language", "esm's product interleaves machines: `system async;`")
        if model.property is not None:
            raise Refused(model.system_pos, f"a property process (`property {model.property}`, a never "
                          "claim) is not imported yet", "import the model without its property: the "
                          "`.dve` beside this `.propK.dve`")
        self.process_names = {p.name: self.fresh(p.name) for p in model.processes}
        lines = [f"# Imported from {self.filename} (DVE) by `esm import`.", ""]
        lines += self._declarations()
        self._remote_reads()
        narrowed = self._narrow()
        lines += self._shared_lines(narrowed)
        channels = self._channels()
        lines += channels.declarations
        for p in model.processes:
            lines += [""] + self._machine(p, channels)
        system = self.fresh(_identifier(self.filename))
        lines += ["", f"system {system} = " + " || ".join(self.process_names[p.name] for p in model.processes)]
        self.diag.raise_if_errors()
        return "\n".join(lines) + "\n"

    def _declarations(self) -> list[str]:
        out = []
        for v in self.model.variables:
            if v.const:
                if v.size is not None:
                    self._refuse(Refused(v.pos, "a constant array is not in esm's language",
                                         "declare it as a variable"))
                    continue
                value = self._try(lambda: self.constant(v.init, self.consts) if v.init is not None else 0, 0)
                self.consts[v.name] = value
                name = self.fresh(v.name)
                if name != v.name:
                    self.consts[name] = value
                out.append(f"const {name} = {value}")
                self._const_names[v.name] = name
            else:
                self.globals[v.name] = self._variable(v, owner=None)
        for p in self.model.processes:
            self.locals[p.name] = {v.name: self._variable(v, owner=p.name) for v in p.variables}
        return out

    @property
    def _const_names(self) -> dict[str, str]:
        if not hasattr(self, "_cnames"):
            self._cnames: dict[str, str] = {}
        return self._cnames

    def _variable(self, v: D.Variable, owner: str | None) -> _Var:
        size = self._try(lambda: self.constant(v.size, self.consts), 1) if v.size is not None else None
        if v.const:
            self._refuse(Refused(v.pos, "a local constant is not in esm's language", "declare it globally"))
        if isinstance(v.init, tuple):
            values = tuple(self._try(lambda e=e: self.constant(e, self.consts), 0) for e in v.init)
            values = values[: size or 1]
        elif v.init is not None:
            values = (self._try(lambda: self.constant(v.init, self.consts), 0),)
        else:
            values = (0,)
        if size is not None and len(values) < size:
            values = values + (0,) * (size - len(values)) if len(values) > 1 else values * size
        name = v.name if owner is not None and v.name not in self.reserved else self.fresh(v.name)
        return _Var(v, name, owner, owner is None, size, values, TYPES[v.type])

    def _remote_reads(self) -> None:
        """Every `P->x` in the model makes P's `x` a shared variable `P_x`."""
        for p in self.model.processes:
            for e in _expressions(p):
                for r in _walk(e):
                    if isinstance(r, D.Remote) and (r.process, r.name) not in self.remote:
                        var = self.locals.get(r.process, {}).get(r.name)
                        if var is None:
                            self._refuse(Refused(r.pos, f"no local variable `{r.name}` in process `{r.process}`"))
                            continue
                        var.shared, var.esm_name = True, self.fresh(f"{r.process}_{r.name}")
                        self.remote[(r.process, r.name)] = var

    def _narrow(self) -> set[int]:
        """Narrow each variable only ever assigned constants to the range of those constants."""
        assigned: dict[int, set[int] | None] = {}
        for p in self.model.processes:
            scope = self._scope(p)
            for t in p.transitions:
                for a in t.effect:
                    var = scope.variables.get(a.target.name)
                    if var is None:
                        continue
                    key = id(var)
                    try:
                        value = self.constant(a.value, self.consts)
                    except Refused:
                        assigned[key] = None
                        continue
                    if assigned.get(key, set()) is not None:
                        assigned.setdefault(key, set()).add(value)
                if t.sync is not None and t.sync.direction == "?":
                    for v in t.sync.values:
                        if isinstance(v, D.Name) and v.name in scope.variables:
                            assigned[id(scope.variables[v.name])] = None
        narrowed = set()
        for var in self._all_vars():
            values = assigned.get(id(var), set())
            if values is None:
                continue
            values = set(values) | set(var.init)
            low, high = min(values), max(values)
            if (low, high) != var.range and var.range[0] <= low and high <= var.range[1]:
                var.range = (low, high)
                narrowed.add(id(var))
        return narrowed

    def _all_vars(self) -> list[_Var]:
        return list(self.globals.values()) + [v for vs in self.locals.values() for v in vs.values()]

    def _shared_lines(self, narrowed: set[int]) -> list[str]:
        out = []
        for var in self._all_vars():
            if var.shared:
                out.append(self._declare("shared", var, id(var) in narrowed))
        return out

    def _declare(self, word: str, var: _Var, narrowed: bool) -> str:
        index = f"[0..{var.size - 1}]" if var.size is not None else ""
        init = str(var.init[0]) if len(set(var.init)) == 1 else f"[{', '.join(map(str, var.init))}]"
        note = ""
        if narrowed:
            note = f"  # {var.decl.type}, only ever assigned {var.range[0]}..{var.range[1]}"
        elif var.owner is not None and word == "shared":
            note = f"  # {var.owner}'s `{var.decl.name}`, read by other processes"
        return f"{word} {var.esm_name}{index} : {var.range[0]}..{var.range[1]} = {init}{note}"

    # -- channels

    @dataclass
    class _Channels:
        declarations: list[str]
        pairs: dict[str, list[tuple[str, str]]]  # channel -> (sender, receiver) processes
        names: dict[tuple[str, str, str], str]  # (channel, sender, receiver) -> the spec's channel
        fifo: dict[str, str]

    def _channels(self) -> "Translation._Channels":
        senders: dict[str, set[str]] = {}
        receivers: dict[str, set[str]] = {}
        for p in self.model.processes:
            for t in p.transitions:
                if t.sync is not None:
                    side = senders if t.sync.direction == "!" else receivers
                    side.setdefault(t.sync.channel, set()).add(p.name)
                    if t.sync.index is not None:
                        self._refuse(Refused(t.sync.pos, "a sync on an element of a channel array is not "
                                             "imported yet"))
        known = {c.name: c for c in self.model.channels}
        out = self._Channels([], {}, {}, {})
        for name, channel in known.items():
            s, r = sorted(senders.get(name, ())), sorted(receivers.get(name, ()))
            if channel.size is not None and self._try(lambda: self.constant(channel.size, self.consts), 0) > 0:
                if len(s) != 1 or len(r) != 1 or s == r:
                    self._refuse(Refused(channel.pos, f"buffered channel `{name}` is used by "
                                         f"{', '.join(sorted(set(s) | set(r))) or 'no process'}; an esm "
                                         "fifo channel joins one sender and one receiver"))
                    continue
                capacity = self.constant(channel.size, self.consts)
                types = ", ".join(f"{TYPES[t][0]}..{TYPES[t][1]}" for t in channel.types) or "0..0"
                fifo = self.fresh(name)
                out.fifo[name] = fifo
                out.declarations.append(f"channel {fifo} : fifo {capacity} of ({types})")
                continue
            pairs = [(a, b) for a in s for b in r if a != b]
            out.pairs[name] = pairs
            for a, b in pairs:
                out.names[(name, a, b)] = self.fresh(name if len(pairs) == 1 else f"{name}_{a}_{b}")
        for name in set(senders) | set(receivers):
            if name not in known:
                self._refuse(Refused(self.model.system_pos, f"channel `{name}` is used but not declared"))
        return out

    # -- machines

    def _channel_names(self, t: D.Transition, p: D.Process, channels: "Translation._Channels") -> list[str]:
        """The spec's channels a transition of process `p` may use."""
        if t.sync is None:
            return []
        if t.sync.channel in channels.fifo:
            return [channels.fifo[t.sync.channel]]
        return [name for (c, a, b), name in channels.names.items()
                if c == t.sync.channel and p.name == (a if t.sync.direction == "!" else b)]

    def _scope(self, p: D.Process) -> _Scope:
        variables = dict(self.globals)
        variables.update(self.locals.get(p.name, {}))
        return _Scope(p, variables, self.consts, self.remote)

    def _machine(self, p: D.Process, channels: "Translation._Channels") -> list[str]:
        if p.commit:
            self._refuse(Refused(p.pos, f"committed states (`commit {', '.join(p.commit)}`) are not in esm's "
                                 "language yet"))
        if p.accept:
            self._refuse(Refused(p.pos, "accepting states belong to a property process (a never claim), "
                                 "which is not imported yet"))
        scope = self._scope(p)
        states = self._state_names(p)
        lines = [f"esm {self.process_names[p.name]} {{  # process {p.name}, line {p.pos.line}",
                 f"  activity state : {{{', '.join(states[s] for s in p.states)}}} = {states[p.init]}"]
        for var in self.locals.get(p.name, {}).values():
            if not var.shared:
                lines.append("  " + self._declare("data", var, var.range != TYPES[var.decl.type]))
        used = sorted({name for t in p.transitions for name in self._channel_names(t, p, channels)})
        if used:
            lines.append(f"  channels {', '.join(used)}")
        lines.append("  actions {")
        for t in p.transitions:
            for text in self._try(lambda t=t: self._actions(t, scope, channels), []):
                lines.append(f"    {text}")
        lines += ["  }", "}"]
        return lines

    def _state_names(self, p: D.Process) -> dict[str, str]:
        """A process's states as the spec names them (a keyword of esm's gets a `_`)."""
        return {s: (f"{s}_" if s in self.reserved else s) for s in p.states}

    def _actions(self, t: D.Transition, scope: _Scope, channels: "Translation._Channels") -> list[str]:
        for state in (t.source, t.target):
            if state not in scope.process.states:
                raise Refused(t.pos, f"`{state}` is not a state of process `{scope.process.name}`")
        guard = self._condition(t.guard, scope, {}) if t.guard is not None else None
        ops = self._operations(t, scope, channels)
        updates = self._effect(t.effect, scope)
        out = []
        if not ops:
            other = "receives" if t.sync.direction == "!" else "sends"
            return [f"# {t.source} -> {t.target} never fires: no other process {other} on `{t.sync.channel}`"]
        for op in ops:
            parts = []
            if guard is not None:
                parts.append(f"[{_bare(guard)}]")
            if op:
                parts.append(op)
            if updates:
                parts.append("{ " + ", ".join(updates) + " }")
            tail = f" : {' '.join(parts)}" if parts else ""
            states = self._state_names(scope.process)
            out.append(f"{states[t.source]} -> {states[t.target]}{tail}")
        return out

    def _operations(self, t: D.Transition, scope: _Scope, channels: "Translation._Channels") -> list[str]:
        """The operation of each action a transition becomes: none, or one handshake per partner."""
        sync = t.sync
        if sync is None:
            return [""]
        me = scope.process.name
        if sync.direction == "!":
            values = [self._integer(v, scope, {}) for v in sync.values]
            message = _message([v.text for v in values]) if values else "0"
        else:
            targets = []
            for v in sync.values:
                if not isinstance(v, D.Name):
                    raise Refused(v.pos, "a receive stores into a variable", "write `c?x` or `c?a[i]`")
                if v.index is not None:  # a member chosen at run time: in the state before the step
                    targets.append(_element(self._var(v, scope).esm_name, self._integer(v.index, scope, {}).text))
                else:
                    targets.append(self._var(v, scope).esm_name)
            message = _message(targets) if targets else "0"
        if sync.channel in channels.fifo:
            return [f"{channels.fifo[sync.channel]}{sync.direction}{message}"]
        pairs = channels.pairs.get(sync.channel, [])
        mine = [(a, b) for a, b in pairs if (a if sync.direction == "!" else b) == me]
        if not mine:  # no partner: the transition never fires, and is left out
            return []
        return [f"{channels.names[(sync.channel, a, b)]}{sync.direction}{message}" for a, b in mine]

    def _effect(self, effect: tuple[D.Assignment, ...], scope: _Scope) -> list[str]:
        """DVE's left-to-right effect as one simultaneous update block."""
        env = _Effect()
        for a in effect:
            var = self._var(a.target, scope)
            value = self._integer(a.value, scope, env)
            if a.target.index is None:
                if var.size is not None:
                    raise Refused(a.pos, f"`{a.target.name}` is an array: assign an element")
                env.assign(var.esm_name, None, value.text)
            else:
                index = self._integer(a.target.index, scope, env).text
                env.assign(var.esm_name, index, value.text, _as_constant(index))
        return env.updates()

    # -- expressions

    def _var(self, name: D.Name, scope: _Scope) -> _Var:
        var = scope.variables.get(name.name)
        if var is None:
            if name.name in scope.consts:
                raise Refused(name.pos, f"`{name.name}` is a constant: it cannot be assigned")
            raise Refused(name.pos, f"unknown variable `{name.name}`")
        return var

    def _condition(self, e: D.Expr, scope: _Scope, env: "_Effect") -> str:
        t = self._expr(e, scope, env)
        return t.text if t.boolean else f"({t.text} != 0)"

    def _integer(self, e: D.Expr, scope: _Scope, env: "_Effect") -> _Typed:
        t = self._expr(e, scope, env)
        return t if not t.boolean else _Typed(f"(if {_bare(t.text)} then 1 else 0)", False)

    def _expr(self, e: D.Expr, scope: _Scope, env) -> _Typed:
        if isinstance(e, D.Number):
            return _Typed(str(e.value), False)
        if isinstance(e, D.Boolean):
            return _Typed("true" if e.value else "false", True)
        if isinstance(e, D.Name):
            if e.index is None and e.name in scope.consts and e.name not in scope.variables:
                return _Typed(self._const_names.get(e.name, e.name), False)
            var = self._var(e, scope)
            return _Typed(self._read(var, e, scope, env), False)
        if isinstance(e, D.Remote):
            var = self.remote[(e.process, e.name)]
            index = None if e.index is None else self._integer(e.index, scope, env).text
            return _Typed(env.read(var.esm_name, index) if env else _element(var.esm_name, index), False)
        if isinstance(e, D.InState):
            process = next((p for p in self.model.processes if p.name == e.process), None)
            if process is None or e.state not in process.states:
                raise Refused(e.pos, f"`{e.process}.{e.state}`: no process `{e.process}` with a state "
                              f"`{e.state}`")
            return _Typed(f"{self.process_names[e.process]}@{self._state_names(process)[e.state]}", True)
        if isinstance(e, D.Unary):
            if e.op == "not":
                return _Typed(f"(not {self._condition(e.operand, scope, env)})", True)
            if e.op in ("-", "~"):
                return _Typed(f"({e.op}{self._integer(e.operand, scope, env).text})", False)
            raise Refused(e.pos, f"the operator `{e.op}` is not in esm's language")
        if isinstance(e, D.Binary):
            return self._binary(e, scope, env)
        raise Refused(e.pos, "an expression esm cannot translate")

    def _read(self, var: _Var, e: D.Name, scope: _Scope, env) -> str:
        if e.index is None:
            if var.size is not None:
                raise Refused(e.pos, f"`{e.name}` is an array: read an element")
            return env.read(var.esm_name, None) if env else var.esm_name
        index = self._integer(e.index, scope, env).text
        return env.read(var.esm_name, index) if env else _element(var.esm_name, index)

    def _binary(self, e: D.Binary, scope: _Scope, env) -> _Typed:
        op = e.op
        if op in ("and", "or"):
            return _Typed(f"({self._condition(e.left, scope, env)} {op} {self._condition(e.right, scope, env)})", True)
        if op == "imply":
            return _Typed(f"({self._condition(e.left, scope, env)} -> {self._condition(e.right, scope, env)})", True)
        if op in _COMPARE:
            left, right = self._expr(e.left, scope, env), self._expr(e.right, scope, env)
            if left.boolean != right.boolean:
                left, right = (self._integer(x, scope, env) for x in (e.left, e.right))
            return _Typed(f"({left.text} {_COMPARE[op]} {right.text})", True)
        if op in _ARITH:
            left, right = self._integer(e.left, scope, env), self._integer(e.right, scope, env)
            return _Typed(f"({left.text} {op} {right.text})", False)
        raise Refused(e.pos, f"the operator `{op}` is not in esm's language")

    # -- errors

    def _refuse(self, r: Refused) -> None:
        self.diag.error(r.message, r.pos, r.hint)

    def _try(self, fn, default):
        try:
            return fn()
        except Refused as r:
            self._refuse(r)
            return default


class _Effect:
    """The assignments of one effect so far, for reading the values later ones see."""

    def __init__(self) -> None:
        self.scalars: dict[str, str] = {}
        self.elements: dict[str, list[tuple[str, str, int | None]]] = {}  # array -> (index, value, constant)
        self.order: list[tuple[str, str | None]] = []

    def __bool__(self) -> bool:
        return True

    def assign(self, name: str, index: str | None, value: str, constant: int | None = None) -> None:
        if index is None:
            self.scalars[name] = value
            if (name, None) not in self.order:
                self.order.append((name, None))
            return
        self.elements.setdefault(name, []).append((index, value, constant))

    def read(self, name: str, index: str | None) -> str:
        if index is None:
            return self.scalars.get(name, name)
        value = _element(name, index)
        k = _as_constant(index)
        for j, v, c in self.elements.get(name, []):
            if k is not None and c is not None:
                value = v if k == c else value
            else:
                value = f"(if {_bare(index)} = {_bare(j)} then {_bare(v)} else {_bare(value)})"
        return value

    def updates(self) -> list[str]:
        out = [f"{name} := {_bare(self.scalars[name])}" for name, _ in self.order]
        for name, items in self.elements.items():
            last: dict[str, str] = {}
            for index, value, _ in items:  # a later assignment of one index wins, as DVE's does
                last.pop(index, None)
                last[index] = value
            out += [f"{_element(name, index)} := {_bare(value)}" for index, value in last.items()]
        return out


def _element(name: str, index: str) -> str:
    return f"{name}[{_bare(index)}]"


def _as_constant(text: str) -> int | None:
    try:
        return int(text)
    except ValueError:
        return None


def _bare(text: str) -> str:
    """`text` without one pair of outer parentheses, when they enclose all of it."""
    if text.startswith("(") and text.endswith(")"):
        depth = 0
        for i, ch in enumerate(text):
            depth += ch == "("
            depth -= ch == ")"
            if depth == 0 and i < len(text) - 1:
                return text
        return text[1:-1]
    return text


def _message(fields: list[str]) -> str:
    return fields[0] if len(fields) == 1 else "(" + ", ".join(_bare(f) for f in fields) + ")"


def _fold(op: str, a: int, b: int, pos: Pos) -> int:
    if op in ("/", "%") and b == 0:
        raise Refused(pos, "division by zero in a constant")
    if op in ("<<", ">>") and not 0 <= b <= 63:
        raise Refused(pos, f"shift count {b} in a constant is outside 0..63")
    table = {"+": a + b, "-": a - b, "*": a * b, "==": int(a == b), "!=": int(a != b),
             "<": int(a < b), "<=": int(a <= b), ">": int(a > b), ">=": int(a >= b),
             "and": int(bool(a and b)), "or": int(bool(a or b)), "imply": int(not a or bool(b)),
             "|": a | b, "&": a & b, "^": a ^ b, "<<": a << b, ">>": a >> b}
    if op in ("/", "%"):
        q = abs(a) // abs(b) * (1 if (a >= 0) == (b >= 0) else -1)
        return q if op == "/" else a - b * q
    return table[op]


def _identifier(filename: str) -> str:
    """The system's name from the file's: `phils.3.dve` → `phils_3`."""
    stem = filename.rsplit("/", 1)[-1]
    stem = stem[:-4] if stem.endswith(".dve") else stem
    name = "".join(c if c.isalnum() or c == "_" else "_" for c in stem) or "Model"
    return name if name[0].isalpha() else f"M_{name}"


def _expressions(p: D.Process) -> Iterable[D.Expr]:
    for t in p.transitions:
        if t.guard is not None:
            yield t.guard
        if t.sync is not None:
            yield from t.sync.values
        for a in t.effect:
            yield a.value
            if a.target.index is not None:
                yield a.target.index


def _walk(e: D.Expr) -> Iterable[D.Expr]:
    yield e
    for child in (getattr(e, "index", None), getattr(e, "operand", None), getattr(e, "left", None),
                  getattr(e, "right", None)):
        if isinstance(child, D.Expr):
            yield from _walk(child)
