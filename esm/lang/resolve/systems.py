"""Systems: their machines laid out in a product state, the channel rules, handshakes and properties."""
from __future__ import annotations

from dataclasses import replace

from ...base.errors import Pos, did_you_mean
from .. import model as M
from .. import syntax as S
from .common import _Bail, _Instance, _Scope
from .expressions import _fold, _kind
from .shared import QUEUE_BASE


class Systems:
    """Systems, channels, handshakes and properties; part of the Resolver."""

    def _systems(self) -> dict[str, M.System]:
        decls = list(self.spec.systems)
        systems: dict[str, M.System] = {}
        if not decls:
            if not self.spec.machines:
                self.error("the file declares no machine", Pos(1, 1), "declare one: `esm NAME { … }`")
                return {}
            name = "main"
            parts = [inst for inst in self.instances.values()]
            systems[name] = self._system(name, parts, Pos(), bool(self.refused_machines))
            return systems
        for d in decls:
            if d.name in systems:
                self.error(f"system `{d.name}` is declared twice", d.pos)
                continue
            parts, lost = self._system_parts(d)
            systems[d.name] = self._system(d.name, parts, d.pos, lost, d.ends)
        return systems

    def _system_parts(self, d: S.SystemDecl) -> tuple[list[_Instance], bool]:
        """The machines of system `d`, and whether it lost one to an error (an unknown or a refused
        machine): then what only follows from the loss is not reported."""
        parts: list[_Instance] = []
        named: set[str] = set()  # a set: a system of thousands of machines stays linear
        lost = False
        for part in d.parts:
            if part.name in self.refused_machines:
                lost = True
                continue  # its declaration was refused, with an error saying why
            try:
                names = self._part_names(part)
            except _Bail:
                lost = True
                continue
            for n in names:
                inst = self.instances.get(n)
                if inst is None:
                    self.error(f"unknown machine `{n}` in system `{d.name}`", part.pos,
                               did_you_mean(n, [*self.instances, *self.families]))
                    lost = True
                    continue
                if n in named:
                    self.error(f"machine `{n}` appears twice in system `{d.name}`", part.pos,
                               "a machine appears in a system at most once")
                    continue
                named.add(n)
                parts.append(inst)
        return parts, lost

    def systems_with(self, machine: str) -> list[str]:
        """The declared systems that have `machine`."""
        having = []
        for d in self.spec.systems:
            try:
                if any(machine in self._part_names(part) for part in d.parts):
                    having.append(d.name)
            except _Bail:
                continue
        return having

    def _part_names(self, part: S.SystemPart) -> list[str]:
        if not part.indexes:
            if part.name in self.families:
                return [i.name for i in self.families[part.name]]
            return [part.name]
        return self.expand_decl_names(S.Name(part.name, part.indexes, part.pos), dict(self.consts))

    def _system(self, name: str, parts: list[_Instance], pos: Pos, lost: bool,
                own_ends: list[S.EndDecl] | None = None) -> M.System:
        lost = lost or any(p.machine is None for p in parts)
        # A machine that lost an action to an error may leave messages unmatched: no warning then.
        quiet = lost or any(p.broken for p in parts)
        parts = [p for p in parts if p.machine is not None]
        machines: list[M.Machine] = []
        slot = 0
        slot_of: dict = {}
        # The state: every machine's variables, then the shared variables, then the queues.
        end = sum(len(inst.machine.variables) for inst in parts)  # type: ignore[union-attr]
        shared = [replace(v, slot=end + k) for k, v in enumerate(self.part2.shared.values())]
        for v_orig, v in zip(self.part2.shared.values(), shared):
            slot_of[id(v_orig)] = v.slot
        channels, queues = self._channels(parts, end + len(shared))
        lengths = {f.index: channels[f.name].length_slot for f in self.part2.fifos.values()
                   if f.name in channels}
        for cname, ch in channels.items():
            if ch.kind == "fifo":
                slot_of[("queue", cname)] = ch.length_slot
        activities = self._activity_slots(parts, name)
        for inst in parts:
            m = _relocated(inst.machine, _layout(slot, end, lengths, activities))  # type: ignore[arg-type]
            for v_orig, v in zip(inst.variables.values(), m.variables):
                slot_of[id(v_orig)] = v.slot
            slot += len(m.variables)
            machines.append(m)
        system = M.System(name, machines, [], filename=self.spec.filename, shared=shared,
                          queues=queues, channels=channels, syncs=list(self.part2.syncs))
        self._channel_rules(system, parts)
        self._sync_rules(system)
        system.handshakes = self._handshakes(system, quiet)
        self._no_double_assignment(system)
        system.properties = self._properties(system, parts, slot_of, lost)
        system.ends = (self._ends(self._end_scope, self.spec.ends)
                       + self._ends(replace(self._end_scope, where="system end"), own_ends or []))
        system.uncontrollable = list(self.part2.uncontrollable)
        self.lay_out_timers(system)  # type: ignore[attr-defined]
        system.fairness = self._fairness(system)
        return system

    def _activity_slots(self, parts: list[_Instance], system: str) -> dict[int, int]:
        """Where each machine's activity lies in the system's state, by the machine's index
        among the file's; a machine whose guard reads one the system lacks is an error there."""
        order = list(self.instances)
        slots, at = {}, 0
        for inst in parts:
            slots[order.index(inst.name)] = at
            at += len(inst.machine.variables)  # type: ignore[union-attr]
        present = {inst.name for inst in parts}
        for inst in parts:
            for other, pos in inst.activity_reads.items():
                if other not in present:
                    self.error(f"`{inst.name}` reads `{other}@…`, but system `{system}` has no "
                               f"machine `{other}`", pos, f"add `{other}` to system `{system}`")
                    slots.setdefault(order.index(other), 0)  # the error stands; keep building
        return slots

    def _channels(self, parts: list[_Instance], start: int) -> tuple[dict[str, M.Channel], list[M.Variable]]:
        """The system's fifo and broadcast channels; each fifo's queue laid out from `start`: its
        length, then each place's fields (their types declared with `of`, or the messages')."""
        channels: dict[str, M.Channel] = {}
        queues: list[M.Variable] = []
        for name, pos in self.part2.broadcasts.items():
            channels[name] = M.Channel(name, "broadcast", pos=pos)
        for fifo in self.part2.fifos.values():
            types = fifo.field_types or self._message_types(parts, fifo.name)
            if types is None:
                types = []  # no machine of this system uses it: it stays empty
            length = M.Variable("", f"len({fifo.name})", M.RangeType(0, fifo.capacity), 0, "queue",
                                slot=start + len(queues), pos=fifo.pos)
            queues.append(length)
            places = []
            for place in range(fifo.capacity):
                slots = []
                for k, t in enumerate(types):
                    label = f"{fifo.name}[{place}]" + (f".{k + 1}" if len(types) > 1 else "")
                    queues.append(M.Variable("", label, t, t.lo, "queue", slot=start + len(queues),
                                             pos=fifo.pos))
                    slots.append(queues[-1].slot)
                places.append(tuple(slots))
            channels[fifo.name] = M.Channel(fifo.name, "fifo", fifo.capacity, fifo.lossy, tuple(types),
                                            length.slot, tuple(places), fifo.pos)
        return channels, queues

    def _message_types(self, parts: list[_Instance], channel: str) -> list[M.Type] | None:
        """A fifo channel's field types from the first send or receive on it: values by their
        type, labels as the enumeration of the labels its actions use in that field."""
        actions = [a for inst in parts for a in inst.machine.actions  # type: ignore[union-attr]
                   if a.channel == channel and a.op in ("send", "receive")]
        if not actions:
            return None
        first = actions[0]
        types: list[M.Type] = []
        for k, f in enumerate(first.fields):
            if f.kind == "label":
                labels = [a.fields[k].label for a in actions if len(a.fields) > k
                          and a.fields[k].kind == "label"]
                types.append(M.EnumType(tuple(dict.fromkeys(labels))))  # type: ignore[arg-type]
            else:
                t = f.type or M.RangeType(0, 1)
                if not isinstance(t, (M.EnumType, M.BoolType)):
                    t = _range_of(actions, k, t)
                types.append(t)
        return types

    def _messages_agree(self, system: M.System) -> None:
        """On a fifo channel every send and receive has the channel's fields (arity and types)."""
        for name, ch in system.channels.items():
            if ch.kind != "fifo":
                continue
            for m in system.machines:
                for a in m.actions:
                    if a.channel != name:
                        continue
                    if len(a.fields) != len(ch.field_types):
                        self.error(f"`{a.op_text}` has {len(a.fields)} field(s); messages on fifo channel "
                                   f"`{name}` have {len(ch.field_types)}", a.pos,
                                   "every send and receive on a fifo channel has the same fields")
                        continue
                    for f, t in zip(a.fields, ch.field_types):
                        if f.kind == "label":
                            ok = isinstance(t, M.EnumType) and f.label in t.values
                        else:
                            ok = f.type is not None and t.same_as(f.type)
                        if not ok:
                            self.error(f"a field of `{a.op_text}` is {_kind(f.type) if f.type else 'a label'}, "
                                       f"but messages on `{name}` carry {_kind(t)} there", a.pos,
                                       "declare the message's types: `channel k : fifo N of (T1, T2)`")

    def _sync_rules(self, system: M.System) -> None:
        """A sync event that only one machine of the system has is its local event: a warning."""
        for event in system.syncs:
            having = [m for m in system.machines if any(a.event == event for a in m.actions)]
            # A plant (a file with `uncontrollable`) shares its events with the supervisor to come.
            if len(having) == 1 and not self.part2.uncontrollable:
                a = next(a for a in having[0].actions if a.event == event)
                self.warning(f"sync event `{event}` is used only by `{having[0].name}`: it is a local "
                             "event of that machine", a.pos, "a sync event steps every machine that has it")

    def _no_double_assignment(self, system: M.System) -> None:
        """Two actions that step together may not both assign one variable named by constants
        (sections 10 and 18): every step that takes both would assign it twice. Members chosen at
        run time (`fork[k] := …`) are checked when the step is taken."""
        for a, b in _stepping_together(system):
            twice = _constant_targets(a) & _constant_targets(b)
            if twice:
                var = system.variables[min(twice)]
                self.error(f"`{var.qualname}` is assigned twice in one step: by `{a.text}` in "
                           f"`{a.machine}` and by `{b.text}` in `{b.machine}`", b.pos,
                           "the updates of a step are made together: let one action assign it")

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
            if channel in self.part2.broadcasts:
                continue  # any machine may send on a broadcast channel, any may receive
            s_machines = _owners(senders.get(channel, []))
            r_machines = _owners(receivers.get(channel, []))
            for group, what in ((senders.get(channel, []), "sends"), (receivers.get(channel, []), "receives")):
                owners = _owners(group)
                if len(owners) > 1:
                    second = next(a for a in group if a.machine == owners[1])
                    kind = "fifo channel" if channel in self.part2.fifos else "channel"
                    self.error(f"{kind} `{channel}` has {what} in two machines, `{owners[0]}` and "
                               f"`{owners[1]}`", second.pos,
                               "a channel connects exactly two machines, in one direction"
                               + ("; declare it `broadcast` for many" if kind == "channel" else ""))
            both = set(s_machines) & set(r_machines)
            for mname in both:
                a = next(x for x in receivers[channel] if x.machine == mname)
                self.error(f"machine `{mname}` both sends and receives on channel `{channel}`", a.pos,
                           "there is no internal communication: use another channel, to another machine")

    def _handshakes(self, system: M.System, quiet: bool = False) -> list[M.Handshake]:
        rendezvous = [a for m in system.machines for a in m.actions if a.op in ("send", "receive")
                      and a.channel not in system.channels]
        self._messages_agree(system)
        sends = [a for a in rendezvous if a.op == "send"]
        receives = [a for a in rendezvous if a.op == "receive"]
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
                if M.fields_match(s.fields, r.fields):
                    result.append(M.Handshake(s, r))
                    matched.update((id(s), id(r)))
        for s in sends:
            data_receives = [r for r in by_channel.get(s.channel, [])  # type: ignore[arg-type]
                             if r.target is not None and r.machine != s.machine]
            if id(s) not in matched and s.term is not None and data_receives:
                r = data_receives[0]
                target = variables[r.target]  # type: ignore[index]
                self.type_conflict(target, f"type mismatch in message: `{s.op_text}` sends "
                                   f"{_kind(s.term_type)}, but `{r.op_text}` in `{r.machine}` receives "
                                   f"{_kind(target.type)}", s.pos,
                                   "a send matches a receive into a variable of the message's type")
                matched.update(id(a) for a in (s, *data_receives))  # the error says it all
        for a in [*sends, *receives]:
            if id(a) not in matched and not quiet:
                self.warning(_unmatched_message(a, system), a.pos,
                             "check the channel name and the message's label or type")
        return result

    def _properties(self, system: M.System, parts: list[_Instance], slot_of: dict[int, int],
                    lost: bool = False) -> list[M.Property]:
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
                       ambiguous, "property", incomplete=lost, system=system.name)
        self._end_scope = scope  # `end FORMULA` reads what properties read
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

    def _ends(self, scope: _Scope, decls: list[S.EndDecl]) -> list[M.Expr]:
        """The `end FORMULA` declarations of a system (section 17: the file's, then those inside its
        own declaration): state formulas, without temporal operators."""
        ends = []
        for d in decls:
            if _has_temporal(d.formula):
                self.error("`end` takes a state formula, without temporal operators", d.formula.pos,
                           "write `end (P)` with P about one state, e.g. `end count(Leg, S) = 6`")
                continue
            try:
                expr, t = self.compile(d.formula, scope, M.BOOL)
            except _Bail:
                continue
            self._want(d.formula, t, M.BOOL, "an `end` declaration")
            ends.append(expr)
        return ends

    def _property(self, p: S.PropertyDecl, scope: _Scope) -> M.Property:
        f = p.formula
        if not _has_temporal(f):
            self.error("a property must say when it holds", f.pos, f"write `always {p.text}` for an invariant")
            raise _Bail
        if isinstance(f, S.Temporal) and f.op == "reachable":
            return self._reachable(p, f, scope)
        bounded = self.bounded_property(p, scope)  # type: ignore[attr-defined]
        if bounded is not None:
            return bounded
        body, negate = _invariant_body(f)
        if body is not None:
            expr, t = self.compile(body, scope, M.BOOL)
            self._want(body, t, M.BOOL, "a property")
            if negate:
                expr = _fold(M.Unary("not", expr))
            return M.Property(p.name, "invariant", expr, p.text, p.pos)
        return M.Property(p.name, "ltl", M.TRUE, p.text, p.pos, ltl=self._ltl(f, scope))

    def _reachable(self, p: S.PropertyDecl, f: S.Temporal, scope: _Scope) -> M.Property:
        """`reachable P` (section 14): P a state formula that some reachable state satisfies."""
        body = f.args[0]
        if _has_temporal(body):
            self.error("`reachable` takes a state formula, without temporal operators",
                       body.pos, "write `reachable (P)` with P about one state")
            raise _Bail
        expr, t = self.compile(body, scope, M.BOOL)
        self._want(body, t, M.BOOL, "a property")
        return M.Property(p.name, "reachable", expr, p.text, p.pos)

    def _ltl(self, node: S.Node, scope: _Scope) -> M.LtlFormula:
        """The linear-time tree of `node`; its maximal state subformulas become compiled atoms."""
        if not _has_temporal(node):
            expr, t = self.compile(node, scope, M.BOOL)
            self._want(node, t, M.BOOL, "a property")
            return M.Atom(expr)
        if isinstance(node, S.UnaryOp) and node.op == "not" and _is_reachable(node.arg):
            self.error("`not reachable P` is not allowed", node.pos,
                       "a state that is never reached is `never P`: write `never P`")
            raise _Bail
        if _is_reachable(node):
            self.error("`reachable` is a whole property; it cannot stand inside a formula",
                       node.pos, "write it on its own: `property NAME : reachable P`")
            raise _Bail
        if isinstance(node, S.Temporal):
            args = tuple(self._ltl(a, scope) for a in node.args)
            if node.op == "never":
                return M.Temporal("always", (M.Temporal("not", args),))
            return M.Temporal(node.op, args)
        if isinstance(node, S.UnaryOp) and node.op == "not":
            return M.Temporal("not", (self._ltl(node.arg, scope),))
        if isinstance(node, S.BinaryOp) and node.op in ("and", "or", "implies"):
            return M.Temporal(node.op, (self._ltl(node.left, scope), self._ltl(node.right, scope)))
        if isinstance(node, S.Quantifier) and node.kind in ("forall", "exists"):
            self._fresh_bound_name(node.var, scope.env, node.pos)
            values = self.const_range(node.range, scope.env, empty_ok=True)
            weight = self.reserve_quantified(len(values), scope.weight, node)
            parts = [self._ltl(node.body, replace(scope, env={**scope.env, node.var: v}, weight=weight))
                     for v in values]
            if not parts:
                return M.Atom(M.Const(int(node.kind == "forall")))
            return _balanced("and" if node.kind == "forall" else "or", parts)
        self.error("a temporal operator cannot stand inside this expression", getattr(node, "pos", Pos()),
                   "temporal operators combine with `not`, `and`, `or`, `->` and quantifiers only")
        raise _Bail

    def _fairness(self, system: M.System) -> dict[str, str]:
        """Fairness unit -> "weak" | "strong" from the file's `fair` declarations (strong wins).
        A unit is a machine, or with `fair KIND actions` each action of the machine on its own."""
        fairness: dict[str, str] = {}
        in_system = {m.name for m in system.machines}
        for d in self.spec.fairness:
            if d.kind not in ("weak", "strong"):
                self.error(f"unknown fairness `{d.kind}`", d.kind_pos,
                           "write `fair weak` or `fair strong`, optionally followed by machines")
                continue
            names = [m.name for m in system.machines] if not d.parts else self._fair_names(d)
            for n in names:
                if n not in in_system:
                    continue
                units = [M.action_unit(a) for a in system.machine(n).actions] if d.actions else [n]
                for unit in units:
                    if fairness.get(unit) != "strong":
                        fairness[unit] = d.kind
        return fairness

    def _fair_names(self, d: S.FairDecl) -> list[str]:
        names: list[str] = []
        for part in d.parts:
            try:
                found = self._part_names(part)
            except _Bail:
                continue
            for n in found:
                if n not in self.instances:
                    self.error(f"unknown machine `{n}` in `fair`", part.pos,
                               did_you_mean(n, [*self.instances, *self.families]))
                else:
                    names.append(n)
        return names


