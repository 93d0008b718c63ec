"""Every code block of README.md and docs/*.md is checked, so the docs cannot drift from the tool.

What a block is decides how it is checked (an HTML comment just before a block can say more):

- `$ esm …` lines followed by output: the commands are run (from a scratch directory that sees
  the repository's specs, gaits and docs) and what they print is compared, timings aside;
- a spec (`esm NAME {`, `const`, `system`, …) must load; `<!-- error: MESSAGE -->` marks one
  that must fail with MESSAGE; `<!-- excerpt: FILE -->` one whose lines (`…` for the elided
  rest) all come from FILE; `<!-- fragment: FILE -->` declarations that load when added to FILE;
- `esm …` command lines without output must be accepted by the parser and name files that
  exist (or that an earlier line writes); `make TARGET` must name a target of the Makefile;
- usage lines (`esm check FILE [--system NAME] …`) must list every option of the parser, with
  its choices;
- a `python` block is run, and a line `expression  # value` asserts the value;
- `<!-- shell: TEXT -->` marks shell lines (SPIN's, say) that are run in order with bash, the
  venv's `esm` first on PATH; what they print must contain TEXT (skipped when a program is missing);
- a `toml` block must be a valid gait file (a scene file when it has `[actors.…]`), a `json` block valid JSON (a schematic one, with
  `…`, aside); `<!-- step: FILE -->` marks a trace step that FILE's first counterexample has.

A block that fits none of these fails the test: say what it is, so that it is checked too."""
from __future__ import annotations

import argparse
import ast
import json
import os
import re
import shlex
import shutil
from dataclasses import dataclass
from pathlib import Path

import pytest

import esm
from esm.cli import main
from esm.cli.main import build_parser

ROOT = Path(__file__).resolve().parent.parent
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SPEC_START = re.compile(r"^(esm \w[\w\[\]:., -]*\{|const |type |system |property |fair |shared |sync |broadcast |channel |uncontrollable |end |timeunit )")
COMMAND = re.compile(r"^esm (check|animate|diagram|export|synthesize|simulate|import)\b")
USAGE = re.compile(r"esm (check|animate|diagram|export|synthesize|simulate|import) [A-Z]+\b[^`\n]*(?:\n +[\[-][^`\n]*)*")
TIMING = re.compile(r"\d+\.\d+ s, [\d,]+ states/s")


