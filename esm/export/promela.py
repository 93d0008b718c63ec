"""A checked system → a Promela model with the same product, for SPIN (section 15).

The translation keeps SPIN's state vector in one-to-one correspondence with the ESM product
state, so that SPIN's "states, stored" equals esm's reachable states:

- one `active proctype` per machine; its activity is the control location (a label `in_A`),
  its data variables are the process's locals;
- each basic action is one option of the `if` at its source label, whose first statement is
  the whole action (one SPIN transition), followed by a jump to the destination label;
- handshakes are rendezvous (`[0]`) channels carrying (tag, value). A send's guard is folded
  into the message (`c!((g) -> TAG : NO_SEND), v`) and a receive's into what it accepts
  (`c?eval((g) -> TAG : NO_RECEIVE), y`), so neither guard is a transition of its own;
- a local action with updates is one `d_step` (updates evaluated in the state before the step,
  through hidden temporaries where one reads another's target); those of one source and
  destination share one `goto`, as SPIN refuses more than 2,046 d_steps followed by a statement
  (past that, or past pan's 255 processes or channels, the product form is written instead);
- `end F` (section 17): a state without a step that satisfies F is a valid end for SPIN too
  (the product form, `_EndLabels`); `uncontrollable` needs nothing: it only tells synthesis
  which events a supervisor may not prevent, and the product is the same without it;
- properties become `ltl` claims over remote references (`P@in_A`, `P:y`); `reachable P`, which
  SPIN cannot say, becomes the claim `[] !P`: SPIN finding it violated is the witness; one
  with `next`, which Debian's SPIN cannot read in `ltl`, a never claim (esm.export.never);
- every identifier comes from esm.export.names; a variable that `int` cannot hold is refused,
  an expression that may pass 32 bits warned about (esm.export.ranges).

SPIN must be run without the optimisations that could merge states esm keeps apart:
`spin -o1 -o2 -o3 -a FILE.pml; gcc -DNOREDUCE -o pan pan.c; ./pan -E` (add `-DNOCLAIM` to count
states without the claims, `-a -N NAME` to check one claim, `-f` for weak fairness).
"""
from __future__ import annotations

import re
import textwrap
from dataclasses import dataclass

from ..base.errors import Diagnostic, SpecError
from ..check.ltl import TableauTooLarge
from ..lang.evaluate import MAX_SHIFT
from ..lang.intervals import interval
from .names import PromelaNames
from .never import never_claim, uses_next
from .ranges import overflows, promela_type, unrepresentable
from ..lang.model import (
    Action,
    Atom,
    Binary,
    BoolType,
    Cond,
    Const,
    Count,
    Expr,
    Handshake,
    LtlFormula,
    Machine,
    Select,
    Slot,
    System,
    Type,
    Unary,
    Variable,
    slots_read,
)

__all__ = ["PromelaExport", "export_promela", "to_promela"]

NO_SEND, NO_RECEIVE = 0, 1  # tags that no receive accepts / no send carries


def _c_type(t: Type) -> str:
    """The Promela type of a variable (the export refused those that fit none)."""
    return promela_type(t) or "int"


PRODUCT = "product"  # the one process of the product form, and its scope of labels


def _expected_names(system: System) -> PromelaNames:
    """The names of `system`'s file, told before any is given, so that a safe name stays as it
    is whatever the order in which the translation asks for them."""
    names = PromelaNames()
    names.expect([m.name for m in system.machines] + [v.qualname for v in system.variables]
                 + sorted({a.channel for m in system.machines for a in m.actions if a.channel})
                 + [p.name for p in system.properties] + [PRODUCT])
    for m in system.machines:
        names.expect([v.name for v in m.data] + [f"in_{a}" for a in m.activities], m.name)
    names.expect(["end_valid", "busy"], PRODUCT)
    return names


