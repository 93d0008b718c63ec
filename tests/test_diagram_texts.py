"""The pictures hide nothing: every action's update block is on its diagram edge and its step
button (Peterson's `{ flag[0] := true }` was a bare `τ`), and a timed product's states show
their timers (biped-timed's 126 states had 6 labels)."""
from __future__ import annotations

import re
from pathlib import Path

import esm
from esm.drawing.diagram import machines_graph, product_graph
from esm.simulate.session import Session

from diagram_helpers import button_texts_vs_action_texts, dot_label, edge_texts_vs_action_texts

ROOT = Path(__file__).resolve().parent.parent
# Every spec of specs/ and examples/ goes through edge_texts_vs_action_texts and
# button_texts_vs_action_texts in the seam matrix (tests/test_seams.py, its diagram cell).


def test_petersons_update_blocks_are_drawn_not_tau():
    system = esm.load(ROOT / "specs/peterson.esm").system()
    labels = [dot_label(m[1]) for line in machines_graph(system).body
              if (m := re.search(r'label=("(?:[^"\\]|\\.)*"|[^\s\]]+) class=action', line))]
    assert "{ flag[0] := true }" in labels and "{ turn := 1 - 1 }" in labels and "τ" not in labels
    buttons = [s["label"] for s in Session(system).view()["enabled"]]
    assert buttons == ["{ flag[0] := true }", "{ flag[1] := true }"]
    assert edge_texts_vs_action_texts(system) == [] and button_texts_vs_action_texts(system) == []


def state_labels(system) -> list[str]:
    graph = product_graph(system, max_nodes=1000)
    return [dot_label(m[1]) for line in graph.body
            if (m := re.match(r'\s*s\d+ \[label=("(?:[^"\\]|\\.)*"|[^\s\]]+)', line))]


def test_a_timed_products_states_all_look_different():
    labels = state_labels(esm.load(ROOT / "specs/biped-timed.esm").system())
    assert len(labels) == 126 == len(set(labels))
    assert any("timers alpha_D=2 Down→Ok=2" in label for label in labels)


def test_an_untimed_product_has_no_timer_line():
    labels = state_labels(esm.load(ROOT / "specs/biped.esm").system())
    assert not any("timers" in label for label in labels)


def test_a_for_loop_in_an_update_block_is_drawn_as_written():
    from test_part_two import LOOPED

    system = esm.loads(LOOPED.format(updates="n := 2, for k in 0..N-1 { y[k] := k, flag[k] := k > 0 }")).system()
    assert system.machines[0].actions[0].update_text == "n := 2, for k in 0..N-1 { y[k] := k, flag[k] := k > 0 }"
    assert edge_texts_vs_action_texts(system) == [] and button_texts_vs_action_texts(system, 4) == []
