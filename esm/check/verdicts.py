"""Verdicts: run the explorer on a system and say, for each check, whether it holds."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, TypeVar

from ..base.text import count
from ..lang.model import System
from .reference import (
    DEFAULT_MAX_MEMORY,
    Exploration,
    MemoryLimit,
    Violation,
    explore,
    reference_budget,
    valid_end,
)


@dataclass
class PropertyVerdict:
    """`holds` is True, False, or None when the search ended before a verdict. A `reachable`
    property that holds has its `witness`; one that fails has no trace."""

    name: str
    text: str
    holds: bool | None
    violation: Violation | None = None
    witness: Violation | None = None

    def __repr__(self) -> str:
        word = {True: "holds", False: "fails", None: "unknown"}[self.holds]
        return f"<PropertyVerdict {self.name}: {word}>"


@dataclass
class CheckResult:
    """The outcome of `esm check` on one system."""

    exploration: Exploration
    properties: list[PropertyVerdict]
    deadlock_checked: bool
    fairness: dict[str, str] = field(default_factory=dict)  # what liveness was checked under
    zeno: Violation | None = None  # a timed spec's cycle without `tick` (a warning, with its lasso)

    @property
    def system(self) -> System:
        return self.exploration.system

    @property
    def states(self) -> int:
        return self.exploration.states

    @property
    def transitions(self) -> int:
        return self.exploration.transitions

    @property
    def deadlock(self) -> Violation | None:
        return self.exploration.deadlock

    @property
    def deadlock_free(self) -> bool | None:
        """True / False, or None when not checked or the search was incomplete without finding one."""
        if not self.deadlock_checked:
            return None
        if self.exploration.deadlock is not None:
            return False
        return True if self.exploration.complete else None

    @property
    def violations(self) -> list[Violation]:
        found = [p.violation for p in self.properties if p.violation is not None]
        if self.exploration.deadlock is not None:
            found.append(self.exploration.deadlock)
        if self.exploration.runtime_error is not None:
            found.append(self.exploration.runtime_error)
        return found

    @property
    def witnesses(self) -> list[Violation]:
        """The witnesses of the `reachable` properties that hold, in the file's order."""
        return [p.witness for p in self.properties if p.witness is not None]

    @property
    def failed(self) -> bool:
        """Something checked fails: a violation with its trace, or a `reachable` without one."""
        return bool(self.violations) or any(p.holds is False for p in self.properties)

    @property
    def ok(self) -> bool:
        """Everything checked holds and the search was complete (no limit stopped a verdict)."""
        return not self.failed and self.exploration.complete and not self.exploration.limit_reached

    def verdict(self, name: str) -> PropertyVerdict:
        return next(p for p in self.properties if p.name == name)

    def report(self, format: str = "text") -> str:
        """The report `esm check` prints, as text: "text" (as on a terminal, without colour) or
        "json" (the `--json` text; `to_dict()` gives that object as a dict)."""
        from .report import format_json, format_text

        if format not in ("text", "json"):
            raise ValueError(f"unknown report format {format!r} (choose \"text\" or \"json\"; "
                             "to_dict() gives the JSON object as a dict)")
        return format_json(self) if format == "json" else format_text(self)

    def to_dict(self, spec_file: str | None = None) -> dict:
        """The `--json` object as a dict (schema: docs/json.md; `file` is `spec_file`), as
        `Trace.to_dict` is a trace's: `json.dumps(result.to_dict(), indent=2)` is `report("json")`."""
        from .report import to_json_dict

        return to_json_dict(self, spec_file)

    def __repr__(self) -> str:
        """One line: `<CheckResult Biped: 14 states, 1 property holds, no deadlock>`."""
        return f"<CheckResult {self.system.name}: {summary(self)}>"


def summary(result: CheckResult) -> str:
    """The verdicts in a few words: states, properties by verdict, deadlock, run-time error."""
    parts = [count(result.states, "state") + ("" if result.exploration.complete else " (search incomplete)")]
    tally = [(n, verb) for value, verb in ((True, "hold"), (False, "fail"), (None, "unknown"))
             if (n := sum(p.holds is value for p in result.properties))]
    if not tally:
        parts.append("no properties")
    elif len(tally) == 1:
        n, verb = tally[0]
        parts.append(f"{count(n, 'property')} {_agreeing(n, verb)}")
    else:
        parts.append(f"{count(len(result.properties), 'property')}: "
                     + ", ".join(f"{n} {_agreeing(n, verb)}" for n, verb in tally))
    free = result.deadlock_free
    parts.append("deadlock not checked" if not result.deadlock_checked else
                 "no deadlock" if free else "deadlock found" if free is False else "deadlock unknown")
    if result.exploration.runtime_error is not None:
        parts.append("a run-time error")
    return ", ".join(parts)


