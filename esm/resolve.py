"""Syntax tree → checked model: names, types and the static rules of the language (section 5).

Every error found is collected (all errors of a file in one run); `resolve` raises a SpecError
carrying them all. Families are expanded here, so the back end only sees plain machines.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field, replace
from typing import Iterable, Optional

from . import model as M
from . import syntax as S
from .errors import Diagnostics, Pos, SpecError, did_you_mean
from .unparse import unparse

MAX_EXPANSION = 10_000  # members of a range that a family, a `for` or a quantifier may expand to
MAX_ACTIONS = 100_000  # basic actions of a whole file once families and `for` loops are expanded
MAX_NAMES = 500_000  # indexed names (`c[0..9]`) a whole file may expand to, summed over its families
MAX_INT = 2**62  # bounds of integer types, so that packed states fit numpy's int64
INT = M.RangeType(-MAX_INT, MAX_INT)  # the type of integer expressions


class _Bail(Exception):
    """Abandon the current declaration: an error was recorded and nothing sensible follows."""


# ---------------------------------------------------------------- scopes


@dataclass
class _Instance:
    """A machine instance being built: its declaration, index environment and variables."""

    decl: S.EsmDecl
    name: str
    env: dict[str, int]
    index: tuple[int, ...]
    variables: dict[str, M.Variable] = field(default_factory=dict)
    channels: dict[str, Pos] = field(default_factory=dict)
    events: dict[str, Pos] = field(default_factory=dict)
    machine: Optional[M.Machine] = None


@dataclass
class _Scope:
    """What names mean while compiling an expression."""

    env: dict[str, int]  # constants, family parameters, `for` and quantifier variables
    variables: dict[str, M.Variable]  # names visible unqualified (a machine's own, or the system's)
    slot_of: dict[int, int] | None = None  # id(variable) -> slot; None: local (machine) numbering
    machines: dict[str, _Instance] | None = None  # for properties: the system's machines
    families: dict[str, list[_Instance]] | None = None
    ambiguous: dict[str, list[str]] = field(default_factory=dict)
    where: str = "guard"


class Resolver:
    """Turns a parsed `SpecFile` into checked `System`s, collecting every diagnostic."""

    def __init__(self, spec: S.SpecFile):
        self.spec = spec
        self.diag = Diagnostics(spec.filename, spec.source)
        self.consts: dict[str, int] = {}
        self.types: dict[str, S.TypeExpr] = {}
        self.enum_types: dict[frozenset, M.EnumType] = {}
        self.instances: dict[str, _Instance] = {}
        self.families: dict[str, list[_Instance]] = {}
        self._seen_errors: set[tuple] = set()
        self._typed: set[str] = set()
        self._expanded_actions = 0
        self._expanded_names = 0

    # -- diagnostics, once per source position

    def error(self, message: str, pos: Pos, hint: str | None = None) -> None:
        key = (pos.line, pos.column, "e")
        if key not in self._seen_errors:
            self._seen_errors.add(key)
            self.diag.error(message, pos, hint)

    def warning(self, message: str, pos: Pos, hint: str | None = None) -> None:
        key = (pos.line, pos.column, message)
        if key not in self._seen_errors:
            self._seen_errors.add(key)
            self.diag.warning(message, pos, hint)

    # ================================================================ top level

    def resolve(self) -> dict[str, M.System]:
        self._constants()
        self._named_types()
        self._expand_machines()
        for inst in self.instances.values():
            self._declare_variables(inst)
        for inst in self.instances.values():
            self._variable_types(inst)
        for inst in self.instances.values():
            self._build_machine(inst)
        systems = self._systems()
        self.diag.raise_if_errors()
        return systems

    def _constants(self) -> None:
        for c in self.spec.consts:
            if c.name in self.consts:
                self.error(f"constant `{c.name}` is declared twice", c.pos)
                continue
            try:
                self.consts[c.name] = self.const_int(c.value, dict(self.consts))
            except _Bail:
                pass

    def _named_types(self) -> None:
        for t in self.spec.types:
            if t.name in self.types:
                self.error(f"type `{t.name}` is declared twice", t.pos)
            self.types[t.name] = t.type

    # ================================================================ constant expressions

    def const_int(self, node: S.Node, env: dict[str, int]) -> int:
        """Evaluate a constant integer expression (indexes, ranges, bounds)."""
        if isinstance(node, S.IntLit):
            return node.value
        if isinstance(node, S.BoolLit):
            return int(node.value)
        if isinstance(node, S.Qualified) and node.machine is None and not node.name.indexes:
            ident = node.name.ident
            if ident in env:
                return env[ident]
            if ident in self.consts:
                return self.consts[ident]
            self.error(f"`{ident}` is not a constant", node.pos,
                       did_you_mean(ident, [*env, *self.consts]) or
                       "indexes and bounds are built from numbers, constants and family indexes")
            raise _Bail
        if isinstance(node, S.UnaryOp) and node.op == "neg":
            return -self.const_int(node.arg, env)
        if isinstance(node, S.BinaryOp) and node.op in "+-*/%":
            a, b = self.const_int(node.left, env), self.const_int(node.right, env)
            if node.op in "/%" and b == 0:
                self.error("division by zero in a constant expression", node.pos)
                raise _Bail
            from .expr import _div, _mod
            return {"+": a + b, "-": a - b, "*": a * b, "/": _div(a, b) if b else 0,
                    "%": _mod(a, b) if b else 0}[node.op]
        self.error("expected a constant number here", getattr(node, "pos", Pos()))
        raise _Bail

    def const_range(self, rng: S.Range, env: dict[str, int], limit: int | None = MAX_EXPANSION
                    ) -> range:
        lo, hi = self.const_int(rng.lo, env), self.const_int(rng.hi, env)
        if hi < lo:
            self.error(f"empty range {lo}..{hi}", rng.pos, f"write {hi}..{lo}?")
            raise _Bail
        if limit is not None and hi - lo + 1 > limit:
            self.error(f"range {lo}..{hi} has {hi - lo + 1} members; at most {limit} can be expanded",
                       rng.pos, "families, `for` loops and quantifiers expand every member")
            raise _Bail
        return range(lo, hi + 1)

    def name_str(self, name: S.Name, env: dict[str, int]) -> str:
        """`c[i+1]` with i = 2 → "c[3]"."""
        if not name.indexes:
            return name.ident
        return f"{name.ident}[{', '.join(str(self.const_int(i, env)) for i in name.indexes)}]"

    def expand_decl_names(self, name: S.Name, env: dict[str, int]) -> list[str]:
        """A declared name; an index that is a range declares every member (`m[0..5]`)."""
        if not name.indexes:
            return [name.ident]
        choices = []
        for idx in name.indexes:
            if isinstance(idx, S.Range):
                choices.append(list(self.const_range(idx, env)))
            else:
                choices.append([self.const_int(idx, env)])
        combos = list(itertools.islice(itertools.product(*choices), MAX_EXPANSION + 1))
        if len(combos) > MAX_EXPANSION:
            self.error(f"`{name.ident}[…]` expands to more than {MAX_EXPANSION} names", name.pos)
            raise _Bail
        self._expanded_names += len(combos)
        if self._expanded_names > MAX_NAMES:
            self.error(f"more than {MAX_NAMES:,} indexed names once families are expanded", name.pos,
                       "a family multiplies every indexed declaration in it")
            raise _Bail
        return [f"{name.ident}[{', '.join(map(str, c))}]" for c in combos]

    # ================================================================ types

    def enum_type(self, values: list[str]) -> M.EnumType:
        """Enumerations with the same values are one type (interned; first declared order kept)."""
        key = frozenset(values)
        if key not in self.enum_types:
            self.enum_types[key] = M.EnumType(tuple(values))
        return self.enum_types[key]

    def type_of(self, texpr: S.TypeExpr, env: dict[str, int], seen: frozenset = frozenset()
                ) -> tuple[M.Type, list[str] | None]:
        """The model type of a type expression, and (for an enumeration) its values as declared."""
        if isinstance(texpr, S.EnumTypeExpr):
            values: list[str] = []
            for v in texpr.values:
                for name in self.expand_decl_names(v, env):
                    if name in values:
                        self.error(f"value `{name}` appears twice in the enumeration", v.pos)
                        raise _Bail
                    values.append(name)
            if len(values) > MAX_EXPANSION:
                self.error(f"an enumeration of {len(values)} values is too large", texpr.pos)
                raise _Bail
            return self.enum_type(values), values
        if isinstance(texpr, S.RangeTypeExpr):
            lo, hi = (self.const_int(texpr.range.lo, env), self.const_int(texpr.range.hi, env))
            if hi < lo:
                self.error(f"empty type {lo}..{hi}", texpr.pos, f"write {hi}..{lo}?")
                raise _Bail
            if lo < -MAX_INT or hi > MAX_INT:
                self.error(f"type {lo}..{hi} is too large: bounds must lie within ±2^62",
                           texpr.pos, "integer values are packed in 64-bit slots")
                raise _Bail
            return M.RangeType(lo, hi), None
        if isinstance(texpr, S.BoolTypeExpr):
            return M.BOOL, None
        if isinstance(texpr, S.NamedType):
            if texpr.name not in self.types:
                self.error(f"unknown type `{texpr.name}`", texpr.pos,
                           did_you_mean(texpr.name, self.types) or "declare it with `type NAME = …`")
                raise _Bail
            if texpr.name in seen:
                self.error(f"type `{texpr.name}` is defined in terms of itself", texpr.pos)
                raise _Bail
            return self.type_of(self.types[texpr.name], dict(self.consts), seen | {texpr.name})
        assert isinstance(texpr, S.TypeOf)
        var = self.lookup_qualified_var(texpr.var, env)
        return var.type, (list(var.type.values) if isinstance(var.type, M.EnumType) else None)

    def lookup_qualified_var(self, q: S.Qualified, env: dict[str, int]) -> M.Variable:
        """`M.v` as used by `type(M.v)`."""
        if q.machine is None:
            self.error("`type(…)` needs a qualified variable, `type(M.v)`", q.pos)
            raise _Bail
        mname = self.name_str(q.machine, env)
        inst = self.instances.get(mname)
        if inst is None:
            self.error(f"unknown machine `{mname}`", q.machine.pos, did_you_mean(mname, self.instances))
            raise _Bail
        self._variable_types(inst)
        var = inst.variables.get(self.name_str(q.name, env))
        if var is None:
            self.error(f"machine `{mname}` has no variable `{q.name.ident}`", q.name.pos,
                       did_you_mean(q.name.ident, inst.variables))
            raise _Bail
        return var

    # ================================================================ machines

    def _expand_machines(self) -> None:
        for decl in self.spec.machines:
            if decl.name in self.families or decl.name in self.instances:
                self.error(f"machine `{decl.name}` is declared twice", decl.name_pos)
                continue
            try:
                members = self._family_members(decl)
            except _Bail:
                continue
            insts = []
            for env_extra, index in members:
                name = decl.name if not decl.params else f"{decl.name}[{', '.join(map(str, index))}]"
                inst = _Instance(decl, name, {**self.consts, **env_extra}, index)
                self.instances[name] = inst
                insts.append(inst)
            if decl.params:
                self.families[decl.name] = insts

    def _family_members(self, decl: S.EsmDecl) -> list[tuple[dict[str, int], tuple[int, ...]]]:
        if not decl.params:
            return [({}, ())]
        ranges = [self.const_range(p.range, dict(self.consts), 1024) for p in decl.params]
        names = [p.name for p in decl.params]
        combos = list(itertools.islice(itertools.product(*ranges), 1025))
        if len(combos) > 1024:
            self.error(f"family `{decl.name}` has more than 1024 members", decl.pos)
            raise _Bail
        return [(dict(zip(names, c)), tuple(c)) for c in combos]

    def _declare_variables(self, inst: _Instance) -> None:
        decl = inst.decl
        if not decl.activities:
            self.error(f"machine `{inst.name}` has no `activity` declaration", decl.name_pos,
                       "every machine declares exactly one: `activity x : {A, B} = A`")
            return
        for extra in decl.activities[1:]:
            self.error(f"machine `{decl.name}` declares a second activity variable", extra.pos,
                       "a machine has exactly one activity; use `data` for other variables")
        for vdecl in [decl.activities[0], *decl.data]:
            try:
                names = ([vdecl.name] if isinstance(vdecl.name, str)
                         else self.expand_decl_names(vdecl.name, inst.env))
            except _Bail:
                continue
            for vname in names:
                if vname in inst.variables:
                    self.error(f"variable `{vname}` is declared twice in `{inst.name}`", vdecl.pos)
                    continue
                # Types may refer to other machines' variables; they are filled in by _types().
                inst.variables[vname] = M.Variable(inst.name, vname, M.BOOL, 0, vdecl.kind, pos=vdecl.pos)

    def _variable_types(self, inst: _Instance) -> None:
        """Fill in the types and initial values of `inst`'s variables. A `type(M.v)` may need
        another machine's types first, so this runs on demand, once per machine."""
        if inst.name in self._typed:
            return
        self._typed.add(inst.name)
        decl = inst.decl
        if not decl.activities:
            return
        for vdecl in [decl.activities[0], *decl.data]:
            names: list[str] = []
            try:
                names = ([vdecl.name] if isinstance(vdecl.name, str)
                         else self.expand_decl_names(vdecl.name, inst.env))
                vtype, declared = self.type_of(vdecl.type, inst.env)
            except _Bail:
                for n in names:
                    inst.variables.pop(n, None)
                continue
            if vdecl.kind == "activity" and not isinstance(vtype, M.EnumType):
                self.error("an activity variable needs an enumeration type, its activities",
                           vdecl.type.pos, "write `activity x : {A, B, C} = A`")
                continue
            for vname in names:
                var = inst.variables.get(vname)
                if var is None:
                    continue
                var.type = vtype
                var.init = self._initial_value(vdecl, vtype, declared, inst)

    def _initial_value(self, vdecl: S.VarDecl, vtype: M.Type, declared: list[str] | None,
                       inst: _Instance) -> int:
        if vdecl.init is None:
            # Documented choice: an omitted initial value is the type's first value as written.
            if declared is not None:
                return vtype.encode(declared[0])  # type: ignore[arg-type]
            return vtype.lo
        scope = _Scope(dict(inst.env), {}, where="initial value")
        try:
            expr, etype = self.compile(vdecl.init, scope, vtype)
        except _Bail:
            return vtype.lo
        if not self.agree(vtype, etype):
            self.type_mismatch(vdecl.init, vtype, etype, "initial value")
            return vtype.lo
        if not isinstance(expr, M.Const):
            self.error("an initial value must be a constant", vdecl.init.pos)
            return vtype.lo
        if not vtype.lo <= expr.value <= vtype.hi:
            self.error(f"initial value {expr.value} is outside the type {vtype}", vdecl.init.pos)
            return vtype.lo
        return expr.value

    def _build_machine(self, inst: _Instance) -> None:
        decl = inst.decl
        if not decl.activities or decl.activities[0].name not in inst.variables:
            return
        activity = inst.variables[decl.activities[0].name]  # type: ignore[index]
        if not isinstance(activity.type, M.EnumType):
            return
        self._declare_names(inst, decl.channels, inst.channels, "channel")
        self._declare_names(inst, decl.events, inst.events, "event")
        for name, pos in [*inst.channels.items(), *inst.events.items()]:
            if name in inst.variables:
                self.error(f"`{name}` is declared both as a variable and as a "
                           f"{'channel' if name in inst.channels else 'event'}", pos)
        if decl.actions_blocks > 1:
            self.warning(f"machine `{decl.name}` has {decl.actions_blocks} `actions` blocks; "
                         "they are joined", decl.name_pos)
        actions: list[M.Action] = []
        for adecl, env in self._flatten_actions(decl.actions, inst.env):
            self._expanded_actions += 1
            if self._expanded_actions > MAX_ACTIONS:
                self.error(f"more than {MAX_ACTIONS:,} basic actions once families and `for` loops "
                           "are expanded", adecl.pos, "nested `for` loops multiply; use fewer or "
                           "smaller ranges")
                break
            try:
                actions.append(self._action(inst, adecl, env, len(actions)))
            except _Bail:
                pass
        data = [v for v in inst.variables.values() if v is not activity]
        inst.machine = M.Machine(inst.name, activity, data, list(inst.channels), list(inst.events),
                                 actions, decl.name if decl.params else None, inst.index, decl.pos)
        for a in actions:
            self._warn_never_enabled(inst, a)

    def _declare_names(self, inst: _Instance, names: list[S.Name], into: dict[str, Pos], what: str):
        for n in names:
            try:
                expanded = self.expand_decl_names(n, inst.env)
            except _Bail:
                continue
            for name in expanded:
                if name in into:
                    self.error(f"{what} `{name}` is declared twice in `{inst.name}`", n.pos)
                into[name] = n.pos

    def _flatten_actions(self, items, env: dict[str, int]):
        for item in items:
            if isinstance(item, S.ForActions):
                try:
                    self._fresh_bound_name(item.var, env, item.pos)
                    values = self.const_range(item.range, env)
                except _Bail:
                    continue
                for v in values:
                    yield from self._flatten_actions(item.body, {**env, item.var: v})
            else:
                yield item, env

    def _fresh_bound_name(self, var: str, env: dict[str, int], pos: Pos) -> None:
        """A `for` or quantifier variable may not hide a family index, an outer variable or a constant."""
        if var in env or var in self.consts:
            self.error(f"`{var}` already names a constant or an index here; a `for` or quantifier "
                       "variable needs a new name", pos,
                       "e.g. `j` inside a family indexed by `i`")
            raise _Bail

    # ---------------------------------------------------------------- one action

    def _activity_code(self, inst: _Instance, name: S.Name, env: dict[str, int]) -> int:
        activity = inst.variables[inst.decl.activities[0].name]  # type: ignore[index]
        text = self.name_str(name, env)
        atype = activity.type
        assert isinstance(atype, M.EnumType)
        if text not in atype.values:
            self.error(f"`{text}` is not an activity of `{inst.name}`", name.pos,
                       did_you_mean(text, atype.values) or
                       f"the activities are {', '.join(atype.values[:10])}")
            raise _Bail
        return atype.encode(text)

    def _action(self, inst: _Instance, a: S.ActionDecl, env: dict[str, int], index: int) -> M.Action:
        source = self._activity_code(inst, a.source, env)
        dest = self._activity_code(inst, a.dest, env)
        scope = _Scope(dict(env), inst.variables)
        guard_node, op = a.guard, a.operation
        if a.form == "quad":
            guard_node, op = self._quad_slots(inst, a, env)
        guard: M.Expr = M.TRUE
        if guard_node is not None:
            guard, gtype = self.compile(guard_node, scope, M.BOOL)
            if not isinstance(gtype, M.BoolType):
                self.error(f"a guard must be true or false, not of type {gtype}", guard_node.pos,
                           "compare it: `[y = V]`")
        action = M.Action(inst.name, index, source, dest, guard, pos=a.pos)
        if op is not None:
            self._operation(inst, op, env, scope, action)
        action.guard_text = unparse(guard_node, env) if guard_node is not None else ""
        action.op_text = unparse(op, env) if op is not None else ""
        activity = inst.variables[inst.decl.activities[0].name]  # type: ignore[index]
        guard_part = f"[{action.guard_text}] " if action.guard_text else ""
        tail = f"{guard_part}{action.op_text}".strip()
        action.text = (f"{activity.show(source)} -> {activity.show(dest)}" + (f" : {tail}" if tail else ""))
        return action

    def _quad_slots(self, inst: _Instance, a: S.ActionDecl, env: dict[str, int]):
        """In the paper's form an event label or a receive in the guard slot is the operation."""
        guard_node, op = a.guard, a.operation
        slot_op = a.guard_slot_op
        if slot_op is None and isinstance(guard_node, S.Qualified) and guard_node.machine is None:
            name = self.name_str(guard_node.name, env)
            if name in inst.events and name not in inst.variables:
                slot_op = S.Operation("event", label=guard_node.name, pos=guard_node.pos)
        if slot_op is not None:
            if op is not None:
                self.error("this action has two operations: one in the guard slot and one in the "
                           "operation slot", op.pos, "an action has at most one operation; write `-` "
                           "in one of the slots")
                raise _Bail
            return None, slot_op
        return guard_node, op

    def _operation(self, inst: _Instance, op: S.Operation, env: dict[str, int], scope: _Scope,
                   action: M.Action) -> None:
        action.op = op.kind
        if op.kind in ("event", "assign"):
            action.event = self._event(inst, op.label, env)  # type: ignore[arg-type]
            assignments = []
            targets: set[str] = set()
            for target_name, value, pos in op.assignments:
                tname = self.name_str(target_name, env)
                var = inst.variables.get(tname)
                if var is None or var.kind != "data":
                    self.error(f"`{tname}` is not a data variable of `{inst.name}`", pos,
                               did_you_mean(tname, [v.name for v in inst.variables.values()
                                                    if v.kind == "data"])
                               or ("the activity changes by the action's destination, not by assignment"
                                   if var is not None else None))
                    continue
                if tname in targets:
                    self.error(f"`{tname}` is assigned twice in one action", pos)
                targets.add(tname)
                expr, etype = self.compile(value, scope, var.type)
                if not self.agree(var.type, etype):
                    self.type_mismatch(value, var.type, etype, f"assignment to `{tname}`")
                assignments.append((self._local_slot(inst, var), expr))
            action.assignments = tuple(assignments)
            return
        action.channel = self._channel(inst, op.channel, env)  # type: ignore[arg-type]
        if op.kind == "send":
            msg = op.message
            if (isinstance(msg, S.Qualified) and msg.machine is None
                    and self.name_str(msg.name, env) not in inst.variables
                    and self.name_str(msg.name, env) in inst.events):
                action.event = self.name_str(msg.name, env)
            elif isinstance(msg, S.Qualified) and msg.machine is None and self._undeclared_event_like(
                    inst, msg, env, scope):
                action.event = self._event(inst, msg.name, env)
            else:
                action.term, action.term_type = self.compile(msg, scope, None)
            return
        target = op.target
        assert target is not None
        tname = self.name_str(target, env)
        var = inst.variables.get(tname)
        if var is not None:
            if var.kind != "data":
                self.error(f"cannot receive into the activity variable `{tname}`", target.pos,
                           "receive into a data variable, or an event label")
                raise _Bail
            action.target = self._local_slot(inst, var)
        else:
            action.event = self._event(inst, target, env)

    def _undeclared_event_like(self, inst: _Instance, msg: S.Qualified, env, scope) -> bool:
        """A bare name sent that is neither a variable, a constant nor an enumeration value is
        taken for an (undeclared) event label, so the error says so."""
        name = self.name_str(msg.name, env)
        return (name not in env and name not in self.consts and name not in scope.variables
                and not any(name in t.values for t in self.enum_types.values()))

    def _event(self, inst: _Instance, label: S.Name, env: dict[str, int]) -> str:
        name = self.name_str(label, env)
        if name not in inst.events:
            self.error(f"unknown event `{name}` in `{inst.name}`", label.pos,
                       _negative_index_hint(name) or did_you_mean(name, inst.events)
                       or f"declare it: `events …, {name}`")
            raise _Bail
        return name

    def _channel(self, inst: _Instance, channel: S.Name, env: dict[str, int]) -> str:
        name = self.name_str(channel, env)
        if name not in inst.channels:
            self.error(f"unknown channel `{name}` in `{inst.name}`", channel.pos,
                       _negative_index_hint(name) or did_you_mean(name, inst.channels)
                       or f"declare it: `channels …, {name}`")
            raise _Bail
        return name

    def _local_slot(self, inst: _Instance, var: M.Variable) -> int:
        return list(inst.variables.values()).index(var)

    # ---------------------------------------------------------------- warnings on actions

    def _warn_never_enabled(self, inst: _Instance, action: M.Action) -> None:
        """Warn when no values of the machine's own variables make the guard true."""
        if isinstance(action.guard, M.Const):
            if not action.guard.value:
                self.warning(f"action `{action.text}` can never be enabled: its guard is false",
                             action.pos)
            return
        from .expr import EvalError, compile_expr

        variables = list(inst.variables.values())
        used = sorted(_slots_in(action.guard))
        sizes = [1 if i == 0 else variables[i].type.size for i in used]
        total = 1
        for s in sizes:
            total *= s
        if total > 4096:
            return  # too many valuations to enumerate; stay silent rather than guess
        fn = compile_expr(action.guard)
        state = [v.init for v in variables]
        state[0] = action.source
        choices = [[action.source] if i == 0 else range(variables[i].type.lo, variables[i].type.hi + 1)
                   for i in used]
        for values in itertools.product(*choices):
            for i, v in zip(used, values):
                state[i] = v
            try:
                if fn(state):
                    return
            except EvalError:
                continue
        self.warning(f"action `{action.text}` can never be enabled: no values of "
                     f"`{inst.name}`'s variables satisfy its guard", action.pos)

    # ================================================================ expressions

    def agree(self, want: M.Type, got: M.Type) -> bool:
        return want.same_as(got)

    def type_mismatch(self, node: S.Node, want: M.Type, got: M.Type, where: str) -> None:
        self.error(f"type mismatch in {where}: expected {_kind(want)}, got {_kind(got)}",
                   getattr(node, "pos", Pos()))

    def compile(self, node: S.Node, scope: _Scope, expected: M.Type | None) -> tuple[M.Expr, M.Type]:
        """Type-check and compile an expression to the IR; raises _Bail after recording an error."""
        if isinstance(node, S.IntLit):
            return M.Const(node.value), INT
        if isinstance(node, S.BoolLit):
            return M.Const(int(node.value)), M.BOOL
        if isinstance(node, S.Qualified):
            return self._compile_name(node, scope, expected)
        if isinstance(node, S.UnaryOp):
            if node.op == "not":
                arg, t = self.compile(node.arg, scope, M.BOOL)
                self._want(node.arg, t, M.BOOL, "`not`")
                return _fold(M.Unary("not", arg)), M.BOOL
            arg, t = self.compile(node.arg, scope, INT)
            self._want(node.arg, t, INT, "`-`")
            return _fold(M.Unary("neg", arg)), INT
        if isinstance(node, S.BinaryOp):
            return self._compile_binary(node, scope)
        if isinstance(node, S.InActivity):
            return self._compile_in_activity(node, scope)
        if isinstance(node, S.Quantifier):
            return self._compile_quantifier(node, scope)
        if isinstance(node, S.CountFamily):
            return self._compile_count_family(node, scope)
        if isinstance(node, S.Temporal):
            self.error(f"`{node.op}` is a temporal operator; it cannot appear inside a state formula",
                       node.pos, "temporal operators apply to whole formulas: `always P`")
            raise _Bail
        self.error("expected an expression", getattr(node, "pos", Pos()))
        raise _Bail

    def _want(self, node: S.Node, got: M.Type, want: M.Type, what: str) -> None:
        if not want.same_as(got):
            self.error(f"{what} needs {_kind(want)}, not {_kind(got)}", getattr(node, "pos", Pos()))
            raise _Bail

    def _compile_binary(self, node: S.BinaryOp, scope: _Scope) -> tuple[M.Expr, M.Type]:
        op = node.op
        if op in ("and", "or", "implies"):
            left, lt = self.compile(node.left, scope, M.BOOL)
            right, rt = self.compile(node.right, scope, M.BOOL)
            self._want(node.left, lt, M.BOOL, f"`{_OP_WORD.get(op, op)}`")
            self._want(node.right, rt, M.BOOL, f"`{_OP_WORD.get(op, op)}`")
            return _fold(M.Binary(op, left, right)), M.BOOL
        if op in ("=", "!="):
            # An enumeration value takes the type of the other side: compile that side first.
            if self._is_bare_value(node.left, scope) and not self._is_bare_value(node.right, scope):
                right, rt = self.compile(node.right, scope, None)
                left, lt = self.compile(node.left, scope, rt)
            else:
                left, lt = self.compile(node.left, scope, None)
                right, rt = self.compile(node.right, scope, lt)
            if not lt.same_as(rt):
                self.error(f"cannot compare {_kind(lt)} with {_kind(rt)}", node.pos,
                           _enum_hint(lt, rt))
                raise _Bail
            return _fold(M.Binary(op, left, right)), M.BOOL
        left, lt = self.compile(node.left, scope, INT)
        right, rt = self.compile(node.right, scope, INT)
        self._want(node.left, lt, INT, f"`{op}`")
        self._want(node.right, rt, INT, f"`{op}`")
        if op in ("<", "<=", ">", ">="):
            return _fold(M.Binary(op, left, right)), M.BOOL
        if op in ("/", "%") and isinstance(right, M.Const) and right.value == 0:
            self.error("division by zero", node.right.pos)
            raise _Bail
        return _fold(M.Binary(op, left, right)), INT

    def _is_bare_value(self, node: S.Node, scope: _Scope) -> bool:
        if not (isinstance(node, S.Qualified) and node.machine is None and not node.name.indexes):
            return False
        ident = node.name.ident
        return (ident not in scope.env and ident not in scope.variables and ident not in self.consts
                and ident not in scope.ambiguous)

    def _compile_name(self, node: S.Qualified, scope: _Scope, expected: M.Type | None):
        if node.machine is not None:
            return self._compile_qualified_var(node, scope)
        ident = node.name.ident
        if not node.name.indexes:
            if ident in scope.env:
                return M.Const(scope.env[ident]), INT
            if ident in self.consts:
                return M.Const(self.consts[ident]), INT
        try:
            name = self.name_str(node.name, scope.env)
        except _Bail:
            raise
        var = scope.variables.get(name)
        if var is not None:
            return self._var_expr(var, scope), var.type
        if name in scope.ambiguous:
            owners = scope.ambiguous[name]
            self.error(f"`{name}` is ambiguous: it is a variable of {', '.join(owners[:4])}"
                       + ("…" if len(owners) > 4 else ""), node.pos,
                       f"qualify it: `{owners[0]}.{name}`")
            raise _Bail
        return self._enum_value(node, name, scope, expected)

    def _enum_value(self, node: S.Qualified, name: str, scope: _Scope, expected: M.Type | None):
        if isinstance(expected, M.EnumType):
            if name in expected.values:
                return M.Const(expected.encode(name)), expected
        candidates = [t for t in self.enum_types.values() if name in t.values]
        if isinstance(expected, M.EnumType) and candidates:
            self.error(f"`{name}` is not a value of the type {expected}", node.pos,
                       did_you_mean(name, expected.values) or f"the values are {expected}")
            raise _Bail
        if len(candidates) == 1 and not isinstance(expected, (M.RangeType, M.BoolType)):
            t = candidates[0]
            return M.Const(t.encode(name)), t
        if len(candidates) > 1:
            self.error(f"cannot tell which enumeration `{name}` belongs to", node.pos,
                       "compare it with a variable of the type you mean")
            raise _Bail
        known = [*scope.variables, *scope.env, *self.consts]
        if isinstance(expected, M.EnumType):
            known += list(expected.values)
            if scope.where == "initial value":
                self.error(f"initial value `{name}` is not in the type {expected}", node.pos,
                           did_you_mean(name, expected.values) or f"the values are {expected}")
                raise _Bail
        what = "variable" if scope.where != "property" else "variable or machine"
        self.error(f"unknown {what} `{name}` in {scope.where}", node.pos, did_you_mean(name, known)
                   or ("a guard sees only its own machine's variables; the other machines' state comes by "
                       "messages" if scope.where == "guard" else None))
        raise _Bail

    def _var_expr(self, var: M.Variable, scope: _Scope) -> M.Expr:
        if scope.slot_of is None:
            return M.Slot(list(scope.variables.values()).index(var))
        return M.Slot(scope.slot_of[id(var)])

    def _machine(self, name: S.Name, scope: _Scope) -> _Instance:
        if scope.machines is None:
            self.error("a guard sees only its own machine's variables", name.pos,
                       "other machines' state reaches a machine by messages")
            raise _Bail
        mname = self.name_str(name, scope.env)
        inst = scope.machines.get(mname)
        if inst is None or inst.machine is None:
            hint = did_you_mean(mname, scope.machines)
            if mname in self.instances:
                hint = f"`{mname}` is not part of this system"
            self.error(f"unknown machine `{mname}`", name.pos, hint)
            raise _Bail
        return inst

    def _compile_qualified_var(self, node: S.Qualified, scope: _Scope):
        inst = self._machine(node.machine, scope)  # type: ignore[arg-type]
        vname = self.name_str(node.name, scope.env)
        var = inst.variables.get(vname)
        if var is None:
            self.error(f"machine `{inst.name}` has no variable `{vname}`", node.name.pos,
                       did_you_mean(vname, inst.variables))
            raise _Bail
        return self._var_expr(var, scope), var.type

    def _compile_in_activity(self, node: S.InActivity, scope: _Scope):
        inst = self._machine(node.machine, scope)
        activity = inst.machine.activity  # type: ignore[union-attr]
        code = self._activity_code(inst, node.activity, scope.env)
        return M.Binary("=", self._var_expr(activity, scope), M.Const(code)), M.BOOL

    def _compile_quantifier(self, node: S.Quantifier, scope: _Scope):
        self._fresh_bound_name(node.var, scope.env, node.pos)
        values = self.const_range(node.range, scope.env)
        parts = []
        for v in values:
            inner = replace(scope, env={**scope.env, node.var: v})
            expr, t = self.compile(node.body, inner, M.BOOL)
            self._want(node.body, t, M.BOOL, f"`{node.kind}`")
            parts.append(expr)
        if node.kind == "count":
            return M.Count(tuple(parts)), INT
        op = "and" if node.kind == "forall" else "or"
        # A balanced tree, so that the interpreters' recursion stays shallow over wide ranges.
        level: list[M.Expr] = parts or [M.Const(1 if op == "and" else 0)]
        while len(level) > 1:
            paired = [_fold(M.Binary(op, a, b)) for a, b in zip(level[::2], level[1::2])]
            level = paired + ([level[-1]] if len(level) % 2 else [])
        return _fold(level[0]) if isinstance(level[0], M.Binary) else level[0], M.BOOL

    def _compile_count_family(self, node: S.CountFamily, scope: _Scope):
        if scope.families is None:
            self.error("`count` over a family is for properties", node.pos)
            raise _Bail
        members = scope.families.get(node.family)
        if not members:
            self.error(f"no family `{node.family}` in this system", node.pos,
                       did_you_mean(node.family, scope.families or {}))
            raise _Bail
        parts = []
        for inst in members:
            code = self._activity_code(inst, node.activity, scope.env)
            parts.append(M.Binary("=", self._var_expr(inst.machine.activity, scope), M.Const(code)))  # type: ignore[union-attr]
        return M.Count(tuple(parts)), INT

    # ================================================================ systems

    def _systems(self) -> dict[str, M.System]:
        decls = list(self.spec.systems)
        systems: dict[str, M.System] = {}
        if not decls:
            if not self.spec.machines:
                self.error("the file declares no machine", Pos(1, 1), "declare one: `esm NAME { … }`")
                return {}
            name = "main"
            parts = [inst for inst in self.instances.values()]
            systems[name] = self._system(name, parts, Pos())
            return systems
        for d in decls:
            if d.name in systems:
                self.error(f"system `{d.name}` is declared twice", d.pos)
                continue
            parts = self._system_parts(d)
            systems[d.name] = self._system(d.name, parts, d.pos)
        return systems

    def _system_parts(self, d: S.SystemDecl) -> list[_Instance]:
        parts: list[_Instance] = []
        for part in d.parts:
            try:
                names = self._part_names(part)
            except _Bail:
                continue
            for n in names:
                inst = self.instances.get(n)
                if inst is None:
                    self.error(f"unknown machine `{n}` in system `{d.name}`", part.pos,
                               did_you_mean(n, [*self.instances, *self.families]))
                    continue
                if inst in parts:
                    self.error(f"machine `{n}` appears twice in system `{d.name}`", part.pos,
                               "a machine appears in a system at most once")
                    continue
                parts.append(inst)
        return parts

    def _part_names(self, part: S.SystemPart) -> list[str]:
        if not part.indexes:
            if part.name in self.families:
                return [i.name for i in self.families[part.name]]
            return [part.name]
        return self.expand_decl_names(S.Name(part.name, part.indexes, part.pos), dict(self.consts))

    def _system(self, name: str, parts: list[_Instance], pos: Pos) -> M.System:
        parts = [p for p in parts if p.machine is not None]
        machines: list[M.Machine] = []
        slot = 0
        slot_of: dict[int, int] = {}
        for inst in parts:
            m = _relocated(inst.machine, slot)  # type: ignore[arg-type]
            for v_orig, v in zip(inst.variables.values(), m.variables):
                slot_of[id(v_orig)] = v.slot
            slot += len(m.variables)
            machines.append(m)
        system = M.System(name, machines, [], filename=self.spec.filename)
        self._channel_rules(system, parts)
        system.handshakes = self._handshakes(system)
        system.properties = self._properties(system, parts, slot_of)
        return system

    def _channel_rules(self, system: M.System, parts: list[_Instance]) -> None:
        senders: dict[str, list[M.Action]] = {}
        receivers: dict[str, list[M.Action]] = {}
        for m in system.machines:
            for a in m.actions:
                if a.op == "send":
                    senders.setdefault(a.channel, []).append(a)  # type: ignore[arg-type]
                elif a.op == "receive":
                    receivers.setdefault(a.channel, []).append(a)  # type: ignore[arg-type]
        for channel in sorted(set(senders) | set(receivers)):
            s_machines = _owners(senders.get(channel, []))
            r_machines = _owners(receivers.get(channel, []))
            for group, what in ((senders.get(channel, []), "sends"), (receivers.get(channel, []), "receives")):
                owners = _owners(group)
                if len(owners) > 1:
                    second = next(a for a in group if a.machine == owners[1])
                    self.error(f"channel `{channel}` has {what} in two machines, `{owners[0]}` and "
                               f"`{owners[1]}`", second.pos,
                               "a channel connects exactly two machines, in one direction")
            both = set(s_machines) & set(r_machines)
            for mname in both:
                a = next(x for x in receivers[channel] if x.machine == mname)
                self.error(f"machine `{mname}` both sends and receives on channel `{channel}`", a.pos,
                           "there is no internal communication: use another channel, to another machine")

    def _handshakes(self, system: M.System) -> list[M.Handshake]:
        sends = [a for m in system.machines for a in m.actions if a.op == "send"]
        receives = [a for m in system.machines for a in m.actions if a.op == "receive"]
        by_channel: dict[str, list[M.Action]] = {}
        for r in receives:
            by_channel.setdefault(r.channel, []).append(r)  # type: ignore[arg-type]
        variables = system.variables
        result = []
        matched: set[int] = set()
        for s in sends:
            for r in by_channel.get(s.channel, []):  # type: ignore[arg-type]
                if r.machine == s.machine:
                    continue
                if _matches(s, r, variables):
                    result.append(M.Handshake(s, r))
                    matched.update((id(s), id(r)))
        for s in sends:
            data_receives = [r for r in by_channel.get(s.channel, [])  # type: ignore[arg-type]
                             if r.target is not None and r.machine != s.machine]
            if id(s) not in matched and s.term is not None and data_receives:
                r = data_receives[0]
                self.error(f"type mismatch in message: `{s.op_text}` sends {_kind(s.term_type)}, but "
                           f"`{r.op_text}` in `{r.machine}` receives {_kind(variables[r.target].type)}",
                           s.pos, "a send matches a receive into a variable of the message's type")
                matched.add(id(s))
        for a in [*sends, *receives]:
            if id(a) not in matched:
                self.warning(_unmatched_message(a, system), a.pos,
                             "check the channel name and the message's label or type")
        return result

    def _properties(self, system: M.System, parts: list[_Instance], slot_of: dict[int, int]
                    ) -> list[M.Property]:
        visible: dict[str, M.Variable] = {}
        owners: dict[str, list[str]] = {}
        for inst in parts:
            for vname, var in inst.variables.items():
                owners.setdefault(vname, []).append(inst.name)
                visible[vname] = var
        ambiguous = {n: o for n, o in owners.items() if len(o) > 1}
        for n in ambiguous:
            visible.pop(n)
        families: dict[str, list[_Instance]] = {}
        for inst in parts:
            if inst.decl.params:
                families.setdefault(inst.decl.name, []).append(inst)
        scope = _Scope(dict(self.consts), visible, slot_of, {i.name: i for i in parts}, families,
                       ambiguous, "property")
        props: list[M.Property] = []
        names: set[str] = set()
        for p in self.spec.properties:
            if p.name in names:
                self.error(f"property `{p.name}` is declared twice", p.pos)
                continue
            names.add(p.name)
            try:
                props.append(self._property(p, scope))
            except _Bail:
                pass
        return props

    def _property(self, p: S.PropertyDecl, scope: _Scope) -> M.Property:
        f = p.formula
        negate = False
        if isinstance(f, S.Temporal) and f.op in ("always", "never"):
            negate = f.op == "never"
            body = f.args[0]
            if isinstance(body, S.Temporal) and body.op == "never" and not negate:
                body, negate = body.args[0], True
        elif isinstance(f, S.Temporal):
            self.error(f"`{f.op}` properties are not checked yet: only invariants, `always P` and "
                       "`never P` with P a state formula", f.pos,
                       "liveness (eventually, until, next) is planned; see docs/language.md")
            raise _Bail
        else:
            self.error("a property must say when it holds", f.pos, f"write `always {p.text}` for an invariant")
            raise _Bail
        if isinstance(body, S.Temporal):
            self.error(f"nested temporal operator `{body.op}` is not checked yet", body.pos,
                       "only invariants `always P` with P a state formula")
            raise _Bail
        expr, t = self.compile(body, scope, M.BOOL)
        self._want(body, t, M.BOOL, "a property")
        if negate:
            expr = _fold(M.Unary("not", expr))
        return M.Property(p.name, "invariant", expr, p.text, p.pos)


