"""The timed run of the product machine: the product decides which steps can happen, Girard's
timing (seed 8.1–8.3) decides when.

Timing rules (docs/animation.md):
- a leg's lift (its lift event, by an action from its support to its transfer activity) may
  happen once the leg has been in support for the support time (the first lift of leg i at its
  relative phase R_i · P), and its touchdown (its touchdown event, from transfer to support) once
  it has been in transfer for the transfer time; every other step takes no time, the lift event
  elsewhere too (a leg looping on a sync lift in the air); a step that lifts or lands several
  legs (a handshake, a sync event, a broadcast) starts each one's clock, and waits until each one
  is due;
- steps happen as soon as they may (the run is urgent): at each instant the run takes the shortest
  path of zero-time steps to a lift or touchdown that is due, and takes that too;
- when no due lift or touchdown can be reached by zero-time steps (a controller polling a leg that
  is still in the air), no more zero-time steps are taken at that instant — each state is visited
  once per instant, so a polling loop can neither hang the run nor stall time — and time advances
  to the next instant at which a lift or touchdown falls due.

In a timed spec (section 16) the product keeps its own time: a `tick` is one `timeunit`. The
run then lets time pass by ticks (`_ticked_run`): at each tick it takes the lifts and touchdowns
that Girard's timing has made due and the spec allows, and the steps the spec makes urgent; a due
event the spec does not allow yet waits for it. The run is a path of the timed product, so it
lies within the spec's bounds; `bounds_report` says which bounds it used and how the run's
transfer and support times compare with them and with the gait's; `timing_warnings` (from
`transfer_mismatches` and `support_mismatches`) where any run's differ from the gait's.

The result is a `Trace` with `times`, a path of the checked product that `load_trace` replays.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Protocol, Sequence

import numpy as np

from ..base.errors import InputError
from ..check.product import Product, State, Step
from ..check.trace import Trace
from ..lang.model import System

__all__ = ["LegClock", "Timing", "LegEvent", "Phase", "TimedRun", "EventTimer", "timed_run",
           "run_timers", "schedule_trace", "schedule_timers", "transfer_mismatches", "support_mismatches",
           "timing_warnings", "due_instants", "warning_tolerance", "bounds_report"]

EPS = 1e-9
LIFT, TOUCHDOWN = "lift", "touchdown"
WARN_TOLERANCE = 1e-3  # seconds: see warning_tolerance


@dataclass(frozen=True)
class LegClock:
    """The part of a leg the timed run needs: its machine, activities, events and relative phase."""

    machine: str
    support: str
    transfer: str
    lift: str
    touchdown: str
    phase: float


@dataclass(frozen=True)
class Timing:
    """Girard's times: the period P, the support time (8.1) and the transfer time (8.3), seconds."""

    period: float
    support_time: float

    @property
    def transfer_time(self) -> float:
        return self.period - self.support_time


@dataclass(frozen=True)
class LegEvent:
    """A lift or touchdown of leg `leg` (an index into the legs) at `time`, step `step` of the trace."""

    time: float
    leg: int
    kind: str
    step: int


@dataclass(frozen=True)
class Phase:
    """A stretch of time a leg's machine spends in one activity; `end` is None if it never leaves."""

    activity: str
    airborne: bool
    start: float
    end: float | None


@dataclass
class TimedRun:
    """A timed path of the product with the lifts and touchdowns picked out.

    `stalled_at` is the instant after which no lift or touchdown could ever happen again (the
    timed run is stuck), or None if the run went on to `duration`."""

    trace: Trace
    legs: tuple[LegClock, ...]
    events: list[LegEvent]
    duration: float
    stalled_at: float | None = None
    _times: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._times = np.asarray(self.trace.times or [], dtype=float)

    def state_indices(self, times: np.ndarray) -> np.ndarray:
        """For each instant, the index into `trace.states` of the state the run is in then (after
        every step taken at or before it)."""
        return np.searchsorted(self._times, np.asarray(times, dtype=float) + EPS, side="right")

    def phases(self, leg: int) -> list[Phase]:
        """The activities of leg `leg`'s machine over time, from the states of the trace."""
        clock = self.legs[leg]
        system = self.trace.system
        times = [0.0] + self._times.tolist()
        out: list[Phase] = []
        for time, state in zip(times, self.trace.states):
            activity = system.activity_of(state, clock.machine)
            if out and out[-1].activity == activity:
                continue
            if out:
                last = out[-1]
                out[-1] = Phase(last.activity, last.airborne, last.start, time)
            out.append(Phase(activity, activity == clock.transfer, time, None))
        return out


