"""`esm diagram`: the machines and product views read back as graphs, trace highlighting, the
quotient and the size limit, rendering (with and without Graphviz) and the command line."""
from __future__ import annotations

import shutil
import sys
import types
import xml.etree.ElementTree as ET
from pathlib import Path

import networkx as nx
import pydot
import pytest

import esm
from esm.base.errors import InputError
from esm.check.trace import load_trace
from esm.check.verdicts import check
from esm.cli import main
from esm.drawing.diagram import (
    DiagramTooLarge,
    GraphvizMissing,
    ProductView,
    action_label,
    machines_graph,
    machines_svg,
    product_graph,
    render,
)
from esm.lang.evaluate import evaluate
from esm.lang.model import System

# pydot's parser uses pyparsing names that newer pyparsing deprecates; not ours to fix.
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

SPECS = Path(__file__).resolve().parent.parent / "specs"
BIPED = SPECS / "biped.esm"
BROKEN = SPECS / "biped-broken.esm"
needs_dot = pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz's dot is not installed")

SVG_NS = "{http://www.w3.org/2000/svg}"


# ---------------------------------------------------------------- reading DOT back


def _unquote(value: str) -> str:
    return value[1:-1] if len(value) >= 2 and value[0] == value[-1] == '"' else value


def read_dot(source: str) -> nx.MultiDiGraph:
    """The DOT text as a graph: node and edge attributes unquoted; each node and edge knows the
    cluster it was declared in (`cluster`); the clusters' labels are in `graph["clusters"]`."""
    top = pydot.graph_from_dot_data(source)[0]
    g = nx.MultiDiGraph(clusters={})

    def walk(sub, cluster: str | None) -> None:
        for node in sub.get_nodes():
            name = node.get_name()
            if name in ("node", "edge", "graph"):
                continue
            attrs = {k: _unquote(v) for k, v in node.get_attributes().items()}
            g.add_node(name, cluster=cluster, **attrs)
        for edge in sub.get_edges():
            attrs = {k: _unquote(v) for k, v in edge.get_attributes().items()}
            g.add_edge(edge.get_source(), edge.get_destination(), cluster=cluster, **attrs)
        for child in sub.get_subgraphs():
            name = child.get_name()
            if name.startswith("cluster"):
                g.graph["clusters"][name] = _unquote(child.get_attributes().get("label", ""))
                walk(child, name)
            else:
                walk(child, cluster)

    walk(top, None)
    return g


def classes(attrs: dict) -> set[str]:
    return set(attrs.get("class", "").split())


def edges_of(g: nx.MultiDiGraph, cls: str) -> list[tuple[str, str, dict]]:
    return [(u, v, d) for u, v, d in g.edges(data=True) if cls in classes(d)]


def label(g: nx.MultiDiGraph, node: str) -> str:
    return g.nodes[node].get("label", node)


@pytest.fixture(scope="module")
def biped() -> System:
    return esm.load(BIPED).system()


@pytest.fixture(scope="module")
def broken() -> System:
    return esm.load(BROKEN).system()


@pytest.fixture(scope="module")
def counterexample(broken):
    result = check(broken)
    (violation,) = result.violations
    return violation.trace


# ---------------------------------------------------------------- machines view


def test_machines_view_has_a_cluster_per_machine_with_its_activities(biped):
    g = read_dot(machines_graph(biped).source)
    assert sorted(g.graph["clusters"].values()) == ["CONTROLADOR", "P_D", "P_E"]
    by_machine: dict[str, set[str]] = {}
    for node, attrs in g.nodes(data=True):
        if "activity" in classes(attrs):
            by_machine.setdefault(g.graph["clusters"][attrs["cluster"]], set()).add(attrs["label"])
    assert by_machine == {"P_E": {"S_E", "T_E"}, "P_D": {"S_D", "T_D"},
                          "CONTROLADOR": {"L1", "L2", "L3", "L4"}}


def test_machines_view_marks_each_initial_activity_with_an_entry_arrow(biped):
    g = read_dot(machines_graph(biped).source)
    initial = {label(g, n) for n, d in g.nodes(data=True) if "initial" in classes(d)}
    assert initial == {"S_E", "S_D", "L1"}
    entered = {label(g, v) for u, v, d in edges_of(g, "entry")}
    assert entered == initial


