"""What the pictures must show, as functions a test of any spec can call: every action's text
(guard, operation, update block) on its edge of the machines diagram (the simulator's picture
too), and on the simulator's step buttons."""
from __future__ import annotations

import re
from collections import defaultdict

from esm.drawing.diagram import machines_graph
from esm.lang.model import Action, System
from esm.simulate.session import Session

_EDGE = re.compile(r'^\s*m(\d+)_a(\d+) -> m(\d+)_a(\d+) \[label=("(?:[^"\\]|\\.)*"|[^\s\]]+)')
_ESCAPE = re.compile(r"\\(.)")


def dot_label(quoted: str) -> str:
    """A DOT label as plain text: quotes off, `\\n` and `\\l` as line breaks, escapes undone."""
    text = quoted[1:-1] if quoted.startswith('"') else quoted
    return _ESCAPE.sub(lambda m: "\n" if m[1] in "nl" else m[1], text)


def action_texts(action: Action) -> list[str]:
    """The parts of an action as written that its edge must show."""
    return [t for t in (action.guard_text, action.op_text, action.update_text) if t]


def edge_texts_vs_action_texts(system: System) -> list[str]:
    """Each action whose guard, operation or update block is on no edge of the machines diagram
    from its source to its destination, as a line saying what is missing (empty: all shown)."""
    labels: dict[tuple[int, int, int], list[str]] = defaultdict(list)
    for line in machines_graph(system).body:
        found = _EDGE.match(line)
        if found and found[1] == found[3]:
            labels[(int(found[1]), int(found[2]), int(found[4]))].append(dot_label(found[5]))
    problems = []
    for i, machine in enumerate(system.machines):
        for action in machine.actions:
            edges = labels.get((i, action.source, action.dest), [])
            lines = [line for label in edges for line in label.split("\n")]
            if not any(all(text in line for text in action_texts(action)) for line in lines):
                problems.append(f"{machine.name}: `{action.text}` {action_texts(action)} not on its edge "
                                f"(labels: {edges})")
    return problems


def button_texts_vs_action_texts(system: System, steps: int = 200, seed: int = 1) -> list[str]:
    """Along a random run of the simulator, each enabled step whose button leaves out an
    action's operation or update block (or an internal step's guard)."""
    session = Session(system)
    problems: list[str] = []
    for _ in range(steps + 1):
        for choice, shown in zip(session.choices(), session.view()["enabled"]):
            for action in choice.step.actions:
                wanted = [action.op_text, action.update_text]
                if choice.step.kind == "local" and not action.op_text:
                    wanted.append(action.guard_text)
                missing = [t for t in wanted if t and t not in shown["label"]]
                if missing:
                    problems.append(f"button `{shown['label']}` lacks {missing} of `{action.text}`")
        if not session.random_run(1, seed=seed + session.cursor):
            break
    return sorted(set(problems))
