"""The checked model: what the front end (parse, resolve, type-check) hands to the back end.

Nothing here knows about lark or syntax trees. Values of every type are encoded as small
integers (an enumeration value by its index, a boolean as 0/1, an integer as itself), so a
product state is a tuple of ints — one slot per variable — and can be packed into numpy arrays.
Expressions are a tiny IR (`Expr`) that a scalar interpreter and a vectorised one both evaluate.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Union

from ..base.errors import NOWHERE, Pos
from ..base.text import count

# ---------------------------------------------------------------- types


@dataclass(frozen=True)
class EnumType:
    """An enumeration; two enumerations with the same values are the same type."""

    values: tuple[str, ...]

    @property
    def size(self) -> int:
        return len(self.values)

    @property
    def lo(self) -> int:
        return 0

    @property
    def hi(self) -> int:
        return len(self.values) - 1

    def same_as(self, other: "Type") -> bool:
        return isinstance(other, EnumType) and set(other.values) == set(self.values)

    def decode(self, code: int) -> str:
        return self.values[code]

    def encode(self, value: str) -> int:
        return self.values.index(value)

    def __str__(self) -> str:
        shown = ", ".join(self.values[:8]) + (", …" if len(self.values) > 8 else "")
        return "{" + shown + "}"


@dataclass(frozen=True)
class RangeType:
    """A bounded integer type LO..HI (inclusive)."""

    lo: int
    hi: int

    @property
    def size(self) -> int:
        return self.hi - self.lo + 1

    def same_as(self, other: "Type") -> bool:
        return isinstance(other, RangeType)

    def decode(self, code: int) -> int:
        return code

    def encode(self, value: int) -> int:
        return value

    def __str__(self) -> str:
        return f"{self.lo}..{self.hi}"


@dataclass(frozen=True)
class BoolType:
    lo: int = 0
    hi: int = 1

    @property
    def size(self) -> int:
        return 2

    def same_as(self, other: "Type") -> bool:
        return isinstance(other, BoolType)

    def decode(self, code: int) -> bool:
        return bool(code)

    def encode(self, value: bool) -> int:
        return int(value)

    def __str__(self) -> str:
        return "bool"


Type = Union[EnumType, RangeType, BoolType]
BOOL = BoolType()

# ---------------------------------------------------------------- expressions (IR)


@dataclass(frozen=True)
class Const:
    value: int


@dataclass(frozen=True)
class Slot:
    """The value of state slot `index` (a variable)."""

    index: int


@dataclass(frozen=True)
class Unary:
    op: str  # "not", "neg", "abs", "~"
    arg: "Expr"


@dataclass(frozen=True)
class Binary:
    op: str  # "and" "or" "implies" "=" "!=" "<" "<=" ">" ">=" "+" "-" "*" "/" "%" "min" "max"
    #          and the bitwise "&" "|" "^" "<<" ">>"
    left: "Expr"
    right: "Expr"


@dataclass(frozen=True)
class Cond:
    """`if cond then then else other`: only the branch chosen is evaluated."""

    cond: "Expr"
    then: "Expr"
    other: "Expr"


@dataclass(frozen=True)
class Select:
    """`y[k]` with an index known only at run time: the value of `members[index - lo]`, the
    array's members `name[lo]`, `name[lo+1]`, …; an index outside is a run-time error.
    As an assignment target it names the slot written."""

    members: tuple[Slot, ...]  # nodes, so that relocating the expression relocates them
    lo: int
    index: "Expr"
    name: str

    @property
    def slots(self) -> tuple[int, ...]:
        return tuple(m.index for m in self.members)

    @property
    def hi(self) -> int:
        return self.lo + len(self.members) - 1


@dataclass(frozen=True)
class Count:
    """How many of `args` are true (used for `count(...)` over families)."""

    args: tuple["Expr", ...]


Expr = Union[Const, Slot, Unary, Binary, Count, Cond, Select]
TRUE = Const(1)
# Machine-local numbering of shared variable k, before the system lays out its state.
SHARED_BASE = 1 << 40
# … and of the activity of the file's machine instance k (`P@A` in a guard), laid out likewise.
ACTIVITY_BASE = 1 << 42
Target = Union[int, Select]  # what an assignment writes: a slot, or an array member chosen at run time


def map_slots(e: "Expr", replace_slot) -> "Expr":
    """`e` with each `Slot(i)` replaced by `replace_slot(i)` where that is not None. Generic over
    the node types (any frozen dataclass whose fields hold expressions)."""
    if isinstance(e, Slot):
        new = replace_slot(e.index)
        return e if new is None else new
    if not dataclasses.is_dataclass(e) or isinstance(e, Const):
        return e
    changes = {}
    for f in dataclasses.fields(e):
        value = getattr(e, f.name)
        if isinstance(value, tuple):
            new_value = tuple(map_slots(v, replace_slot) if dataclasses.is_dataclass(v) else v
                              for v in value)
        elif dataclasses.is_dataclass(value):
            new_value = map_slots(value, replace_slot)
        else:
            continue
        if new_value is not value:
            changes[f.name] = new_value
    return dataclasses.replace(e, **changes) if changes else e


def map_target(t: Target, slot) -> Target:
    """An assignment target with every slot `i` it names moved to `slot(i)`."""
    return slot(t) if isinstance(t, int) else map_slots(t, lambda i: Slot(slot(i)))


def slots_read(e: "Expr") -> set[int]:
    """Every slot `e` may read (all the members of a run-time indexed array)."""
    if isinstance(e, Slot):
        return {e.index}
    if isinstance(e, Select):
        return set(e.slots) | slots_read(e.index)
    children = {Unary: ("arg",), Binary: ("left", "right"), Cond: ("cond", "then", "other")}
    if isinstance(e, Count):
        return set().union(*(slots_read(a) for a in e.args)) if e.args else set()
    for kind, names in children.items():
        if isinstance(e, kind):
            return set().union(*(slots_read(getattr(e, n)) for n in names))
    return set()

# ---------------------------------------------------------------- machines


@dataclass
class Variable:
    """An activity or data variable of a machine; `slot` is its index in a product state."""

    machine: str
    name: str
    type: Type
    init: int
    kind: str  # "activity" or "data"
    slot: int = -1
    pos: Pos = NOWHERE

    @property
    def qualname(self) -> str:
        """`M.v` for a machine's variable; a shared variable (or a queue's slot) by its own name."""
        return f"{self.machine}.{self.name}" if self.machine else self.name

    def __repr__(self) -> str:
        return f"<Variable {self.qualname} : {self.type}>"

    def show(self, code: int) -> str:
        """The value `code` as the user writes it."""
        value = self.type.decode(code)
        if isinstance(value, bool):
            return "true" if value else "false"
        return str(value)


@dataclass
class Action:
    """A basic action SOURCE -> DEST : [guard] operation, with codes for SOURCE and DEST.

    `op` is one of "none", "event", "assign", "send", "receive".
    For "event" and "assign", `event` is the label. For "send": `channel`, and either `event`
    (a command label) or `term` (an expression). For "receive": `channel`, and either `event`
    or `target` (the slot of the data variable that takes the value).
    """

    machine: str
    index: int  # position within the machine's actions, for deterministic order
    source: int
    dest: int
    guard: Expr = TRUE
    op: str = "none"
    event: str | None = None
    assignments: tuple[tuple[Target, Expr], ...] = ()  # a target is a slot, or a Select
    channel: str | None = None
    term: Expr | None = None
    term_type: "Type | None" = None
    target: int | None = None
    text: str = ""  # as written, for reports and diagrams
    guard_text: str = ""  # the guard as written ("" when omitted)
    op_text: str = ""  # the operation as written ("" when none)
    update_text: str = ""  # the update block's assignments as written, `y := e, x := 0` ("" when none)
    pos: Pos = NOWHERE
    fields: tuple["Field", ...] = ()  # every field of a send or receive (part two: several)
    lower: int = 0  # section 16: `within [lower, upper]` in ticks; upper None is `inf`
    upper: int | None = None
    timer: int | None = None  # the slot of its timer (a timed action whose timer matters)

    def __repr__(self) -> str:
        return f"<Action {self.machine}: {self.text}>"

    @property
    def timed(self) -> bool:
        """Whether the action has bounds other than [0, inf] (section 16)."""
        return self.lower > 0 or self.upper is not None

    @property
    def bounds_text(self) -> str:
        """`[l, u]` as written, or "" for an untimed action."""
        if not self.timed:
            return ""
        return f"[{self.lower}, {'inf' if self.upper is None else self.upper}]"


@dataclass(frozen=True)
class Field:
    """One field of a message. In a send: a command `label`, or a `value` expression of `type`.
    In a receive: a `label`, a `target` slot that takes the value, or a `match` expression that the
    value must equal for the message to be taken (`ack?(S_E, n)`)."""

    kind: str  # "label", "value", "target", "match"
    label: str | None = None
    expr: "Expr | None" = None
    type: "Type | None" = None
    target: "Target | None" = None  # a slot, or an array member chosen at run time (`c?buf[n]`)


def fields_match(sent: tuple[Field, ...], received: tuple[Field, ...]) -> bool:
    """A send meets a receive when their fields agree one by one: the same label, or a value of
    the receiving variable's type, or of the constant's (which must then equal it)."""
    if len(sent) != len(received):
        return False
    for sf, rf in zip(sent, received):
        if sf.kind == "label" or rf.kind == "label":
            if not (sf.kind == rf.kind == "label" and sf.label == rf.label):
                return False
        elif sf.type is None or rf.type is None or not rf.type.same_as(sf.type):
            return False
    return True


@dataclass
class Channel:
    """A declared channel of part two: `fifo` (a queue of `capacity` messages, maybe `lossy`) or
    `broadcast`. `slots`: where the queue lives in the product state — its length, then each
    place's fields — laid out by the system."""

    name: str
    kind: str  # "fifo" or "broadcast"
    capacity: int = 0
    lossy: bool = False
    field_types: tuple["Type", ...] = ()
    length_slot: int = -1
    place_slots: tuple[tuple[int, ...], ...] = ()  # per place, its fields' slots
    pos: Pos = NOWHERE