class _Translator:
    def __init__(self, system: System, processes: bool = True):
        """`processes`: the process form (a proctype per machine); else the product form."""
        self.system = system
        self.names = _expected_names(system)
        self.variables = system.variables
        self.owner: dict[int, Machine] = {v.slot: m for m in system.machines for v in m.variables}
        self.proc = {m.name: self.names.proctype(m.name) for m in system.machines} if processes else {}
        self.tags: dict[int, tuple[int, Action]] = {}
        self.by_send: dict[int, list[Handshake]] = {}
        self.by_receive: dict[int, list[Handshake]] = {}
        for h in system.handshakes:
            self.by_send.setdefault(id(h.send), []).append(h)
            self.by_receive.setdefault(id(h.receive), []).append(h)
        self.temps: list[tuple[str, str]] = []  # hidden temporaries (name, type)
        self.global_names: list[str] | None = None  # the product form: every slot a global
        self._strict = False  # a property being written computes both branches of its `if`s
        self.post: dict[int, str] | None = None  # slots read after a move (their new values)
        self.warnings: list[Diagnostic] = []  # what a user of SPIN must know (properties left out)

    # -- names (esm.export.names: one identifier per esm name, safe for SPIN and for C)

    def var(self, v: Variable, remote: bool) -> str:
        local = self.names.get("variable", v.name, v.machine)
        return f"{self.proc[v.machine]}:{local}" if remote else local

    def label(self, m: Machine, code: int) -> str:
        return self.names.get("label", "in_" + m.activities[code], m.name)

    def tag(self, receive: Action) -> int:
        """The message tag of a receive action: what a send must carry to meet it."""
        return self.tags.setdefault(id(receive), (4 * len(self.tags) + 2, receive))[0]

    # -- expressions

    def expr(self, e: Expr, here: Machine | None, at: int | None) -> str:
        """`e` in Promela; `here`/`at`: the machine and activity the expression is evaluated in
        (its own activity is then a constant); None for properties (remote references)."""
        if isinstance(e, Const):
            # SPIN re-reads its own print of an ltl formula, where `x < -3` comes out as `x<-(3)`.
            return str(e.value) if e.value >= 0 else f"(0 - {-e.value})"
        if isinstance(e, Slot):
            if self.post is not None and e.index in self.post:
                return self.post[e.index]
            if self.global_names is not None:
                return self.global_names[e.index]
            v = self.variables[e.index]
            m = self.owner[e.index]
            if v.kind == "activity":
                if here is not None and m.name == here.name and at is not None:
                    return str(at)
                return self._activity_value(m)
            return self.var(v, remote=here is None or m.name != here.name)
        if isinstance(e, Unary):
            inner = self.expr(e.arg, here, at)
            if e.op == "abs":
                # In a property (an `ltl` formula) there is no conditional expression: arithmetic.
                return (f"({inner} * (1 - 2 * ({inner} < 0)))" if here is None
                        else f"({inner} < 0 -> (0 - {inner}) : {inner})")
            return {"not": f"(!{inner})", "~": f"(~{inner})"}.get(e.op, f"(0 - {inner})")
        if isinstance(e, Cond):
            cond, then, other = (self.expr(x, here, at) for x in (e.cond, e.then, e.other))
            if here is None:
                truth = self._truth(e.cond, here, at)
                return f"({truth} * {then} + (1 - {truth}) * {other})"
            return f"({cond} -> {then} : {other})"
        if isinstance(e, Select):
            return self._select(e, here, at)
        if isinstance(e, Count):
            if not e.args:
                return "0"
            # C's comparisons give 0 or 1; no conditional expression, which `ltl` cannot parse.
            return "(" + " + ".join(self._truth(a, here, at) for a in e.args) + ")"
        if isinstance(e, Binary):
            activity = self._activity_test(e, here) if self.global_names is None else None
            if activity is not None:
                return activity
            left, right = self.expr(e.left, here, at), self.expr(e.right, here, at)
            if e.op in ("min", "max"):
                first = "<=" if e.op == "min" else ">="
                if here is None:
                    return f"({left} * ({left} {first} {right}) + {right} * (!({left} {first} {right})))"
                return f"({left} {first} {right} -> {left} : {right})"
            if e.op in ("/", "%") and here is None and self._strict:
                # Both branches of an `if` are computed in a property: a zero divisor in the
                # branch not chosen must not stop pan (the value is then not used).
                right = f"({right} + ({right} == 0))"
            op = {"and": "&&", "or": "||", "=": "==", "implies": None}.get(e.op, e.op)
            if op is None:
                return f"(!{left} || {right})"
            return f"({left} {op} {right})"
        raise TypeError(f"not an expression: {e!r}")

    def _select(self, e: Select, here: Machine | None, at: int | None) -> str:
        """`y[k]`: in a process a chain of conditional expressions, in a property a sum of
        each member times (k = its index). An index out of range is refused by `safe`."""
        k = self.expr(e.index, here, at)
        members = [self.expr(Slot(s), here, at) for s in e.slots]
        if here is None:
            return "(" + " + ".join(f"({k} == {e.lo + i}) * {m}" for i, m in enumerate(members)) + ")"
        text = members[-1]
        for i in range(len(members) - 2, -1, -1):
            text = f"({k} == {e.lo + i} -> {members[i]} : {text})"
        return text

    def _activity_test(self, e: Binary, here: Machine | None) -> str | None:
        """`M@A` (an activity slot compared with a constant) as a remote label reference."""
        if e.op not in ("=", "!=") or not isinstance(e.left, Slot) or not isinstance(e.right, Const):
            return None
        v, m = self.variables[e.left.index], self.owner[e.left.index]
        if v.kind != "activity" or (here is not None and m.name == here.name):
            return None
        if not 0 <= e.right.value < v.type.size:
            return "false" if e.op == "=" else "true"
        test = f"{self.proc[m.name]}@{self.label(m, e.right.value)}"
        return test if e.op == "=" else f"(!{test})"

    def _truth(self, e: Expr, here: Machine | None, at: int | None) -> str:
        """`e` as 0 or 1."""
        if isinstance(e, Const):
            return "1" if e.value else "0"
        return f"({self.expr(e, here, at)} != 0)"

    def _activity_value(self, m: Machine) -> str:
        """Another machine's activity as a number: the sum of code × (at that label)."""
        terms = [f"{code} * {self.proc[m.name]}@{self.label(m, code)}"
                 for code in range(1, m.activity.type.size)]
        return "(" + " + ".join(terms) + ")" if terms else "0"

    # -- run-time errors: a step whose guard, value or update cannot be computed, or whose value
    #    leaves its type, is not taken (as in esm's product) but fails an assertion instead

    def safe(self, e: Expr, here: Machine | None, at: int | None) -> str | None:
        """A condition under which evaluating `e` raises no division by zero (None: never
        raises), with the short-circuit of `and`, `or` and `implies` as esm evaluates them."""
        if isinstance(e, (Const, Slot)):
            return None
        if isinstance(e, Unary):
            return self.safe(e.arg, here, at)
        if isinstance(e, Count):
            return _all([self.safe(a, here, at) for a in e.args])
        if isinstance(e, Select):
            return _all([self.safe(e.index, here, at), self.index_ok(e, here, at)])
        if isinstance(e, Cond):
            cond = self.expr(e.cond, here, at)
            then, other = self.safe(e.then, here, at), self.safe(e.other, here, at)
            return _all([self.safe(e.cond, here, at), None if then is None else f"(!{cond} || {then})",
                         None if other is None else f"({cond} || {other})"])
        left, right = self.safe(e.left, here, at), self.safe(e.right, here, at)
        if e.op in ("and", "implies", "or") and right is not None:
            shown = self.expr(e.left, here, at)
            when = f"(!{shown})" if e.op == "or" else shown
            right = f"(!{when} || {right})"
        if e.op in ("/", "%"):
            right = _all([right, f"({self.expr(e.right, here, at)} != 0)"])
        if e.op in ("<<", ">>"):  # esm's shift counts: 0..63 (C's int has 32 bits: see docs/promela.md)
            count = self.expr(e.right, here, at)
            right = _all([right, f"(0 <= {count} && {count} <= {MAX_SHIFT})"])
        return _all([left, right])

    def index_ok(self, e: Select, here: Machine | None, at: int | None) -> str | None:
        """A condition that the run-time index of `e` lies in its array's range (None: always)."""
        lo, hi = _bounds(e.index, self.variables)
        if e.lo <= lo and hi <= e.hi:
            return None
        k = self.expr(e.index, here, at)
        return f"({e.lo} <= {k} && {k} <= {e.hi})"

    def in_type(self, e: Expr, t: Type, here: Machine, at: int) -> str | None:
        """A condition that the value of `e` lies in `t` (None when its bounds say it always does)."""
        lo, hi = _bounds(e, self.variables)
        if t.lo <= lo and hi <= t.hi:
            return None
        shown = self.expr(e, here, at)
        return f"({t.lo} <= {shown} && {shown} <= {t.hi})"

    def value_ok(self, e: Expr, t: Type, here: Machine, at: int) -> str | None:
        """A condition that `e` can be computed and lies in `t` (None: always)."""
        return _all([self.safe(e, here, at), self.in_type(e, t, here, at)])

    # -- actions

    def local_action(self, m: Machine, a: Action) -> list[str]:
        guard, safe = self.expr(a.guard, m, a.source), self.safe(a.guard, m, a.source)
        updates_ok = _all([_all([self.value_ok(e, self._target_var(t).type, m, a.source),
                                 self.target_ok(t, m, a.source)]) for t, e in a.assignments]
                          + [self.distinct(a, m)])
        go = f"goto {self.label(m, a.dest)}"
        ok = _all([safe, guard, updates_ok])
        # pan refuses an unconditional self-loop; `_nr_pr > 0` is true but not constant.
        ok = ok or ("(_nr_pr > 0)" if a.dest == a.source and not a.assignments else "true")
        # A step with updates is a d_step without its `goto`: `proctype` adds it, one per
        # destination (SPIN refuses more than 2,046 d_steps followed by a statement).
        options = [f"{ok} -> {go}" if not a.assignments else f"d_step {{ {ok}; {self.updates(m, a)} }}"]
        fault = _any([_not(safe), _all([guard, _not(updates_ok)]) if updates_ok else None])
        if fault is not None:
            options.append(f"{fault} -> assert(false)  /* a run-time error */")
        return options

    def _target_var(self, t) -> Variable:
        return self.variables[t if isinstance(t, int) else t.slots[0]]

    def target_ok(self, t, m: Machine, at: int) -> str | None:
        """A condition that a run-time indexed target's index can be computed and is in range."""
        if isinstance(t, int):
            return None
        return _all([self.safe(t.index, m, at), self.index_ok(t, m, at)])

    def _member(self, t, m: Machine, at: int) -> str:
        """The slot an assignment target writes, as a number."""
        if isinstance(t, int):
            return str(t)
        k = self.expr(t.index, m, at)
        text = str(t.slots[-1])
        for i in range(len(t.slots) - 2, -1, -1):
            text = f"({k} == {t.lo + i} -> {t.slots[i]} : {text})"
        return text

    def distinct(self, a: Action, m: Machine) -> str | None:
        """A condition that no two run-time indexed targets of `a` name one variable."""
        conds = []
        for i, (t, _) in enumerate(a.assignments):
            for u, _ in a.assignments[:i]:
                if isinstance(t, int) and isinstance(u, int) or not _target_slots(t) & _target_slots(u):
                    continue
                conds.append(f"({self._member(t, m, a.source)} != {self._member(u, m, a.source)})")
        return _all(conds)

    def _slot_name(self, slot: int) -> str:
        """The variable a slot is written as: a process's local, or a global in the product form."""
        if self.global_names is not None:
            return self.global_names[slot]
        return self.var(self.variables[slot], False)

    def _assign(self, t, value: str, index: str | None) -> str:
        if isinstance(t, int):
            return f"{self._slot_name(t)} = {value}"
        options = " ".join(f":: ({index} == {t.lo + i}) -> {self._slot_name(s)} = {value}"
                           for i, s in enumerate(t.slots))
        return f"if {options} fi"

    def updates(self, m: Machine, a: Action) -> str:
        """Simultaneous assignments: each right side (and run-time index) read in the state
        before the step."""
        targets = set().union(*(_target_slots(t) for t, _ in a.assignments))
        indexes = [None if isinstance(t, int) else t.index for t, _ in a.assignments]
        reads_a_target = len(a.assignments) > 1 and any(
            _reads(e, targets) or (k is not None and _reads(k, targets))
            for (_, e), k in zip(a.assignments, indexes))
        shown = [self.expr(e, m, a.source) for _, e in a.assignments]
        keys = [None if k is None else self.expr(k, m, a.source) for k in indexes]
        if not reads_a_target:
            return "; ".join(self._assign(t, v, k) for (t, _), v, k in zip(a.assignments, shown, keys))
        first, then = [], []
        for i, ((t, _), v, k) in enumerate(zip(a.assignments, shown, keys)):
            first.append(f"{self._temp(str(i))} = {v}")
            if k is not None:
                first.append(f"{self._temp(f'k{i}')} = {k}")
            then.append(self._assign(t, self._temp(str(i)), None if k is None else self._temp(f"k{i}")))
        return "; ".join(first + then)

    def _temp(self, i: str) -> str:
        name = self.names.get("hidden", f"tmp_{i}")
        if name not in {n for n, _ in self.temps}:
            self.temps.append((name, "int"))
        return name

    # A handshake is a rendezvous on (tag, value). Each receive has four tags: STEP, the step
    # itself, and three that lead both sides to a failed assertion, for the run-time errors of
    # esm's product (which tests them in this order, with the receiver at its source):
    # SENDER_GUARD, the sender's guard cannot be computed; VALUE, both guards hold but the value
    # cannot be computed or leaves the receiver's type; RECEIVER_GUARD, the sender's guard holds
    # and the receiver's cannot be computed. A process never reads another's state.
    STEP, SENDER_GUARD, VALUE, RECEIVER_GUARD = range(4)

    def send(self, m: Machine, a: Action) -> list[str]:
        """One option per receive the send can meet (the tag names that receive), and one per
        run-time error that the meeting can raise."""
        options = []
        go, fail = f"goto {self.label(m, a.dest)}", "assert(false)  /* a run-time error */"
        g_s, safe_s = self.expr(a.guard, m, a.source), self.safe(a.guard, m, a.source)
        for h in self.by_send.get(id(a), []):
            r = h.receive
            value, value_ok = self._value(a, r, m)
            tag = self.tag(r)
            ready = _all([safe_s, g_s])
            receiver_guard_can_fail = self.safe(r.guard, self._machine(r), r.source) is not None
            # (does this meeting exist, when the sender offers it (None: always), tag, value, then)
            sends = [(True, _all([ready, value_ok]), tag + self.STEP, value, go),
                     (safe_s is not None, _not(safe_s), tag + self.SENDER_GUARD, "0", fail),
                     (value_ok is not None, _all([ready, _not(value_ok)]), tag + self.VALUE, "0", fail),
                     (receiver_guard_can_fail, ready, tag + self.RECEIVER_GUARD, "0", fail)]
            for exists, when, code, payload, then in sends:
                if exists:
                    message = str(code) if when is None else f"({when} -> {code} : {NO_SEND})"
                    options.append(f"{self.chan(a)}!{message},{payload} -> {then}")
        return options or [f"false -> {go}  /* no receive matches it */"]

    def _value(self, s: Action, r: Action, m: Machine) -> tuple[str, str | None]:
        """The value a send passes to a receive (0 for a command), and when it is valid."""
        if s.term is None or r.target is None:
            return "0", None
        value = self.expr(s.term, m, s.source)
        safe = self.safe(s.term, m, s.source)
        ok = self.value_ok(s.term, self.variables[r.target].type, m, s.source)
        return (value if safe is None else f"({safe} -> {value} : 0)"), ok

    def _machine(self, a: Action) -> Machine:
        return self.system.machine(a.machine)

    def receive(self, m: Machine, a: Action) -> list[str]:
        into = "_" if a.target is None else self.var(self.variables[a.target], False)
        guard, safe = self.expr(a.guard, m, a.source), self.safe(a.guard, m, a.source)
        ready = _all([safe, guard])
        tag = self.tag(a)
        peers = [h.send for h in self.by_receive.get(id(a), [])]
        fail = "assert(false)  /* a run-time error */"
        accepts = [(ready, tag + self.STEP, into, f"goto {self.label(m, a.dest)}")]
        if any(self.safe(s.guard, self._machine(s), s.source) for s in peers):
            accepts.append((None, tag + self.SENDER_GUARD, "_", fail))
        if any(self._value(s, a, self._machine(s))[1] for s in peers):
            accepts.append((ready or "true", tag + self.VALUE, "_", fail))
        if safe is not None and peers:
            accepts.append((_not(safe), tag + self.RECEIVER_GUARD, "_", fail))
        options = []
        for when, code, payload, then in accepts:
            accepted = str(code) if when is None else f"({when} -> {code} : {NO_RECEIVE})"
            options.append(f"{self.chan(a)}?eval({accepted}),{payload} -> {then}")
        return options

    def chan(self, a: Action) -> str:
        return self.names.get("channel", a.channel)

    def action(self, m: Machine, a: Action) -> list[str]:
        if a.op == "send":
            return self.send(m, a)
        if a.op == "receive":
            return self.receive(m, a)
        return self.local_action(m, a)

    # -- machines

    def proctype(self, m: Machine) -> list[str]:
        lines = [f"active proctype {self.proc[m.name]}() {{"]
        for v in m.data:
            lines.append(f"  {_c_type(v.type)} {self.var(v, False)} = {v.init};"
                         f"  /* {v.name} : {v.type} */")
        codes = list(range(m.activity.type.size))
        order = [m.activity.init] + [c for c in codes if c != m.activity.init]
        by_source: dict[int, list[Action]] = {}
        for a in m.actions:
            by_source.setdefault(a.source, []).append(a)
        for k, code in enumerate(order):
            label = self.label(m, code)
            end = ";" if k < len(order) - 1 else ""
            actions = by_source.get(code, [])
            if not actions:
                lines.append(f"{label}: false{end}  /* {m.activities[code]}: no action */")
                continue
            lines.append(f"{label}:  /* {m.activities[code]} */")
            lines.append("  if")
            d_steps: dict[int, list[str]] = {}  # by destination: one `goto` after them all
            for a in actions:
                first, *more = self.action(m, a)
                if _updates_locally(a):
                    d_steps.setdefault(a.dest, []).append(f"{first}  /* {_comment(a.text)} */")
                else:
                    lines.append(f"  :: {first}  /* {_comment(a.text)} */")
                lines += [f"  :: {option}" for option in more]
            for dest, steps in d_steps.items():
                go = f"goto {self.label(m, dest)}"
                lines += ([f"  :: {steps[0].replace('  /*', f'; {go}  /*', 1)}"] if len(steps) == 1 else
                          ["  :: if"] + [f"     :: {d}" for d in steps] + [f"     fi; {go}"])
            lines.append(f"  fi{end}")
        lines.append("}")
        return lines

    # -- properties

    def state_formula(self, e: Expr) -> str:
        """A state formula of a property: false where it cannot be computed, as esm counts it."""
        self._strict = _branches(e)
        return _all([self.safe(e, None, None), self.expr(e, None, None)]) or "true"

    def ltl(self, f: LtlFormula) -> str:
        if isinstance(f, Atom):
            return self.state_formula(f.expr)
        args = [self.ltl(a) for a in f.args]
        unary = {"not": "!", "next": "X", "always": "[]", "eventually": "<>"}
        if f.op in unary:
            return f"({unary[f.op]} {args[0]})"
        binary = {"and": "&&", "or": "||", "implies": "->", "until": "U"}
        return "(" + f" {binary[f.op]} ".join(args) + ")"


