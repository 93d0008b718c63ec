"""Machines: families expanded, variables typed, actions checked (the static rules of section 5)."""
from __future__ import annotations

import itertools
from dataclasses import replace

from ...base.errors import Pos, did_you_mean
from .. import model as M
from .. import syntax as S
from ..evaluate import EvalError, compile_expr
from ..limits import MAX_ACTIONS, MAX_EXPANSION, MAX_FAMILY, MAX_MACHINES
from ..unparse import as_written, unparse
from .common import _Bail, _Instance, _negative_index_hint, _Scope
from .expressions import _slots_in


class Machines:
    """Machine instances, their variables and their actions; part of the Resolver."""

    def _expand_machines(self) -> None:
        for decl in self.spec.machines:
            if decl.name in self.families or decl.name in self.instances:
                self.error(f"machine `{decl.name}` is declared twice", decl.name_pos)
                continue
            try:
                members = self._family_members(decl)
            except _Bail:
                self.refused_machines.add(decl.name)
                continue
            if len(self.instances) + len(members) > MAX_MACHINES:
                self.error(f"more than {MAX_MACHINES:,} machines once families are expanded "
                           f"(`{decl.name}` adds {len(members):,} to {len(self.instances):,})", decl.pos,
                           "a product of so many machines cannot be explored; model fewer")
                self.refused_machines.update(d.name for d in self.spec.machines[
                    self.spec.machines.index(decl):])
                return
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
        for p in decl.params:
            lo, hi = self.const_int(p.range.lo, dict(self.consts)), self.const_int(p.range.hi, dict(self.consts))
            if hi < lo:
                self.error(f"family `{decl.name}` has no members: `{p.name}` ranges over {lo}..{hi}",
                           p.range.pos, "a family has at least one member; for none, leave the family "
                           "out of the system")
                raise _Bail
        ranges = [self.const_range(p.range, dict(self.consts), MAX_FAMILY) for p in decl.params]
        names = [p.name for p in decl.params]
        combos = list(itertools.islice(itertools.product(*ranges), MAX_FAMILY + 1))
        if len(combos) > MAX_FAMILY:
            self.error(f"family `{decl.name}` has more than {MAX_FAMILY} members", decl.pos)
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
        given = self._tipo_types(decl)
        for vdecl in [decl.activities[0], *decl.data]:
            names: list[str] = []
            try:
                names = ([vdecl.name] if isinstance(vdecl.name, str)
                         else self.expand_decl_names(vdecl.name, inst.env))
                texpr = vdecl.type or given.get(_ident(vdecl))
                if texpr is None:
                    self._no_type(vdecl)
                vtype, declared = self.type_of(texpr, inst.env)
            except _Bail:
                for n in names:
                    inst.variables.pop(n, None)
                continue
            if vdecl.kind == "activity" and not isinstance(vtype, M.EnumType):
                self.error("an activity variable needs an enumeration type, its activities",
                           texpr.pos, "write `activity x : {A, B, C} = A`")
                continue
            for vname, initial in zip(names, self.member_initials(vdecl, len(names))):
                var = inst.variables.get(vname)
                if var is None:
                    continue
                var.type = vtype
                var.init = self._initial_value(initial, var, declared, inst)

    def _tipo_types(self, decl: S.EsmDecl) -> dict[str, S.TypeExpr]:
        """The types the paper's `tipo(x) = …` gives the variables of `decl` declared without one."""
        variables = {_ident(v): v for v in [*decl.activities, *decl.data]}
        given: dict[str, S.TypeExpr] = {}
        for t in decl.var_types:
            var = variables.get(t.var)
            if var is None:
                self.error(f"machine `{decl.name}` has no variable `{t.var}`", t.var_pos,
                           did_you_mean(t.var, variables) or
                           f"declare it first: `activity {t.var}` or `data {t.var}`")
            elif var.type is not None:
                self.error(f"`{t.var}` already has a type, given where it is declared", t.pos,
                           f"remove this `tipo({t.var}) = …`, or the type after `{t.var} :`")
            elif t.var in given:
                self.error(f"`tipo({t.var})` is given twice", t.pos)
            else:
                given[t.var] = t.type
        return given

    def _no_type(self, vdecl: S.VarDecl) -> None:
        name = _ident(vdecl)
        self.error(f"variable `{name}` has no type", vdecl.pos,
                   f"write `{vdecl.kind} {name} : {{A, B}}`, or the paper's `tipo({name}) = {{A, B}}`")
        raise _Bail

    def _initial_value(self, initial: S.Node | None, var: M.Variable, declared: list[str] | None,
                       inst: _Instance) -> int:
        vtype = var.type
        if initial is None:
            # Documented choice: an omitted initial value is the type's first value as written.
            if declared is not None:
                return vtype.encode(declared[0])  # type: ignore[arg-type]
            return vtype.lo
        scope = _Scope(dict(inst.env), {}, where="initial value", subject=var)
        try:
            expr, etype = self.compile(initial, scope, vtype)
        except _Bail:
            return vtype.lo
        if not self.agree(vtype, etype):
            self.type_mismatch(initial, vtype, etype, "initial value", var)
            return vtype.lo
        if not isinstance(expr, M.Const):
            self.error("an initial value must be a constant", initial.pos)
            return vtype.lo
        if not vtype.lo <= expr.value <= vtype.hi:
            if vtype in self.clamped_types:
                return vtype.lo  # the type's own error is the root
            self.error(f"initial value {expr.value} is outside the type {vtype}", initial.pos)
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
            except _Absent:
                continue  # a guard over indexes is false for this member: no such action
            except _Bail:
                inst.broken = True
        data = [v for v in inst.variables.values() if v is not activity]
        inst.machine = M.Machine(inst.name, activity, data, list(inst.channels), list(inst.events),
                                 actions, decl.name if decl.params else None, inst.index, decl.pos)
        variables = list(inst.variables.values())
        initial = [v.init for v in variables]
        for a in actions:
            self._warn_never_enabled(inst, a, variables, initial)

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

    def _flatten_actions(self, items, env: dict[str, int], weight: int = 1):
        """The basic actions of `items`, `for` loops expanded; `weight` is how many times the
        enclosing loops repeat `items`, so that nested loops are refused before they run."""
        for item in items:
            if isinstance(item, S.ForActions):
                try:
                    self._fresh_bound_name(item.var, env, item.pos)
                    values = self.const_range(item.range, env, empty_ok=True)
                except _Bail:
                    continue
                if weight * len(values) > MAX_ACTIONS:
                    self.error(f"nested `for` loops repeat this one {weight * len(values):,} times; "
                               f"at most {MAX_ACTIONS:,} basic actions can be expanded", item.pos,
                               "nested `for` loops multiply; use fewer or smaller ranges")
                    continue
                for v in values:
                    yield from self._flatten_actions(item.body, {**env, item.var: v},
                                                     weight * len(values))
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
        if guard_node is not None and self._folded_false(guard_node, scope):
            raise _Absent
        guard: M.Expr = M.TRUE
        if guard_node is not None:
            guard, gtype = self.compile(guard_node, scope, M.BOOL)
            if not isinstance(gtype, M.BoolType):
                self.error(f"a guard must be true or false, not of type {gtype}", guard_node.pos,
                           "compare it: `[y = V]`")
        action = M.Action(inst.name, index, source, dest, guard, pos=a.pos)
        if a.within is not None:
            self.action_bounds(a.within, env, action)  # type: ignore[attr-defined]
        if op is not None:
            self._operation(inst, op, env, replace(scope, where="action"), action)
        if a.updates:
            assigned = {self.name_str(t, env) for t, _, _ in (op.assignments if op is not None else [])}
            action.assignments = action.assignments + self._updates(
                inst, a.updates, env, replace(scope, where="update"), assigned)
            if action.op == "none":
                action.op = "assign"  # a local step that writes variables
        if guard_node is not None and self._folded_true(guard_node, guard, scope):
            guard_node = None  # `[i = 0]` for this member: the action as if unguarded
        action.guard_text = self._as_written(guard_node, env) if guard_node is not None else ""
        action.op_text = self._as_written(op, env) if op is not None else ""
        action.update_text = self._updates_text(a.updates, env)
        activity = inst.variables[inst.decl.activities[0].name]  # type: ignore[index]
        guard_part = f"[{action.guard_text}] " if action.guard_text else ""
        tail = f"{guard_part}{action.op_text}".strip()
        action.text = (f"{activity.show(source)} -> {activity.show(dest)}" + (f" : {tail}" if tail else ""))
        return action

    def _folded_false(self, guard: S.Node, scope: _Scope) -> bool:
        """Whether a conjunct of `guard` that reads no variable but a family index or a `for`
        variable is false (section 13): then the action does not exist for this member. Only
        such conjuncts are folded; a guard of constants alone (`[FALSE]`) keeps its warning."""
        bound = {k for k in scope.env if k not in self.consts}
        for conjunct in _conjuncts(guard):
            if not _names_in(conjunct) & bound or self.reads_variables(conjunct, scope):
                continue
            expr, _ = self.compile(conjunct, scope, M.BOOL)
            if isinstance(expr, M.Const) and not expr.value:
                return True
        return False

    def _folded_true(self, node: S.Node, guard: M.Expr, scope: _Scope) -> bool:
        """Whether a guard over indexes alone (no variable) folded to true for this member."""
        bound = {k for k in scope.env if k not in self.consts}
        return (guard == M.TRUE and bool(_names_in(node) & bound)
                and not self.reads_variables(node, scope))

    def _as_written(self, node, env: dict[str, int]) -> str:
        """A guard or operation for reports and diagrams, as written (see `unparse.as_written`)."""
        lines = getattr(self, "_source_lines", None)
        if lines is None:
            lines = self._source_lines = self.spec.source.split("\n")
        return as_written(node, env, lines, {k for k in env if k not in self.consts})

    def _updates_text(self, items, env: dict[str, int]) -> str:
        """An update block's items as written, for diagrams: `y := e, for k in 0..2 { z[k] := 0 }`."""
        parts = []
        for item in items:
            if isinstance(item, S.ForUpdates):
                parts.append(f"for {item.var} in {self._as_written(item.range, env)} "
                             f"{{ {self._updates_text(item.body, env)} }}")
            else:
                target, value, _ = item
                parts.append(f"{unparse(target, env)} := {self._as_written(value, env)}")
        return ", ".join(parts)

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
            action.assignments = self._updates(inst, op.assignments, env, scope)
            return
        action.channel = self._channel(inst, op.channel, env)  # type: ignore[arg-type]
        fields = [self._send_field(inst, node, env, scope) if op.kind == "send"
                  else self._receive_field(inst, op, node, env, scope) for node in op.fields]
        action.fields = tuple(fields)
        if len(fields) == 1:  # the single-field attributes of part one
            f = fields[0]
            action.event = f.label
            if op.kind == "send" and f.kind == "value":
                action.term, action.term_type = f.expr, f.type
            if f.kind == "target" and isinstance(f.target, int):  # `c?buf[n]` keeps it in `fields`
                action.target = f.target

    def _updates(self, inst: _Instance, items, env: dict[str, int], scope: _Scope,
                 assigned: set[str] | None = None) -> tuple[tuple[int, M.Expr], ...]:
        """Assignments `y := e` (or the paper's `alpha[y : e]`) to data or shared variables; a
        variable assigned twice in one action is an error (section 10)."""
        out: list = []
        targets: set[str] = set() if assigned is None else assigned
        for item in items:
            if isinstance(item, S.ForUpdates):
                out += self._loop_updates(inst, item, env, scope, targets)
                continue
            target_name, value, pos = item
            if self.runtime_indexed(target_name, scope):  # `y[k] := e`: the member chosen at run time
                out.append(self._indexed_assignment(inst, target_name, value, scope))
                continue
            tname = self.name_str(target_name, env)
            var = inst.variables.get(tname) or self.shared_variable(tname)
            if var is None or var.kind not in ("data", "shared"):
                self.error(f"`{tname}` is not a data variable of `{inst.name}` nor a shared variable", pos,
                           did_you_mean(tname, [v.name for v in inst.variables.values() if v.kind == "data"]
                                        + list(self.part2.shared))
                           or ("the activity changes by the action's destination, not by assignment"
                               if var is not None else None))
                continue
            if tname in targets:
                self.error(f"`{tname}` is assigned twice in one action", pos,
                           "the updates of a step are made together: assign each variable once")
            targets.add(tname)
            expr, etype = self.compile(value, replace(scope, subject=var), var.type)
            if not self.agree(var.type, etype):
                self.type_mismatch(value, var.type, etype, f"assignment to `{tname}`", var)
            out.append((self._slot_of_target(inst, var), expr))
        return tuple(out)

    def _loop_updates(self, inst: _Instance, loop: S.ForUpdates, env: dict[str, int], scope: _Scope,
                      targets: set[str]) -> list:
        """`for k in LO..HI { … }` in an update block: its updates once for each value of `k`
        (an empty range: none). Nested loops multiply, and are refused past MAX_EXPANSION."""
        try:
            self._fresh_bound_name(loop.var, env, loop.pos)
            values = self.const_range(loop.range, env, empty_ok=True)
        except _Bail:
            return []
        if scope.weight * len(values) > MAX_EXPANSION:
            self.error(f"nested `for` loops repeat these updates {scope.weight * len(values):,} times; "
                       f"at most {MAX_EXPANSION:,} can be expanded", loop.pos,
                       "nested `for` loops multiply; use fewer or smaller ranges")
            return []
        out: list = []
        for v in values:
            inner = {**env, loop.var: v}
            out += self._updates(inst, loop.body, inner, replace(scope, env={**scope.env, loop.var: v},
                                 weight=scope.weight * len(values)), targets)
        return out

    def _slot_of_target(self, inst: _Instance, var: M.Variable) -> int:
        return self.shared_slot(var) if var.kind == "shared" else self._local_slot(inst, var)

    def _send_field(self, inst: _Instance, msg: S.Node, env: dict[str, int], scope: _Scope) -> M.Field:
        if isinstance(msg, S.Qualified) and msg.machine is None and not self.runtime_indexed(msg.name, scope):
            name = self.name_str(msg.name, env)
            is_var = name in inst.variables or self.shared_variable(name) is not None
            if not is_var and (name in inst.events or name in self.part2.syncs):
                return M.Field("label", label=name)
            if not is_var and self._undeclared_event_like(inst, msg, env, scope):
                return M.Field("label", label=self._event(inst, msg.name, env))
        expr, etype = self.compile(msg, scope, None)
        return M.Field("value", expr=expr, type=etype)

    def _receive_field(self, inst: _Instance, op: S.Operation, node: S.Node, env: dict[str, int],
                       scope: _Scope) -> M.Field:
        """A variable takes the value; an event label is a command; any other constant (a number,
        an enumeration value, a constant expression) must equal the value received. A member
        chosen at run time (`c?buf[n]`) is chosen in the state before the step, as an update's."""
        if isinstance(node, S.Qualified) and node.machine is None and self.runtime_indexed(node.name, scope):
            select, vtype = self._runtime_member(inst, node.name, scope)
            return M.Field("target", type=vtype, target=select)
        if isinstance(node, S.Qualified) and node.machine is None:
            name = self.name_str(node.name, env)
            var = inst.variables.get(name) or self.shared_variable(name)
            if var is not None:
                if var.kind not in ("data", "shared"):
                    self.error(f"cannot receive into the activity variable `{name}`", node.pos,
                               "receive into a data variable, or an event label")
                    raise _Bail
                return M.Field("target", type=var.type, target=self._slot_of_target(inst, var))
            if name in inst.events or name in self.part2.syncs:
                return M.Field("label", label=name)
            if self._undeclared_event_like(inst, node, env, scope):
                return M.Field("label", label=self._event(inst, node.name, env))
        expr, etype = self.compile(node, replace(scope, where="receive field"), None)
        if not isinstance(expr, M.Const):
            self.error("a receive field is a variable that takes the value, or a constant the "
                       "value must equal", node.pos,
                       "receive into a data variable and test it in the next action's guard")
            raise _Bail
        return M.Field("match", expr=expr, type=etype)

    def _indexed_assignment(self, inst: _Instance, target: S.Name, value: S.Node, scope: _Scope
                            ) -> tuple[M.Select, M.Expr]:
        """`alpha[y[k] : e]`: the member written is chosen by k, in the state before the step."""
        select, vtype = self._runtime_member(inst, target, scope)
        first = select.slots[0]  # the machine's own numbering, or a shared variable's
        var = (list(self.part2.shared.values())[first - M.SHARED_BASE] if first >= M.SHARED_BASE
               else list(inst.variables.values())[first])
        expr, etype = self.compile(value, replace(scope, subject=var), vtype)
        if not self.agree(vtype, etype):
            self.type_mismatch(value, vtype, etype, f"assignment to `{target.ident}[…]`", var)
        return select, expr


    def _runtime_member(self, inst: _Instance, target: S.Name, scope: _Scope) -> tuple[M.Select, M.Type]:
        """The member of a data or shared array that an index known at run time writes."""
        select, vtype = self.select(target, inst.variables, scope, {})
        first = select.slots[0]
        var = (list(self.part2.shared.values())[first - M.SHARED_BASE] if first >= M.SHARED_BASE
               else list(inst.variables.values())[first])
        if var.kind not in ("data", "shared"):
            self.error(f"`{target.ident}` is not a data variable of `{inst.name}`", target.pos)
            raise _Bail
        return select, vtype

    def _undeclared_event_like(self, inst: _Instance, msg: S.Qualified, env, scope) -> bool:
        """A bare name sent that is neither a variable, a constant nor an enumeration value is
        taken for an (undeclared) event label, so the error says so."""
        name = self.name_str(msg.name, env)
        return (name not in env and name not in self.consts and name not in scope.variables
                and not any(name in t.values for t in self.enum_types.values()))

    def _event(self, inst: _Instance, label: S.Name, env: dict[str, int]) -> str:
        name = self.name_str(label, env)
        if name in self.part2.syncs:  # declared at top level with `sync`
            return name
        return self._declared(inst, label, env, inst.events, "event", "events")

    def _channel(self, inst: _Instance, channel: S.Name, env: dict[str, int]) -> str:
        name = self.name_str(channel, env)
        if self.top_level_channel(name):  # a `channel … : fifo` or `broadcast` declaration
            return name
        return self._declared(inst, channel, env, inst.channels, "channel", "channels")

    def _declared(self, inst: _Instance, name_node: S.Name, env: dict[str, int], declared: dict,
                  what: str, keyword: str) -> str:
        """The name of an event or channel as used, which the machine must declare."""
        name = self.name_str(name_node, env)
        if name not in declared:
            self.error(f"unknown {what} `{name}` in `{inst.name}`", name_node.pos,
                       _negative_index_hint(name) or did_you_mean(name, declared)
                       or f"declare it: `{keyword} …, {name}`")
            raise _Bail
        return name

    def _local_slot(self, inst: _Instance, var: M.Variable) -> int:
        return self.local_slot(inst.variables, var)

    # ---------------------------------------------------------------- warnings on actions

    def _warn_never_enabled(self, inst: _Instance, action: M.Action, variables: list[M.Variable],
                            initial: list[int]) -> None:
        """Warn when no values of the machine's own variables make the guard true."""
        if isinstance(action.guard, M.Const):
            if not action.guard.value:
                self.warning(f"action `{action.text}` can never be enabled: its guard is false",
                             action.pos)
            return
        used = sorted(_slots_in(action.guard))
        if any(i >= M.SHARED_BASE for i in used):
            return  # shared variables and queues can hold anything the system makes of them
        sizes = [1 if i == 0 else variables[i].type.size for i in used]
        total = 1
        for s in sizes:
            total *= s
        if total > 4096:
            return  # too many valuations to enumerate; stay silent rather than guess
        fn = compile_expr(action.guard)
        state = list(initial)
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


class _Absent(Exception):
    """An action that a family member does not have: a guard over its indexes is false."""


def _conjuncts(node: S.Node) -> list[S.Node]:
    """The operands of a chain of `and`s."""
    if isinstance(node, S.BinaryOp) and node.op == "and":
        return _conjuncts(node.left) + _conjuncts(node.right)
    return [node]


def _names_in(node) -> set[str]:
    """The identifiers a syntax node mentions unqualified."""
    if isinstance(node, S.Qualified):
        found = {node.name.ident} if node.machine is None else set()
        return found.union(*(_names_in(i) for i in node.name.indexes))
    fields = getattr(node, "__dataclass_fields__", None)
    if fields is None:
        return set()
    found: set[str] = set()
    for f in fields:
        if f == "pos":
            continue
        value = getattr(node, f)
        for child in value if isinstance(value, list) else (value,):
            if hasattr(child, "__dataclass_fields__"):
                found |= _names_in(child)
    return found


def _ident(vdecl: S.VarDecl) -> str:
    """The declared name of a variable, without its indexes."""
    return vdecl.name if isinstance(vdecl.name, str) else vdecl.name.ident
