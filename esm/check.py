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
          properties: list[str] | None = None,
          on_progress: Callable[[Exploration], None] | None = None) -> CheckResult:
    """Explore `system` breadth-first and give a verdict per property, plus deadlock freedom."""
    if properties is not None:
        known = {p.name for p in system.properties}
        missing = [p for p in properties if p not in known]
        if missing:
            from .errors import InputError, did_you_mean

            hint = did_you_mean(missing[0], known)
            raise InputError(f"no property `{missing[0]}` in system `{system.name}`"
                             + (f"; {hint}" if hint else f" (properties: {', '.join(sorted(known)) or 'none'})"))
    result = explore(system, max_states=max_states, deadlock=deadlock, properties=properties,
                     on_progress=on_progress)
    verdicts = []
    for p in system.properties:
        if properties is not None and p.name not in properties:
            continue
        v = result.violations.get(p.name)
        holds = False if v else (True if result.complete else None)
        verdicts.append(PropertyVerdict(p.name, p.text, holds, v))
    return CheckResult(result, verdicts, deadlock)