def _updates_locally(a: Action) -> bool:
    """Whether `a` is a local step with updates: one d_step in the process form."""
    return a.op not in ("send", "receive") and bool(a.assignments)


# SPIN refuses a file with more than this many d_steps followed by another statement (here a
# `goto`): "d_step sequence too long" (SPIN 6.5.2, found by bisection).
SPIN_FOLLOWED_D_STEPS = 2046
SPIN_PROCESSES = 255  # pan's MAXPROC: "too many processes" past it (the never claim is one)
SPIN_CHANNELS = 255  # pan's MAXQ


def followed_d_steps(system: System) -> int:
    """How many d_steps followed by a `goto` the process form of `system` has: one per machine,
    activity and destination of its steps with updates."""
    return len({(m.name, a.source, a.dest) for m in system.machines for a in m.actions
                if _updates_locally(a)})


def _all(parts: list[str | None]) -> str | None:
    """The conjunction of the conditions given (None stands for true)."""
    kept = [p for p in parts if p is not None and p != "1"]
    if not kept:
        return None
    return kept[0] if len(kept) == 1 else "(" + " && ".join(kept) + ")"


def _any(parts: list[str | None]) -> str | None:
    """The disjunction of the conditions given (None stands for false here)."""
    kept = [p for p in parts if p is not None and p != "0"]
    if not kept:
        return None
    return kept[0] if len(kept) == 1 else "(" + " || ".join(kept) + ")"