@dataclass
class Block:
    path: Path
    line: int
    lang: str
    text: str
    marker: str  # the HTML comment just before the block, without `<!--` and `-->`

    @property
    def where(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"


def _blocks() -> list[Block]:
    found = []
    for path in DOCS:
        text = path.read_text(encoding="utf-8")
        for m in re.finditer(r"^```(\w*)\n(.*?)^```", text, re.M | re.S):
            before = text[:m.start()].rstrip("\n").rsplit("\n", 1)[-1]
            marker = re.fullmatch(r"<!--\s*(.*?)\s*-->", before)
            found.append(Block(path, text[:m.start()].count("\n") + 1, m.group(1), m.group(2),
                               marker.group(1) if marker else ""))
    return found


BLOCKS = _blocks()


def _kind(block: Block) -> str:
    lines = [line for line in block.text.splitlines() if line.strip()]
    first = lines[0] if lines else ""
    if block.marker.split(":")[0] in ("error", "excerpt", "fragment", "step", "shell"):
        return block.marker.split(":")[0]
    if block.lang in ("python", "toml", "json"):
        return block.lang
    if first.startswith("$ "):
        return "session"
    if COMMAND.match(first) and re.search(r" \[-", block.text):
        return "usage"
    if all(COMMAND.match(line) or line.startswith("make ") for line in lines):
        return "commands"
    if SPEC_START.match(first) or first.startswith("#"):
        return "spec"
    return "unknown"


@pytest.fixture
def scratch(tmp_path, monkeypatch):
    """A working directory that sees the repository's inputs, so that commands may write."""
    for name in ("specs", "gaits", "scenes", "docs", "examples"):
        (tmp_path / name).symlink_to(ROOT / name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _ids(blocks: list[Block]) -> list[str]:
    return [b.where for b in blocks]


def _of(kind: str) -> list[Block]:
    return [b for b in BLOCKS if _kind(b) == kind]


def test_every_block_is_of_a_kind_that_is_checked():
    unknown = [b.where for b in BLOCKS if _kind(b) == "unknown"]
    assert not unknown, f"code blocks that no test checks (mark them): {unknown}"
    assert len(BLOCKS) >= 19


# ---------------------------------------------------------------- sessions: run and compare


@pytest.mark.parametrize("block", _of("session"), ids=_ids(_of("session")))
def test_a_session_prints_what_the_docs_show(block, scratch, capsys):
    for command, shown in _sessions(block.text):
        argv = shlex.split(command)
        assert argv[0] == "esm", f"{block.where}: only `esm` commands are run"
        main(argv[1:])
        out, err = capsys.readouterr()
        printed = (err + out).rstrip("\n")
        assert _untimed(printed) == _untimed(shown), f"{block.where}: `{command}` printed\n{printed}"


def _sessions(text: str) -> list[tuple[str, str]]:
    sessions: list[tuple[str, list[str]]] = []
    for line in text.rstrip("\n").split("\n"):
        if line.startswith("$ "):
            sessions.append((line[2:], []))
        else:
            sessions[-1][1].append(line)
    return [(command, "\n".join(lines).rstrip("\n")) for command, lines in sessions]


def _untimed(text: str) -> str:
    return TIMING.sub("T s, R states/s", text)


# ---------------------------------------------------------------- specs


@pytest.mark.parametrize("block", _of("spec"), ids=_ids(_of("spec")))
def test_a_spec_in_the_docs_loads(block):
    spec = esm.loads(block.text, block.where)
    assert spec.systems


@pytest.mark.parametrize("block", _of("error"), ids=_ids(_of("error")))
def test_an_error_example_fails_with_the_message_shown(block):
    message = block.marker.split(":", 1)[1].strip()
    with pytest.raises(esm.SpecError) as caught:
        esm.loads(block.text, block.where)
    assert message in str(caught.value)


@pytest.mark.parametrize("block", _of("excerpt"), ids=_ids(_of("excerpt")))
def test_an_excerpt_is_taken_from_its_file(block, tmp_path):
    source = ROOT / block.marker.split(":", 1)[1].strip()
    lines = {_code(line) for line in source.read_text(encoding="utf-8").splitlines()}
    for line in block.text.splitlines():
        if _code(line) and _code(line) != "…":
            assert _code(line) in lines, f"{block.where}: `{line.strip()}` is not in {source.name}"
    if block.lang == "toml":
        test_a_toml_block_is_a_valid_gait(block, tmp_path)


def _code(line: str) -> str:
    return " ".join(line.split("#", 1)[0].split())


@pytest.mark.parametrize("block", _of("fragment"), ids=_ids(_of("fragment")))
def test_a_fragment_loads_when_added_to_its_file(block):
    source = ROOT / block.marker.split(":", 1)[1].strip()
    spec = esm.loads(source.read_text(encoding="utf-8") + "\n" + block.text, block.where)
    assert spec.systems


# ---------------------------------------------------------------- command lines and usage


@pytest.mark.parametrize("block", _of("commands"), ids=_ids(_of("commands")))
def test_command_lines_parse_and_name_files_that_exist(block):
    parser = build_parser()
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    written: set[str] = set()
    for line in block.text.splitlines():
        if line.startswith("make "):
            for target in line.split()[1:]:
                assert re.search(rf"^{re.escape(target)}:", makefile, re.M), f"{block.where}: no `make {target}`"
            continue
        args = parser.parse_args(shlex.split(line)[1:])
        for name in ("file", "spec", "gait", "trace"):
            value = getattr(args, name, None)
            if value is not None:
                assert value in written or (ROOT / value).exists(), f"{block.where}: {value} does not exist"
        written.update(v for k in ("output", "trace_out", "footfall") if (v := getattr(args, k, None)))


def _usages() -> list[tuple[str, str]]:
    found = []
    for path in DOCS:
        text = path.read_text(encoding="utf-8")
        for m in USAGE.finditer(text):
            if re.search(r" \[-", m.group()):
                found.append((f"{path.relative_to(ROOT)}:{text[:m.start()].count(chr(10)) + 1}", m.group()))
    return found


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_every_command_has_a_usage_line():
    assert {u.split()[1] for _, u in _usages()} >= set(_subparsers())


@pytest.mark.parametrize("where, usage", _usages(), ids=[w for w, _ in _usages()])
def test_a_usage_line_lists_every_option_with_its_choices(where, usage):
    parser = _subparsers()[usage.split()[1]]
    shown = dict(re.findall(r"(?<![\w-])(--?[a-z][\w-]*)(?: ([^\s\]]+))?", usage))
    for action in parser._actions:
        if not action.option_strings or isinstance(action, argparse._HelpAction):
            continue
        named = [o for o in action.option_strings if o in shown]
        assert named, f"{where}: the usage line misses {'/'.join(action.option_strings)}"
        if action.choices:
            assert shown[named[0]].split("|") == list(action.choices), \
                f"{where}: {named[0]} takes {'|'.join(action.choices)}"
        elif action.metavar:
            assert shown[named[0]] == action.metavar, f"{where}: {named[0]} {action.metavar}, as in --help"
    known = {o for a in parser._actions for o in a.option_strings}
    assert set(shown) <= known, f"{where}: options the parser does not have: {set(shown) - known}"


# ---------------------------------------------------------------- shell


@pytest.mark.parametrize("block", _of("shell"), ids=_ids(_of("shell")))
def test_shell_lines_run_and_print_what_the_docs_say(block, scratch):
    import subprocess
    import sys

    programs = {line.split()[0] for line in block.text.splitlines() if line.strip()}
    missing = [p for p in programs if not p.startswith("./") and shutil.which(p) is None
               and p != "esm"]
    if missing:
        pytest.skip(f"needs {', '.join(sorted(missing))}")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    done = subprocess.run(["bash", "-e", "-c", block.text], cwd=scratch, env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    expected = block.marker.split(":", 1)[1].strip()
    assert expected in done.stdout, f"{block.where}: `{expected}` not in\n{done.stdout[-2000:]}"


# ---------------------------------------------------------------- python, toml, json


@pytest.mark.parametrize("block", _of("python"), ids=_ids(_of("python")))
def test_a_python_block_runs_and_its_shown_values_hold(block, scratch, capsys):
    if "drawing" in block.text and shutil.which("dot") is None:
        pytest.skip("needs Graphviz's dot")
    exec(compile(_with_assertions(block.text), block.where, "exec"), {"__name__": "__docs__"})
    capsys.readouterr()


def _with_assertions(source: str) -> ast.Module:
    """The block, with each `expression  # value` statement turned into an assertion."""
    tree = ast.parse(source)
    lines = source.splitlines()
    for i, node in enumerate(tree.body):
        if isinstance(node, ast.Expr) and "#" in lines[node.end_lineno - 1]:
            shown = lines[node.end_lineno - 1].split("#", 1)[1].strip()
            try:
                value = ast.parse(shown, mode="eval").body
                ast.literal_eval(value)
            except (SyntaxError, ValueError):
                continue
            check = ast.Assert(ast.Compare(node.value, [ast.Eq()], [value]), ast.Constant(f"not {shown}"))
            tree.body[i] = ast.copy_location(check, node)
    return ast.fix_missing_locations(tree)


@pytest.mark.parametrize("block", _of("toml"), ids=_ids(_of("toml")))
def test_a_toml_block_is_a_valid_gait(block, tmp_path):
    from esm.actors.scenefile import load_scene
    from esm.motion.gaitfile import load_gait

    path = tmp_path / "gait.toml"
    path.write_text(block.text, encoding="utf-8")
    # A block with actors is a scene file (docs/scenes.md), any other a gait file.
    (load_scene if "[actors." in block.text else load_gait)(str(path))


@pytest.mark.parametrize("block", _of("json"), ids=_ids(_of("json")))
def test_a_json_block_is_valid_json(block):
    if "…" not in block.text:
        json.loads(block.text)


@pytest.mark.parametrize("block", _of("step"), ids=_ids(_of("step")))
def test_a_step_shown_is_a_step_of_the_counterexample(block):
    spec = esm.load(ROOT / block.marker.split(":", 1)[1].strip())
    shown = json.loads(block.text)
    steps = spec.check().violations[0].trace.to_dict()["steps"]
    assert steps[shown["index"] - 1] == shown


def test_the_docs_examples_say_what_the_tool_does():
    """The conventions above are in force: at least one block of each kind is checked."""
    kinds = {_kind(b) for b in BLOCKS}
    assert {"session", "spec", "excerpt", "fragment", "commands", "usage", "python", "json",
            "step"} <= kinds
    assert os.path.exists(ROOT / "docs/typo.esm")
