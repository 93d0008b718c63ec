"""`--max-memory` bounds the bytes a check uses, as `--max-states` bounds its states: the search
stops with the statistics so far and exit 3, and says which limit. A real MemoryError is the
same kind of stop (exit 3, one line), never a traceback or exit 1."""
from __future__ import annotations

import json
import tracemalloc

import pytest

import esm
from esm.check import reference, vectorised
from esm.check.reference import explore
from esm.check.vectorised import explore_vectorised
from esm.cli.check import _size
from esm.cli.main import main

MIB = 1 << 20


def toggles(k: int, liveness: bool = False) -> str:
    """k booleans, each toggled by its own action: 2^k states, each of k + 1 slots."""
    data = "\n".join(f"  data b{i} : bool = false" for i in range(k))
    actions = "\n".join(f"    A -> A : t{i}[b{i} : not b{i}]" for i in range(k))
    events = ", ".join(f"t{i}" for i in range(k))
    return (f"esm W {{\n  activity a : {{A}} = A\n{data}\n  events {events}\n  actions {{\n{actions}\n"
            "  }\n}\nproperty p : always true\n"
            + ("property q : always eventually b0\n" if liveness else ""))


def check_json(capsys, tmp_path, text: str, *options: str) -> tuple[int, dict]:
    spec = tmp_path / "wide.esm"
    spec.write_text(text)
    code = main(["check", "-q", "--json", str(spec), *options])
    return code, json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("k, engine", [(500, "reference"), (40, "numpy"), (40, "auto")])
def test_a_wide_spec_stops_at_the_memory_limit(capsys, tmp_path, k, engine):
    code, data = check_json(capsys, tmp_path, toggles(k), "--max-memory", "2M", "--engine", engine)
    assert code == 3
    assert data["limit_reached"] and data["limit"] == "memory" and not data["ok"]
    assert 0 < data["states"] < 100_000 and data["properties"]["p"]["holds"] is None


def test_the_text_report_says_which_limit(capsys, tmp_path):
    spec = tmp_path / "wide.esm"
    spec.write_text(toggles(500))
    assert main(["check", "-q", str(spec), "--max-memory", "2MiB"]) == 3
    assert "limit reached: memory limit 2 MiB reached after" in capsys.readouterr().out
    assert main(["check", "-q", str(spec), "--max-states", "10"]) == 3
    assert "stopped after 10 states (raise --max-states)" in capsys.readouterr().out


def test_liveness_stops_at_the_memory_limit_while_exploring(capsys, tmp_path):
    code, data = check_json(capsys, tmp_path, toggles(12, liveness=True), "--max-memory", "3M",
                            "--engine", "reference")
    assert code == 3 and data["limit"] == "memory" and not data["complete"]
    assert data["properties"]["q"]["holds"] is None


def test_liveness_stops_at_the_memory_limit_of_the_automaton_product(capsys, tmp_path):
    # The graph (1,024 states, 10,240 edges) fits in 8 MiB; its product with the automaton not.
    code, data = check_json(capsys, tmp_path, toggles(10, liveness=True), "--max-memory", "8M",
                            "--engine", "reference")
    assert code == 3 and data["limit"] == "memory" and data["complete"] and not data["ok"]
    assert data["properties"]["p"]["holds"] is True and data["properties"]["q"]["holds"] is None
    assert data["deadlock"] is None
    code, data = check_json(capsys, tmp_path, toggles(10, liveness=True), "--max-memory", "200M",
                            "--engine", "reference")
    assert code == 1 and data["properties"]["q"]["holds"] is False


@pytest.mark.parametrize("run", [
    lambda s, m: explore(s, max_memory=m),
    lambda s, m: explore(s, max_memory=m, keep_graph=True),
    lambda s, m: explore_vectorised(s, max_memory=m),
], ids=["reference", "reference-graph", "numpy"])
def test_the_estimate_bounds_the_real_peak(run):
    system = esm.loads(toggles(24)).system()
    tracemalloc.start()
    try:
        ex = run(system, 2 * MIB)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert ex.limit == "memory" and ex.states > 1000
    assert peak <= 2 * MIB


def test_a_real_memory_error_in_the_search_keeps_the_statistics(capsys, tmp_path, monkeypatch):
    calls = []
    real = reference.Product.successors

    def successors(self, state):
        calls.append(1)
        if len(calls) > 50:
            raise MemoryError
        return real(self, state)

    monkeypatch.setattr(reference.Product, "successors", successors)
    code, data = check_json(capsys, tmp_path, toggles(8), "--engine", "reference")
    assert code == 3 and data["limit"] == "out-of-memory" and data["states"] > 50


def test_a_real_memory_error_in_the_numpy_engine_keeps_the_statistics(capsys, tmp_path, monkeypatch):
    real = vectorised._expand
    calls = []

    def expand(*args):
        calls.append(1)
        if len(calls) > 3:
            raise MemoryError
        return real(*args)

    monkeypatch.setattr(vectorised, "_expand", expand)
    code, data = check_json(capsys, tmp_path, toggles(8), "--engine", "numpy")
    assert code == 3 and data["limit"] == "out-of-memory" and data["states"] > 1


def test_a_memory_error_anywhere_in_check_is_one_line_and_exit_3(capsys, tmp_path, monkeypatch):
    import esm.check.verdicts

    def check(*args, **options):
        raise MemoryError

    monkeypatch.setattr(esm.check.verdicts, "check", check)
    spec = tmp_path / "s.esm"
    spec.write_text(toggles(2))
    assert main(["check", str(spec)]) == 3
    err = capsys.readouterr().err
    assert "out of memory" in err and "--max-memory" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("text, size", [("512M", 512 * MIB), ("2G", 2 << 30), ("1.5GiB", 3 << 29),
                                        ("100000", 100000), ("64kb", 65536), ("1_000", 1000)])
def test_sizes_are_read_as_people_write_them(text, size):
    assert _size(text) == size


@pytest.mark.parametrize("text", ["", "G", "lots", "0", "-5M", "1.5x", "512"])
def test_bad_sizes_are_input_errors(capsys, tmp_path, text):
    spec = tmp_path / "s.esm"
    spec.write_text(toggles(2))
    assert main(["check", str(spec), "--max-memory", text]) == 2
    err = capsys.readouterr().err
    assert "--max-memory" in err
    if text == "512":  # a SPIN user's megabytes (MEMLIM): a hint, not 512 bytes
        assert "give a unit: 512M or 512G (or 512B for bytes)" in err


def test_a_memory_error_while_reporting_is_exit_3_too(capsys, tmp_path, monkeypatch):
    import esm.check.report

    def format_text(*args):
        raise MemoryError

    monkeypatch.setattr(esm.check.report, "format_text", format_text)
    spec = tmp_path / "s.esm"
    spec.write_text(toggles(2))
    assert main(["check", str(spec)]) == 3
    assert "out of memory" in capsys.readouterr().err


def test_sizes_are_shown_as_people_say_them():
    from esm.check.reference import format_bytes

    assert [format_bytes(n) for n in (4 << 30, 3 << 29, 2 * MIB, 800, 1)] == [
        "4 GiB", "1.5 GiB", "2 MiB", "800 bytes", "1 byte"]