class EventTimer(Protocol):
    """Whatever decides when some events of one machine fall due (docs/scenes.md): a leg under
    Girard's timing, or an actor whose mode ends on an event of its own. Every other step of the
    product takes no time."""

    machine: str

    def timed_events(self) -> dict[str, str]:
        """The machine's events this timer may decide (the keys), each with a kind it may record
        in a LegEvent; `timed_kind` says which actions of them it decides, and as what."""

    def timed_kind(self, event: str, source: str, dest: str) -> str | None:
        """The kind of timed event an action of the machine from activity `source` to `dest`
        labelled `event` is, or None if this timer does not decide it (a zero-time step)."""

    def start(self, activity: str) -> None:
        """The run begins with the machine in `activity`, at time 0."""

    def is_due(self, kind: str, activity: str, now: float) -> bool:
        """May a timed event of `kind` happen at `now`, from a state in which the machine is in
        `activity`?"""

    def fired(self, kind: str, now: float) -> None:
        """A timed event of `kind` happened at `now` (on the committed path of the run)."""

    def entered(self, activity: str, now: float) -> None:
        """A committed step at `now` moved the machine into `activity` (a different one)."""

    def next_due(self, now: float) -> float | None:
        """The first instant after `now` at which one of its events falls due, if any."""

    def starts_timing(self, activity: str) -> bool:
        """Does entering `activity` start a stretch that ends on one of its events (an actor's
        timed mode)? Zero-time steps that lead there are taken even when no event is due yet."""


# The timed events a step fires: (timer index, event, kind) for every action of the step that its
# machine's timer decides. A sync or broadcast step may lift several legs at once, and each gets
# its own transfer; an empty tuple is a zero-time step.
Fired = tuple[tuple[int, str, str], ...]


def _classifier(system: System, timers: Sequence[EventTimer]) -> Callable[[Step], Fired]:
    """Which timers decide a step, each with its machine's event in the step (a handshake's
    receive has the label of its send; every participant of a sync has the sync event) and the
    kind the timer gives that action: a leg's lift only from its support to its transfer, so a
    leg that loops on a shared lift event in the air neither lifts nor blocks the others."""
    table = {}
    for i, timer in enumerate(timers):
        for event in timer.timed_events():
            table[(timer.machine, event)] = i
    shows = {m.name: m.activity.show for m in system.machines}
    known: dict[tuple[str, int, str | None], tuple[int, str, str] | None] = {}

    def timed(action, label: str | None) -> tuple[int, str, str] | None:
        key = (action.machine, action.index, label)
        if key not in known:
            i = table.get((action.machine, label))
            kind = None
            if i is not None:
                show = shows[action.machine]
                kind = timers[i].timed_kind(label, show(action.source), show(action.dest))
            known[key] = (i, label, kind) if kind is not None else None
        return known[key]

    def classify(step: Step) -> Fired:
        fired = (timed(a, a.event if a.event is not None else step.event) for a in step.actions)
        return tuple(f for f in fired if f is not None)

    return classify


def _all_due(timers: Sequence[EventTimer], fired: Fired, system: System, state: State, now: float) -> bool:
    """May every timed event of a step happen at `now`? The legs a step lifts move together, so
    the step waits for the last of them."""
    return all(timers[i].is_due(kind, system.activity_of(state, timers[i].machine), now)
               for i, _, kind in fired)


class _Clocks:
    """When each leg's next lift or touchdown falls due."""

    def __init__(self, system: System, legs: Sequence[LegClock], timing: Timing, state: State):
        self.timing = timing
        self.due: list[float] = []
        for leg in legs:
            airborne = system.activity_of(state, leg.machine) == leg.transfer
            self.due.append(timing.transfer_time if airborne else leg.phase * timing.period)

    def is_due(self, leg: int, now: float) -> bool:
        return self.due[leg] <= now + EPS

    def fired(self, leg: int, kind: str, now: float) -> None:
        # After a lift the leg must stay up for the transfer time; after a touchdown, down for the
        # support time (8.1, 8.3).
        self.due[leg] = now + (self.timing.transfer_time if kind == LIFT else self.timing.support_time)