def _not(cond: str | None) -> str | None:
    """The negation of a condition that None means true of; None (false) for None."""
    return None if cond is None else f"(!{cond})"


def _bounds(e: Expr, variables: list[Variable]) -> tuple[int, int]:
    """The values `e` can take, from the variables' types (esm.lang.intervals)."""
    return interval(e, [(v.type.lo, v.type.hi) for v in variables])


def _target_slots(t) -> set[int]:
    """Every slot an assignment target may write."""
    return {t} if isinstance(t, int) else set(t.slots)


def _reads(e: Expr, slots: set[int]) -> bool:
    return bool(slots_read(e) & slots)


def _branches(e: Expr) -> bool:
    """Whether `e` has an `if`, `min`, `max`, `abs` or run-time index (whose arithmetic form in a
    property computes what the reference leaves out)."""
    if isinstance(e, (Cond, Select)) or (isinstance(e, (Unary, Binary)) and e.op in ("abs", "min", "max")):
        return True
    if isinstance(e, Unary):
        return _branches(e.arg)
    if isinstance(e, Binary):
        return _branches(e.left) or _branches(e.right)
    if isinstance(e, Count):
        return any(_branches(a) for a in e.args)
    return False


def _comment(text: str) -> str:
    return text.replace("*/", "* /")