def _has_temporal(node: S.Node) -> bool:
    """Whether a temporal operator occurs in `node` outside any arithmetic (where it is an error)."""
    if isinstance(node, S.Temporal):
        return True
    if isinstance(node, S.UnaryOp) and node.op == "not":
        return _has_temporal(node.arg)
    if isinstance(node, S.BinaryOp) and node.op in ("and", "or", "implies"):
        return _has_temporal(node.left) or _has_temporal(node.right)
    if isinstance(node, S.Quantifier) and node.kind in ("forall", "exists"):
        return _has_temporal(node.body)
    return False


def _is_reachable(node: S.Node) -> bool:
    return isinstance(node, S.Temporal) and node.op == "reachable"


def _invariant_body(f: S.Node) -> tuple[S.Node | None, bool]:
    """(P, negate) when `f` is `always P`, `never P` or `always never P` with P a state formula."""
    if not (isinstance(f, S.Temporal) and f.op in ("always", "never")):
        return None, False
    negate = f.op == "never"
    body = f.args[0]
    if isinstance(body, S.Temporal) and body.op == "never" and not negate:
        body, negate = body.args[0], True
    if _has_temporal(body):
        return None, False
    return body, negate


def _balanced(op: str, parts: list[M.LtlFormula]) -> M.LtlFormula:
    if len(parts) == 1:
        return parts[0]
    mid = len(parts) // 2
    return M.Temporal(op, (_balanced(op, parts[:mid]), _balanced(op, parts[mid:])))