def _agreeing(n: int, verb: str) -> str:
    """`1 holds`, `2 hold`; `unknown` either way."""
    return verb + "s" if n == 1 and verb != "unknown" else verb


T = TypeVar("T")
NO_COUNT = 1 << 62  # "no --max-states": only the memory bound stops the search


def check(system: System, *, max_states: int | None = None, deadlock: bool = True,
          properties: list[str] | None = None, engine: str = "auto", fairness: str | None = None,
          on_progress: Callable[[Exploration], None] | None = None,
          max_memory: int = DEFAULT_MAX_MEMORY, por: bool = False) -> CheckResult:
    """Explore `system` breadth-first and give a verdict per property, plus deadlock freedom.

    `engine` is "reference" (plain Python BFS, the oracle), "numpy" (whole BFS levels over numpy
    arrays: the same states, verdicts and traces, faster on wide state spaces) or "auto".
    Linear-time properties need the whole state graph, so they are checked after a complete
    exploration by the reference engine, under `fairness` ("none", "weak", "strong" for every
    machine; None: the file's `fair` declarations). `max_memory` bounds the bytes the search may
    use (estimated from what it stores): past it, the search stops as past `max_states`, with
    `limit` "memory"; so does a real MemoryError. `max_states` None: no count, the memory bound
    alone sizes the search. `por`: partial-order reduction on the reference engine (esm/check/por.py)
    for deadlocks, state properties and linear-time properties without `next` (not with fairness)."""
    if max_states is None:
        max_states = NO_COUNT
    if properties is not None:
        known = {p.name for p in system.properties}
        missing = [p for p in properties if p not in known]
        if missing:
            from ..base.errors import InputError, did_you_mean

            hint = did_you_mean(missing[0], known)
            raise InputError(f"no property `{missing[0]}` in system `{system.name}`"
                             + (f"; {hint}" if hint else f" (properties: {', '.join(sorted(known)) or 'none'})"))
    if fairness not in (None, *FAIRNESS):
        from ..base.errors import InputError

        raise InputError(f"unknown fairness `{fairness}` (choose from {', '.join(FAIRNESS)})")
    selected = [p for p in system.properties if properties is None or p.name in properties]
    linear = [p for p in selected if p.kind == "ltl"]
    early: dict[str, PropertyVerdict] = {}  # linear-time verdicts found by a first, partial search
    _automata_fit(system, linear)
    if por:
        result = _reduced_search(system, engine, linear, fairness)(
            system, max_states=max_states, deadlock=deadlock, properties=properties,
            on_progress=on_progress, max_memory=max_memory, por=True)
    elif linear:
        result, early = _linear_search(system, engine, linear, fairness, max_states=max_states,
                                       deadlock=deadlock, properties=properties,
                                       on_progress=on_progress, max_memory=max_memory)
    else:
        whole = dict(stop_early=False, keep_graph=True) if system.timed else {}  # for the zeno check
        result = _engine(system, engine, max_memory, max_states)(
            system, max_states=max_states, deadlock=deadlock, properties=properties,
            on_progress=on_progress, max_memory=max_memory, **whole)
    if system.timed and not linear and result.complete and result.limit == "memory":
        result.limit_check = "keeping the state graph for the zeno check"  # the search fit, its edges not
        result.limit_states = result.states
    zeno = _timed(result, lambda: _zeno(system, result, max_states, max_memory)) if system.timed else None
    verdicts = []
    for p in selected:
        if p.kind == "ltl":
            verdicts.append(early.get(p.name) or _timed(result, lambda: _interruptible_verdict(
                system, p, result, fairness, max_memory, partial=not result.complete,
                on_progress=on_progress)))
            continue
        if p.kind == "bounded":
            size = result.states if result.complete and not por else None  # --por's graph is reduced
            verdicts.append(_timed(result, lambda: _bounded_verdict(system, p, result, max_states,
                                                                    max_memory, size)))
            continue
        if p.kind == "reachable":
            w = result.witnesses.get(p.name)
            holds = True if w else (False if result.complete else None)
            verdicts.append(PropertyVerdict(p.name, p.text, holds, witness=w))
            continue
        v = result.violations.get(p.name)
        holds = False if v else (True if result.complete else None)
        verdicts.append(PropertyVerdict(p.name, p.text, holds, v))
    result.graph = None  # the graph was only needed for the linear-time properties
    from .liveness import fairness_of  # networkx is imported only when checking

    if system.timed:
        _fold_traces(result, verdicts, zeno)
    return CheckResult(result, verdicts, deadlock, fairness_of(system, fairness), zeno)


