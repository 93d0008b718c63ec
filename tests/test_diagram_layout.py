"""Diagrams a user can read: machines in the order of the `system` declaration, the self-loops
of one node merged into one loop with a label line each, and a warning and a progress line
before Graphviz lays out a graph it will take minutes on."""
from __future__ import annotations

import re
import shutil
import stat
from pathlib import Path

import pytest

import esm
from esm.cli import main
from esm.drawing.diagram import (
    SLOW_LAYOUT_NODES,
    layout_size,
    machines_graph,
    product_graph,
)

ROOT = Path(__file__).resolve().parent.parent

LOOPS = """\
esm A {
  activity x : {P, Q} = P
  data n : 0..1 = 0
  data b : 0..1 = 0
  events go, up, down, back
  actions {
    P -> Q : go
    Q -> Q : up[n : 1]
    Q -> Q : down[b : 1]
    Q -> P : back
  }
}
esm B {
  activity y : {R} = R
  events tick
  actions { R -> R : tick }
}
system S = B || A
"""

COUNTER = """\
esm C {
  activity x : {A} = A
  data n : 0..199 = 0
  events inc
  actions { A -> A : [n < 199] inc[n : n + 1] }
}
system Count = C
"""


def _cluster_labels_in_order(dot: str) -> list[str]:
    return re.findall(r"subgraph cluster_m\d+ \{\s*\S.*?label=(\S+)", dot)


@pytest.mark.skipif(shutil.which("dot") is None, reason="needs Graphviz's dot")
@pytest.mark.parametrize("name", ["hexapod-tripod", "philosophers-live", "biped"])
def test_machines_are_laid_out_in_system_order(name):
    import subprocess

    system = esm.load(ROOT / "specs" / f"{name}.esm").system()
    laid_out = subprocess.run(["dot", "-Txdot"], input=machines_graph(system).source, text=True,
                              capture_output=True, check=True).stdout
    lefts = []
    for m in re.finditer(r"subgraph cluster_m(\d+) \{", laid_out):
        left = re.search(r'bb="([\d.]+),', laid_out[m.end():])
        lefts.append((float(left.group(1)), int(m.group(1))))
    assert [i for _, i in sorted(lefts)] == list(range(len(system.machines)))


def test_clusters_follow_the_system_declaration_not_the_file():
    dot = machines_graph(esm.loads(LOOPS).system()).source
    assert _cluster_labels_in_order(dot) == ["B", "A"]


def test_self_loops_of_one_activity_are_one_loop_a_label_line_each():
    dot = machines_graph(esm.loads(LOOPS).system()).source
    loops = [line for line in dot.splitlines() if "m1_a1 -> m1_a1" in line]
    assert loops == ['\t\tm1_a1 -> m1_a1 [label="up[n : 1]\\ldown[b : 1]\\l" class="action merged"]']
    assert 'm0_a0 -> m0_a0 [label=tick class=action]' in dot  # a lone loop stays as it was


def test_merged_loops_keep_the_trace_numbers_of_each_action():
    spec = esm.loads(LOOPS)
    system = spec.system()
    result = spec.check(deadlock=False)
    from esm.check.product import Product
    from esm.check.trace import Trace

    product = Product(system)
    state, steps = product.initial(), []
    for wanted in ("go", "up", "down"):
        step, state = next((s, n) for s, n in product.steps(state) if s.event == wanted)
        steps.append((step, state))
    assert result.ok
    dot = machines_graph(system, Trace(system, product.initial(), steps)).source
    assert '[label="(2) up[n : 1]\\l(3) down[b : 1]\\l" class="action trace merged"' in dot.replace(
        ' color="#1f5fd6" fontcolor="#1f5fd6" penwidth=2.5', "")


def test_product_self_loops_are_merged_too():
    hexapod = esm.load(ROOT / "specs/hexapod-tripod.esm").system()
    dot = product_graph(hexapod, group=["Controller"]).source
    merged = [line for line in dot.splitlines() if "merged" in line]
    assert merged and all("\\l" in line for line in merged)
    assert any("beta[0] ×8\\lbeta[2] ×8\\lbeta[4] ×8\\l" in line for line in merged)


def test_layout_size_counts_what_dot_lays_out():
    biped = esm.load(ROOT / "specs/biped.esm").system()
    assert layout_size(product_graph(biped)) == (14 + 1, 20 + 1)  # and the entry point


@pytest.fixture
def fake_dot(tmp_path, monkeypatch):
    """A `dot` on PATH that takes `seconds` and draws an empty SVG."""
    def install(seconds: float) -> None:
        script = tmp_path / "bin" / "dot"
        script.parent.mkdir(exist_ok=True)
        script.write_text(f"#!/bin/sh\ncat >/dev/null\nsleep {seconds}\necho '<svg/>'\n")
        script.chmod(script.stat().st_mode | stat.S_IEXEC)
        monkeypatch.setenv("PATH", f"{script.parent}:/usr/bin:/bin")
    return install


def test_a_large_graph_is_announced_before_dot_runs(tmp_path, capsys, fake_dot):
    fake_dot(0)
    spec = tmp_path / "count.esm"
    spec.write_text(COUNTER)
    out = tmp_path / "count.svg"
    assert main(["diagram", str(spec), "--product", "--max-nodes", "500", "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert SLOW_LAYOUT_NODES < 201
    assert err.startswith("esm: warning: 201 nodes and 200 edges: Graphviz's `dot` may take minutes")
    assert "--group M1,M2" in err and f"-o {tmp_path / 'count.dot'}" in err
    assert out.read_text() == "<svg/>\n"
    assert main(["diagram", "-q", str(spec), "--product", "--max-nodes", "500", "-o", str(out)]) == 0
    assert capsys.readouterr().err == ""
    small = tmp_path / "biped.svg"
    assert main(["diagram", str(ROOT / "specs/biped.esm"), "-o", str(small)]) == 0
    assert "warning" not in capsys.readouterr().err


def test_a_slow_dot_shows_a_progress_line(tmp_path, capsys, fake_dot, monkeypatch):
    import functools

    import esm.drawing.diagram as diagram

    # progress from the first wait on (not after a second), so that a short sleep shows it
    monkeypatch.setattr(diagram, "Progress", functools.partial(diagram.Progress, delay=0.0))
    fake_dot(0.8)
    out = tmp_path / "biped.svg"
    assert main(["diagram", str(ROOT / "specs/biped.esm"), "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert re.search(r"^dot: laying out 12 nodes and 24 edges, \d+ s…$", err, re.M), err


def test_a_failing_dot_is_an_error_with_its_message(tmp_path, capsys, monkeypatch):
    script = tmp_path / "dot"
    script.write_text("#!/bin/sh\ncat >/dev/null\necho 'syntax error in line 1' >&2\nexit 1\n")
    script.chmod(0o755)
    monkeypatch.setenv("PATH", f"{tmp_path}:/usr/bin:/bin")
    assert main(["diagram", str(ROOT / "specs/biped.esm"), "-o", str(tmp_path / "b.svg")]) == 2
    assert "Graphviz's `dot` failed on" in capsys.readouterr().err