def _leg_kind(leg: LegClock, event: str, source: str, dest: str) -> str | None:
    """LIFT for the leg's lift event from its support to its transfer, TOUCHDOWN for its touchdown
    event from transfer to support, else None (a self-loop or another activity takes no time)."""
    if event == leg.lift and (source, dest) == (leg.support, leg.transfer):
        return LIFT
    if event == leg.touchdown and (source, dest) == (leg.transfer, leg.support):
        return TOUCHDOWN
    return None


class _LegTimer:
    """One leg under Girard's timing, as an EventTimer (its due instant is kept in `_Clocks`)."""

    def __init__(self, leg: LegClock, index: int, clocks: _Clocks):
        self.machine = leg.machine
        self.leg, self.index, self.clocks = leg, index, clocks

    def timed_events(self) -> dict[str, str]:
        return {self.leg.lift: LIFT, self.leg.touchdown: TOUCHDOWN}

    def timed_kind(self, event: str, source: str, dest: str) -> str | None:
        return _leg_kind(self.leg, event, source, dest)

    def start(self, activity: str) -> None:
        pass

    def is_due(self, kind: str, activity: str, now: float) -> bool:
        return self.clocks.is_due(self.index, now)

    def fired(self, kind: str, now: float) -> None:
        self.clocks.fired(self.index, kind, now)

    def entered(self, activity: str, now: float) -> None:
        pass

    def next_due(self, now: float) -> float | None:
        due = self.clocks.due[self.index]
        return due if due > now + EPS else None

    def starts_timing(self, activity: str) -> bool:
        return False  # a leg's clock runs whatever its machine does


def _path_to_due_event(product: Product, start: State, now: float, timers: Sequence[EventTimer],
                       classify: Callable[[Step], Fired]):
    """The shortest path of zero-time steps from `start` ending with a timed event that is due at
    `now`, or None. Visits each state once, so polling loops end the search."""
    system = product.system
    parents: dict[State, tuple[State, Step] | None] = {start: None}
    queue = deque([start])
    while queue:
        state = queue.popleft()
        for step, nxt in product.steps(state):
            timed = classify(step)
            if not timed:
                if nxt not in parents:
                    parents[nxt] = (state, step)
                    queue.append(nxt)
                continue
            if not _all_due(timers, timed, system, state, now):
                continue
            path = [(step, nxt)]
            while parents[state] is not None:
                before, via = parents[state]  # type: ignore[misc]
                path.append((via, state))
                state = before
            path.reverse()
            return path, timed
    return None


def _path_to_timed_mode(product: Product, start: State, timers: Sequence[EventTimer],
                        activities: Sequence[str], classify: Callable[[Step], Fired],
                        seen: set[State]):
    """For an eager run (one with actors): the shortest path of zero-time steps from `start` to a
    state, not yet visited at this instant, in which some timer's machine has entered an activity
    that starts timing; else the first zero-time step to a state not yet visited; else None."""
    system = product.system
    parents: dict[State, tuple[State, Step] | None] = {start: None}
    queue = deque([start])
    first: tuple[Step, State] | None = None  # the first zero-time step to a state not yet seen
    while queue:
        state = queue.popleft()
        for step, nxt in product.steps(state):
            if classify(step) or nxt in parents:
                continue
            parents[nxt] = (state, step)
            if state == start and first is None and nxt not in seen:
                first = (step, nxt)
            if nxt not in seen and any(
                    system.activity_of(nxt, t.machine) != activities[i]
                    and t.starts_timing(system.activity_of(nxt, t.machine)) for i, t in enumerate(timers)):
                path, at = [], nxt
                while parents[at] is not None:
                    before, via = parents[at]  # type: ignore[misc]
                    path.append((via, at))
                    at = before
                path.reverse()
                return path
            queue.append(nxt)
    return [first] if first is not None else None


def _activities(system: System, machine: str) -> tuple[str, ...]:
    return system.machine(machine).activities