def uses_part_two(system: System) -> bool:
    """Whether `system` needs the product form: shared variables, declared channels, sync
    events, several or constant message fields, updates on a send or receive, time, `end`, a
    guard reading another machine's activity, or a receive into a member chosen at run time."""
    if system.shared or system.channels or system.syncs or system.timed:
        return True  # time (section 16): timers are slots and `tick` a move, as in esm
    if system.ends:
        return True  # `end F` (section 17): valid ends are told apart by the product's label
    if _reads_other_activities(system):
        return True  # SPIN refuses `P@label` in a process before P is declared
    if any(f.kind == "target" and not isinstance(f.target, int) for m in system.machines for a in m.actions
           for f in a.fields):
        return True  # a receive into a member chosen at run time (`c?buf[n]`): an update of the step
    return any(a.op in ("send", "receive") and (a.assignments or len(a.fields) > 1
                                               or any(f.kind == "match" for f in a.fields))
               for m in system.machines for a in m.actions)


def _reads_other_activities(system: System) -> bool:
    """Whether a machine's guard or update reads another machine's activity (`P@A`)."""
    activities = {m.activity.slot for m in system.machines}
    for m in system.machines:
        foreign = activities - {m.activity.slot}
        for a in m.actions:
            exprs = [a.guard, *(e for _, e in a.assignments), *(f.expr for f in a.fields if f.expr is not None)]
            if a.term is not None:
                exprs.append(a.term)
            if any(slots_read(e) & foreign for e in exprs):
                return True
    return False


@dataclass
class PromelaExport:
    """A system's Promela model, and what a user of SPIN must know about it (warnings at the
    lines of the spec: expressions that may pass 32 bits, properties left out)."""

    text: str
    warnings: list[Diagnostic]


def export_promela(system: System, source: str = "", spec_text: str | None = None,
                   write=None) -> PromelaExport:
    """The Promela model of `system` with its warnings; `source` names the spec in the header,
    `spec_text` is its text (for the lines the diagnostics show). Raises SpecError when a
    variable cannot be represented in Promela. `write(system, source)` gives the text and its
    notes (esm.export.promela_machines writes it machine by machine); this module's forms when
    None."""
    errors = unrepresentable(system)
    if errors:
        raise SpecError(errors, spec_text)
    warnings = overflows(system) + [
        Diagnostic("warning", f"property `{p.name}` is not exported: LTL cannot count ticks "
                   "(`eventually within`); `esm check` decides it", p.pos, None, system.filename)
        for p in system.properties if p.kind == "bounded"]
    text, notes = (write or _promela)(system, source)
    return PromelaExport(text, sorted(warnings + notes, key=lambda d: (d.pos.line, d.pos.column)))


def to_promela(system: System, source: str = "") -> str:
    """The Promela model of `system` (see the module's docstring for the correspondence)."""
    return export_promela(system, source).text