def test_machines_view_labels_actions_with_guard_and_operation(biped):
    g = read_dot(machines_graph(biped).source)
    actions = {(g.graph["clusters"][d["cluster"]], label(g, u), label(g, v), d["label"])
               for u, v, d in edges_of(g, "action")}
    assert len(edges_of(g, "action")) == sum(len(m.actions) for m in biped.machines) == 14
    assert {("CONTROLADOR", "L2", "L3", "[y_E = S_E] c_D!alpha_D"),
            ("CONTROLADOR", "L2", "L1", "[y_E = T_E]"),
            ("CONTROLADOR", "L1", "L2", "m_E?y_E"),
            ("P_E", "S_E", "T_E", "c_E?alpha_E"),
            ("P_E", "T_E", "S_E", "beta_E"),
            ("P_D", "T_D", "T_D", "m_D!x_D")} <= actions


def test_each_channel_is_drawn_once_from_sender_to_receiver(biped):
    g = read_dot(machines_graph(biped).source)
    clusters = g.graph["clusters"]
    channels = sorted((d["xlabel"], clusters[d["ltail"]], clusters[d["lhead"]])
                      for _, _, d in edges_of(g, "channel"))
    assert channels == [("c_D", "CONTROLADOR", "P_D"), ("c_E", "CONTROLADOR", "P_E"),
                        ("m_D", "P_D", "CONTROLADOR"), ("m_E", "P_E", "CONTROLADOR")]
    for u, v, d in edges_of(g, "channel"):  # the edge's ends lie in the clusters it names
        assert g.nodes[u]["cluster"] == d["ltail"] and g.nodes[v]["cluster"] == d["lhead"]


def test_a_channel_without_a_receiver_is_not_drawn(broken):
    g = read_dot(machines_graph(broken).source)
    assert sorted(d["xlabel"] for _, _, d in edges_of(g, "channel")) == ["c_D", "c_E", "m_E"]


def test_action_labels_of_every_operation_kind():
    system = esm.loads("""
    esm A { activity x : {a, b, c} = a
            data n : 0..3 = 0
            events tick, go
            actions { a -> a : [n < 3] tick[n : n + 1]
                      a -> b : [n = 3] go
                      b -> c } }
    """).system()
    assert [action_label(a) for a in system.machines[0].actions] == [
        "[n < 3] tick[n : n + 1]", "[n = 3] go", "τ"]


def test_machines_view_highlights_the_actions_a_trace_used(broken, counterexample):
    g = read_dot(machines_graph(broken, counterexample).source)
    used = {(label(g, u), label(g, v), d["label"]) for u, v, d in edges_of(g, "trace")}
    assert used == {("S_E", "S_E", "(1) m_E!x_E"), ("L1", "L2", "(1) m_E?y_E"),
                    ("L2", "L3", "(2) [y_E = S_E] c_D!alpha_D"), ("S_D", "T_D", "(2) c_D?alpha_D"),
                    ("L3", "L1", "(3) c_E!alpha_E"), ("S_E", "T_E", "(3) c_E?alpha_E")}
    assert all(d.get("color") for _, _, d in edges_of(g, "trace"))


def test_family_names_are_safe_in_dot():
    g = read_dot(machines_graph(esm.load(SPECS / "hexapod-tripod.esm").system()).source)
    assert "Leg[3]" in g.graph["clusters"].values()


# ---------------------------------------------------------------- product view


def test_product_of_the_biped_has_its_14_states_and_20_transitions(biped):
    g = read_dot(product_graph(biped).source)
    states = [n for n, d in g.nodes(data=True) if "state" in classes(d)]
    assert len(states) == 14
    assert len(edges_of(g, "step")) == 20
    assert len(set(label(g, n) for n in states)) == 14  # every state has its own label
    (initial,) = [n for n in states if "initial" in classes(g.nodes[n])]
    assert label(g, initial) == "S_E S_D L1\\ny_E=S_E y_D=S_D"
    assert [v for _, v, _ in edges_of(g, "entry")] == [initial]
    assert not any(classes(g.nodes[n]) & {"deadlock", "violation"} for n in states)


