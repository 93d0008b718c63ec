"""Expressions: type-checked and compiled to the IR of `esm.lang.model`, enumeration values resolved by context."""
from __future__ import annotations

from dataclasses import replace

from ...base.errors import Pos, did_you_mean
from .. import model as M
from .. import syntax as S
from ..evaluate import MAX_SHIFT, EvalError, evaluate
from ..limits import MAX_QUANTIFIED, MAX_VALUE_BITS
from .common import INT, _Bail, _Instance, _Scope


class Expressions:
    """Type checking and compilation of expressions; part of the Resolver."""

    def agree(self, want: M.Type, got: M.Type) -> bool:
        return want.same_as(got)

    def type_mismatch(self, node: S.Node, want: M.Type, got: M.Type, where: str,
                      var: M.Variable | None = None) -> None:
        """`node` has type `got` where `want` is needed (the type of `var`, when it is a variable's)."""
        self.type_conflict(var, f"type mismatch in {where}: expected {_kind(want)}, got {_kind(got)}",
                           getattr(node, "pos", Pos()), _declared_hint(var))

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
            self._want(node.arg, t, INT, "`~`" if node.op == "~" else "`-`")
            return self._folded_int(M.Unary("~" if node.op == "~" else "neg", arg), node), INT
        if isinstance(node, S.BinaryOp):
            return self._compile_binary(node, scope)
        if isinstance(node, S.InActivity):
            return self._compile_in_activity(node, scope)
        if isinstance(node, S.Quantifier):
            return self._compile_quantifier(node, scope)
        if isinstance(node, S.CountFamily):
            return self._compile_count_family(node, scope)
        if isinstance(node, S.QueueQuery):
            return self._compile_queue_query(node, scope)
        if isinstance(node, S.IfThenElse):
            return self._compile_if(node, scope, expected)
        if isinstance(node, S.Call):
            return self._compile_call(node, scope)
        if isinstance(node, S.Temporal):
            self.error(f"`{node.op}` is a temporal operator; it cannot appear inside a state formula",
                       node.pos, "temporal operators apply to whole formulas: `always P`")
            raise _Bail
        self.error("expected an expression", getattr(node, "pos", Pos()))
        raise _Bail

    def _compile_if(self, node: S.IfThenElse, scope: _Scope, expected: M.Type | None
                    ) -> tuple[M.Expr, M.Type]:
        """`if C then A else B`: both branches of one type (an enumeration value takes the other
        branch's type, or the type expected of the whole)."""
        cond, ct = self.compile(node.cond, scope, M.BOOL)
        self._want(node.cond, ct, M.BOOL, "the condition of `if`")
        if self._is_bare_value(node.then, scope) and not self._is_bare_value(node.other, scope):
            other, ot = self.compile(node.other, scope, expected)
            then, tt = self.compile(node.then, scope, expected or ot)
        else:
            then, tt = self.compile(node.then, scope, expected)
            other, ot = self.compile(node.other, scope, expected or tt)
        if not tt.same_as(ot):
            self.error(f"the branches of `if` have different types: {_kind(tt)} after `then`, "
                       f"{_kind(ot)} after `else`", node.pos,
                       "both branches of `if … then … else …` must have one type")
            raise _Bail
        expr = _fold(M.Cond(cond, then, other))
        if isinstance(tt, M.RangeType):
            return self._folded_int(expr, node), INT
        return expr, tt

    def _compile_call(self, node: S.Call, scope: _Scope) -> tuple[M.Expr, M.Type]:
        """`min(a, b)`, `max(a, b)`, `abs(a)`: integers."""
        args = []
        for arg in node.args:
            expr, t = self.compile(arg, scope, INT)
            self._want(arg, t, INT, f"`{node.function}`")
            args.append(expr)
        if node.function == "abs":
            return self._folded_int(M.Unary("abs", args[0]), node), INT
        return self._folded_int(M.Binary(node.function, args[0], args[1]), node), INT

    def _want(self, node: S.Node, got: M.Type, want: M.Type, what: str) -> None:
        if not want.same_as(got):
            # `&`, `|` and `~` are bitwise: on conditions, C's and SPIN's users mean the connectives
            hint = {"`&`": "write `and` / `or`", "`|`": "write `and` / `or`",
                    "`~`": "write `not`"}.get(what) if isinstance(got, M.BoolType) else None
            self.error(f"{what} needs {_kind(want)}, not {_kind(got)}", getattr(node, "pos", Pos()), hint)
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
                self._comparable_value(node, node.left, node.right, rt, scope)
                left, lt = self.compile(node.left, scope, rt)
            else:
                left, lt = self.compile(node.left, scope, None)
                self._comparable_value(node, node.right, node.left, lt, scope)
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
        if op in ("<<", ">>") and isinstance(right, M.Const) and not 0 <= right.value <= MAX_SHIFT:
            self.error(f"shift count {right.value} is outside 0..{MAX_SHIFT}", node.right.pos)
            raise _Bail
        return self._folded_int(M.Binary(op, left, right), node), INT

    def _folded_int(self, expr: M.Expr, node: S.Node) -> M.Expr:
        """`expr` folded; a folded constant must stay within the constants' limit, and the values
        of the rest within MAX_VALUE_BITS (so that a run never builds integers of a million digits)."""
        folded = _fold(expr)
        if isinstance(folded, M.Const):
            self.within_const_limit(folded.value, node)
            return folded
        bits = self._value_bits(folded)
        self._bits[id(folded)] = (folded, bits)
        if bits > MAX_VALUE_BITS:
            self.error(f"the values of this expression may need {bits:,} bits; at most "
                       f"{MAX_VALUE_BITS:,} are allowed", node.pos,
                       "each `*` adds the sizes of its operands (a variable counts as 63 bits): "
                       "multiply fewer variables")
            raise _Bail
        return folded

    def _value_bits(self, e: M.Expr) -> int:
        """An upper bound on the bit length of `e`'s values, every variable within ±2^62. The
        arithmetic below `e` was bounded when it was built (`_bits`), so this looks one level down."""
        known = self._bits.get(id(e))
        if known is not None and known[0] is e:
            return known[1]
        if isinstance(e, M.Const):
            return abs(e.value).bit_length()
        if isinstance(e, M.Slot):
            return 63
        if isinstance(e, M.Count):
            return len(e.args).bit_length()
        if isinstance(e, M.Select):
            return 63
        if isinstance(e, M.Cond):
            return max(self._value_bits(e.then), self._value_bits(e.other))
        if isinstance(e, M.Unary):
            return 1 if e.op == "not" else self._value_bits(e.arg) + (e.op == "~")  # ~(2^k - 1) = -2^k
        if isinstance(e, M.Binary) and e.op in ("+", "-", "*", "/", "%", "min", "max", "&", "|", "^",
                                                "<<", ">>"):
            left, right = self._value_bits(e.left), self._value_bits(e.right)
            return {"+": max(left, right) + 1, "-": max(left, right) + 1, "*": left + right,
                    "/": left, "%": min(left, right), "min": max(left, right),
                    "max": max(left, right), "&": max(left, right), "|": max(left, right),
                    "^": max(left, right), "<<": left + MAX_SHIFT, ">>": left}[e.op]
        return 1  # comparisons and connectives are 0 or 1

    def _comparable_value(self, node: S.BinaryOp, value: S.Node, known: S.Node, known_type: M.Type,
                          scope: _Scope) -> None:
        """Refuse `y = T_E` when `T_E` is an enumeration value and `y` is no enumeration: say so,
        rather than call `T_E` an unknown variable."""
        if isinstance(known_type, M.EnumType) or not self._is_bare_value(value, scope):
            return
        name = self.name_str(value.name, scope.env)  # type: ignore[union-attr]
        holders = [t for t in self.enum_types.values() if name in t.values]
        if not holders:
            return
        var = self._plain_variable(known, scope)
        who = f"`{var.name}`, {_kind(known_type)}," if var else _kind(known_type)
        self.type_conflict(var, f"cannot compare {who} with `{name}`, {_kind(holders[0])}", node.pos,
                           _declared_hint(var))
        raise _Bail

    def _plain_variable(self, node: S.Node, scope: _Scope) -> M.Variable | None:
        """The variable `node` names, when it is just a variable of the scope."""
        if isinstance(node, S.Qualified) and node.machine is None and not node.name.indexes:
            return scope.variables.get(node.name.ident)
        return None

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
        if self.runtime_indexed(node.name, scope):
            return self.select(node.name, scope.variables, scope, scope.ambiguous)
        if not node.name.indexes:
            if ident in scope.env:
                return M.Const(scope.env[ident]), INT
            if ident in self.consts:
                return M.Const(self.consts[ident]), INT
            if ident in self.refused_consts and ident not in scope.variables:
                raise _Bail  # its declaration has the error
        try:
            name = self.name_str(node.name, scope.env)
        except _Bail:
            raise
        var = scope.variables.get(name) or self.shared_variable(name)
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
        if isinstance(expected, (M.RangeType, M.BoolType)) and candidates:
            self.type_conflict(scope.subject, f"`{name}` is a value of {candidates[0]}, not "
                               f"{_kind(expected)}", node.pos, _declared_hint(scope.subject))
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
        owner = self._owner_elsewhere(name, scope)
        if owner is not None and scope.incomplete:
            raise _Bail  # a machine the system lost to an error: that error is the one to fix
        if owner is not None and scope.machines is None and scope.where != "initial value":
            self._foreign_variable(name, owner, node.pos, scope)
        what = "variable" if scope.where != "property" else "variable or machine"
        self.error(f"unknown {what} `{name}` in {scope.where}", node.pos, did_you_mean(name, known)
                   or ("a guard sees only its own machine's variables; the other machines' state comes by "
                       "messages" if scope.where == "guard" else None))
        raise _Bail

    def _owner_elsewhere(self, name: str, scope: _Scope) -> str | None:
        """The machine, other than the scope's own, that has a variable `name` (the first declared)."""
        if self._owners is None:  # built on the first error that needs it: every name is declared by then
            self._owners = {}
            for inst in self.instances.values():
                for vname in inst.variables:
                    self._owners.setdefault(vname, []).append(inst)
        return next((i.name for i in self._owners.get(name, []) if i.variables is not scope.variables),
                    None)

    def _foreign_variable(self, name: str, owner: str, pos: Pos, scope: _Scope) -> None:
        reader = "a guard" if scope.where == "guard" else "an action"
        self.error(f"`{name}` belongs to `{owner}`; {reader} may read only its own machine's "
                   "variables and shared ones", pos,
                   f"share it (`shared {name} : …` at top level, instead of `{owner}`'s `data`), or "
                   f"send it on a channel: `c!{name}` in `{owner}`, `c?v` into a data variable `v` here")
        raise _Bail

    def _var_expr(self, var: M.Variable, scope: _Scope) -> M.Expr:
        if scope.slot_of is None:
            if var.kind == "shared":
                return M.Slot(self.shared_slot(var))
            return M.Slot(self.local_slot(scope.variables, var))
        return M.Slot(scope.slot_of[id(var)])

    def _compile_queue_query(self, node: S.QueueQuery, scope: _Scope):
        length, fifo = self.queue_length(node.channel, scope.env)
        if scope.slot_of is not None:  # a property: the system's own slot for the length
            length = M.Slot(scope.slot_of[("queue", fifo.name)])  # type: ignore[index]
        if node.kind == "len":
            return length, M.RangeType(0, fifo.capacity)
        if node.kind == "empty":
            return M.Binary("=", length, M.Const(0)), M.BOOL
        return M.Binary("=", length, M.Const(fifo.capacity)), M.BOOL

    def local_slot(self, variables: dict[str, M.Variable], var: M.Variable) -> int:
        """The index of `var` among its machine's `variables` (the machine's own numbering). Kept
        in a map per machine: a list search per use was quadratic in a machine of 10,000 variables."""
        cached = self._local_slots.get(id(variables))
        if cached is None or cached[0] is not variables or len(cached[1]) != len(variables):
            cached = (variables, {id(v): i for i, v in enumerate(variables.values())})
            self._local_slots[id(variables)] = cached
        return cached[1][id(var)]

    def _machine(self, name: S.Name, scope: _Scope) -> _Instance:
        if scope.machines is None:
            self.error("a guard sees only its own machine's variables", name.pos,
                       "other machines' state reaches a machine by messages")
            raise _Bail
        mname = self.name_str(name, scope.env)
        inst = scope.machines.get(mname)
        if (inst is None or inst.machine is None) and scope.incomplete:
            raise _Bail  # the system lost a machine to an error: that error is the one to fix
        if inst is None or inst.machine is None:
            if mname in self.instances and scope.system:
                self._outside_system(mname, name.pos, scope)
            else:
                self.error(f"unknown machine `{mname}`", name.pos, did_you_mean(mname, scope.machines))
            raise _Bail
        return inst

    def _outside_system(self, machine: str, pos: Pos, scope: _Scope) -> None:
        """A property or an `end` names a machine that a system of the file lacks: say which, and
        where the machine is."""
        system = scope.system
        having = self.systems_with(machine)  # type: ignore[attr-defined]
        where = (f"`{machine}` is in {', '.join(f'`{s}`' for s in having)}, not in `{system}`; "
                 if having else "")
        if scope.where == "system end":
            hint = f"{where}an `end` inside a system's declaration names only that system's machines"
        else:
            hint = (f"{where}properties and top-level `end`s apply to every system of the file: add "
                    f"`{machine}` to `{system}`, or check the systems in separate files")
        self.error(f"unknown machine `{machine}` in system `{system}`", pos, hint)

    def _compile_qualified_var(self, node: S.Qualified, scope: _Scope):
        if scope.machines is None:  # a machine's own expression naming another machine's variable
            owner = self.instances.get(self.name_str(node.machine, scope.env))  # type: ignore[arg-type]
            vname = self.name_str(node.name, scope.env)
            if owner is not None and vname in owner.variables:
                self._foreign_variable(vname, owner.name, node.pos, scope)
        inst = self._machine(node.machine, scope)  # type: ignore[arg-type]
        if self.runtime_indexed(node.name, scope):
            return self.select(node.name, inst.variables, scope, {})
        vname = self.name_str(node.name, scope.env)
        var = inst.variables.get(vname)
        if var is None:
            self.error(f"machine `{inst.name}` has no variable `{vname}`", node.name.pos,
                       did_you_mean(vname, inst.variables))
            raise _Bail
        return self._var_expr(var, scope), var.type

    # -- run-time indexes (section 13): `y[k]` with k a variable

    def reads_variables(self, node: S.Node, scope: _Scope) -> bool:
        """Whether `node` reads any variable of `scope` (so is no constant)."""
        def is_array(ident: str) -> bool:  # asked rarely: only of an indexed name that is no variable
            return (ident in self.arrays(scope.variables) or ident in self.arrays(scope.ambiguous)
                    or ident in self.arrays(self.part2.shared))

        return _reads_variable(node, scope, is_array, self.part2.shared)

    def runtime_indexed(self, name: S.Name, scope: _Scope) -> bool:
        """Whether an index of `name` reads a variable (so is known only at run time)."""
        return any(self.reads_variables(i, scope) for i in name.indexes) if name.indexes else False

    def arrays(self, variables: dict) -> dict[str, dict[int, M.Variable]]:
        """The arrays among `variables` (a machine's, a system's, or names only): for each `y`
        with members `y[n]`, {n: member}. Kept per dict, as `local_slot` does: a scan per use was
        quadratic in a machine of 10,000 variables."""
        cache = self.__dict__.setdefault("_array_cache", {})
        cached = cache.get(id(variables))
        if cached is None or cached[0] is not variables or cached[1] != len(variables):
            found: dict[str, dict[int, M.Variable]] = {}
            for name, var in variables.items():
                ident, bracket, inner = name.partition("[")
                if bracket and inner.endswith("]") and inner[:-1].lstrip("-").isdigit():
                    found.setdefault(ident, {})[int(inner[:-1])] = var
            cached = cache[id(variables)] = (variables, len(variables), found)
        return cached[2]

    def select(self, name: S.Name, variables: dict[str, M.Variable], scope: _Scope,
               ambiguous: dict[str, list[str]]) -> tuple[M.Select, M.Type]:
        """`y[k]` over the members `y[lo]` … `y[hi]` among `variables`, all of one type and
        declared together; the index is checked against lo..hi at run time."""
        ident = name.ident
        if len(name.indexes) != 1:
            self.error(f"`{ident}[…]` has {len(name.indexes)} indexes and one of them is known only "
                       "at run time", name.pos, "run-time indexes are for one-dimensional arrays: "
                       "declare `data y[0..N] : …` and index it with one expression")
            raise _Bail
        members = self.arrays(variables).get(ident, {}) or self.arrays(self.part2.shared).get(ident, {})
        if not members and ident in self.arrays(ambiguous):
            owners = next(o for n, o in ambiguous.items() if n.startswith(ident + "["))
            self.error(f"`{ident}[…]` is ambiguous: it is an array of {', '.join(owners[:4])}",
                       name.pos, f"qualify it: `{owners[0]}.{ident}[…]`")
            raise _Bail
        if not members:
            what = "a variable that is not indexed" if ident in variables else "not an indexed variable"
            self.error(f"`{ident}` is {what}: it cannot take an index known only at run time",
                       name.pos, f"declare it indexed, `data {ident}[0..N] : …`, or index it with "
                       "constants and family indexes only")
            raise _Bail
        indexes = sorted(members)
        first = members[indexes[0]]
        if indexes != list(range(indexes[0], indexes[-1] + 1)) or any(
                members[i].type != first.type for i in indexes):
            self.error(f"the members of `{ident}[…]` are not one array: a run-time index needs "
                       "`{ident}[lo]` … `{ident}[hi]` declared together, of one type", name.pos,
                       f"declare them as one: `data {ident}[{indexes[0]}..{indexes[-1]}] : …`")
            raise _Bail
        index, t = self.compile(name.indexes[0], scope, INT)
        self._want(name.indexes[0], t, INT, "an index")
        slots = tuple(self._var_expr(members[i], scope) for i in indexes)
        shown = f"{first.machine}.{ident}" if first.machine else ident  # a shared array: its own name
        return M.Select(slots, indexes[0], index, shown), first.type  # type: ignore[arg-type]

    def _compile_in_activity(self, node: S.InActivity, scope: _Scope):
        if scope.machines is None:  # a machine's own guard or update reading a machine's activity
            return self._machine_reads_activity(node, scope)
        inst = self._machine(node.machine, scope)
        activity = inst.machine.activity  # type: ignore[union-attr]
        code = self._activity_code(inst, node.activity, scope.env)
        return M.Binary("=", self._var_expr(activity, scope), M.Const(code)), M.BOOL

    def _machine_reads_activity(self, node: S.InActivity, scope: _Scope):
        """`P@A` inside machine M: M's own activity, or P's, in M's local numbering
        (ACTIVITY_BASE + P's index among the file's machines), laid out by each system that has
        both (`activity_reads` says where, so a system without P can say so)."""
        mname = self.name_str(node.machine, scope.env)
        inst = self.instances.get(mname)
        if inst is None or not inst.decl.activities or mname in self.refused_machines:
            if mname in self.refused_machines:
                raise _Bail  # its declaration has the error
            self.error(f"unknown machine `{mname}`", node.machine.pos, did_you_mean(mname, self.instances))
            raise _Bail
        code = self._activity_code(inst, node.activity, scope.env)
        reader = self.instances[next(iter(scope.variables.values())).machine]
        if inst is reader:
            return M.Binary("=", M.Slot(0), M.Const(code)), M.BOOL
        reader.activity_reads.setdefault(mname, node.pos)
        return M.Binary("=", M.Slot(M.ACTIVITY_BASE + list(self.instances).index(mname)), M.Const(code)), M.BOOL

    def _compile_quantifier(self, node: S.Quantifier, scope: _Scope):
        self._fresh_bound_name(node.var, scope.env, node.pos)
        values = self.const_range(node.range, scope.env, empty_ok=True)
        weight = self.reserve_quantified(len(values), scope.weight, node)
        parts = []
        for v in values:
            inner = replace(scope, env={**scope.env, node.var: v}, weight=weight)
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

    def reserve_quantified(self, members: int, weight: int, node: S.Quantifier) -> int:
        """Account for a quantifier of `members` members expanded `weight` times (once per value
        of its enclosing quantifiers); refuse beyond MAX_QUANTIFIED, before expanding anything.
        Returns the weight of its body."""
        total = weight * members
        if total > MAX_QUANTIFIED:
            self.error(f"nested quantifiers expand to {total:,} instances of this body; at most "
                       f"{MAX_QUANTIFIED:,} can be expanded", node.pos,
                       "nested quantifiers multiply: use smaller ranges, or fewer levels")
            raise _Bail
        if self._quantified > MAX_QUANTIFIED:
            raise _Bail  # already refused, at the quantifier that crossed the limit
        self._quantified += members
        if self._quantified > MAX_QUANTIFIED:
            self.error(f"the quantifiers of this file expand to more than {MAX_QUANTIFIED:,} "
                       "instances of their bodies", node.pos,
                       "every `forall`, `exists` and `count(i in …)` expands each member; use "
                       "smaller ranges")
            raise _Bail
        return total

    def _compile_count_family(self, node: S.CountFamily, scope: _Scope):
        if scope.families is None:
            self.error("`count` over a family is for properties", node.pos)
            raise _Bail
        members = scope.families.get(node.family)
        if not members and (scope.incomplete or node.family in self.refused_machines):
            raise _Bail  # the family was refused, with its own error
        if not members:
            self.error(f"no family `{node.family}` in this system", node.pos,
                       did_you_mean(node.family, scope.families or {}))
            raise _Bail
        parts = []
        for inst in members:
            code = self._activity_code(inst, node.activity, scope.env)
            parts.append(M.Binary("=", self._var_expr(inst.machine.activity, scope), M.Const(code)))  # type: ignore[union-attr]
        return M.Count(tuple(parts)), INT