def action_unit(action: Action) -> str:
    """The name of an action as a unit of fairness (`fair weak actions`): machine and text."""
    return f"{action.machine}: {action.text}"


@dataclass
class Machine:
    """One basic ESM (X, Y, C, L, A). Members of a family have `family` and `index` set."""

    name: str
    activity: Variable
    data: list[Variable]
    channels: list[str]
    events: list[str]
    actions: list[Action]
    family: str | None = None
    index: tuple[int, ...] = ()
    pos: Pos = NOWHERE

    @property
    def variables(self) -> list[Variable]:
        return [self.activity, *self.data]

    @property
    def activities(self) -> tuple[str, ...]:
        return tuple(str(v) for v in self.activity.type.values)  # type: ignore[union-attr]

    def __repr__(self) -> str:
        return (f"<Machine {self.name}: {count(len(self.activities), 'activity')}, "
                f"{len(self.data)} data, {count(len(self.actions), 'action')}>")


@dataclass
class Handshake:
    """A send action and a receive action that match statically (same channel and message)."""

    send: Action
    receive: Action


# ---------------------------------------------------------------- linear-time formulas


@dataclass(frozen=True)
class Atom:
    """A state formula as a leaf of a linear-time formula: true or false in one state."""

    expr: Expr


@dataclass(frozen=True)
class Temporal:
    """A linear-time operator over formulas: `op` is one of "not", "and", "or", "implies"
    (one or two args), "next", "always", "eventually" (one) or "until" (two)."""

    op: str
    args: tuple["LtlFormula", ...]