def _layout(offset: int, end: int, lengths: dict[int, int], activities: dict[int, int]):
    """Machine-local slot numbers → the system's: the machine's own variables from `offset`,
    shared variable k at `end + k`, the length of the file's fifo channel j where it lies, the
    activity of the file's machine k where that machine's variables begin."""
    def slot(i: int) -> int:
        if i < M.SHARED_BASE:
            return i + offset
        if i < QUEUE_BASE:
            return end + i - M.SHARED_BASE
        if i < M.ACTIVITY_BASE:
            return lengths[i - QUEUE_BASE]
        return activities[i - M.ACTIVITY_BASE]
    return slot


def _shift(e: M.Expr, slot) -> M.Expr:
    return M.map_slots(e, lambda i: M.Slot(slot(i)))


def _relocated(m: M.Machine, slot) -> M.Machine:
    """A copy of machine `m` laid out in a product state by `slot` (see `_layout`)."""
    variables = [replace(v, slot=slot(i)) for i, v in enumerate(m.variables)]
    actions = []
    for a in m.actions:
        fields = tuple(replace(f, expr=_shift(f.expr, slot) if f.expr is not None else None,
                               target=M.map_target(f.target, slot) if f.target is not None else None)
                       for f in a.fields)
        actions.append(replace(
            a, guard=_shift(a.guard, slot), fields=fields,
            assignments=tuple((M.map_target(s, slot), _shift(e, slot)) for s, e in a.assignments),
            term=_shift(a.term, slot) if a.term is not None else None,
            target=slot(a.target) if a.target is not None else None))
    return replace(m, activity=variables[0], data=variables[1:], actions=actions)


