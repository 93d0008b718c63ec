"""A checked system → Promela machine by machine (`esm export --promela --per-machine`).

The product form (esm.export.promela) writes esm's moves as one process, so SPIN checks esm's
exploration of them but not how they are built. This form leaves the building to SPIN where
Promela has the construct, and writes the rest as one atomic block per step:

- every variable of a machine (its activity too) and every shared variable is a global, so that
  a step of several machines can read and write all of theirs; each machine is an
  `active proctype` whose `do` loop offers the steps it starts. A process's location never
  changes (every option is one `d_step` or `atomic`), so SPIN's stored states are esm's;
- a local action is one `d_step`;
- a handshake is a rendezvous (`[0]`) channel: the sender offers `c!tag, fields`, the tag naming
  the send when its guard holds; each receive accepts it with `c?eval(…), …`, constant fields and
  command labels matched by SPIN. The receiver's `atomic` then stores the values and does both
  update blocks and both destinations;
- a `sync` event is an `atomic` in the first participant's process: every other participant
  picks one of its enabled actions on the event (a nondeterministic `if`: SPIN enumerates the
  choices), then all update blocks are evaluated and assigned together;
- a `broadcast` send is an `atomic` in the sender's process: every other machine picks one of
  its enabled receives, or misses the message (`else`) when it has none;
- a `fifo` channel is a Promela channel of its capacity: a send is `k!…` (SPIN blocks it when
  full), a receive `k?…` with SPIN matching the constant fields against the head; a `lossy`
  channel has a process of its own whose option per place removes that message (a `d_step`
  that turns the queue round once, keeping every other message in order).

Within an `atomic`, SPIN stores no intermediate state; its scratch variables are globals that the
block resets before it ends (their values are then constant in every stored state, and SPIN
restores them when it backtracks inside the block, as it does not a `hidden` variable).
A run-time error is an option that fails `assert(false)` where esm reports it: for a step of one
machine written with the step; for a step of several machines written from esm's move (as in the
product form), so what SPIN checks on those is which steps exist, not when they fail.
Time (section 16) and `end` (section 17) have no machine-by-machine form: refused, with a hint to
use the product form.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..base.errors import NOWHERE, Diagnostic, SpecError
from ..check.moves import Move, fields_of, moves_of
from ..lang.model import Action, Channel, Field, Machine, Select, System, fields_match
from .promela import (
    NO_RECEIVE,
    NO_SEND,
    PromelaExport,
    _all,
    _any,
    _bounds,
    _c_type,
    _claims,
    _comment,
    _move_options,
    _vector_flag,
    export_promela,
    _not,
    _simultaneous,
    _target_slots,
    _Translator,
)

__all__ = ["export_promela_machines", "to_promela_machines"]

NOBODY = 255  # a broadcast receiver's pick when it misses the message
FAULT = "assert(false)  /* a run-time error */"


@dataclass
class _Part:
    """One candidate action of a participant of a step: `pick` the condition that it is the one
    chosen (None: the only one), `stored` the received values it stores (slot, value, its bounds)."""

    action: Action
    machine: Machine
    pick: str | None = None
    stored: list[tuple[int, str, tuple[int, int]]] = field(default_factory=list)


def refusal(system: System) -> Diagnostic | None:
    """Why `system` has no machine-by-machine form (None: it has one)."""
    if system.timed:
        timed = next(a for m in system.machines for a in m.actions if a.timed)
        return Diagnostic("error", "`--per-machine` cannot write time (`within`): every step of "
                          "every machine resets timers", timed.pos,
                          "export without `--per-machine`: the product form writes time", system.filename)
    if system.ends:
        return Diagnostic("error", "`--per-machine` cannot write `end`: SPIN's valid end states are "
                          "labels of processes, not a formula of the state", NOWHERE,
                          "export without `--per-machine`: the product form writes `end`", system.filename)
    return None


class _Writer:
    def __init__(self, system: System):
        self.system = system
        self.t = t = _Translator(system)
        queues = {v.slot for v in system.queues}
        t.global_names = [None if v.slot in queues else t.names.get("variable", v.qualname)
                          for v in system.variables]  # type: ignore[misc]
        self.fifo = {n: ch for n, ch in system.channels.items() if ch.kind == "fifo"}
        used = sorted({a.channel for m in system.machines for a in m.actions if a.channel})
        self.chan = {n: t.names.get("channel", n) for n in sorted(set(used) | set(system.channels))}
        for n, ch in self.fifo.items():
            t.global_names[ch.length_slot] = f"len({self.chan[n]})"
        self.rendezvous = [n for n in used if n not in system.channels]
        self.options: dict[str, list[str]] = {m.name: [] for m in system.machines}
        self.scratch: list[str] = []  # globals of the atomic block being written
        self.scratch_all: list[str] = []  # … of every atomic block, 0 in every stored state
        self.hidden: list[str] = []  # temporaries of the d_steps
        self.labels: dict[str, int] = {}  # command labels in messages, as codes
        self.tags: dict[int, int] = {}  # id of a send on a rendezvous channel -> its tag

    # -- names

    def temp(self, key: str, hidden: bool = False) -> str:
        name = self.t.names.get("temp", key)
        kept = self.hidden if hidden else self.scratch
        if name not in kept:
            kept.append(name)
        return name

    def code(self, label: str) -> int:
        return self.labels.setdefault(label, len(self.labels))

    def at(self, a: Action) -> str:
        return f"({self.t.global_names[self.system.machine(a.machine).activity.slot]} == {a.source})"

    def ready(self, a: Action) -> str:
        """`a` can be taken by its machine: at its source, its guard computable and true."""
        m = self.system.machine(a.machine)
        return _all([self.at(a), self.t.safe(a.guard, m, None), self.t.expr(a.guard, m, None)]) or "true"

    def value(self, e, m: Machine) -> str:
        """A value that never stops pan: 0 where it cannot be computed (esm's move then fails)."""
        safe = self.t.safe(e, m, None)
        shown = self.t.expr(e, m, None)
        return shown if safe is None else f"({safe} -> {shown} : 0)"

    # -- steps of one machine

    def local(self, a: Action) -> None:
        slot = self.system.machine(a.machine).activity.slot
        move = Move("local", (a,), ((slot, a.source, a.dest),), (a.guard,), a.assignments)
        steps, fault = _move_options(self.t, self.system, move)
        self.options[a.machine] += [d for _, d in steps] + ([fault] if fault else [])

    def updates_ok(self, a: Action, m: Machine) -> str | None:
        """The update block of `a` can be computed, its values lie in their types, its run-time
        indexes in range and name distinct members."""
        t = self.t
        return _all([_all([t.value_ok(e, t._target_var(x).type, m, None), t.target_ok(x, m, None)])
                     for x, e in a.assignments] + [t.distinct(a, m)])

    def block(self, a: Action, first: str | None = None) -> str:
        """`first` (a check), then `a`'s update block and destination in a d_step: a run-time
        error fails the assertion instead."""
        m = self.system.machine(a.machine)
        slot = m.activity.slot
        body = _simultaneous(self.t, a.assignments, [(slot, a.source, a.dest)])
        fault = _any([first, _not(self.updates_ok(a, m))])
        return body if fault is None else f"if :: {fault} -> {FAULT} :: else -> {body} fi"

    def fifo_send(self, a: Action, ch: Channel) -> None:
        m, t = self.system.machine(a.machine), self.t
        values, valid = [], []
        for k, f in enumerate(fields_of(a)):
            if f.kind == "label":
                values.append(str(ch.field_types[k].encode(f.label)))  # type: ignore[union-attr]
                continue
            values.append(self.value(f.expr, m))
            valid.append(t.value_ok(f.expr, self.system.variables[ch.place_slots[0][k]].type, m, None))
        safe, guard = t.safe(a.guard, m, None), t.expr(a.guard, m, None)
        send = f"{self.chan[ch.name]}!{','.join(values)}"
        bad_values = _not(_all(valid))
        enter = _all([self.at(a), f"nfull({self.chan[ch.name]})", guard if safe is None else f"(!{safe} || {guard})"])
        then = self.block(a)
        if bad_values is not None or safe is not None:
            then = f"if :: {_any([_not(safe), bad_values])} -> {FAULT} :: else -> {send}; {then} fi"
        else:
            then = f"{send}; {then}"
        self.options[a.machine].append(f"d_step {{ {enter} -> {then} }}  /* {_comment(a.text)} */")

    def fifo_receive(self, a: Action, ch: Channel) -> None:
        m, t = self.system.machine(a.machine), self.t
        take, poll = [], []
        for k, f in enumerate(fields_of(a)):
            if f.kind == "target":
                take.append(t.global_names[f.target])
                poll.append("_")
                continue
            code = (str(ch.field_types[k].encode(f.label)) if f.kind == "label"  # type: ignore[union-attr]
                    else t.expr(f.expr, m, None))
            take.append(f"eval({code})")
            poll.append(f"eval({code})")
        k = self.chan[ch.name]
        safe, guard = t.safe(a.guard, m, None), t.expr(a.guard, m, None)
        polled = f"{k}?[{','.join(poll)}]"
        then = f"{k}?{','.join(take)}; {self.block(a)}"
        if safe is None:
            enter = _all([self.at(a), guard, polled])
        else:
            enter = _all([self.at(a), f"nempty({k})", f"(!{safe} || ({guard} && {polled}))"])
            then = f"if :: !{safe} -> {FAULT} :: else -> {then} fi"
        self.options[a.machine].append(f"d_step {{ {enter} -> {then} }}  /* {_comment(a.text)} */")

    def loss(self, ch: Channel) -> list[str]:
        """One option per place: the message there is lost, the others keep their order."""
        k = self.chan[ch.name]
        n, i = self.temp(f"{ch.name}_length", hidden=True), self.temp(f"{ch.name}_place", hidden=True)
        fields = [self.temp(f"{ch.name}_field{j}", hidden=True) for j in range(len(ch.place_slots[0]))]
        msg = ",".join(fields)
        return [f"d_step {{ len({k}) > {p} -> {n} = len({k}); {i} = 0; "
                f"do :: {i} < {n} -> {k}?{msg}; if :: {i} != {p} -> {k}!{msg} :: else -> skip fi; {i}++ "
                f":: else -> break od; {n} = 0; {i} = 0; " + "; ".join(f"{x} = 0" for x in fields)
                + f" }}  /* message {p + 1} is lost */" for p in range(ch.capacity)]

    # -- steps of several machines

    def commit(self, parts: list[_Part]) -> list[str]:
        """The statements that end a step of several machines: the received values stored (a
        value outside its variable's type fails), every update block evaluated in that state,
        checked, assigned together, and every participant moved to its destination."""
        t, out = self.t, []
        for p in parts:
            for slot, shown, (lo, hi) in p.stored:
                typ = self.system.variables[slot].type
                store = f"{t.global_names[slot]} = {shown}"
                if not (typ.lo <= lo and hi <= typ.hi):
                    store = f"if :: ({typ.lo} <= {shown} && {shown} <= {typ.hi}) -> {store} :: else -> {FAULT} fi"
                out.append(_when(p.pick, store))
        members: list[tuple[_Part, object, str]] = []
        writes: list[list[str]] = []
        for j, p in enumerate(parts):
            first, then = [], []
            ok = self.updates_ok(p.action, p.machine)
            if ok is not None:
                first.append(f"if :: {ok} -> skip :: else -> {FAULT} fi")
            for i, (x, e) in enumerate(p.action.assignments):
                u = self.temp(f"u{j}_{i}")
                first.append(f"{u} = {t.expr(e, p.machine, None)}")
                k = None
                if isinstance(x, Select):
                    k = self.temp(f"k{j}_{i}")
                    first.append(f"{k} = {t.expr(x.index, p.machine, None)}")
                    members.append((p, x, k))
                then.append(t._assign(x, u, k))
            slot = p.machine.activity.slot
            then.append(f"{t.global_names[slot]} = {p.action.dest}")
            if first:
                out.append(_when(p.pick, "; ".join(first)))
            writes.append(then)
        out += self.distinct_members(members, parts)
        out += [_when(p.pick, "; ".join(then)) for p, then in zip(parts, writes)]
        return out

    def distinct_members(self, members, parts: list[_Part]) -> list[str]:
        """Two participants writing one array member chosen at run time: a run-time error."""
        out = []
        for i, (p, x, k) in enumerate(members):
            for q, y, h in members[:i]:
                if q.machine is p.machine or not _target_slots(x) & _target_slots(y):
                    continue
                same = _all([p.pick, q.pick, f"({_member(x, k)} == {_member(y, h)})"])
                out.append(f"if :: {same} -> {FAULT} :: else -> skip fi")
        for p in parts:  # a run-time member of one participant against another's fixed target
            for x, _ in p.action.assignments:
                if not isinstance(x, int):
                    continue
                for q, y, h in members:
                    if q.machine is not p.machine and x in y.slots:
                        same = _all([p.pick, q.pick, f"({_member(y, h)} == {x})"])
                        out.append(f"if :: {same} -> {FAULT} :: else -> skip fi")
        return out

    def atomic(self, machine: str, enter: str, body: list[str], what: str) -> None:
        """An option of `machine`'s process: `enter`, then `body` without interleaving, then
        every scratch variable it used set back to 0."""
        used = list(self.scratch)
        self.scratch.clear()
        reset = [f"{v} = 0" for v in used]
        self.scratch_all.extend(v for v in used if v not in self.scratch_all)
        self.options[machine].append(f"atomic {{ {enter} -> " + "; ".join(body + reset) + f" }}  /* {_comment(what)} */")

    def pick(self, machine: Machine, choices: list[tuple[str, int]], miss: bool) -> tuple[str, str]:
        """A nondeterministic choice among `choices` (condition, index): the pick variable and the
        statement; with `miss`, `else` picks nobody."""
        var = self.temp(f"pick_{machine.name}")
        options = [f":: {cond} -> {var} = {i}" for cond, i in choices]
        if miss:
            options.append(f":: else -> {var} = {NOBODY}")
        return var, "if " + " ".join(options) + " fi"

    def sync(self, event: str, participants: list[list[Action]]) -> None:
        first, *others = participants
        for a in first:
            body, parts = [], [_Part(a, self.system.machine(a.machine))]
            for actions in others:
                m = self.system.machine(actions[0].machine)
                var, choose = self.pick(m, [(self.ready(b), i) for i, b in enumerate(actions)], miss=False)
                body.append(choose)
                parts += [_Part(b, m, f"({var} == {i})") for i, b in enumerate(actions)]
            enabled = [_any([self.ready(b) for b in actions]) for actions in others]
            self.atomic(a.machine, _all([self.ready(a), *enabled]) or "true", body + self.commit(parts),
                        f"sync {event}: " + a.text)

    def broadcast(self, s: Action, name: str) -> None:
        sender, t = self.system.machine(s.machine), self.t
        sent = fields_of(s)
        values: dict[int, str] = {}
        body = []
        for k, f in enumerate(sent):
            if f.kind == "value":
                values[k] = self.temp(f"sent{k}")
                body.append(f"{values[k]} = {t.expr(f.expr, sender, None)}")
        parts = [_Part(s, sender)]
        for m in self.system.machines:
            receives = [r for r in m.actions if r.op == "receive" and r.channel == name
                        and m.name != s.machine and fields_match(sent, fields_of(r))]
            if not receives:
                continue
            choices = [(_all([self.ready(r)] + [f"({values[k]} == {t.expr(f.expr, m, None)})"
                                                for k, f in enumerate(fields_of(r)) if f.kind == "match"]), i)
                       for i, r in enumerate(receives)]
            var, choose = self.pick(m, choices, miss=True)
            body.append(choose)
            for i, r in enumerate(receives):
                stored = [(f.target, values[k], _bounds(sent[k].expr, self.system.variables))
                          for k, f in enumerate(fields_of(r)) if f.kind == "target"]
                parts.append(_Part(r, m, f"({var} == {i})", stored))
        safe = _all([t.safe(f.expr, sender, None) for f in sent if f.kind == "value"])
        self.atomic(s.machine, _all([self.ready(s), safe]) or "true", body + self.commit(parts),
                    f"broadcast {s.text}")

    def handshake_send(self, s: Action, width: int) -> None:
        m = self.system.machine(s.machine)
        tag = self.tags.setdefault(id(s), 2 + len(self.tags))
        fields = [str(self.code(f.label)) if f.kind == "label" else self.value(f.expr, m) for f in fields_of(s)]
        fields += ["0"] * (width - len(fields))
        safe = _all([self.t.safe(f.expr, m, None) for f in fields_of(s) if f.kind == "value"])
        when = _all([self.ready(s), safe]) or "true"
        self.options[s.machine].append(f"{self.chan[s.channel]}!({when} -> {tag} : {NO_SEND}),"
                                       f"{','.join(fields)}  /* {_comment(s.text)} */")

    def handshake_receive(self, r: Action, sends: list[Action], width: int) -> None:
        m, t = self.system.machine(r.machine), self.t
        for s in sends:
            if not _may_meet(fields_of(s), fields_of(r)):
                continue
            tag = self.tags.setdefault(id(s), 2 + len(self.tags))
            sender = self.system.machine(s.machine)
            accepts, stored = [], []
            for k, (sf, rf) in enumerate(zip(fields_of(s), fields_of(r))):
                if rf.kind == "target":
                    v = self.temp(f"got{k}")
                    accepts.append(v)
                    stored.append((rf.target, v, _bounds(sf.expr, self.system.variables)))
                elif rf.kind == "match":
                    accepts.append(f"eval({t.expr(rf.expr, m, None)})")
                else:
                    accepts.append(f"eval({self.code(rf.label)})")
            accepts += ["_"] * (width - len(accepts))
            parts = [_Part(s, sender), _Part(r, m, None, stored)]
            received = f"{self.chan[r.channel]}?eval(({self.ready(r)} -> {tag} : {NO_RECEIVE})),{','.join(accepts)}"
            self.atomic(r.machine, received, self.commit(parts), f"{s.text} / {r.text}")

    # -- the whole model

    def on(self, channel: str, op: str) -> list[Action]:
        """Every action of the system that does `op` ("send", "receive") on `channel`."""
        return [a for m in self.system.machines for a in m.actions if a.op == op and a.channel == channel]

    def width(self, channel: str) -> int:
        """The most fields of a message on a rendezvous channel (its Promela message, tag aside)."""
        return max(len(fields_of(a)) for a in self.on(channel, "send") + self.on(channel, "receive"))

    def write(self) -> None:
        """Every step, as options of the processes of the machines that start them."""
        system = self.system
        participants = {e: [acts for acts in ([a for a in m.actions if a.event == e and a.op in ("event", "assign")]
                                              for m in system.machines) if acts] for e in system.syncs}
        synchronised = {e for e, p in participants.items() if len(p) > 1}
        for m in system.machines:
            for a in m.actions:
                if a.op in ("none", "event", "assign") and a.event not in synchronised:
                    self.local(a)
                elif a.op == "send" and a.channel in self.fifo:
                    self.fifo_send(a, self.fifo[a.channel])
                elif a.op == "receive" and a.channel in self.fifo:
                    self.fifo_receive(a, self.fifo[a.channel])
        for name in self.rendezvous:
            for s in self.on(name, "send"):
                self.handshake_send(s, self.width(name))
            for r in self.on(name, "receive"):
                self.handshake_receive(r, self.on(name, "send"), self.width(name))
        for e in system.syncs:
            if e in synchronised:
                self.sync(e, participants[e])
        for name, ch in system.channels.items():
            for s in self.on(name, "send") if ch.kind == "broadcast" else []:
                self.broadcast(s, name)
        for move in moves_of(system):  # run-time errors of the steps of several machines
            fault = _move_options(self.t, system, move)[1] if move.kind in ("handshake", "sync", "broadcast") else None
            if fault is not None:
                self.options[move.actions[0].machine].append(fault)

    def declarations(self) -> list[str]:
        system, t = self.system, self.t
        queues = {v.slot for v in system.queues}
        lines = [f"{_c_type(v.type)} {t.global_names[v.slot]} = {v.init};  /* {v.qualname} : {_comment(str(v.type))} */"
                 for v in system.variables if v.slot not in queues]
        for name in self.rendezvous:
            lines.append(f"chan {self.chan[name]} = [0] of {{ byte{', int' * self.width(name)} }};"
                         f"  /* {_comment(name)} */")
        for name, ch in self.fifo.items():
            # A channel no action uses has no message type: one byte, never sent.
            types = ", ".join(_c_type(system.variables[s].type) for s in ch.place_slots[0]) or "byte"
            lines.append(f"chan {self.chan[name]} = [{ch.capacity}] of {{ {types} }};  /* {_comment(name)} : fifo"
                         f" {ch.capacity}{' lossy' if ch.lossy else ''} */")
        lines += [f"int {v} = 0;  /* scratch of the atomic blocks: 0 in every stored state */"
                  for v in self.scratch_all]
        lines += [f"hidden int {v};" for v in self.hidden]
        lines += [f"hidden {kind} {name};" for name, kind in t.temps]
        if self.labels:
            lines.append("/* command labels in messages: " + ", ".join(
                f"{code} = {_comment(label)}" for label, code in self.labels.items()) + " */")
        return lines

    def processes(self) -> list[str]:
        out = []
        for m in self.system.machines:
            out += _process(self.t.proc[m.name], self.options[m.name], m.name)
        for name, ch in self.fifo.items():
            if ch.lossy and ch.place_slots[0]:  # (a channel no action uses never holds a message)
                out += _process(self.t.names.proctype(f"loses_{name}"), self.loss(ch), f"losses of {name}")
        return out


def _process(name: str, options: list[str], what: str) -> list[str]:
    if not options:
        return [f"active proctype {name}() {{", f"  false  /* {_comment(what)}: takes part only in others' steps */",
                "}", ""]
    return [f"active proctype {name}() {{  /* {_comment(what)} */", "  do"] + [
        f"  :: {o}" for o in options] + ["  od", "}", ""]


def _when(pick: str | None, statement: str) -> str:
    return statement if pick is None else f"if :: {pick} -> {statement} :: else -> skip fi"


def _member(x: Select, k: str) -> str:
    """The slot a run-time indexed target writes, as a number, from its index `k`."""
    text = str(x.slots[-1])
    for i in range(len(x.slots) - 2, -1, -1):
        text = f"({k} == {x.lo + i} -> {x.slots[i]} : {text})"
    return text


def _may_meet(sent: tuple[Field, ...], received: tuple[Field, ...]) -> bool:
    """Whether a send and a receive of a rendezvous channel have fields of one shape (command
    labels apart, which SPIN compares): those that do not never meet in esm either."""
    if len(sent) != len(received):
        return False
    for sf, rf in zip(sent, received):
        if (sf.kind == "label") != (rf.kind == "label"):
            return False
        if sf.kind != "label" and (sf.type is None or rf.type is None or not rf.type.same_as(sf.type)):
            return False
    return True


def export_promela_machines(system: System, source: str = "", spec_text: str | None = None) -> PromelaExport:
    """The Promela model of `system` machine by machine (the module's docstring), with the
    export's warnings; SpecError when the system has no such form (time, `end`) or a variable
    cannot be represented in Promela."""
    refused = refusal(system)
    if refused is not None:
        raise SpecError([refused], spec_text)
    return export_promela(system, source, spec_text, write=_machines)


def to_promela_machines(system: System, source: str = "") -> str:
    """The text of `export_promela_machines`."""
    return export_promela_machines(system, source).text


def _machines(system: System, source: str) -> tuple[str, list[Diagnostic]]:
    w = _Writer(system)
    w.write()
    processes = w.processes()
    count = sum(line.startswith("active proctype") for line in processes)
    # pan's state vector: the scratch globals too (4 to a process's 32 bytes in its estimate)
    vector = _vector_flag(system, count + -(-len(w.scratch_all) // 4), len(w.chan))
    head = [f"/* esm export of system {_comment(system.name)}" + (f" ({_comment(source)})" if source else "")
            + ", machine by machine.", " *",
            " * One process per machine; every variable a global; handshakes as rendezvous, fifo channels",
            " * as Promela channels, sync and broadcast steps as atomic blocks over their participants.",
            " * SPIN's \"states, stored\" is esm's number of reachable states:",
            f" *   spin -o1 -o2 -o3 -a FILE.pml && gcc -DNOREDUCE{vector} -DNOCLAIM -o pan pan.c && ./pan -E",
            " * (drop -E to report deadlocks as invalid end states); for a property:",
            f" *   gcc -DNOREDUCE{vector} -o pan pan.c && ./pan -a -N NAME",
            " * pan's -f is fairness between processes, not esm's fairness of machines (a sync step",
            " * is taken by its first participant's process): check liveness under fairness with esm.",
            " */", ""]
    text = "\n".join(head + w.declarations() + [""] + processes + _claims(w.t, system)) + "\n"
    return text, w.t.warnings