LtlFormula = Union[Atom, Temporal]


@dataclass
class Property:
    """`always P` (kind "invariant": `formula` is P as an expression over state slots),
    `reachable P` (kind "reachable": `formula` is P), or any other linear-time formula
    (kind "ltl": `ltl` is its tree, `formula` is unused)."""

    name: str
    kind: str
    formula: Expr
    text: str
    pos: Pos = NOWHERE
    ltl: LtlFormula | None = None
    bounded: "Bounded | None" = None  # kind "bounded" (section 16)

    def __repr__(self) -> str:
        return f"<Property {self.name}: {self.text}>"


@dataclass(frozen=True)
class Bounded:
    """`eventually within N Q` (`trigger` None: from the initial state) or
    `always (P -> eventually within N Q)` (`trigger` P): Q within N ticks of P."""

    trigger: Expr | None
    response: Expr
    ticks: int


@dataclass
class System:
    """A checked system: its machines, the product's variables in slot order, and its properties."""

    name: str
    machines: list[Machine]
    properties: list[Property]
    handshakes: list[Handshake] = field(default_factory=list)
    filename: str = "<input>"
    warnings: list = field(default_factory=list)
    fairness: dict[str, str] = field(default_factory=dict)  # machine -> "weak" | "strong"
    shared: list[Variable] = field(default_factory=list)  # after the machines' variables
    queues: list[Variable] = field(default_factory=list)  # fifo channels' slots, after the shared
    uncontrollable: list[str] = field(default_factory=list)  # section 17: for synthesis
    ends: list[Expr] = field(default_factory=list)  # `end F`: states that are valid ends, no deadlock
    timers: list[Variable] = field(default_factory=list)  # section 16: after the queues
    timeunit: float | None = None  # seconds per tick (`timeunit`), None without one
    timed: bool = False  # some action has time bounds: the product has `tick` steps
    channels: dict[str, Channel] = field(default_factory=dict)  # fifo and broadcast channels
    syncs: list[str] = field(default_factory=list)  # the `sync` events

    @property
    def variables(self) -> list[Variable]:
        """Every slot of a product state, in order: machines' variables, shared, queues, timers."""
        return [v for m in self.machines for v in m.variables] + self.shared + self.queues + self.timers

    def __repr__(self) -> str:
        return (f"<System {self.name}: {count(len(self.machines), 'machine')}, "
                f"{count(len(self.variables), 'variable')}, {count(len(self.properties), 'property')}>")

    def machine(self, name: str) -> Machine:
        for m in self.machines:
            if m.name == name:
                return m
        raise KeyError(name)

    def initial_state(self) -> tuple[int, ...]:
        return tuple(v.init for v in self.variables)

    def decode(self, state: tuple[int, ...]) -> dict[str, object]:
        """The state as {qualified variable name: value} (enumeration values as names)."""
        return {v.qualname: v.type.decode(state[v.slot]) for v in self.variables}

    def activity_of(self, state: tuple[int, ...], machine: str) -> str:
        """The activity machine `machine` is in, in `state`."""
        var = self.machine(machine).activity
        return str(var.type.decode(state[var.slot]))
