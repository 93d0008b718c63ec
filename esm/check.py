"""Verdicts: run the explorer on a system and say, for each check, whether it holds."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .explore import DEFAULT_MAX_STATES, Exploration, Violation, explore
from .model import System


@dataclass
class PropertyVerdict:
    """`holds` is True, False, or None when the search ended before a verdict."""

    name: str
    text: str
    holds: bool | None
    violation: Violation | None = None


@dataclass
class CheckResult:
    """The outcome of `esm check` on one system."""

    exploration: Exploration
    properties: list[PropertyVerdict]
    deadlock_checked: bool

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
    def ok(self) -> bool:
        """Everything checked holds and the search was complete."""
        return not self.violations and self.exploration.complete

    def verdict(self, name: str) -> PropertyVerdict:
        return next(p for p in self.properties if p.name == name)


def check(system: System, *, max_states: int = DEFAULT_MAX_STATES, deadlock: bool = True,
          properties: list[str] | None = None, engine: str = "auto",
          on_progress: Callable[[Exploration], None] | None = None) -> CheckResult:
    """Explore `system` breadth-first and give a verdict per property, plus deadlock freedom.

    `engine` is "reference" (plain Python BFS, the oracle), "numpy" (whole BFS levels over numpy
    arrays: the same states, verdicts and traces, faster on wide state spaces) or "auto"."""
    if properties is not None:
        known = {p.name for p in system.properties}
        missing = [p for p in properties if p not in known]
        if missing:
            from .errors import InputError, did_you_mean

            hint = did_you_mean(missing[0], known)
            raise InputError(f"no property `{missing[0]}` in system `{system.name}`"
                             + (f"; {hint}" if hint else f" (properties: {', '.join(sorted(known)) or 'none'})"))
    result = _engine(system, engine)(system, max_states=max_states, deadlock=deadlock,
                                     properties=properties, on_progress=on_progress)
    verdicts = []
    for p in system.properties:
        if properties is not None and p.name not in properties:
            continue
        v = result.violations.get(p.name)
        holds = False if v else (True if result.complete else None)
        verdicts.append(PropertyVerdict(p.name, p.text, holds, v))
    return CheckResult(result, verdicts, deadlock)


ENGINES = ("auto", "reference", "numpy")


def _engine(system: System, name: str):
    from .vexplore import NotPackable, choose_engine, explore_vectorised

    if name not in ENGINES:
        from .errors import InputError

        raise InputError(f"unknown engine `{name}` (engines: {', '.join(ENGINES)})")
    if name == "auto":
        name = choose_engine(system)
    if name == "numpy":
        def vectorised(system: System, **options) -> Exploration:
            try:
                return explore_vectorised(system, **options)
            except NotPackable as exc:
                from .errors import InputError

                raise InputError(f"the numpy engine cannot explore system `{system.name}`: {exc}; "
                                 "use --engine reference") from None
        return vectorised
    return explore


def failing_invariants(system: System) -> Callable[[tuple[int, ...]], list[str]]:
    """A function giving the names of the invariants that a state violates. A run-time error
    while evaluating one (a division by zero) counts as a violation, as it does for the checker."""
    from .expr import EvalError, compile_expr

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