# ---------------------------------------------------------------- helpers

_OP_WORD = {"implies": "->"}


def _negative_index_hint(name: str) -> str | None:
    """`c[-1]` usually comes from `c[(i-1)%N]`: `%` truncates toward zero, as in C and Promela."""
    if "[-" in name or ", -" in name:
        return ("a negative index: `%` truncates toward zero (as in C), so `(i-1)%N` is -1 for"
                " i = 0; write `(i+N-1)%N`")
    return None


def _kind(t: M.Type) -> str:
    if isinstance(t, M.BoolType):
        return "a boolean"
    if isinstance(t, M.RangeType):
        return "an integer"
    return f"a value of {t}"


def _enum_hint(a: M.Type, b: M.Type) -> str | None:
    if isinstance(a, M.EnumType) and isinstance(b, M.EnumType):
        return "two enumerations are the same type only when they hold the same values"
    return None


def _fold(e: M.Expr) -> M.Expr:
    """Constant folding, so that guards like `[TRUE]` and expanded quantifiers stay small."""
    from .expr import EvalError, evaluate

    if isinstance(e, M.Unary) and isinstance(e.arg, M.Const):
        return M.Const(evaluate(e, ()))
    if isinstance(e, M.Binary):
        l, r = e.left, e.right
        if isinstance(l, M.Const) and isinstance(r, M.Const):
            try:
                return M.Const(evaluate(e, ()))
            except EvalError:
                return e
        if e.op == "and":
            if isinstance(l, M.Const):
                return r if l.value else M.Const(0)
            if isinstance(r, M.Const):
                return l if r.value else M.Const(0)
        if e.op == "or":
            if isinstance(l, M.Const):
                return M.Const(1) if l.value else r
            if isinstance(r, M.Const):
                return M.Const(1) if r.value else l
    return e