def _fold_traces(result: Exploration, verdicts: list[PropertyVerdict], zeno: Violation | None) -> None:
    """Every trace of a timed check with its runs of ticks folded, one step each (`5 ticks`):
    so the report, `--json` and `--trace-out` show them (esm.check.trace.fold_ticks)."""
    from .trace import fold_ticks

    found = [result.deadlock, result.runtime_error, zeno, *result.violations.values(),
             *result.witnesses.values()]
    found += [v for p in verdicts for v in (p.violation, p.witness)]
    for v in {id(v): v for v in found if v is not None}.values():
        v.trace = fold_ticks(v.trace)


def _timed(result: Exploration, work: Callable[[], T]) -> T:
    """`work()`, its seconds added to the search's: the time shown is the whole check's."""
    import time

    start = time.monotonic()
    try:
        return work()
    finally:
        result.seconds += time.monotonic() - start


def _zeno(system: System, result: Exploration, max_states: int, max_memory: int) -> Violation | None:
    """A timed spec's reachable cycle without `tick` (esm.check.zeno), on the whole product the
    main search kept (its state graph, or the numpy engine's arrays); only a --por search, whose
    graph is reduced, is explored again. One stopped by a limit is not checked."""
    if result.limit_reached or result.interrupted:
        return None
    from .reference import StateGraph
    from .vectorised import VectorGraph
    from .zeno import find_zeno, find_zeno_arrays

    if isinstance(result.graph, VectorGraph):
        lasso = find_zeno_arrays(system, result.graph)
        return None if lasso is None else _zeno_warning(lasso)
    graph = result.graph if isinstance(result.graph, StateGraph) else None
    if graph is None:
        whole = explore(system, max_states=max_states, deadlock=False, stop_early=False,
                        keep_graph=True, max_memory=max_memory)
        if not whole.complete or whole.graph is None:
            return None
        graph = whole.graph
    lasso = find_zeno(system, graph)
    return None if lasso is None else _zeno_warning(lasso)


def _zeno_warning(lasso) -> Violation:
    lasso.violation = {"kind": "zeno", "loop_start": lasso.loop_start}
    return Violation("zeno", "zeno", "warning: a cycle of steps without `tick` (a zeno run: "
                     "infinitely many steps in no time)", lasso)


FAIRNESS = ("none", "weak", "strong", "weak-actions", "strong-actions")


def _bounded_verdict(system: System, p, result: Exploration, max_states: int,
                     max_memory: int, product_states: int | None = None) -> PropertyVerdict:
    """A bounded-response property (section 16), by its own search with a monitor
    (esm.check.bounded), within the same limits (counted in the monitor's states); past them
    the verdict is unknown. `product_states`, when the product's size is known, bounds the
    monitor's counter (see check_bounded); else the states its search meets do."""
    from .bounded import check_bounded

    cap = min(max_states, reference_budget(system, max_memory).states)
    outcome = check_bounded(system, p, cap, product_states)
    if outcome.holds is None:
        result.stop_at_limit("states" if cap == max_states else "memory")
        result.limit_check = f"the monitor search of bounded response `{p.name}`"
        result.limit_states = outcome.states
        return PropertyVerdict(p.name, p.text, None)
    if outcome.holds:
        return PropertyVerdict(p.name, p.text, True)
    trace = outcome.trace
    trace.violation = {"kind": "bounded", "property": p.name}  # type: ignore[union-attr]
    if trace.loop_start is not None:  # type: ignore[union-attr]
        trace.violation["loop_start"] = trace.loop_start  # type: ignore[union-attr]
    ticks = p.bounded.ticks
    seconds = f" ({ticks * system.timeunit:g} s)" if system.timeunit else ""
    return PropertyVerdict(p.name, p.text, False, Violation(
        "bounded", p.name, f"property `{p.name}` is violated: no response within "
        f"{count(ticks, 'tick')}{seconds}", trace, outcome.shortest))  # type: ignore[arg-type]