def process_form_limit(system: System) -> str | None:
    """Why the process form of `system` would pass one of SPIN's limits (None: it would not);
    the product form, one process of d_steps that end their options, passes none of them."""
    machines = len(system.machines)
    channels = len({a.channel for m in system.machines for a in m.actions if a.channel})
    followed = followed_d_steps(system)
    if machines + 1 > SPIN_PROCESSES:
        return f"{machines} machines and a never claim are more processes than pan's {SPIN_PROCESSES}"
    if channels > SPIN_CHANNELS:
        return f"{channels} channels are more than pan's {SPIN_CHANNELS}"
    if followed > SPIN_FOLLOWED_D_STEPS:
        return (f"its {followed:,} groups of steps with updates would be as many d_steps followed by a "
                f"`goto`, and SPIN refuses more than {SPIN_FOLLOWED_D_STEPS:,} (\"d_step sequence too long\")")
    return None


def _promela(system: System, source: str) -> tuple[str, list[Diagnostic]]:
    """The model's text, and the warnings its writing gave (properties left out)."""
    limit = None if uses_part_two(system) else process_form_limit(system)
    if limit is not None or uses_part_two(system):
        return _product_promela(system, source, limit)
    t = _Translator(system)
    body: list[str] = []
    for m in system.machines:
        body += t.proctype(m) + [""]
    claims = _claims(t, system)
    channels = sorted({a.channel for m in system.machines for a in m.actions if a.channel})
    vector = _vector_flag(system, len(system.machines), len(channels))
    head = [f"/* esm export of system {system.name}" + (f" ({source})" if source else "") + ".",
            " *",
            " * One process per machine, its activity the control location, one SPIN transition",
            " * per ESM step: SPIN's \"states, stored\" is esm's number of reachable states.",
            f" *   spin -o1 -o2 -o3 -a FILE.pml && gcc -DNOREDUCE{vector} -DNOCLAIM -o pan pan.c && ./pan -E",
            " * counts them (drop -E to report deadlocks as invalid end states); for a property:",
            *_claim_recipe(len(system.machines), vector),
            *_fairness_note(system),
            " */", ""]
    decls = [f"chan {t.names.get('channel', c)} = [0] of {{ byte, int }};" for c in channels]
    decls += [f"hidden {kind} {name};" for name, kind in t.temps]
    tags = [f"/* message tags: {NO_SEND} = guard of the send false, {NO_RECEIVE} = guard of the receive false"]
    tags += [f" * {code}..{code + 3} = `{r.op_text}` in {r.machine} (step; run-time errors: sender's guard,"
             " value, receiver's guard)" for code, r in sorted(t.tags.values(), key=lambda cr: cr[0])]
    tags[-1] += " */"
    return "\n".join(head + tags + decls + [""] + body + claims) + "\n", t.warnings


def _claims(t: "_Translator", system: System) -> list[str]:
    """Each property as an `ltl` claim (or a comment saying why it is left out), in both forms."""
    claims: list[str] = []
    for p in system.properties:
        note = ""
        if p.kind == "bounded":
            claims.append(f"/* property {p.name} ({_comment(p.text)}) is not exported: {UNBOUNDED} */")
            continue
        if p.kind == "reachable":  # SPIN has no E<>: claim that no state satisfies P
            formula = f"[] (!{t.state_formula(p.formula)})"
            note = " — SPIN has no E<>: a violation of this claim is the witness that P is reachable"
        elif p.kind != "invariant" and uses_next(p.ltl):
            claims += _never_claim(t, p)
            continue
        else:
            formula = f"[] {t.state_formula(p.formula)}" if p.kind == "invariant" else t.ltl(p.ltl)
        claims.append(f"ltl {t.names.get('property', p.name)} {{ {formula} }}  /* {_comment(p.text)}{note} */")
    return claims


def _never_claim(t: "_Translator", p) -> list[str]:
    """A property using `next` as a never claim from esm's automaton (esm.export.never), or,
    when that automaton is too large to build, a comment and a warning that it is left out."""
    try:
        return never_claim(t.names.get("property", p.name), p.ltl, t.state_formula, t.names,
                           _comment(p.text) + " — `next`, which SPIN's ltl cannot read here: the "
                           "claim is esm's automaton of the violations")
    except TableauTooLarge as exc:
        why = f"its automaton is too large to write ({exc})"
        t.warnings.append(Diagnostic("warning", f"property `{p.name}` is not exported: {why}; "
                                     "`esm check` decides it", p.pos, None, t.system.filename))
        return [f"/* property {p.name} ({_comment(p.text)}) is not exported: {_comment(why)} */"]