def test_product_edges_are_labelled_with_the_event_or_handshake(biped):
    g = read_dot(product_graph(biped).source)
    labels = {d["label"] for _, _, d in edges_of(g, "step")}
    assert labels == {"m_E!x_E / m_E?y_E", "m_D!x_D / m_D?y_D", "c_D!alpha_D / c_D?alpha_D",
                      "c_E!alpha_E / c_E?alpha_E", "beta_E", "beta_D",
                      "τ [y_E = T_E]", "τ [y_D = T_D]"}


def test_product_marks_the_states_that_violate_a_property(broken):
    g = read_dot(product_graph(broken).source)
    bad = [n for n, d in g.nodes(data=True) if "violation" in classes(d)]
    assert bad and all(label(g, n).startswith("T_E T_D ") for n in bad)
    assert all("never_both_in_transfer" in label(g, n) for n in bad)
    ok = [n for n, d in g.nodes(data=True) if "state" in classes(d) and n not in bad]
    assert not any(label(g, n).startswith("T_E T_D ") for n in ok)


def test_product_marks_deadlocks():
    system = esm.loads("esm A { activity x : {a, b} = a  events go  actions { a -> b : go } }").system()
    g = read_dot(product_graph(system).source)
    dead = [label(g, n) for n, d in g.nodes(data=True) if "deadlock" in classes(d)]
    assert dead == ["b\\ndeadlock"]


def test_highlighted_path_is_the_counterexample(broken, counterexample):
    g = read_dot(product_graph(broken, counterexample).source)
    path = sorted(edges_of(g, "trace"), key=lambda e: int(e[2]["label"][1:].split(")")[0]))
    assert len(path) == len(counterexample) == 3
    expected = [_state_label(broken, s) for s in counterexample.states]
    assert [label(g, path[0][0])] + [label(g, v) for _, v, _ in path] == expected
    assert [u for u, _, _ in path[1:]] == [v for _, v, _ in path[:-1]]  # a connected path
    assert [d["label"] for _, _, d in path] == [
        "(1) m_E!x_E / m_E?y_E", "(2) c_D!alpha_D / c_D?alpha_D", "(3) c_E!alpha_E / c_E?alpha_E"]
    on_trace = {n for n, d in g.nodes(data=True) if "trace" in classes(d)}
    assert on_trace == {path[0][0]} | {v for _, v, _ in path}
    assert "violation" in classes(g.nodes[path[-1][1]])


def _state_label(system, state) -> str:
    activities = " ".join(system.activity_of(state, m.name) for m in system.machines)
    data = " ".join(f"{v.name}={v.show(state[v.slot])}" for m in system.machines for v in m.data)
    marks = ["✗ " + p.name for p in system.properties if not evaluate(p.formula, state)]
    return "\\n".join([activities, data, *marks])


def test_a_trace_read_back_from_json_highlights_the_same_path(broken, counterexample, tmp_path):
    path = tmp_path / "t.json"
    path.write_text(counterexample.to_json())
    replayed = load_trace(str(path), broken)
    assert product_graph(broken, replayed).source == product_graph(broken, counterexample).source


def test_a_product_over_the_limit_is_refused_with_a_way_forward(biped):
    with pytest.raises(DiagramTooLarge) as info:
        product_graph(biped, max_nodes=13)
    message = str(info.value)
    assert "more than 13 states" in message and "--max-nodes" in message and "--group" in message
    assert info.value.exit_code == 3
    assert len(read_dot(product_graph(biped, max_nodes=14).source).nodes) == 15  # 14 + entry point


def test_quotient_groups_states_by_the_chosen_machines_activities(biped):
    g = read_dot(product_graph(biped, group=["CONTROLADOR"]).source)
    groups = {label(g, n) for n, d in g.nodes(data=True) if "state" in classes(d)}
    assert {s.split("\\n")[0] for s in groups} == {"L1", "L2", "L3", "L4"}
    assert sum(int(s.split("\\n")[1].split()[0]) for s in groups) == 14
    g2 = read_dot(product_graph(biped, group=["P_E", "P_D"]).source)
    assert {label(g2, n).split("\\n")[0] for n, d in g2.nodes(data=True) if "state" in classes(d)} \
        == {"S_E S_D", "T_E S_D", "S_E T_D"}