def _range_of(actions: list[M.Action], k: int, t: M.Type) -> M.Type:
    """An integer field's type: the widest receiving variable's (values outside it are run-time
    errors of the send), else the send's."""
    targets = [a.fields[k].type for a in actions if a.op == "receive" and len(a.fields) > k
               and a.fields[k].kind == "target" and isinstance(a.fields[k].type, M.RangeType)]
    if targets:
        return M.RangeType(min(x.lo for x in targets), max(x.hi for x in targets))  # type: ignore[union-attr]
    return t if isinstance(t, M.RangeType) and t.size <= 1 << 16 else M.RangeType(0, 255)


def _owners(actions: list[M.Action]) -> list[str]:
    seen: list[str] = []
    for a in actions:
        if a.machine not in seen:
            seen.append(a.machine)
    return seen


def _unmatched_message(a: M.Action, system: M.System) -> str:
    verb = "send" if a.op == "send" else "receive"
    peer = "receive" if a.op == "send" else "send"
    return (f"{verb} `{a.op_text}` in `{a.machine}` can never happen: no {peer} on `{a.channel}` in "
            f"system `{system.name}` matches it")


def _stepping_together(system: M.System):
    """Each pair of actions, of two machines, that some step takes together: a handshake's send
    and a receive it meets; two actions of one sync event; a broadcast's send and a receive it
    meets, and two receives (of two machines) that one send meets."""
    yield from ((h.send, h.receive) for h in system.handshakes if _may_meet(h.send, h.receive))
    for event in system.syncs:
        having = [[a for a in m.actions if a.event == event] for m in system.machines]
        having = [group for group in having if group]
        for i, group in enumerate(having):
            for other in having[i + 1:]:
                yield from ((a, b) for a in group for b in other)
    seen: set[tuple[int, int]] = set()
    for name, ch in system.channels.items():
        if ch.kind != "broadcast":
            continue
        actions = [a for m in system.machines for a in m.actions if a.channel == name]
        for s in (a for a in actions if a.op == "send"):
            met = [r for r in actions if r.op == "receive" and r.machine != s.machine and _may_meet(s, r)]
            yield from ((s, r) for r in met)
            for i, r in enumerate(met):
                for q in met[i + 1:]:
                    if q.machine != r.machine and (id(r), id(q)) not in seen:
                        seen.add((id(r), id(q)))
                        yield r, q


def _may_meet(send: M.Action, receive: M.Action) -> bool:
    """Whether a receive can take a send's message: their fields agree, and no constant field of the receive differs from a constant the send sends there."""
    if not M.fields_match(send.fields, receive.fields):
        return False
    return not any(rf.kind == "match" and isinstance(sf.expr, M.Const) and isinstance(rf.expr, M.Const)
                   and sf.expr.value != rf.expr.value for sf, rf in zip(send.fields, receive.fields))


def _constant_targets(action: M.Action) -> set[int]:
    """The slots an action's updates assign, where the names and their indexes are constants."""
    return {target for target, _ in action.assignments if isinstance(target, int)}