def _slots_in(e: M.Expr) -> set[int]:
    if isinstance(e, M.Slot):
        return {e.index}
    if isinstance(e, M.Unary):
        return _slots_in(e.arg)
    if isinstance(e, M.Binary):
        return _slots_in(e.left) | _slots_in(e.right)
    if isinstance(e, M.Count):
        return set().union(*(_slots_in(a) for a in e.args)) if e.args else set()
    return set()


def _shift(e: M.Expr, offset: int) -> M.Expr:
    if isinstance(e, M.Slot):
        return M.Slot(e.index + offset)
    if isinstance(e, M.Unary):
        return M.Unary(e.op, _shift(e.arg, offset))
    if isinstance(e, M.Binary):
        return M.Binary(e.op, _shift(e.left, offset), _shift(e.right, offset))
    if isinstance(e, M.Count):
        return M.Count(tuple(_shift(a, offset) for a in e.args))
    return e


def _relocated(m: M.Machine, offset: int) -> M.Machine:
    """A copy of machine `m` whose variables occupy slots offset, offset+1, … of a product state."""
    variables = [replace(v, slot=offset + i) for i, v in enumerate(m.variables)]
    actions = []
    for a in m.actions:
        actions.append(replace(
            a, guard=_shift(a.guard, offset),
            assignments=tuple((s + offset, _shift(e, offset)) for s, e in a.assignments),
            term=_shift(a.term, offset) if a.term is not None else None,
            target=a.target + offset if a.target is not None else None))
    return replace(m, activity=variables[0], data=variables[1:], actions=actions)