def _automata_fit(system: System, linear: list) -> None:
    """Translate every linear-time property before exploring: one whose tableau blows up (it is
    exponential in the temporal operators a conjunction joins) is refused at its position,
    not left to run for minutes after the search."""
    from ..base.errors import Diagnostic, SpecError
    from .liveness import conjuncts
    from .ltl import TableauTooLarge, violation_automaton

    for p in linear:
        for part in conjuncts(p.ltl):
            try:
                violation_automaton(part)
            except TableauTooLarge as exc:
                raise SpecError([Diagnostic(
                    "error", f"property `{p.name}` is too large to check: {exc}", p.pos,
                    _too_large_hint(part), system.filename)]) from None


def _too_large_hint(part) -> str:
    """What to do with a property whose tableau blows up: a conjunction splits into properties
    (each conjunct is checked with its own automaton); a disjunction does not."""
    from ..lang.model import Temporal

    if isinstance(part, Temporal) and part.op == "or":
        return ("the automaton doubles with each temporal operator an `or` joins, and a disjunction "
                "cannot be split into properties: check fewer disjuncts at once, or state it with "
                "fewer temporal operators")
    return ("the automaton doubles with each temporal operator joined by `and`/`or`: split a "
            "conjunction into one property per conjunct, or check fewer operators at once")


def _interruptible_verdict(system: System, p, result: Exploration, fairness: str | None,
                           max_memory: int, partial: bool = False,
                           on_progress: Callable[[Exploration], None] | None = None) -> PropertyVerdict:
    """A linear-time verdict; Ctrl-C during its search stops the checking of this and the
    remaining linear-time properties (unknown), and the report is printed as after a search."""
    if result.interrupted:
        return PropertyVerdict(p.name, p.text, None)
    try:
        return _linear_verdict(system, p, result, fairness, max_memory, partial, on_progress)
    except (KeyboardInterrupt, SystemError) as exc:  # Ctrl-C, maybe inside compiled code
        from ..base.errors import is_interrupt

        if not is_interrupt(exc):
            raise
        result.interrupted = True
        return PropertyVerdict(p.name, p.text, None)


def _linear_verdict(system: System, p, result: Exploration, fairness: str | None,
                    max_memory: int = DEFAULT_MAX_MEMORY, partial: bool = False,
                    on_progress: Callable[[Exploration], None] | None = None) -> PropertyVerdict:
    """A linear-time property needs the whole product: unknown after an incomplete search or a
    run-time error (the faulty steps are missing from the graph), or when its product with the
    property's automaton does not fit in what `max_memory` leaves beside the graph. `partial`:
    the search stopped at its states limit and kept the graph of what it expanded, where only a
    violation is a verdict: only the numpy engine's graph says which states were expanded (the
    reference's would show the states past the limit as deadlocks). `on_progress` is told of
    the product states searched."""
    from .liveness import fairness_of, find_violation
    from .vectorised import VectorGraph

    partial = partial and isinstance(result.graph, VectorGraph)
    if (not result.complete and not partial) or result.runtime_error is not None or result.graph is None:
        return PropertyVerdict(p.name, p.text, None)

    def searched(nodes: int, part: int = 1, parts: int = 1) -> None:
        result.checking = f"`{p.name}`" + (f" (conjunct {part} of {parts})" if parts > 1 else "")
        result.product_states = nodes
        if on_progress is not None:
            on_progress(result)

    if isinstance(result.graph, VectorGraph):
        from . import vliveness

        find_violation = vliveness.find_violation  # the same question, over arrays
        memory = max(max_memory - result.graph.nbytes, 0)
    else:
        memory = reference_budget(system, max_memory, keep_graph=True).left(
            len(result.graph.states), len(result.graph.edges))
    try:
        lasso = find_violation(system, p, result.graph, fairness_of(system, fairness), memory,
                               progress=searched)
    except (MemoryLimit, MemoryError) as exc:  # the estimate said so, or the system did
        result.stop_at_limit("memory" if isinstance(exc, MemoryLimit) else "out-of-memory")
        return PropertyVerdict(p.name, p.text, None)
    finally:
        result.checking = ""
    if lasso is None:
        return PropertyVerdict(p.name, p.text, None if partial else True)
    # A run that stops stutters on its last state (section 19): a deadlock, or a valid end state
    # (an `end` declaration's), which is no deadlock but still ends the run there.
    end = lasso.stutter and valid_end(system, lasso.trace.states[-1])
    lasso.trace.violation = {"kind": "ltl", "property": p.name, "loop_start": lasso.trace.loop_start,
                             "stutter": lasso.stutter, **({"end": True} if end else {})}
    shape = ("a valid end state" if end else "a deadlock") if lasso.stutter else "a cycle"
    return PropertyVerdict(p.name, p.text, False, Violation(
        "ltl", p.name, f"property `{p.name}` is violated by a run ending in {shape}", lasso.trace))