def timed_run(system: System, legs: Sequence[LegClock], timing: Timing, duration: float,
              max_steps: int = 1_000_000, progress: Callable[[], None] | None = None,
              others: Sequence[EventTimer] = ()) -> TimedRun:
    """Run the product of `system` under Girard's timing from time 0 to `duration` seconds;
    `others` time further events (actors' modes, docs/scenes.md) after the legs."""
    if system.timed:
        if others:
            raise InputError("a scene's actors cannot yet drive a spec with time bounds (`within`): "
                             "time passes by the spec's ticks there; use the spec without bounds")
        return _ticked_run(system, legs, timing, duration, max_steps, progress)
    product = Product(system)
    clocks = _Clocks(system, legs, timing, product.initial())
    timers = [_LegTimer(leg, i, clocks) for i, leg in enumerate(legs)] + list(others)
    trace, events, stalled = run_timers(system, timers, duration, max_steps, progress, product)
    return TimedRun(trace, tuple(legs), events, duration, stalled)


def run_timers(system: System, timers: Sequence[EventTimer], duration: float,
               max_steps: int = 1_000_000, progress: Callable[[], None] | None = None,
               product: Product | None = None) -> tuple[Trace, list[LegEvent], float | None]:
    """The urgent timed run (module docstring) with each timer deciding when its events fall due:
    the trace, the timed events taken (`leg` is the timer's index) and the instant the run
    stalled at (None if it reached `duration`)."""
    product = product or Product(system)
    classify = _classifier(system, timers)
    state = product.initial()
    commit = _Commit(system, timers, state)
    steps: list[tuple[Step, State]] = []
    times: list[float] = []
    now, stalled = 0.0, None
    seen: set[State] = {state}  # the states the run has been in at this instant
    eager = any(t.starts_timing(a) for t in timers for a in _activities(system, t.machine))
    while now <= duration + EPS:
        found = _path_to_due_event(product, state, now, timers, classify)
        if found is None and eager:
            path = _path_to_timed_mode(product, state, timers, commit.activities, classify, seen)
            if path is not None:
                found = path, ()
        if found is None:
            upcoming = [d for d in (t.next_due(now) for t in timers) if d is not None]
            if not upcoming:
                stalled = now
                break
            now = min(upcoming)
            seen = {state}
            continue
        path, timed = found
        for k, (step, nxt) in enumerate(path):
            commit(step, nxt, now, timed if k == len(path) - 1 else (), len(steps) + k)
            seen.add(nxt)
        steps.extend(path)
        times.extend([now] * len(path))
        state = path[-1][1]
        if len(steps) > max_steps:
            raise InputError(f"the timed run took more than {max_steps} steps before {duration} s")
        if progress is not None:
            progress()
    return Trace(system, product.initial(), steps, times), commit.events, stalled


class _Commit:
    """Tells the timers about each step the run takes: the timed event it fires, and the
    activities their machines enter."""

    def __init__(self, system: System, timers: Sequence[EventTimer], initial: State):
        self.system, self.timers = system, timers
        self.activities = [system.activity_of(initial, t.machine) for t in timers]
        self.events: list[LegEvent] = []
        for timer, activity in zip(timers, self.activities):
            timer.start(activity)

    def __call__(self, step: Step, nxt: State, now: float, timed: Fired, index: int) -> None:
        for i, _, kind in timed:
            self.timers[i].fired(kind, now)
            self.events.append(LegEvent(now, i, kind, index))
        for i, timer in enumerate(self.timers):
            activity = self.system.activity_of(nxt, timer.machine)
            if activity != self.activities[i]:
                self.activities[i] = activity
                timer.entered(activity, now)