def _owners(actions: list[M.Action]) -> list[str]:
    seen: list[str] = []
    for a in actions:
        if a.machine not in seen:
            seen.append(a.machine)
    return seen


def _matches(send: M.Action, receive: M.Action, variables: list[M.Variable]) -> bool:
    if send.event is not None or receive.event is not None:
        return send.event is not None and send.event == receive.event
    target_type = variables[receive.target].type  # type: ignore[index]
    return send.term_type is not None and target_type.same_as(send.term_type)


def _unmatched_message(a: M.Action, system: M.System) -> str:
    verb = "send" if a.op == "send" else "receive"
    peer = "receive" if a.op == "send" else "send"
    return (f"{verb} `{a.op_text}` in `{a.machine}` can never happen: no {peer} on `{a.channel}` in "
            f"system `{system.name}` matches it")


def resolve(spec: S.SpecFile) -> dict[str, M.System]:
    """Check a parsed spec and build its systems; raises SpecError listing every error found."""
    return Resolver(spec).resolve()


def resolve_with_warnings(spec: S.SpecFile) -> tuple[dict[str, M.System], list]:
    """Like `resolve`, and also return the warnings."""
    r = Resolver(spec)
    systems = r.resolve()
    return systems, sorted(r.diag.warnings, key=lambda d: (d.pos.line, d.pos.column))