def _product_promela(system: System, source: str, limit: str | None = None) -> tuple[str, list[Diagnostic]]:
    """Part two's constructs (a step of several machines, a queue that loses any message) have no
    Promela statement of their own: the product is written as one process whose every option is
    one of esm's moves (esm.check.moves) as a `d_step` over global variables, one per slot of
    esm's state. SPIN then explores exactly esm's product: the same states, steps, deadlocks and
    run-time errors (as failed assertions)."""
    from ..check.moves import moves_of

    t = _Translator(system, processes=False)
    t.global_names = [t.names.get("variable", v.qualname) for v in system.variables]
    process = t.names.proctype("product")
    decls = [f"{_c_type(v.type)} {name} = {v.init};  /* {v.qualname} : {v.type} */"
             for v, name in zip(system.variables, t.global_names)]
    ends = _EndLabels(t, system) if system.ends else None
    moves = [_move_options(t, system, move, ends) for move in moves_of(system)]
    options = [o for steps, fault in moves for o in [d for _, d in steps] + ([fault] if fault else [])]
    if ends is not None:
        body = ends.body(moves, process)
    elif options:
        body = [f"active proctype {process}() {{", "  do"] + [f"  :: {o}" for o in options] + ["  od", "}"]
    else:
        body = [f"active proctype {process}() {{", "  false  /* no step at all */", "}"]
    claims = _claims(t, system)
    head = [f"/* esm export of system {system.name}" + (f" ({source})" if source else "") + ".",
            " *",
            *([" * The system uses part two of the language (shared variables, update blocks on messages,",
               " * sync events, broadcast or fifo channels, time, `end`), so it is written in the product form: one",
               " * process, one global variable per slot of esm's state, one d_step per kind of step."]
              if limit is None else
              [" * " + line for line in textwrap.wrap(
                  "The system is written in the product form (one process, one global variable per slot "
                  "of esm's state, one d_step per kind of step), as its form of one process per machine "
                  f"would pass SPIN's limits: {_comment(limit)}.", 92)]),
            " * SPIN's \"states, stored\" is esm's number of reachable states:",
            f" *   spin -o1 -o2 -o3 -a FILE.pml && gcc -DNOREDUCE{_vector_flag(system, 1, 0)} -DNOCLAIM -o pan pan.c"
            " && ./pan -E",
            " * Weak fairness of machines has no counterpart here (there is one process).",
            *_time_note(system),
            *_end_note(system),
            " */", ""]
    hidden = [f"hidden {kind} {name};" for name, kind in t.temps]
    return "\n".join(head + decls + hidden + [""] + body + [""] + claims) + "\n", t.warnings


class _EndLabels:
    """`end F` (section 17) in the product form. SPIN accepts a state without a step as a valid
    end when the process stands at a label beginning with `end`, so the product has two copies of
    its options: one at `end_valid`, where the state satisfies one of the `end` formulas, and one
    at `busy`, where it does not. Each move goes to the copy its destination belongs to (the
    formulas read through the move's new values), so the label is a function of the globals:
    SPIN stores esm's states and transitions, and reports as invalid end states exactly esm's
    deadlocks."""

    def __init__(self, t: "_Translator", system: System):
        from ..check.reference import valid_end

        self.t, self.system = t, system
        self.valid = t.names.get("label", "end_valid", PRODUCT)
        self.busy = t.names.get("label", "busy", PRODUCT)
        self.initially = valid_end(system, system.initial_state())

    def after(self, move) -> str:
        """Whether the state `move` leads to satisfies an `end` formula (false where a formula
        cannot be computed), as a condition on the state before the move."""
        t = self.t
        post: dict[int, str] = {}
        for target, value in move.updates:
            shown = t.expr(value, None, None)
            if isinstance(target, int):
                post[target] = shown
                continue
            k = t.expr(target.index, None, None)
            for i, slot in enumerate(target.slots):
                old = post.get(slot, t.global_names[slot])
                post[slot] = f"(({k}) == {target.lo + i} -> {shown} : {old})"
        for slot, _, dest in move.activities:
            post[slot] = str(dest)
        t.post = post
        try:
            return "(" + (_any([t.state_formula(f) for f in self.system.ends]) or "false") + ")"
        finally:
            t.post = None

    def body(self, moves: list[tuple[list[tuple[str, str]], str | None]], process: str) -> list[str]:
        """The process: the copy of the initial state's kind first (it is where SPIN starts).
        In each copy, a step that stays in it is a `d_step` ending its option of the loop, and
        the steps that leave it are one `if` of d_steps followed by one `goto`: SPIN refuses a
        file with more than 2,046 d_steps followed by a statement ("d_step sequence too long"),
        and this way there are two, however many steps the product has."""
        order = [self.valid, self.busy] if self.initially else [self.busy, self.valid]
        lines = [f"active proctype {process}() {{"]
        for k, label in enumerate(order):
            more = ";" if k == 0 else ""
            if not moves:
                lines.append(f"{label}: false{more}  /* no step at all */")
                continue
            other = order[1 - k]
            lines += [f"{label}:", "  do"]
            for steps, fault in moves:
                lines += [f"  :: {d}" for dest, d in steps if dest == label]
                lines += [f"  :: {fault}"] if fault else []
            leave = [d for steps, _ in moves for dest, d in steps if dest != label]
            lines += ["  :: if"] + [f"     :: {d}" for d in leave] + [f"     fi; goto {other}", f"  od{more}"]
        return lines + ["}"]


def _end_note(system: System) -> list[str]:
    if not system.ends:
        return []
    return [" * `end` (section 17): the options are written twice, at `end_valid` (a state satisfying",
            " * an `end` formula: a valid end for SPIN) and at `busy`; each step goes to its destination's copy."]


UNBOUNDED = ("LTL cannot count ticks (`eventually within N`); a monitor would add a counter to "
             "the state, and SPIN's count would no longer be esm's. `esm check` decides it")


def _time_note(system: System) -> list[str]:
    """How time (section 16) is written: timers are globals, `tick` one more d_step."""
    if not system.timed:
        return []
    return [" * Time (section 16): each timer is a global (ticks its action has been enabled),",
            " * every step resets the timers it must in its d_step, and `tick` is the last option."]