def schedule_timers(trace: Trace, timers: Sequence[EventTimer]) -> tuple[Trace, list[LegEvent], list[str]]:
    """Give the steps of an untimed trace the instants its timers allow (as `schedule_trace` does for
    legs): a timed event when it falls due but not before the step before it, any other step at
    the instant of the step before it. A timed event that never falls due (the actor never gets
    there) keeps the instant of the step before it, with a warning."""
    system = trace.system
    classify = _classifier(system, timers)
    commit = _Commit(system, timers, trace.initial)
    times: list[float] = []
    warnings: list[str] = []
    now = 0.0
    state = trace.initial
    for index, (step, nxt) in enumerate(trace.steps):
        timed = classify(step)
        if trace.times is not None:
            now = max(now, trace.times[index])
        else:
            later = now
            for i, event, kind in timed:
                timer = timers[i]
                if timer.is_due(kind, system.activity_of(state, timer.machine), now):
                    continue
                due = timer.next_due(now)
                if due is None:
                    warnings.append(f"trace step {index + 1} ({event}) happens at t = {now:.3f} s, "
                                    "although its actor's mode never ends by itself")
                else:
                    later = max(later, due)
            now = later
        commit(step, nxt, now, timed, index)
        times.append(now)
        state = nxt
    timed_trace = Trace(system, trace.initial, list(trace.steps), times, trace.violation, trace.loop_start)
    return timed_trace, commit.events, warnings


def _ticked_run(system: System, legs: Sequence[LegClock], timing: Timing, duration: float,
                max_steps: int, progress: Callable[[], None] | None) -> TimedRun:
    """The timed run of a timed spec: time passes by the product's ticks (module docstring)."""
    product = Product(system)
    unit = system.timeunit or 1.0
    state = product.initial()
    clocks = _Clocks(system, legs, timing, state)
    timers = [_LegTimer(leg, i, clocks) for i, leg in enumerate(legs)]
    classify = _classifier(system, timers)

    def fire(timed: Fired, now: float) -> None:
        for i, _, kind in timed:
            events.append(LegEvent(now, i, kind, len(steps) - 1))
            clocks.fired(i, kind, now)
    steps: list[tuple[Step, State]] = []
    times: list[float] = []
    events: list[LegEvent] = []
    ticks = 0

    def take(path: list[tuple[Step, State]], now: float) -> None:
        steps.extend(path)
        times.extend([now] * len(path))

    while ticks * unit <= duration + EPS:
        now = ticks * unit
        found = _path_to_due_event(_Untimed(product), state, now + unit / 2, timers, classify)
        if found is not None:
            path, timed = found
            take(path, now)
            fire(timed, now)
            state = path[-1][1]
        else:
            options = product.steps(state)
            tick = next(((st, nxt) for st, nxt in options if st.kind == "tick"), None)
            if tick is None:  # the spec makes a step urgent: the first one it allows
                urgent = next(((st, nxt) for st, nxt in options if not classify(st)), None)
                forced = urgent or (options[0] if options else None)
                if forced is None:
                    trace = Trace(system, product.initial(), steps, times)
                    return TimedRun(trace, tuple(legs), events, duration, now)
                take([forced], now)
                # A timed event here: the spec's upper bound comes before Girard's instant.
                fire(classify(forced[0]), now)
                state = forced[1]
            else:
                ticks += 1
                take([tick], ticks * unit)
                state = tick[1]
        if len(steps) > max_steps:
            raise InputError(f"the timed run took more than {max_steps} steps before {duration} s")
        if progress is not None:
            progress()
    trace = Trace(system, product.initial(), steps, times)
    return TimedRun(trace, tuple(legs), events, duration)


class _Untimed:
    """A product whose steps leave out `tick`: the zero-time steps of one instant."""

    def __init__(self, product: Product):
        self.product, self.system = product, product.system

    def steps(self, state: State) -> list[tuple[Step, State]]:
        return [(st, nxt) for st, nxt in self.product.steps(state) if st.kind != "tick"]