def test_quotient_with_an_unknown_machine_is_an_input_error(biped):
    with pytest.raises(InputError, match="did you mean `P_E`"):
        product_graph(biped, group=["P_EE"])


def test_quotient_highlights_the_trace(broken, counterexample):
    g = read_dot(product_graph(broken, counterexample, group=["CONTROLLER"]).source)
    assert sorted(d["label"].split(")")[0] for _, _, d in edges_of(g, "trace")) == ["(1", "(2", "(3"]
    marks = {label(g, n) for n, d in g.nodes(data=True) if "violation" in classes(d)}
    assert marks == {"L1\\n8 states\\n✗ never_both_in_transfer (2 of 8)",
                     "L2\\n6 states\\n✗ never_both_in_transfer (1 of 6)"}


# ---------------------------------------------------------------- rendering


@needs_dot
def test_rendered_svg_is_well_formed_xml(biped, broken, counterexample, tmp_path):
    written = render(product_graph(broken, counterexample), tmp_path / "p.svg")
    assert written == [tmp_path / "p.dot", tmp_path / "p.svg"]
    root = ET.parse(tmp_path / "p.svg").getroot()
    assert root.tag == f"{SVG_NS}svg"
    titles = [t.text for t in root.iter(f"{SVG_NS}title")]
    assert "s0" in titles
    render(machines_graph(biped), tmp_path / "m.svg")
    ET.parse(tmp_path / "m.svg")


@needs_dot
@pytest.mark.parametrize("suffix, magic", [(".png", b"\x89PNG"), (".pdf", b"%PDF")])
def test_png_and_pdf(biped, tmp_path, suffix, magic):
    render(machines_graph(biped), tmp_path / f"m{suffix}")
    assert (tmp_path / f"m{suffix}").read_bytes().startswith(magic)
    assert (tmp_path / "m.dot").exists()


def test_dot_output_needs_no_graphviz(biped, tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    assert render(machines_graph(biped), tmp_path / "m.dot") == [tmp_path / "m.dot"]
    assert read_dot((tmp_path / "m.dot").read_text()).number_of_nodes() > 0


def test_without_dot_a_clear_message_and_the_dot_file_is_written(biped, tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))  # a directory with no `dot` in it
    with pytest.raises(GraphvizMissing) as info:
        render(machines_graph(biped), tmp_path / "m.svg")
    message = str(info.value)
    assert "`dot`" in message and "graphviz" in message.lower() and str(tmp_path / "m.dot") in message
    assert (tmp_path / "m.dot").read_text() == machines_graph(biped).source
    assert not (tmp_path / "m.svg").exists()
    assert machines_svg(biped) is None  # Jupyter falls back to the text form


def test_no_temporary_files_are_left_behind(biped, tmp_path):
    render(machines_graph(biped), tmp_path / "m.dot")
    assert [p.name for p in tmp_path.iterdir()] == ["m.dot"]


# ---------------------------------------------------------------- Jupyter


@needs_dot
def test_models_and_products_display_as_svg(biped):
    spec = esm.load(BIPED)
    for shown in (spec._repr_svg_(), ProductView(biped)._repr_svg_()):
        assert ET.fromstring(shown).tag == f"{SVG_NS}svg"


@needs_dot
def test_a_notebook_shows_a_system_as_its_machines(biped, monkeypatch):
    """The model does not import the drawing stage: `import esm` registers the display with
    IPython's formatter for the System type."""
    registered = {}

    class Formatter:
        def for_type(self, cls, fn):
            registered[cls] = fn

    shell = types.SimpleNamespace(display_formatter=types.SimpleNamespace(
        formatters={"image/svg+xml": Formatter()}))
    monkeypatch.setitem(sys.modules, "IPython", types.SimpleNamespace(get_ipython=lambda: shell))
    assert esm.register_notebook_display()
    shown = registered[type(biped)](biped)
    assert ET.fromstring(shown).tag == f"{SVG_NS}svg"
    assert not hasattr(biped, "_repr_svg_")