def _move_options(t: "_Translator", system: System, move,
                  ends: "_EndLabels | None" = None) -> tuple[list[tuple[str | None, str]], str | None]:
    """A move as the d_steps that take it, each with the label it leads to (None without
    `ends`), and the option that fails an assertion where esm's product has a run-time error
    (a guard, a value or an update that cannot be computed, or a value outside its type; None
    when there is none). With `ends`, the move is two d_steps, by whether the state it leads
    to is a valid end (`_EndLabels`)."""
    at = _all([f"({t.global_names[slot]} == {src})" for slot, src, _ in move.activities])
    fault_parts, ok_parts = [], [at]
    for guard in move.guards:
        safe, shown = t.safe(guard, None, None), t.expr(guard, None, None)
        if safe is not None:
            fault_parts.append(_all([_all(ok_parts), _not(safe)]))
        ok_parts += [safe, shown]
    for target, value in move.updates:
        first = target if isinstance(target, int) else target.slots[0]
        index_ok = None if isinstance(target, int) else _all([t.safe(target.index, None, None),
                                                              t.index_ok(target, None, None)])
        valid = _all([index_ok, t.safe(value, None, None),
                      _in_type_global(t, value, system.variables[first].type)])
        if valid is not None:
            fault_parts.append(_all([_all(ok_parts), _not(valid)]))
        ok_parts.append(valid)
    distinct = _distinct_members(t, move.updates)
    if distinct is not None:  # two run-time indexes naming one member: esm's run-time error
        fault_parts.append(_all([_all(ok_parts), _not(distinct)]))
        ok_parts.append(distinct)
    ok = _all(ok_parts) or "true"
    what = _comment(" / ".join(a.text for a in move.actions) or (
        "time passes" if move.kind == "tick" else f"{move.channel} loses message {move.place + 1}"))
    assignments = _simultaneous(t, move.updates, move.activities)
    if ends is None:
        steps = [(None, f"d_step {{ {ok}; {assignments} }}  /* {move.kind}: {what} */")]
    else:
        after = ends.after(move)
        steps = [(ends.busy, f"d_step {{ {ok} && !{after}; {assignments} }}  /* {move.kind}: {what} */"),
                 (ends.valid, f"d_step {{ {ok} && {after}; {assignments} }}  /* {move.kind}: {what} */")]
    fault = _any(fault_parts)
    return steps, None if fault is None else f"{fault} -> assert(false)  /* a run-time error of: {what} */"


def _distinct_members(t: "_Translator", updates) -> str | None:
    """A condition that no two targets of a move, one of them indexed at run time, name one
    member (None: they never can)."""
    conds = []
    for i, (x, _) in enumerate(updates):
        for y, _ in updates[:i]:
            if isinstance(x, int) and isinstance(y, int) or not _target_slots(x) & _target_slots(y):
                continue
            conds.append(f"({t._member(x, None, None)} != {t._member(y, None, None)})")
    return _all(conds)


def _in_type_global(t: "_Translator", e: Expr, typ) -> str | None:
    lo, hi = _bounds(e, t.variables)
    if typ.lo <= lo and hi <= typ.hi:
        return None
    shown = t.expr(e, None, None)
    return f"({typ.lo} <= {shown} && {shown} <= {typ.hi})"


def _simultaneous(t: "_Translator", updates, activities) -> str:
    """Every right side and run-time index read before any is written (through hidden
    temporaries when one reads another's target), then the activities set."""
    targets = set().union(*(_target_slots(target) for target, _ in updates)) if updates else set()
    indexes = [None if isinstance(target, int) else target.index for target, _ in updates]
    reads_a_target = len(updates) > 1 and any(
        _reads(e, targets) or (k is not None and _reads(k, targets)) for (_, e), k in zip(updates, indexes))
    values = [t.expr(e, None, None) for _, e in updates]
    keys = [None if k is None else t.expr(k, None, None) for k in indexes]
    moves = [f"{t.global_names[slot]} = {dest}" for slot, _, dest in activities]
    if not reads_a_target:
        parts = [t._assign(target, v, k) for (target, _), v, k in zip(updates, values, keys)]
        return "; ".join(parts + moves) or "skip"
    first, then = [], []
    for i, ((target, _), v, k) in enumerate(zip(updates, values, keys)):
        first.append(f"{t._temp(str(i))} = {v}")
        if k is not None:
            first.append(f"{t._temp(f'k{i}')} = {k}")
        then.append(t._assign(target, t._temp(str(i)), None if k is None else t._temp(f"k{i}")))
    return "; ".join(first + then + moves)


def spin_nfair(processes: int) -> int:
    """The -DNFAIR that pan needs for `-f` with `processes` processes, the never claim included:
    pan refuses with weak fairness more than 4·NFAIR − 2 processes (its default NFAIR=2: 6)."""
    return max(2, -(-(processes + 2) // 4))


SPIN_VECTOR = 1024  # pan's default VECTORSZ: bytes of state vector it can hold


def spin_vectorsz(system: System, processes: int, channels: int) -> int | None:
    """The -DVECTORSZ pan needs for `system`'s state vector (None: its default holds it): a
    bound, 8 bytes a variable and 32 a process or channel, the never claim counted."""
    bound = 64 + 8 * len(system.variables) + 32 * (processes + 1 + channels)
    return None if bound <= SPIN_VECTOR else -(-bound // SPIN_VECTOR) * SPIN_VECTOR


def _vector_flag(system: System, processes: int, channels: int) -> str:
    vectorsz = spin_vectorsz(system, processes, channels)
    return "" if vectorsz is None else f" -DVECTORSZ={vectorsz}"


def _claim_recipe(machines: int, vector: str = "") -> list[str]:
    """How to check a property, with -DNFAIR when the machines and the claim are too many for
    pan's default under weak fairness (and `vector`, the -DVECTORSZ the state needs)."""
    nfair = spin_nfair(machines + 1)
    if nfair == 2:
        return [f" *   gcc -DNOREDUCE{vector} -o pan pan.c && ./pan -a -N NAME   (add -f for weak fairness)"]
    return [f" *   gcc -DNOREDUCE{vector} -DNFAIR={nfair} -o pan pan.c && ./pan -a -N NAME   (add -f for weak fairness;",
            f" *   with -f, pan allows 6 processes unless compiled so; here {machines} and the claim)"]


def _fairness_note(system: System) -> list[str]:
    if not system.fairness:
        return []
    kinds = sorted(set(system.fairness.values()))
    units = set(system.fairness)
    machines = {m.name for m in system.machines}
    if kinds == ["weak"] and units == machines:
        return [" * The file assumes weak fairness of every machine: SPIN's `-f`."]
    return [" * The file's fairness (" + ", ".join(f"{u}: {k}" for u, k in sorted(system.fairness.items()))
            + ") has no Promela counterpart beyond weak fairness of every process (`-f`)."]