ENGINES = ("auto", "reference", "numpy")
PROBES = (1 << 12, 1 << 15)  # the states of the first searches for failing linear-time properties
SMALL_STATES = 2048  # under `auto`, products this small are checked by the reference engine


def _linear_search(system: System, engine: str, linear: list, fairness: str | None, *,
                   max_states: int, max_memory: int, **options) -> tuple[Exploration, dict]:
    """The search for linear-time properties, which keeps the state graph, and the verdicts
    found early. On the numpy engine, searches of PROBES states look first for lassos in the
    part of the product they expanded: a failing property is usually found there, as SPIN's
    nested search stops at its first cycle. If every check failed in one, that search is the
    result (stopped once every check had failed); else the whole product is explored for the
    rest, and a search stopped there by `max_states` still has its failing properties judged
    on the part it expanded. Timed systems are explored whole at once (the zeno check needs the
    whole graph: their one probe only finds a small or whole product). A run-time error makes
    the verdicts found early unknown, as the reference's.
    Under `auto`, a product of at most SMALL_STATES states is checked by the reference engine:
    its pure-Python search is done before numba's would be loaded (half a second)."""
    explorer, arrays = _linear_engine(system, engine)
    options.update(stop_early=False, keep_graph=True, max_memory=max_memory)
    early: dict[str, PropertyVerdict] = {}
    seconds = 0.0  # of the partial searches
    # A timed system's probes only tell whether the product is small or whole: the zeno check
    # needs the whole graph, so no verdict is judged on a part of it.
    for size in (PROBES[:1] if system.timed else PROBES) if arrays else ():
        if max_states <= size:
            break
        probe = explorer(system, max_states=size, partial_graph=True, **options)
        probe.seconds += seconds
        if probe.complete and engine == "auto" and probe.states <= SMALL_STATES:
            # so small that the reference is quicker than loading the compiled search
            small = _explaining(explore, f"auto: {count(probe.states, 'state')} in all")(
                system, max_states=max_states, **options)
            small.seconds += probe.seconds
            return small, {}
        if probe.complete or probe.interrupted:
            return probe, _unless_faulty(probe, early)
        if system.timed:
            seconds = probe.seconds
            break
        for p in linear:
            if p.name not in early:
                verdict = _timed(probe, lambda: _interruptible_verdict(
                    system, p, probe, fairness, max_memory, partial=True))
                if probe.interrupted:
                    return probe, early
                if verdict.holds is False:
                    early[p.name] = verdict
        if len(early) == len(linear) and _all_decided(system, probe, options):
            probe.limit_reached, probe.limit, probe.graph = False, None, None
            return probe, early
        seconds = probe.seconds
    if arrays:
        options["partial_graph"] = True
    result = explorer(system, max_states=max_states, **options)
    result.seconds += seconds
    return result, _unless_faulty(result, early)


def _unless_faulty(result: Exploration, early: dict) -> dict:
    """The verdicts found early, none after a run-time error (the faulty steps are missing from
    every graph searched, so its verdicts are unknown, as the reference's)."""
    return {} if result.runtime_error is not None else early


def _all_decided(system: System, probe: Exploration, options: dict) -> bool:
    """Whether a search decided the deadlock check and every state property asked for (no
    bounded response: its own search follows the main one)."""
    names = options.get("properties")
    asked = [p for p in system.properties if (names is None or p.name in names) and p.kind != "ltl"]
    return (probe.deadlock is not None or not options.get("deadlock", True)) and all(
        p.kind in ("invariant", "reachable") and (p.name in probe.violations or p.name in probe.witnesses)
        for p in asked)


