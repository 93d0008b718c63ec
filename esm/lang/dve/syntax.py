"""The syntax tree of a DVE model (DiVinE's language, in which BEEM's models are written)."""
from __future__ import annotations

from dataclasses import dataclass, field

from ...base.errors import NOWHERE, Pos


@dataclass(frozen=True)
class Expr:
    pos: Pos


@dataclass(frozen=True)
class Number(Expr):
    value: int


@dataclass(frozen=True)
class Boolean(Expr):
    value: bool


@dataclass(frozen=True)
class Name(Expr):
    """A variable or constant; `index` for an array element."""

    name: str
    index: Expr | None = None


@dataclass(frozen=True)
class Remote(Expr):
    """`P->x` (or `P->x[i]`): process P's local variable, read from elsewhere."""

    process: str
    name: str
    index: Expr | None = None


@dataclass(frozen=True)
class InState(Expr):
    """`P.s`: process P is in state s."""

    process: str
    state: str


@dataclass(frozen=True)
class Unary(Expr):
    op: str  # "-", "~", "not"
    operand: Expr


@dataclass(frozen=True)
class Binary(Expr):
    op: str  # DVE's spelling, normalised: "or", "and", "imply", "==", "+", "|", ...
    left: Expr
    right: Expr


@dataclass(frozen=True)
class Variable:
    """`byte x[3] = {1, 2, 3};` (one item of a declaration)."""

    pos: Pos
    name: str
    type: str  # "byte" or "int"
    const: bool = False
    size: Expr | None = None
    init: Expr | tuple[Expr, ...] | None = None


@dataclass(frozen=True)
class Channel:
    pos: Pos
    name: str
    types: tuple[str, ...] = ()  # a typed (buffered) channel's value types
    size: Expr | None = None  # its buffer size; None: rendezvous


@dataclass(frozen=True)
class Assignment:
    pos: Pos
    target: Name | Remote
    value: Expr


@dataclass(frozen=True)
class Sync:
    pos: Pos
    channel: str
    direction: str  # "!" or "?"
    values: tuple[Expr, ...] = ()
    index: Expr | None = None  # `c[i]!v`: an element of a channel array


@dataclass(frozen=True)
class Transition:
    pos: Pos
    source: str
    target: str
    guard: Expr | None = None
    sync: Sync | None = None
    effect: tuple[Assignment, ...] = ()


@dataclass(frozen=True)
class Process:
    pos: Pos
    name: str
    variables: tuple[Variable, ...]
    states: tuple[str, ...]
    init: str
    accept: tuple[str, ...] = ()
    commit: tuple[str, ...] = ()
    transitions: tuple[Transition, ...] = ()
    state_pos: dict[str, Pos] = field(default_factory=dict, compare=False)


@dataclass(frozen=True)
class Model:
    variables: tuple[Variable, ...]
    channels: tuple[Channel, ...]
    processes: tuple[Process, ...]
    mode: str  # "async" or "sync"
    property: str | None = None  # the property process of a `.propK.dve`
    system_pos: Pos = NOWHERE