def bounds_report(run: TimedRun, timing: Timing, tolerance: float | None = None) -> tuple[list[str], list[str]]:
    """For a timed spec: (a line per leg saying which `within` bounds constrained the steps that
    lift and land it — the step's latest lower and earliest upper bound over all its actions, so
    a controller's bound on a sync or handshake lift is the one shown — how long each waited once
    possible, and the transfer and support times the run shows against Girard's; warnings where a
    wait lies outside its bounds, or where a touchdown's bounds are wider than the transfer time
    ± `tolerance`). How the run's transfers and supports differ from the gait's is for
    `timing_warnings`."""
    system = run.trace.system
    unit = system.timeunit or 1.0
    lines, warnings = [], []
    for i, leg in enumerate(run.legs):
        bounds = _leg_actions(system, leg)
        shown = []
        for word, a in bounds:
            for lo, hi, by, waits in _step_bounds(run, a):
                named = f" by {', '.join(f'{b.machine} `{b.text}`' for b in by)}" if by else ""
                shown.append(f"{word} `{a.text}` within {_seconds(lo, hi, unit)}{named} "
                             f"(waited {_span(waits[id((by or (a,))[0])][1])})")
                for b, waited in waits.values():  # the run is a path of the timed product: a bug
                    outside = [w for w in waited if not b.lower * unit - EPS <= w <= _upper(b, unit) + EPS]
                    if outside:
                        warnings.append(f"leg {leg.machine}: the {word} waited {outside[0]:g} s on "
                                        f"`{b.text}`, outside {_seconds(b.lower, b.upper, unit)}")
        airs = [p.end - p.start for p in run.phases(i) if p.airborne and p.end is not None]
        downs = [p.end - p.start for p in run.phases(i)[1:] if not p.airborne and p.end is not None]
        lines.append(f"leg {leg.machine}: {'; '.join(shown) or 'no bounds'}; in the run: transfer "
                     f"{_span(airs)}, support {_span(downs)} (the gait: {timing.transfer_time:g} s, "
                     f"{timing.support_time:g} s)")
        for word, a in bounds:
            note = _looser(leg, a, unit, timing, tolerance) if word == "touchdown" and tolerance else ""
            if note:
                warnings.append(note)
    return lines, warnings


def _step_bounds(run: TimedRun, action) -> list[tuple[int, int | None, tuple, dict]]:
    """For each way the run took `action`: the bounds of its steps in ticks (the latest lower and
    the earliest upper bound of their actions), the other actions that set them (none when
    `action`'s own do), and the waits in seconds of `action` and of those, keyed by id:
    {id: (action, waits)}. With no step of `action` in the run, its own bounds and no wait."""
    unit = run.trace.system.timeunit or 1.0
    ways: dict[tuple[int, ...], tuple[int, int | None, tuple, dict]] = {}
    for before, (step, _) in zip(run.trace.states, run.trace.steps):
        if not any(b is action for b in step.actions):
            continue
        lo = max(b.lower for b in step.actions)
        uppers = [b.upper for b in step.actions if b.upper is not None]
        hi = min(uppers) if uppers else None
        by = tuple(b for b in step.actions if b is not action and (
            (b.lower == lo and lo > action.lower) or
            (b.upper is not None and b.upper == hi and (action.upper is None or hi < action.upper))))
        _, _, _, waits = ways.setdefault(tuple(id(b) for b in by), (lo, hi, by, {}))
        for b in (action, *by):
            waits.setdefault(id(b), (b, []))[1].append(before[b.timer] * unit if b.timer is not None else 0.0)
    return list(ways.values()) or [(action.lower, action.upper, (), {id(action): (action, [])})]


def _leg_actions(system: System, leg: LegClock) -> list[tuple[str, object]]:
    """("lift" | "touchdown", action) for the leg machine's actions of those events."""
    machine = system.machine(leg.machine)
    show = machine.activity.show
    out = []
    for word, event, src, dst in (("lift", leg.lift, leg.support, leg.transfer),
                                  ("touchdown", leg.touchdown, leg.transfer, leg.support)):
        out += [(word, a) for a in machine.actions
                if a.event == event and show(a.source) == src and show(a.dest) == dst]
    return out


def _upper(action, unit: float) -> float:
    return action.upper * unit if action.upper is not None else float("inf")


def _looser(leg: LegClock, a, unit: float, timing: Timing, tolerance: float) -> str:
    """The warning that touchdown `a`'s bounds are wider than the transfer time ± tolerance, or ""."""
    lo, hi = a.lower * unit, _upper(a, unit)
    want_lo, want_hi = timing.transfer_time - tolerance, timing.transfer_time + tolerance
    if lo >= want_lo - EPS and hi <= want_hi + EPS:
        return ""
    return (f"leg {leg.machine}: touchdown `{a.text}` within {_seconds(a.lower, a.upper, unit)} is looser "
            f"than the gait's transfer time {timing.transfer_time:g} s ± tolerance {tolerance:g} s = "
            f"[{want_lo:g} s, {want_hi:g} s]")