def test_product_view_explores_once(biped):
    view = ProductView(biped, group=["CONTROLADOR"])
    assert view.graph is view.graph


# ---------------------------------------------------------------- command line


@needs_dot
def test_cli_draws_the_machines_view(tmp_path, capsys):
    out = tmp_path / "m.svg"
    assert main(["diagram", str(BIPED), "-o", str(out)]) == 0
    assert out.exists() and (tmp_path / "m.dot").exists()
    assert f"wrote {out}" in capsys.readouterr().out
    ET.parse(out)


def test_cli_product_with_trace_writes_dot(tmp_path):
    trace = tmp_path / "t.json"
    assert main(["check", "-q", str(BROKEN), "--trace-out", str(trace)]) == 1
    out = tmp_path / "p.dot"
    assert main(["diagram", "-q", str(BROKEN), "--product", "--trace", str(trace), "-o", str(out)]) == 0
    g = read_dot(out.read_text())
    assert len(edges_of(g, "trace")) == 3


def test_cli_default_output_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PATH", str(tmp_path))
    assert main(["diagram", str(BIPED), "--product"]) == 2  # no dot: input-side error, .dot kept
    assert (tmp_path / "biped-product.dot").exists()


def test_cli_without_dot_says_so(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PATH", str(tmp_path))
    assert main(["diagram", str(BIPED), "-o", str(tmp_path / "m.png")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("esm: error: Graphviz's `dot` program was not found")
    assert (tmp_path / "m.dot").exists()


def test_cli_refuses_a_product_over_the_limit_with_exit_3(tmp_path, capsys):
    code = main(["diagram", str(BIPED), "--product", "--max-nodes", "5", "-o", str(tmp_path / "p.dot")])
    assert code == 3
    assert "--max-nodes" in capsys.readouterr().err
    assert not (tmp_path / "p.dot").exists()


def test_cli_group_draws_a_quotient(tmp_path):
    out = tmp_path / "q.dot"
    assert main(["diagram", str(BIPED), "--group", "CONTROLADOR", "--max-nodes", "5", "-o", str(out)]) == 0
    assert len([n for n, d in read_dot(out.read_text()).nodes(data=True) if "state" in classes(d)]) == 4


@pytest.mark.parametrize("args, needle", [
    (["diagram", str(BIPED), "-o", "x.gif"], "suffix"),
    (["diagram", str(BIPED), "--system", "Nope"], "no system `Nope`"),
    (["diagram", str(SPECS / "missing.esm")], "no such file"),
    (["diagram", str(BIPED), "--group", "Nobody"], "no machine `Nobody`"),
])
def test_cli_input_errors_exit_2(args, needle, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    assert needle in capsys.readouterr().err


def test_cli_a_trace_of_another_system_is_refused(tmp_path, capsys, counterexample):
    trace = tmp_path / "t.json"
    trace.write_text(counterexample.to_json())
    assert main(["diagram", str(BIPED), "--trace", str(trace), "-o", str(tmp_path / "m.dot")]) == 2
    assert "Broken" in capsys.readouterr().err
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["diagram", str(BIPED), "--trace", str(bad), "-o", str(tmp_path / "m.dot")]) == 2


def test_a_quotient_of_a_product_too_large_to_explore_is_refused(biped, monkeypatch):
    monkeypatch.setattr("esm.drawing.diagram.DEFAULT_MAX_STATES", 5)
    with pytest.raises(DiagramTooLarge, match="too many to explore"):
        product_graph(biped, group=["CONTROLADOR"])


@pytest.mark.parametrize("option", [["--max-nodes", "0"], ["--max-nodes", "many"], ["--group", ","]])
def test_cli_bad_option_values_exit_2(option, capsys):
    try:
        code = main(["diagram", str(BIPED), *option])
    except SystemExit as exc:  # argparse's own exit, where main() lets it through
        code = exc.code
    assert code == 2
    assert "esm diagram: error:" in capsys.readouterr().err
