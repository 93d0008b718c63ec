"""Constant expressions, indexed names (`c[i+1]` → `c[3]`) and types."""
from __future__ import annotations

import itertools

from ...base.errors import Pos, did_you_mean
from .. import model as M
from .. import syntax as S
from ..evaluate import _BINARY, EvalError, _div, _mod
from ..limits import MAX_CONST, MAX_CONST_BITS, MAX_EXPANSION, MAX_INT, MAX_NAMES
from ..unparse import unparse
from .common import _Bail


class Names:
    """Constants, ranges, indexed names and types; part of the Resolver."""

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
            if ident in self.refused_consts:
                raise _Bail  # its declaration has the error
            self.error(f"`{ident}` is not a constant", node.pos,
                       did_you_mean(ident, [*env, *self.consts]) or
                       "indexes and bounds are built from numbers, constants and family indexes")
            raise _Bail
        if isinstance(node, S.UnaryOp) and node.op in ("neg", "~"):
            value = self.const_int(node.arg, env)
            return -value if node.op == "neg" else ~value
        if isinstance(node, S.BinaryOp) and node.op in ("&", "|", "^", "<<", ">>"):
            a, b = self.const_int(node.left, env), self.const_int(node.right, env)
            try:
                return self.within_const_limit(_BINARY[node.op](a, b), node)
            except EvalError as exc:  # a shift count outside 0..63
                self.error(f"{exc} in a constant expression", node.pos)
                raise _Bail from None
        if isinstance(node, S.BinaryOp) and node.op in "+-*/%":
            a, b = self.const_int(node.left, env), self.const_int(node.right, env)
            if node.op in "/%" and b == 0:
                self.error("division by zero in a constant expression", node.pos)
                raise _Bail
            return self.within_const_limit({"+": a + b, "-": a - b, "*": a * b,
                                            "/": _div(a, b) if b else 0,
                                            "%": _mod(a, b) if b else 0}[node.op], node)
        if isinstance(node, S.Call):  # `c[max(i - 1, 0)]`
            args = [self.const_int(a, env) for a in node.args]
            return abs(args[0]) if node.function == "abs" else (min if node.function == "min" else max)(args)
        if isinstance(node, S.IfThenElse):
            return self.const_int(node.then if self.const_condition(node.cond, env) else node.other, env)
        self.error("expected a constant number here", getattr(node, "pos", Pos()))
        raise _Bail

    def const_condition(self, node: S.Node, env: dict[str, int]) -> bool:
        """A constant condition (of a constant `if`): comparisons, `and`, `or`, `not`."""
        if isinstance(node, S.BoolLit):
            return node.value
        if isinstance(node, S.UnaryOp) and node.op == "not":
            return not self.const_condition(node.arg, env)
        if isinstance(node, S.BinaryOp) and node.op in ("and", "or", "implies"):
            a, b = self.const_condition(node.left, env), self.const_condition(node.right, env)
            return {"and": a and b, "or": a or b, "implies": not a or b}[node.op]
        if isinstance(node, S.BinaryOp) and node.op in ("=", "!=", "<", "<=", ">", ">="):
            a, b = self.const_int(node.left, env), self.const_int(node.right, env)
            return {"=": a == b, "!=": a != b, "<": a < b, "<=": a <= b, ">": a > b, ">=": a >= b}[node.op]
        self.error("expected a constant condition here", getattr(node, "pos", Pos()))
        raise _Bail

    def within_const_limit(self, value: int, node: S.Node) -> int:
        """`value`, the result of `node`, unless it is beyond ±MAX_CONST: then an error there.
        Checked at every operation, so that squaring a constant forty times stops at the eighth."""
        if -MAX_CONST <= value <= MAX_CONST:
            return value
        self.error(f"this constant is beyond ±2^{MAX_CONST_BITS}", getattr(node, "pos", Pos()),
                   f"constants are exact integers within ±2^{MAX_CONST_BITS} (78 digits); no variable "
                   "can hold more (types lie within ±2^62): is something multiplied once too often?")
        raise _Bail

    def const_range(self, rng: S.Range, env: dict[str, int], limit: int | None = MAX_EXPANSION,
                    empty_ok: bool = False) -> range:
        """The values of a constant range. `empty_ok` (a `for` loop, a quantifier): LO > HI is
        empty, no error (section 13), so that `for j in 0..N-1` expands to nothing for N = 0."""
        lo, hi = self.const_int(rng.lo, env), self.const_int(rng.hi, env)
        if hi < lo and empty_ok:
            return range(0)
        if hi < lo:
            self.error(f"empty range {lo}..{hi}", rng.pos, empty_range_hint(rng, lo, hi))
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

    def member_initials(self, vdecl: S.VarDecl, members: int) -> list[S.Node | None]:
        """The initial value (an expression, or None: the type's first value) of each of the
        `members` names a declaration declares: one for all, or one each from `= [a, b, …]`."""
        init = vdecl.init
        if not isinstance(init, S.InitList):
            return [init] * members
        ident = vdecl.name.ident if isinstance(vdecl.name, S.Name) else vdecl.name
        if not (isinstance(vdecl.name, S.Name) and vdecl.name.indexes):
            self.error(f"a list of initial values is for an indexed declaration; `{ident}` is one "
                       "variable", init.pos, f"write `= {unparse(init.values[0])}`")
            return [None] * members
        if len(init.values) != members:
            self.error(f"`{ident}[…]` declares {members} members but has {len(init.values)} initial "
                       "values", init.pos, "give one value per member, in their order (row by row "
                       "for two indexes), or one value for all")
            return [None] * members
        return list(init.values)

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
                self.error(f"empty type {lo}..{hi}", texpr.pos, empty_range_hint(texpr.range, lo, hi))
                raise _Bail
            if lo < -MAX_INT or hi > MAX_INT:
                self.error(f"type {lo}..{hi} is too large: bounds must lie within ±2^62",
                           texpr.pos, "integer values are packed in 64-bit slots")
                # clamped, not dropped: the variable's uses then say nothing more (one root error)
                lo = min(max(lo, -MAX_INT), MAX_INT)
                hi = max(min(hi, MAX_INT), lo)
                self.clamped_types.add(M.RangeType(lo, hi))  # type: ignore[attr-defined]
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


def empty_range_hint(rng: S.Range, lo: int, hi: int) -> str:
    """Written the wrong way round (`5..1`): the other way. Computed (`0..N-1` with N = 0): what
    its bounds came to."""
    if all(isinstance(b, S.IntLit) for b in (rng.lo, rng.hi)):
        return f"write {hi}..{lo}?"
    return f"its upper bound, {hi}, is below its lower bound, {lo}"