def _seconds(lower: int, upper: int | None, unit: float) -> str:
    """Bounds in ticks, shown in seconds."""
    return f"[{lower * unit:g} s, {'inf' if upper is None else f'{upper * unit:g} s'}]"


def _span(values: list[float]) -> str:
    if not values:
        return "none"
    lo, hi = min(values), max(values)
    return f"{lo:.3g} s" if hi - lo < EPS else f"{lo:.3g}–{hi:.3g} s"


def schedule_trace(trace: Trace, legs: Sequence[LegClock], timing: Timing,
                   duration: float | None = None) -> TimedRun:
    """Give the steps of an untimed trace (a counterexample) the instants the timing rules allow:
    each lift or touchdown as soon as it is due but not before the step before it, every other
    step at the instant of the step before it. A trace that already has times keeps them."""
    system = trace.system
    clocks = _Clocks(system, legs, timing, trace.initial)
    classify = _classifier(system, [_LegTimer(leg, i, clocks) for i, leg in enumerate(legs)])
    times: list[float] = []
    events: list[LegEvent] = []
    now = 0.0
    for index, (step, _state) in enumerate(trace.steps):
        timed = classify(step)
        if trace.times is not None:
            if trace.times[index] + EPS < now:
                raise InputError(f"trace step {index + 1} is at {trace.times[index]} s, before the "
                                 f"step before it ({now} s)")
            now = trace.times[index]
        else:
            now = max([now] + [clocks.due[i] for i, _, _ in timed])
        for i, _, kind in timed:
            clocks.fired(i, kind, now)
            events.append(LegEvent(now, i, kind, index))
        times.append(now)
    timed_trace = Trace(system, trace.initial, list(trace.steps), times, trace.violation,
                        trace.loop_start)
    end = duration if duration is not None else now + timing.period
    return TimedRun(timed_trace, tuple(legs), events, end)


def transfer_mismatches(run: TimedRun, timing: Timing, tolerance: float | None = None) -> list[str]:
    """What keeps every transfer of `run` from being the gait's, one line each ([] when none does).

    Each leg's stretches in the air are read twice, from the states of the trace (what the
    animation draws) and from the lifts and touchdowns the run recorded; the two must agree, and
    every finished stretch must last the transfer time within `tolerance` (default: half a tick
    in a timed spec, whose lifts and touchdowns fall on ticks, else 1e-9 s). A leg landing at the
    instant it lifts is a stretch of 0 s. A stretch still going when the run ends is not judged."""
    return [line for _, _, line in _transfer_lines(run, timing, tolerance)]


def support_mismatches(run: TimedRun, timing: Timing, tolerance: float | None = None) -> list[str]:
    """Every support of `run` that is not the gait's support time within `tolerance` (as for
    `transfer_mismatches`), one line each: a stretch on the ground from a touchdown to the next
    lift. A leg's first stretch, from the start of the run, ends at its phase, not after a
    support time, and is not judged; nor is one still going when the run ends."""
    return [line for _, _, line in _support_lines(run, timing, tolerance)]


def timing_warnings(run: TimedRun, timing: Timing, tolerance: float | None = None) -> list[str]:
    """`transfer_mismatches` and `support_mismatches` as warnings: per leg, the first of each
    sort, with how many more there are. `tolerance` defaults to `warning_tolerance`."""
    if tolerance is None:
        tolerance = warning_tolerance(run.trace.system)
    groups: dict[tuple[int, str], list[str]] = {}
    for leg, sort, line in _transfer_lines(run, timing, tolerance) + _support_lines(run, timing, tolerance):
        groups.setdefault((leg, sort), []).append(line)
    return [lines[0] + (f" (and {len(lines) - 1} more like it)" if len(lines) > 1 else "")
            for lines in groups.values()]


def warning_tolerance(system: System) -> float:
    """How far a run's stretch or instant may lie from the gait's before `esm animate` warns:
    half a tick in a timed spec, else 1 ms (an actor's event, a pendulum's beat say, falls where
    its numerics put it, microseconds off)."""
    return _tolerance(system, None) if system.timed else WARN_TOLERANCE