def _linear_engine(system: System, name: str):
    """The explorer for linear-time properties, which keeps the state graph, and whether it is
    the numpy engine: with `auto` the numpy engine whenever the states pack (its graph is
    arrays, and the product with the automaton is searched over them, esm/check/vliveness.py),
    else the reference."""
    if name != "auto":
        return _engine(system, name), name == "numpy"
    from .vectorised import NotPackable, Packing

    try:
        Packing(system.variables)
    except NotPackable as exc:
        return _explaining(_engine(system, "reference"), f"auto: {exc}"), False
    return _explaining(_engine(system, "numpy"), "auto: linear-time properties over arrays"), True


def _reduced_search(system: System, engine: str, linear: list, fairness: str | None):
    """The explorer for --por: the reference engine, which alone takes ample sets. Linear-time
    properties without `next` are preserved (stutter-invariant: ample steps change none of their
    atoms, and every cycle of the reduced graph has a fully expanded state), and their graph is
    kept; `next` and fairness are refused (the reduced graph does not say which steps were
    enabled, which fairness needs)."""
    from ..base.errors import InputError
    from .liveness import fairness_of

    nexts = [p.name for p in linear if _uses_next(p.ltl)]
    if nexts:
        raise InputError(f"--por does not preserve `next` (property `{nexts[0]}`): a reduced run "
                         "may stutter where the full one steps; check it without --por")
    if linear and fairness_of(system, fairness):
        raise InputError("--por does not preserve fairness (the reduced graph leaves out steps that "
                         "were enabled): use --fairness none with --por, or check without --por")
    if engine == "numpy":
        raise InputError("--por runs on the reference engine: use --engine reference or auto")
    atoms = [a for p in linear for a in _atoms(p.ltl)]

    def reduced(system: System, **options) -> Exploration:
        if linear:
            options.update(keep_graph=True, stop_early=False)
        return explore(system, visible=atoms, **options)
    return _explaining(reduced, "partial-order reduction (--por)")


def _uses_next(f) -> bool:
    from ..lang.model import Temporal

    return isinstance(f, Temporal) and (f.op == "next" or any(_uses_next(a) for a in f.args))


def _atoms(f) -> list:
    """The state formulas a linear-time formula reads (its atoms' expressions)."""
    from ..lang.model import Temporal

    if isinstance(f, Temporal):
        return [e for a in f.args for e in _atoms(a)]
    return [f.expr]


def _explaining(explorer, reason: str):
    """`explorer`, its results saying why its engine was chosen."""
    def explaining(system: System, **options) -> Exploration:
        result = explorer(system, **options)
        result.engine_reason = reason
        return result
    return explaining


def _engine(system: System, name: str, max_memory: int = DEFAULT_MAX_MEMORY, max_states: int | None = None):
    from .vectorised import NotPackable, engine_choice, explore_vectorised

    if name not in ENGINES:
        from ..base.errors import InputError

        raise InputError(f"unknown engine `{name}` (engines: {', '.join(ENGINES)})")
    if name == "auto":
        name, reason = engine_choice(system, max_memory, max_states)
        return _explaining(_engine(system, name, max_memory), reason)
    if name == "numpy":
        def vectorised(system: System, **options) -> Exploration:
            try:
                return explore_vectorised(system, **options)
            except NotPackable as exc:
                from ..base.errors import InputError

                raise InputError(f"the numpy engine cannot explore system `{system.name}`: {exc}; "
                                 "use --engine reference") from None
        return vectorised
    return explore


def failing_invariants(system: System) -> Callable[[tuple[int, ...]], list[str]]:
    """A function giving the names of the invariants that a state violates. A run-time error
    while evaluating one (a division by zero) counts as a violation, as it does for the checker."""
    from ..lang.evaluate import EvalError, compile_expr

    checks = [(p.name, compile_expr(p.formula)) for p in system.properties if p.kind == "invariant"]

    def failing(state: tuple[int, ...]) -> list[str]:
        bad = []
        for name, holds in checks:
            try:
                ok = holds(state)
            except EvalError:
                ok = False
            if not ok:
                bad.append(name)
        return bad

    return failing