_OP_WORD = {"implies": "->"}


def _reads_variable(node, scope: _Scope, is_array, shared=()) -> bool:
    """Whether the syntax `node` names a variable of `scope`, a `shared` one (or any qualified
    `M.v`); `is_array(y)` says whether `y[…]` are variables of it."""
    if isinstance(node, S.Qualified):
        if node.machine is not None:
            return True
        ident = node.name.ident
        if ident in scope.env or ident in scope.variables or ident in scope.ambiguous or ident in shared:
            return ident not in scope.env
        if node.name.indexes and is_array(ident):
            return True  # a member of an array, `y[0]`, is a variable too
        return any(_reads_variable(i, scope, is_array, shared) for i in node.name.indexes)
    if isinstance(node, (S.Quantifier, S.CountFamily, S.InActivity)):
        return True
    fields = getattr(node, "__dataclass_fields__", None)
    if fields is None or isinstance(node, (S.Name, S.IntLit, S.BoolLit)):
        return False
    return any(_reads_variable(c, scope, is_array, shared) for f in fields if f != "pos"
               for c in (getattr(node, f) if isinstance(getattr(node, f), list) else (getattr(node, f),))
               if hasattr(c, "__dataclass_fields__"))


def _kind(t: M.Type) -> str:
    if isinstance(t, M.BoolType):
        return "a boolean"
    if isinstance(t, M.RangeType):
        return "an integer"
    return f"a value of {t}"


def _declared_hint(var: M.Variable | None) -> str | None:
    if var is None:
        return None
    return f"`{var.name}` is declared `{var.type}` on line {var.pos.line}" if var.pos else None


def _enum_hint(a: M.Type, b: M.Type) -> str | None:
    if isinstance(a, M.EnumType) and isinstance(b, M.EnumType):
        return "two enumerations are the same type only when they hold the same values"
    return None


def _fold(e: M.Expr) -> M.Expr:
    """Constant folding, so that guards like `[TRUE]` and expanded quantifiers stay small."""
    if isinstance(e, M.Unary) and isinstance(e.arg, M.Const):
        return M.Const(evaluate(e, ()))
    if isinstance(e, M.Cond) and isinstance(e.cond, M.Const):
        return e.then if e.cond.value else e.other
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
    return M.slots_read(e)