def _tolerance(system: System, tolerance: float | None) -> float:
    """`tolerance`, by default half a tick in a timed spec (its lifts and touchdowns fall on
    ticks), else 1e-9 s."""
    if tolerance is not None:
        return tolerance
    return (system.timeunit or 1.0) / 2 + EPS if system.timed else EPS


def _finished(run: TimedRun, leg: int, airborne: bool) -> list[tuple[float, float]]:
    """Leg `leg`'s finished stretches in the air, or on the ground after its first stretch."""
    phases = run.phases(leg) if airborne else run.phases(leg)[1:]
    return [(p.start, p.end) for p in phases if p.airborne == airborne and p.end is not None]


def _transfer_lines(run: TimedRun, timing: Timing, tolerance: float | None) -> list[tuple[int, str, str]]:
    """(leg, sort, line) for transfer_mismatches: sort "order" when the recorded lifts and
    touchdowns disagree with the states, "transfer" for a stretch of another length."""
    tolerance = _tolerance(run.trace.system, tolerance)
    lines = []
    for i, leg in enumerate(run.legs):
        drawn = _finished(run, i, True)
        recorded, problem = _recorded_transfers(run, i)
        if problem:
            lines.append((i, "order", f"leg {leg.machine}: {problem}"))
        elif len(recorded) != len(drawn) or not np.allclose(recorded, drawn, atol=EPS, rtol=0.0):
            lines.append((i, "order", f"leg {leg.machine}: the run recorded transfers "
                                      f"{_stretches(recorded)}, its states show {_stretches(drawn)}"))
        lines += [(i, "transfer", f"leg {leg.machine}: in the air from {start:.6g} s to {end:.6g} s "
                                  f"({end - start:.6g} s), not the gait's transfer time "
                                  f"{timing.transfer_time:g} s")
                  for start, end in drawn if abs(end - start - timing.transfer_time) > tolerance]
    return lines


def _support_lines(run: TimedRun, timing: Timing, tolerance: float | None) -> list[tuple[int, str, str]]:
    """(leg, "support", line) for support_mismatches."""
    tolerance = _tolerance(run.trace.system, tolerance)
    return [(i, "support", f"leg {leg.machine}: on the ground from {start:.6g} s to {end:.6g} s "
                           f"({end - start:.6g} s), not the gait's support time {timing.support_time:g} s")
            for i, leg in enumerate(run.legs) for start, end in _finished(run, i, False)
            if abs(end - start - timing.support_time) > tolerance]


def due_instants(run: TimedRun, timing: Timing) -> list[float | None]:
    """For each of `run.events`, the instant Girard's timing made it due (rule 2 of
    docs/animation.md, from the run's own earlier lifts and touchdowns); None for an event that
    is not a leg's (a scene's actor)."""
    clocks = _Clocks(run.trace.system, run.legs, timing, run.trace.initial)
    out: list[float | None] = []
    for event in run.events:
        if event.leg >= len(run.legs):
            out.append(None)
            continue
        out.append(clocks.due[event.leg])
        clocks.fired(event.leg, event.kind, event.time)
    return out


def _recorded_transfers(run: TimedRun, leg: int) -> tuple[list[tuple[float, float]], str]:
    """Leg `leg`'s (lift, touchdown) instants from the run's events, and what is wrong with their
    order ("" if nothing): lifts and touchdowns alternate, from the leg's initial activity."""
    clock = run.legs[leg]
    up = 0.0 if run.trace.system.activity_of(run.trace.initial, clock.machine) == clock.transfer else None
    out = []
    for event in run.events:
        if event.leg != leg:
            continue
        if (event.kind == LIFT) == (up is not None):
            return out, f"a {event.kind} at {event.time:.6g} s (step {event.step + 1}) while " + (
                "in the air" if up is not None else "down")
        if event.kind == LIFT:
            up = event.time
        else:
            out.append((up, event.time))
            up = None
    return out, ""


def _stretches(spans: list[tuple[float, float]]) -> str:
    shown = ", ".join(f"{a:.6g}–{b:.6g} s" for a, b in spans[:4])
    return f"[{shown}{', …' if len(spans) > 4 else ''}] ({len(spans)})"
